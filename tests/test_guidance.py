"""Paths and the line-of-sight guidance (control/guidance.py) against plane geometry."""
from __future__ import annotations

import numpy as np
import pytest

from tethered_uav.control.guidance import Guidance, Path, from_table
from tethered_uav.scenarios import config


def test_lawnmower_geometry():
    p = Path.lawnmower(4, 100.0, 20.0, lead_in=40.0)
    seg = np.linalg.norm(np.diff(p.points, axis=0), axis=1)
    assert np.isclose(seg[p.legs].sum(), 400.0) and p.legs.sum() == 4
    ys = sorted({round(float(y), 9) for (x, y), leg in zip(p.points[1:], p.legs) if leg})
    assert ys == [0.0, 20.0, 40.0, 60.0]
    turn = p.points[2:24]                                   # the first half circle, centre (140, 10)
    np.testing.assert_allclose(np.linalg.norm(turn - [140.0, 10.0], axis=1), 10.0)


def test_projection_signs_and_distances():
    p = Path.lawnmower(2, 100.0, 20.0, lead_in=40.0)
    i, s, e, chi = p.project((90.0, 3.0))
    assert p.legs[i] and np.isclose(e, 3.0) and np.isclose(chi, 0.0) and np.isclose(s, 90.0)
    i, s, e, chi = p.project((90.0, 23.0), i0=i)            # the next leg is beyond the window
    assert i == 1 and np.isclose(e, 23.0)
    i, s, e, chi = p.project((90.0, 23.0), i0=int(np.flatnonzero(p.legs)[1]))  # it runs towards -x
    assert p.legs[i] and np.isclose(e, -3.0) and np.isclose(abs(chi), np.pi)
    c = Path.circle((5.0, -2.0), 30.0, n=120)               # 3 deg chords: sagitta 0.01 m
    i, s, e, chi = c.project((5.0 + 32.0 / np.sqrt(2), -2.0 - 32.0 / np.sqrt(2)))
    assert np.isclose(e, -2.0, atol=0.02)                   # outside a counter-clockwise circle: right
    assert np.isclose(s, 30.0 * np.pi / 4, atol=0.05) and np.isclose(chi, np.pi / 4, atol=np.radians(1.6))


def test_line_of_sight_turns_back_to_the_path():
    g = Guidance(Path.waypoints([[0, 0], [100, 0]]), speed=2.0, lookahead=10.0, k_i=0.0)
    assert np.isclose(g.step(0.0, (50.0, 10.0)), -np.pi / 4)            # atan(10 / 10) to the right
    assert np.isclose(g.step(0.02, (50.0, -5.0)), np.arctan(0.5))
    x, _ = g.path.at([0.0, 50.0, 500.0])
    np.testing.assert_allclose(x, [[0, 50, 100], [0, 0, 0]])


def test_integral_grows_against_a_steady_offset():
    g = Guidance(Path.waypoints([[0, 0], [1000, 0]]), speed=2.0, k_i=0.5)
    first = g.step(0.0, (10.0, 2.0))
    for k in range(1, 500):
        last = g.step(0.02 * k, (10.0 + 0.04 * k, 2.0))
    assert last < first < 0                                  # steers harder right as the offset stays


def test_bad_path_tables():
    with pytest.raises(ValueError, match="path.kind"):
        from_table({"kind": "spiral"}, 0.02)
    with pytest.raises(ValueError, match="path.lawnmower"):
        from_table({"kind": "lawnmower", "legs": 0}, 0.02)
    with pytest.raises(config.ConfigError, match="path.points"):
        config.load("S1_survey", ["path.points=[[0, 0]]"])
    assert config.load("S1_survey").path["legs"] == 4


def test_crab_angle_cancels_the_current_across_the_path():
    """On the path (e = 0), with 1 m/s across at 2 m/s along: the pull turns into the current by
    asin(1/2) = 30 deg, so that the buoy's ground velocity (2 m/s along its heading plus the current)
    has no component across the path."""
    g = Guidance(Path.waypoints([[0, 0], [100, 0]]), speed=2.0, current=(1.0, np.pi / 2))
    chi = g.step(0.0, (10.0, 0.0))
    assert np.isclose(chi, -np.pi / 6)
    ground = 2.0 * np.array([np.cos(chi), np.sin(chi)]) + [0.0, 1.0]
    assert np.isclose(ground[1], 0.0) and ground[0] > 0


def test_past_the_end_is_not_on_a_leg():
    g = Guidance(Path.waypoints([[0, 0], [100, 0]]), speed=2.0)
    g.step(0.0, (50.0, 1.0))
    g.step(0.02, (120.0, 0.0))                                # beyond the last point
    assert g.log["leg"] == [True, False]
