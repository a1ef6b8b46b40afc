"""Parameter sets: Table 1, the systems of Section 4.4, and the rules of validate()."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tethered_uav.model.parameters import (
    SYSTEMS,
    TABLE1,
    ParameterError,
    parameters,
    validate,
)


def test_table1_validates_and_is_returned_in_table_order():
    validate(dict(TABLE1))
    p = parameters()
    assert p == TABLE1
    assert list(p) == list(TABLE1)


def test_table1_is_the_paper_table():
    assert (TABLE1["l"], TABLE1["m_b"], TABLE1["l_b"], TABLE1["h_b"]) == (7.0, 12.5, 0.8, 0.25)


@pytest.mark.parametrize("system, l, m_b", [("S1", 10.0, 16.0), ("S2", 15.0, 16.0)])
def test_systems_of_section_4_4(system, l, m_b):
    p = parameters(system)
    assert p["l"] == l and p["m_b"] == m_b
    others = {k for k in TABLE1 if k not in ("l", "m_b")}
    assert all(p[k] == TABLE1[k] for k in others)       # otherwise "same system as in Section 4"
    assert set(SYSTEMS) == {"table1", "S1", "S2"} and SYSTEMS["table1"] == {}


def test_overrides_apply_on_top_of_system():
    p = parameters("S2", {"m_b": 20, "rho_a": 1.2})
    assert p["l"] == 15.0 and p["m_b"] == 20.0 and p["rho_a"] == 1.2
    assert isinstance(p["m_b"], float)
    assert parameters(overrides={"m_u": np.float64(4.0)})["m_u"] == 4.0


def test_parameters_does_not_mutate_table1_or_systems():
    parameters("S1", {"l": 12.0})
    assert TABLE1["l"] == 7.0 and SYSTEMS["S1"]["l"] == 10.0


def _raises(overrides, *fragments, system="table1"):
    with pytest.raises(ParameterError) as e:
        parameters(system, overrides)
    msg = str(e.value)
    for f in fragments:
        assert f in msg, f"{f!r} not in {msg!r}"
    return msg


def test_error_is_value_error():
    assert issubclass(ParameterError, ValueError)


@pytest.mark.parametrize("name", ["m_u", "g", "nu_w", "x_GB", "x_GH_u"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_finite(name, bad):
    _raises({name: bad}, f"parameter {name} =", f"violates {name} is finite")


POSITIVE = ["m_u", "m_b", "J_u_xx", "J_u_yy", "J_u_zz", "J_b_xx", "J_b_yy", "J_b_zz",
            "l", "l_b", "h_b", "g", "rho_w", "rho_a", "nu_w", "Re_min"]
NON_NEGATIVE = ([f"a{i}{i}" for i in range(1, 7)] + [f"b{i}{i}" for i in range(1, 7)]
                + ["C_u1", "C_u2", "C_u3", "A_u1", "A_u2", "A_u3", "D_u4", "D_u5", "D_u6"])


@pytest.mark.parametrize("name", POSITIVE)
@pytest.mark.parametrize("bad", [0.0, -1.0])
def test_strictly_positive(name, bad):
    _raises({name: bad}, f"parameter {name} = {bad:g}", f"violates {name} > 0")


@pytest.mark.parametrize("name", NON_NEGATIVE)
def test_non_negative(name):
    _raises({name: -0.5}, f"parameter {name} = -0.5", f"violates {name} >= 0")
    assert parameters(overrides={name: 0.0})[name] == 0.0      # zero is allowed


def test_buoyancy_message_exact():
    msg = _raises({"m_b": 60})
    assert msg == ("parameter m_b = 60 violates m_b < rho_w * l_b * h_b * h_b = 50 "
                   "(a buoy heavier than the water it displaces sinks)")


def test_buoy_of_exactly_displaced_mass_is_rejected():
    p = TABLE1
    limit = p["rho_w"] * p["l_b"] * p["h_b"] * p["h_b"]
    _raises({"m_b": limit}, "parameter m_b = 50", "m_b < rho_w * l_b * h_b * h_b")
    assert parameters(overrides={"m_b": float(np.nextafter(limit, 0))})["m_b"] < limit


def test_buoyancy_uses_the_buoy_volume():
    # a smaller buoy cannot carry S1's 16 kg: 1000 * 0.5 * 0.18^2 = 16.2 kg passes, 0.17 fails
    assert parameters("S1", {"l_b": 0.5, "h_b": 0.18})["m_b"] == 16.0
    _raises({"l_b": 0.5, "h_b": 0.17}, "m_b < rho_w * l_b * h_b * h_b = 14.45", system="S1")


def test_tether_longer_than_hinge_offsets():
    # |r_GH,b| = 0.4 (Table 1); add |r_GH,u| = |(0.3, 0, 0.4)| = 0.5 -> l must exceed 0.9
    hinge = {"x_GH_u": 0.3, "z_GH_u": 0.4}
    assert parameters(overrides={**hinge, "l": 0.91})["l"] == 0.91
    _raises({**hinge, "l": 0.9}, "parameter l = 0.9", "violates l > |r_GH,b| + |r_GH,u| = 0.9")
    _raises({"l": 0.4}, "parameter l = 0.4", "l > |r_GH,b| + |r_GH,u| = 0.4")
    # the norm, not the sum of components, and signs do not matter
    _raises({"x_GH_b": -3.0, "y_GH_b": 4.0, "l": 5.0}, "l > |r_GH,b| + |r_GH,u| = 5")


def test_reynolds_floor_above_ittc_singularity():
    msg = _raises({"Re_min": 100}, "parameter Re_min = 100", "violates Re_min > 100")
    assert "singular at Re = 100" in msg
    _raises({"Re_min": 50}, "Re_min > 100")
    assert parameters(overrides={"Re_min": 101})["Re_min"] == 101.0


def test_unknown_system_lists_known_ones():
    _raises(None, "unknown system 'S3'", "'table1'", "'S1'", "'S2'", system="S3")
    _raises(None, "did you mean 'S1'?", system="s1")


def test_unknown_parameter_named_with_close_match():
    _raises({"mb": 16}, "unknown parameter 'mb'", "did you mean 'm_b'?")
    msg = _raises({"zzzz": 1.0}, "unknown parameter 'zzzz'")
    assert "did you mean" not in msg


@pytest.mark.parametrize("bad", ["16", None, True, 1 + 2j, [16.0]])
def test_wrong_type(bad):
    _raises({"m_b": bad}, "parameter m_b", "expected a real number")


def test_validate_rejects_incomplete_and_unknown_sets():
    p = dict(TABLE1)
    del p["nu_w"]
    with pytest.raises(ParameterError, match="missing parameter.*nu_w"):
        validate(p)
    with pytest.raises(ParameterError, match="unknown parameter 'J_u_x'"):
        validate({**TABLE1, "J_u_x": 1.0})


def test_validate_directly_checks_rules():
    with pytest.raises(ParameterError, match=r"m_b < rho_w \* l_b \* h_b \* h_b"):
        validate({**TABLE1, "rho_w": 100.0})    # 100 * 0.05 = 5 kg < 12.5 kg: sinks
