"""Issue 5's acceptance, from full runs: C1 (noise on, seed 0) against the authors' own run, and
C2 against its own references."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tethered_uav.io import compare
from tethered_uav.scenarios.run import simulate_compiled

REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference" / "C1.csv"


@pytest.fixture(scope="module")
def c1():
    run = simulate_compiled("C1", seed=0)
    return run.status, compare.metrics(run.table)


def test_c1_meets_the_bounds_against_the_reference(c1):
    status, ours = c1
    ref = compare.metrics(compare.load_csv(REFERENCE, compare.Z_OFFSET_REFERENCE))
    assert status == "completed" and ours["duration (s)"] >= 100.0 - 0.02 - 1e-9
    assert abs(ours["first taut (s)"] - ref["first taut (s)"]) <= 1.5
    assert ours["RMS u_b - u_b_ref (m/s)"] <= 0.05
    assert ours["RMS alpha error (deg)"] <= 1.0
    assert ours["RMS azimuth error (deg)"] <= 0.5
    assert abs(ours["tension mean (N)"] / ref["tension mean (N)"] - 1) <= 0.2
    assert ours["max altitude error (m)"] <= 0.35
    assert abs(ours["buoy path (m)"] / ref["buoy path (m)"] - 1) <= 0.1


def test_c2_runs_to_100_s_and_meets_the_same_tracking_bounds():
    """With the buoy acceleration of (58)'s radial row filtered as in (53) (0.2 s), the surge error
    was 0.126 m/s, almost all of it in the head seas of 55-75 s (MODEL.md, "Buoy acceleration")."""
    run = simulate_compiled("C2", seed=0)
    m = compare.metrics(run.table)
    assert run.status == "completed" and m["duration (s)"] >= 100.0 - 0.02 - 1e-9
    assert m["RMS u_b - u_b_ref (m/s)"] <= 0.05
    assert m["RMS alpha error (deg)"] <= 1.0
    assert m["RMS azimuth error (deg)"] <= 0.5
    assert m["max altitude error (m)"] <= 0.35


def test_e6_with_the_long_tether_stays_coupled_and_tracks_its_surge():
    """S2 (l = 15 m) in calm water: once coupled, the tether stays taut and u_b follows 3 m/s (with a
    0.5 s blend between the laws it snapped and slackened every 2 s for a minute, u_b up to 6 m/s)."""
    run = simulate_compiled("E6", seed=0, duration=120.0)
    d = run.table
    w = (d["t"] >= 40) & (d["t"] <= 120)
    assert run.status == "completed" and d["coupled"][w].mean() > 0.97
    assert np.sqrt(np.mean((d["u_b"][w] - d["u_b_ref"][w]) ** 2)) < 0.1 and d["u_b"][w].max() < 3.3


@pytest.mark.parametrize("seed", [1, 2])
def test_e7_keeps_its_buoy_through_the_start_and_couples(seed):
    """The 1.65 m wave at r = 3.5 m: with the full tilt-rate feedforward under the position law the
    pitch chattered, r overshot to l and the snap lifted the buoy at about 4 s with these seeds
    (MODEL.md, "Starts in waves")."""
    run = simulate_compiled("E7", seed=seed, duration=40.0)
    d = run.table
    assert run.status == "completed"
    assert d["immersed_volume"].min() > 0 and d["coupled"][d["t"] >= 30].max() == 1.0
