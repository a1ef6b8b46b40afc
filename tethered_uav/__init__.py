"""Tethered UAV-buoy toolkit: the runtime (compiled dynamics, simulator, DSVCS controller)."""
from .errors import TetheredUAVError
from .version import __version__

__all__ = ["run", "run_many", "load_scenario", "RunResult", "TetheredUAVError", "__version__"]


def __getattr__(name: str):
    """``run``, ``run_many``, ``load_scenario`` and ``RunResult`` load the model on first use only."""
    if name in ("run", "run_many", "load_scenario"):
        from . import api
        return getattr(api, name)
    if name == "RunResult":
        from .io.results import RunResult
        return RunResult
    raise AttributeError(f"module 'tethered_uav' has no attribute {name!r}")
