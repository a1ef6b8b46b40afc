"""Work on a Dask distributed cluster (``montecarlo --dask``, ``sweep --dask``, ``api.run_many``): its errors,
each one line; ``each`` runs a function over items in local processes or on the cluster.

``pool(address)`` connects to the scheduler at ``address`` (``DaskUnavailable`` if none answers within
``DASK_TIMEOUT``; ``DaskMissing`` without Dask installed) and yields a ``Pool`` whose ``results`` maps a
function over items on the cluster's workers and gives the results in the items' order; a result that
does not come back (a worker died, the scheduler went away, the function raised there) is ``DaskLost``,
naming the item, after the results before it.
"""
from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from ..errors import TetheredUAVError
from . import workers

DASK_TIMEOUT = 5.0           # s to wait for a Dask scheduler to answer


class DaskMissing(ImportError):
    """``dask=...`` without Dask installed."""


class DaskUnavailable(TetheredUAVError):
    """No Dask scheduler answered at the address within ``DASK_TIMEOUT``."""


class DaskLost(TetheredUAVError):
    """A piece of work did not come back from the Dask cluster (a worker died, the scheduler went away, ...)."""


def _first_line(err: BaseException) -> str:
    return str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__


class Pool:
    """The workers of one connected cluster."""

    def __init__(self, client, address: str):
        self.client, self.address = client, address

    def results(self, fn: Callable[[Any], Any], items: Iterable, labels: Iterable[str], kept: str) -> Iterator:
        """fn of every item, on the workers, in the items' order; ``labels`` name the items in a ``DaskLost``
        message, ``kept`` says what is kept of the work before it."""
        items = list(items)
        for label, future in zip(labels, self.client.map(fn, items, pure=False)):
            try:
                yield future.result()
            except Exception as err:            # the cluster's failure, not a run's (a run's stop is its status)
                raise DaskLost(f"--dask {self.address}: {label} did not come back ({type(err).__name__}: "
                               f"{_first_line(err)}); {kept}") from None


@contextlib.contextmanager
def pool(address: str) -> Iterator[Pool]:
    """A ``Pool`` on the cluster whose scheduler is at ``address`` (tcp://HOST:PORT)."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise DaskMissing("--dask needs Dask: pip install 'tethered-uav[dask]'") from None
    try:
        client = Client(address, timeout=DASK_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as err:
        raise DaskUnavailable(f"--dask {address}: no Dask scheduler answered within {DASK_TIMEOUT:g} s "
                              f"({_first_line(err)})") from None
    with client:
        yield Pool(client, address)


def each(fn: Callable[[Any], Any], items: Iterable, labels: Iterable[str], kept: str, jobs: int = 1,
         dask: str | None = None) -> Iterator:
    """fn of every item, in the items' order: here (``jobs`` 1), in ``jobs`` local processes, or on the workers
    of the Dask cluster at ``dask`` (``labels`` and ``kept`` for its ``DaskLost``)."""
    if dask is not None:
        with pool(dask) as cluster:
            yield from cluster.results(fn, items, labels, kept)
    elif jobs <= 1:
        yield from map(fn, items)
    else:
        with workers.pool(jobs) as local:
            yield from local.map(fn, items)
