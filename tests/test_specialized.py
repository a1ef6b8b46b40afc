"""The plant step built with some inputs as constants (``Model.specialized``, ``hybrid.fixed_inputs``)
against the generated functions as they are: the same values, less work, the fixed entries unread."""
from __future__ import annotations

import numpy as np
import pytest

from tethered_uav.model.environment import Waves
from tethered_uav.model.generated import load
from tethered_uav.sim import hybrid

AUTHORS_SWITCHES = {"yaw_pitch_coupling": 1.0, "skin_friction_per_axis": 1.0, "skin_friction_rotational": 0.0}
TUNED_SWITCHES = {"yaw_pitch_coupling": 0.0, "skin_friction_per_axis": 0.0, "skin_friction_rotational": 1.0}


@pytest.fixture(scope="module")
def m():
    return load()


def _point(m, seed: int = 1):
    """A state off every symmetry, one wave (components 2-4 unused), a current and wind."""
    rng = np.random.default_rng(seed)
    names = m.manifest["state_slack"]
    z = np.concatenate([rng.normal(0, 0.3, len(names)), [60.0, 0.1, -0.2, 0.05]])
    z[names.index("r")], z[names.index("z_b")], z[names.index("alpha")] = 5.0, 0.05, 0.8
    env = m.env_vector(Waves(A=(0.75,), T=(5.7,), psi_w=(0.3,), sigma=(1.0,)), 1.0, 3.0, (-5.0, 1.0))
    return z, np.array([62.0, 0.3, -0.1, 0.2]), env


def _fixed(m, switches, env):
    return hybrid.fixed_inputs(m, {**dict(zip(m.manifest["params"], m.param_vector())), **switches}, env)


@pytest.mark.parametrize("switches", [AUTHORS_SWITCHES, TUNED_SWITCHES], ids=["authors", "tuned"])
@pytest.mark.parametrize("name", ["step_taut", "step_slack_paper"])
def test_the_folded_step_gives_the_generated_steps_values(m, name, switches):
    z, u, env = _point(m)
    p = m.param_vector(switches)
    fixed = dict(_fixed(m, switches, env))
    args = (z, u, p, 0.7, env, 0.002, [0.05, 120.0])
    ref = m.casadi(name)(*args)
    ref = ref if isinstance(ref, tuple) else (ref,)
    # the fixed entries are not read: other switch values and a wave 2 in p and env change nothing
    p_other = m.param_vector({k: 1.0 - v for k, v in switches.items()})
    env_other = env.copy()
    env_other[list(m.manifest["env"]).index("A_2")] = 0.5
    got = m.specialized(name, fixed)(z, u, p_other, 0.7, env_other, 0.002, [0.05, 120.0])
    got = got if isinstance(got, tuple) else (got,)
    for a, b in zip(ref, got):
        a, b = np.asarray(a), np.asarray(b)
        assert np.max(np.abs(a - b) / np.maximum(np.abs(a), 1.0)) < 1e-13


def test_folding_drops_the_untaken_branches_and_the_unused_waves(m):
    _, _, env = _point(m)
    full = m.casadi("step_taut_paper").n_instructions()
    switches_only = m.specialized("step_taut_paper", TUNED_SWITCHES).n_instructions()
    with_waves = m.specialized("step_taut_paper", dict(_fixed(m, TUNED_SWITCHES, env))).n_instructions()
    assert with_waves < switches_only < 0.9 * full


def test_fixed_inputs_name_the_switches_and_the_unused_waves(m):
    _, _, env = _point(m)
    names = [k for k, _ in _fixed(m, TUNED_SWITCHES, env)]
    assert names[:3] == list(TUNED_SWITCHES)
    assert "A_1" not in names and {"A_2", "omega_3", "sigma_4"} <= set(names) and "wet" not in names


def test_an_unknown_fixed_entry_is_named(m):
    with pytest.raises(KeyError, match="no_such"):
        m.specialized("aux", {"no_such": 1.0})


def test_only_the_outputs_asked_for(m):
    z, _, env = _point(m)
    x, p = z[:-4], m.param_vector()
    f = m.specialized("aux", None, ("Upsilon_im", "r_u"))
    assert f.name_out() == ["Upsilon_im", "r_u"]
    assert f.n_instructions() < m.casadi("aux").n_instructions() / 2
    ref = dict(zip(m.casadi("aux").name_out(), m.casadi("aux")(x, p, 0.3, env)))
    got = f(x, p, 0.3, env)
    assert np.allclose(np.asarray(got[0]), np.asarray(ref["Upsilon_im"]), rtol=1e-14, atol=0)
    assert np.allclose(np.asarray(got[1]), np.asarray(ref["r_u"]), rtol=1e-14, atol=0)


def test_the_runtime_names_every_plant_switch_of_the_derivation():
    """The runtime's list of plant switches (each validated in {0, 1} and built into the step as a constant by
    ``fixed_inputs``) is the derivation's, where each switch is defined: a switch added there and not here would
    be neither checked nor folded."""
    from derivation import symbols
    from tethered_uav.model import parameters
    assert parameters.SWITCHES == symbols.SWITCHES
    assert all(k in load().manifest["params"] for k in parameters.SWITCHES)


def test_a_folded_step_is_kept_in_the_cache_and_a_damaged_copy_or_other_code_builds_it_again(tmp_path, monkeypatch):
    import casadi as ca

    from tethered_uav.model.generated import Model

    monkeypatch.setenv("TETHERED_UAV_CACHE", str(tmp_path))
    fixed = dict(_fixed(Model(), TUNED_SWITCHES, _point(Model())[2]))
    built = Model().specialized("step_taut_paper", fixed)
    kept = list((tmp_path / "specialized").glob("step_taut_paper-*.casadi"))
    assert len(kept) == 1

    def code(f):
        g = ca.CodeGenerator("f.c")
        g.add(f)
        return g.dump()
    loaded = Model().specialized("step_taut_paper", fixed)           # a new model: from the file
    assert code(loaded) == code(built)
    z, u, env = _point(Model())
    args = (z, u, Model().param_vector(TUNED_SWITCHES), 0.7, env, 0.002, [0.05, 120.0])
    for a, b in zip(loaded(*args), built(*args)):
        assert np.array_equal(np.asarray(a), np.asarray(b))

    text = kept[0].read_text()
    kept[0].write_text(text.replace("1", "2", 1) if "1" in text.partition("\n")[2] else text[:-10])
    again = Model().specialized("step_taut_paper", fixed)            # damaged: built again, file replaced
    assert code(again) == code(built)
    assert kept[0].read_text() == text
    from tethered_uav.model import generated
    monkeypatch.setattr(generated, "_code", lambda: "other code")          # the module that builds it, changed
    Model().specialized("step_taut_paper", fixed)
    assert len(list((tmp_path / "specialized").glob("step_taut_paper-*.casadi"))) == 2
