"""The one exception type of the package for anything a user gave or a file it met:
``TetheredUAVError`` (a ``ValueError``). Its message is one line naming the option, file or key;
the command line prints it as ``tethered-uav: MESSAGE`` and exits with 2.

Subclasses: ``ConfigError`` (scenario files, ``--set``, options and API arguments,
``scenarios.config`` and ``scenarios.ranges``), ``ParameterError`` (physical parameters, ``model.parameters``),
``OutputError`` (a place results cannot be written to), ``ResultsFileError`` (a results or
reference file that is cut, malformed or inconsistent), ``ControllerError`` (a plug-in controller
whose period, command or report is not what the simulator takes; it names the controller's class)
and ``CacheError`` (a compiled library
that cannot be loaded even after one rebuild).
"""
from __future__ import annotations


class TetheredUAVError(ValueError):
    """Bad input or a bad file: one line that names what and where."""


class ConfigError(TetheredUAVError):
    """A scenario file, override, option or argument that is malformed, unknown or out of range."""


class OutputError(TetheredUAVError):
    """An output place that is not a writable folder (or file)."""


class ResultsFileError(TetheredUAVError):
    """A results or reference file that is missing columns, cut mid-row or inconsistent with its JSON."""


class ControllerError(TetheredUAVError):
    """A plug-in controller (``control.base.Controller``) with a bad period, command or report."""


class CacheError(TetheredUAVError):
    """A compiled library of the cache that cannot be loaded even after one rebuild."""
