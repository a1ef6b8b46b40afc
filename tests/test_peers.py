"""Issue 28: every peer of ``benchmarks.peers`` (lambdify, PyDy, JAX, numba) evaluates the same taut model
as the generated ``f_taut``: (xdot, T) to 1e-10 relative at random states.

PyDy, JAX and numba are the ``[bench]`` extra, not the dev one (CI): without them their cases skip, and
the lambdify case alone costs the split of the residual into A and b and one lambdify. With them, their
builds (Cython, XLA, LLVM) make this a test of about a minute."""
from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from benchmarks import peers
from tethered_uav.model.generated import load

PACKAGE = {"baseline": "scipy", "pydy": "pydy", "jax": "jax", "numba": "numba"}


@pytest.mark.slow
@pytest.mark.xdist_group("verify")      # the SymPy model built once, by the worker of the verify checks
@pytest.mark.parametrize("key", list(peers.PEERS))
def test_peer_rhs_agrees_with_f_taut(key):
    if importlib.util.find_spec(PACKAGE[key]) is None:
        pytest.skip(f"{PACKAGE[key]} is not installed (the [bench] extra)")
    m = load()
    ref = peers.ours(m, None)
    try:
        peer = peers.PEERS[key]()
    except peers.PeerMissing as err:
        pytest.skip(str(err))
    cases = peers.random_states(m, np.random.default_rng(2028), 10)
    assert peers.disagreement(peer.rhs, ref.rhs, cases) <= peers.TOL


def test_a_wrong_rhs_is_caught():
    """The check can fail: f_taut with its tension off by one part in 1e9."""
    m = load()
    ref = peers.ours(m, None)
    wrong = lambda *c: (ref.rhs(*c)[0], ref.rhs(*c)[1] * (1 + 1e-9))    # noqa: E731
    cases = peers.random_states(m, np.random.default_rng(1), 3)
    assert peers.disagreement(wrong, ref.rhs, cases) > peers.TOL
