"""The authors' sensor chain (control.sensor_chain) against authors-code.md, "Sensor chain, as coded",
and the replay of their logged errors (../shared/reference/C1_sensor_errors.csv.gz)."""
from __future__ import annotations

import gzip
import math
from pathlib import Path

import numpy as np
import pytest

from tethered_uav import cli
from tethered_uav.control import sensor_chain as sc
from tethered_uav.control.sensors import COLUMNS, RATE_SIGNALS, SIGNALS, SensorSpec, draw
from tethered_uav.errors import ResultsFileError, TetheredUAVError
from tethered_uav.scenarios import config, presets

LOG = Path(__file__).resolve().parents[2] / "shared" / "reference" / "C1_sensor_errors.csv.gz"
needs_log = pytest.mark.skipif(not LOG.exists(), reason="the authors' logged errors are not here")
FS = 500.0


# --- an independent transcription of the table, one sample at a time --------------------------------
def lpf(u, w):
    """LPF_w as their file discretises it: y[k] = e^(-w/500) y[k-1] + (1 - e^(-w/500)) u[k-1], y[0] = 0."""
    a, y = math.exp(-w / FS), np.zeros(len(u))
    for k in range(1, len(u)):
        y[k] = a * y[k - 1] + (1 - a) * u[k - 1]
    return y


def D(u):
    """The discrete derivative (u[k] - u[k-1]) * 500, the previous input 0 at the start."""
    d = np.zeros(len(u))
    for k in range(len(u)):
        d[k] = (u[k] - (u[k - 1] if k else 0.0)) * FS
    return d


def reference_chain(e: dict) -> dict:
    out = {"r": e["r"], "psi_b": np.zeros(len(e["r"]))}
    out["r_d"] = 0.5 * lpf(lpf(D(e["r"]), 15), 15)
    out["r_dd"] = 0.3 * lpf(lpf(D(out["r_d"]), 15), 15)
    for a in ("alpha", "varphi"):
        out[a] = e[a]
        out[a + "_d"] = 0.25 * lpf(lpf(D(e[a]), 15), 15)
        out[a + "_dd"] = 0.5 * lpf(D(out[a + "_d"]), 15)
    for x in ("x_u", "y_u", "z_u"):
        out[x] = e[x]
        out[x + "_d"] = 0.25 * lpf(D(e[x]), 15)
        out[x + "_dd"] = lpf(D(out[x + "_d"]), 15)
    for ang, rate in (("phi_u", "p_u"), ("theta_u", "q_u"), ("psi_u", "r_u")):
        out[ang] = out[rate] = e[ang]
    return out


def test_chain_is_the_table_of_authors_code_md():
    rng = np.random.default_rng(7)
    n = 3000
    scale = dict(zip(sc.PRIMARY, (1e-2, 1e-3, 1e-3, 5e-3, 5e-3, 5e-3, 2e-3, 2e-3, 2e-3)))
    e = {k: s * rng.standard_normal(n).cumsum() / 10 for k, s in scale.items()}   # non-zero from the first row
    got = sc.columns(sc.chain(np.column_stack([e[k] for k in sc.PRIMARY])))
    want = reference_chain(e)
    assert list(got) == list(sc.CHAIN_SIGNALS) and set(want) == set(sc.CHAIN_SIGNALS)
    for k in sc.CHAIN_SIGNALS:
        # rtol on every sample, atol only for the samples that cross zero (relative to the column's size)
        np.testing.assert_allclose(got[k], want[k], rtol=1e-12, atol=1e-12 * np.max(np.abs(want[k])), err_msg=k)


def test_sources_through_their_filters_and_the_hold():
    n = 2000
    held = sc.held_noise(n, seed=3)
    got = sc.primary_errors(n, seed=3)
    n_r, n_a, n_g, n_i = held.T
    want = {"r": lpf(n_r, 15), "alpha": lpf(n_a, 15), "varphi": lpf(n_a, 15), "phi_u": lpf(n_i, 60)}
    want.update({x: 0.5 * lpf(lpf(n_g, 15), 15) for x in ("x_u", "y_u", "z_u")})
    want["theta_u"] = want["psi_u"] = want["phi_u"]
    for j, k in enumerate(sc.PRIMARY):
        np.testing.assert_allclose(got[:, j], want[k], rtol=1e-12, atol=1e-15, err_msg=k)
    # held at the source's rate, one slow step late (zero over the first), the 500 Hz source undelayed
    for j, (_, _, rate, _) in enumerate(sc.SOURCES):
        N = round(FS / rate)
        blocks = held[:n - n % N, j].reshape(-1, N)
        assert np.all(blocks == blocks[:, :1])
        if N > 1:
            assert np.all(blocks[0] == 0) and np.all(blocks[1:, 0] != 0)
        else:
            assert np.all(held[:, j] != 0)


@needs_log
def test_the_delays_are_those_of_their_log():
    """Their logged errors, un-filtered (u[k-1] = (e[k] - a e[k-1]) / (1 - a)), are held on the same
    blocks as ours and start at the same rows: r and alpha at row 6 (100 Hz one step late), the
    attitude at row 1 (500 Hz, no delay). (Row numbers from 0, the first data row.)"""
    d = np.loadtxt(LOG, delimiter=",", skiprows=1, max_rows=400)
    ours = sc.primary_errors(400, seed=0)
    for col, name, w, N in (("e_r", "r", 15, 5), ("e_alpha", "alpha", 15, 5), ("e_phi_u", "phi_u", 60, 1)):
        e = d[:, 1 + list(sc.REPLAY_COLUMNS).index(col)]
        a = math.exp(-w / FS)
        u = (e[1:] - a * e[:-1]) / (1 - a)
        first = np.flatnonzero(e)[0]
        assert first == np.flatnonzero(ours[:, sc.PRIMARY.index(name)])[0] == (N + 1 if N > 1 else 1)
        if N > 1:
            blocks = u[:len(u) - len(u) % N].reshape(-1, N)
            # the log's 9 digits, amplified by 1/(1 - a) = 34, against held values of size sigma
            np.testing.assert_allclose(blocks, blocks[:, :1].repeat(N, 1), atol=1e-5 * np.abs(u).max())


# --- the drawn errors' size ---------------------------------------------------------------------------
def stationary(var: float, N: int, corners, scale: float, n: int = 6000) -> np.ndarray:
    """Autocovariance (lags -L..L) of white noise of variance var held over N samples (random phase:
    triangular autocovariance) through the ZOH low-passes of ``corners``, times ``scale``."""
    h = np.array([1.0])
    for w in corners:
        a = math.exp(-w / FS)
        j = np.arange(n)
        h = np.convolve(h, np.where(j >= 1, (1 - a) * a ** (j - 1.0), 0.0))[:n]
    tri = var * np.maximum(0.0, 1 - np.abs(np.arange(-N + 1, N)) / N)
    return np.convolve(np.correlate(scale * h, scale * h, "full"), tri)


SIZES = {   # primary error: source variance, hold, corners, scale; their run's figure (authors-code.md)
    "r": (1e-3, 5, (15,), 1.0, ("mav", 0.0065)),
    "alpha": (1e-5, 5, (15,), 1.0, ("mav", math.radians(0.038))),
    "x_u": (5e-4, 25, (15, 15), 0.5, ("mav", 0.004)),
    "phi_u": (1e-4, 1, (60,), 1.0, ("std", math.radians(0.14))),
}


@pytest.mark.parametrize("name", list(SIZES))
def test_drawn_errors_have_the_stationary_size_of_their_sources(name):
    """Sample std against the analytic one; the tolerance is 4 standard errors of a sample std of n
    correlated Gaussian samples, sigma * sqrt(sum_tau rho(tau)^2 / (2 n))."""
    var, N, corners, scale, _ = SIZES[name]
    g = stationary(var, N, corners, scale)
    g0 = g[len(g) // 2]
    n = 200_000                                  # 400 s
    e = sc.primary_errors(n, seed=11)[N * 40:, sc.PRIMARY.index(name)]    # past the start from rest
    se = math.sqrt(np.sum(g ** 2) / g0 ** 2 / (2 * len(e)))
    assert abs(e.std() / math.sqrt(g0) - 1) < 4 * se, (e.std(), math.sqrt(g0), se)
    assert abs(np.mean(np.abs(e)) / (math.sqrt(2 / math.pi * g0)) - 1) < 4 * se


@pytest.mark.parametrize("name", list(SIZES))
def test_the_sources_give_the_sizes_of_their_run(name):
    """The analytic size against authors-code.md's figures of their 100 s run: two significant digits
    (a rounding of up to 4.5 %) plus their run's own sampling error (at most 2 % for 100 s), 7 %; the
    GPS figure is given as "about 0.004", 10 %."""
    var, N, corners, scale, (kind, stated) = SIZES[name]
    g = stationary(var, N, corners, scale)
    s = math.sqrt(g[len(g) // 2])
    value = s if kind == "std" else s * math.sqrt(2 / math.pi)
    assert abs(value / stated - 1) < (0.10 if name == "x_u" else 0.07), (value, stated)


@needs_log
@pytest.mark.parametrize("col,name", [("e_r", "r"), ("e_alpha", "alpha"), ("e_phi_u", "phi_u")])
def test_their_logged_errors_have_the_size_of_these_sources(col, name):
    var, N, corners, scale, _ = SIZES[name]
    g = stationary(var, N, corners, scale)
    g0 = g[len(g) // 2]
    e = sc.read_replay(LOG, 50001)[:, list(sc.REPLAY_COLUMNS).index(col)]
    se = math.sqrt(np.sum(g ** 2) / g0 ** 2 / (2 * len(e)))
    assert abs(e.std() / math.sqrt(g0) - 1) < 4 * se


def test_shared_samples_and_no_heading_error():
    E = sc.columns(sc.authors_chain(3000, 1 / FS, seed=2))
    assert np.array_equal(E["alpha"], E["varphi"]) and np.array_equal(E["alpha_dd"], E["varphi_dd"])
    assert np.array_equal(E["x_u"], E["z_u"]) and np.array_equal(E["y_u_d"], E["z_u_d"])
    assert np.array_equal(E["phi_u"], E["psi_u"]) and np.array_equal(E["p_u"], E["phi_u"])
    assert not E["psi_b"].any() and E["r"].std() > 0 and E["x_u_dd"].std() > 0


# --- seeds, rates -------------------------------------------------------------------------------------
def test_seeded():
    a, b = sc.authors_chain(4000, 1 / FS, seed=5), sc.authors_chain(4000, 1 / FS, seed=5)
    assert np.array_equal(a, b)
    assert not np.allclose(a, sc.authors_chain(4000, 1 / FS, seed=6))
    np.testing.assert_array_equal(sc.authors_chain(2500, 1 / FS, seed=5), a[:2500])    # a longer draw starts alike
    assert not sc.authors_chain(100, 1 / FS, seed=5, enabled=False).any()


def test_slower_controller_takes_every_kth_sample():
    fast = sc.authors_chain(1001, 1 / FS, seed=1)
    np.testing.assert_array_equal(sc.authors_chain(101, 0.02, seed=1), fast[::10])
    with pytest.raises(TetheredUAVError, match="whole number"):
        sc.authors_chain(10, 1 / 60, seed=1)


# --- replay -------------------------------------------------------------------------------------------
@needs_log
@pytest.mark.parametrize("dt", [1 / FS, 0.02])
def test_replay_gives_their_errors_sign_flipped(dt):
    log = np.loadtxt(LOG, delimiter=",", skiprows=1, max_rows=20001)
    names = ("t", *sc.REPLAY_COLUMNS)
    step = round(dt * FS)
    n = 20000 // step + 1
    got = sc.columns(sc.authors_chain(n, dt, seed=4, replay=str(LOG)))
    for col, ours in sc.REPLAY_COLUMNS.items():
        np.testing.assert_array_equal(got[ours], -log[::step, names.index(col)], err_msg=col)
    assert np.array_equal(got["p_u"], got["phi_u"]) and not got["psi_b"].any()
    # the derived errors are the chain's of the replayed primary errors; the GPS part is the own draw's
    own = sc.primary_errors((n - 1) * step + 1, seed=4)
    own[:, [sc.PRIMARY.index(c) for c in sc.REPLAY_COLUMNS.values()]] = -log[:(n - 1) * step + 1, 1:7]
    np.testing.assert_array_equal(sc.chain(own)[::step], sc.authors_chain(n, dt, seed=4, replay=LOG))
    drawn = sc.columns(sc.authors_chain(n, dt, seed=4))
    for k in ("x_u", "y_u_d", "z_u_dd"):
        np.testing.assert_array_equal(got[k], drawn[k])


@needs_log
def test_replay_through_the_sensor_spec_and_the_padding_of_a_run():
    """sensors.draw as DSVCS calls it for C1 (100 s at 500 Hz: ceil(t_end/dt) + 2 periods, the last two
    past the run and past the file)."""
    spec = SensorSpec(model="authors_chain", replay=str(LOG), sample_rate_hz=FS, bias_fraction=0.0)
    err = draw(spec, 50002, seed=0, dt=1 / FS)
    assert err.shape == (50002, len(COLUMNS))
    chain = sc.columns(sc.authors_chain(50002, 1 / FS, seed=0, replay=LOG, pad=2))
    for k in RATE_SIGNALS:                  # the chain's rate errors reach the controller's draw
        np.testing.assert_array_equal(err[:, COLUMNS.index(k)], chain[k])
    r = sc.read_replay(LOG, 50001)[:, 0]
    np.testing.assert_array_equal(err[:50000, SIGNALS.index("r")], r[:50000])
    assert not err[:, SIGNALS.index("psi_b")].any()
    with pytest.raises(ResultsFileError, match="50001 rows, the run needs 50500"):
        draw(spec, 50502, seed=0, dt=1 / FS)
    with pytest.raises(ValueError, match="needs sensors.model"):
        SensorSpec(model="paper", replay=str(LOG))


def _write(path: Path, text: str) -> str:
    (gzip.open if path.suffix == ".gz" else open)(path, "wt").write(text)
    return str(path)


def _good(n: int, dt: float = 1 / FS, header: str = "t,e_r,e_alpha,e_varphi,e_phi_u,e_theta_u,e_psi_u,e_x_b") -> str:
    rows = "".join(f"{k * dt:.6g},{1e-3 * k},0,0,0,0,0,0\n" for k in range(n))
    return header + "\n" + rows


BAD = {
    "missing": ("t,e_r,e_alpha,e_varphi,e_phi_u,e_theta_u\n" + "0,0,0,0,0,0\n" * 20, "missing column e_psi_u"),
    "rate": (_good(20, dt=0.01), "not at 500 Hz: t steps by 0.01 s to data row 2"),
    "start": (_good(20).replace("\n0,", "\n0.5,", 1), "t starts at 0.5 s"),
    "jump": (_good(20).replace("\n0.02,", "\n0.03,"), "not at 500 Hz: t steps by 0.012 s to data row 11"),
    "nan": (_good(20).replace(",0.003,", ",nan,"), r"non-finite value nan in column e_r, data row 4 \(t = 0.006 s\)"),
    "inf": (_good(20).replace("0.004,0,0", "0.004,inf,0"), "non-finite value inf in column e_alpha"),
    "short": (_good(5), "5 rows, the run needs 11 at 500 Hz"),
    "text": (_good(20).replace(",0.003,", ",abc,"), "data row 4, column e_r: 'abc' is not a number"),
    "ragged": (_good(20).replace("0.003,0,0,0,0,0,0\n", "0.003,0,0\n"), "data row 4 has 4 fields, the header 8"),
    "empty": ("", "empty file"),
}


@pytest.mark.parametrize("case", list(BAD))
@pytest.mark.parametrize("suffix", [".csv", ".csv.gz"])
def test_bad_replay_files(tmp_path, case, suffix):
    text, message = BAD[case]
    path = _write(tmp_path / f"{case}{suffix}", text)
    with pytest.raises(ResultsFileError, match=message) as err:
        sc.authors_chain(11, 1 / FS, seed=0, replay=path)
    assert str(err.value).startswith(path) and "\n" not in str(err.value)


def test_good_small_file_and_unreadable_ones(tmp_path):
    path = _write(tmp_path / "ok.csv.gz", _good(11))
    np.testing.assert_allclose(sc.read_replay(path, 11)[:, 0], -1e-3 * np.arange(11))
    for name, what in (("absent.csv", "no such sensor-error file"), ("corrupt.csv.gz", "cannot read")):
        if name == "corrupt.csv.gz":
            (tmp_path / name).write_bytes(gzip.compress(_good(20).encode())[:60])
        with pytest.raises(ResultsFileError, match=what):
            sc.read_replay(tmp_path / name, 11)


def test_replay_option_in_scenario_files_and_set(tmp_path):
    path = _write(tmp_path / "short.csv", _good(5))
    sc_set = config.load("C1", ["preset=authors", "sensors.model=authors_chain", f"sensors.replay={path}"])
    assert sc_set.settings["sensors"]["replay"] == path
    spec = presets.sensor_spec(sc_set.settings, True, 500.0)
    assert spec.replay == path and spec.model == "authors_chain"
    toml = tmp_path / "s.toml"
    toml.write_text(f'name = "s"\nduration = 1.0\npreset = "authors"\n[sensors]\nmodel = "authors_chain"\n'
                    f'replay = "{path}"\n')
    assert config.load(toml).settings["sensors"]["replay"] == path
    assert presets.resolve("tuned")["sensors"]["replay"] == ""
    with pytest.raises(config.ConfigError, match="sensors.replay: expected str, got 3"):
        config.load("C1", ["sensors.model=authors_chain", "sensors.replay=3"])
    with pytest.raises(presets.PresetError, match="sensors.replay: expected a string, got 3"):
        presets.resolve("authors", sensors={"model": "authors_chain", "replay": 3})
    with pytest.raises(config.ConfigError, match="needs sensors.model = 'authors_chain'"):
        config.load("C1", [f"sensors.replay={path}"])


def test_cli_reports_a_bad_replay_file_with_exit_2(tmp_path, capsys):
    path = _write(tmp_path / "short.csv", _good(5))
    rc = cli.main(["run", "C1", "--preset", "authors", "--duration", "1", "--out", str(tmp_path / "o"),
                   "--set", "sensors.model=authors_chain", "--set", f"sensors.replay={path}"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err == f"tethered-uav: {path}: 5 rows, the run needs 500 at 500 Hz (to t = 0.998 s)"


# --- the GPS part recovered from their e_x_b, e_y_b, e_z_b and their run's state ----------------------

STATE = LOG.with_name("C1.csv")


def test_the_gps_source_is_inverted_exactly():
    """gps_source undoes the source's 0.5 LPF15(LPF15(.)) of a held draw, sample for sample."""
    e, held = sc.primary_errors(3001, 5)[:, sc.PRIMARY.index("x_u")], sc.held_noise(3001, 5)[:, 2]
    assert np.abs(sc.gps_source(e)[:-2] - held[:-2]).max() < 1e-12 * np.abs(held).max()


@needs_log
def test_their_gps_errors_recovered_from_the_buoy_estimate():
    """The three axes' UAV position errors, from e_b less the tether's part and the one-step lag, are one
    sequence (authors-code.md: one sample for x_u, y_u, z_u) to a tenth of its size (the lag left in: 2.6 times), and run back
    through the source's filters it is held over every 20 Hz step (to 4 % of the source's spread): what the
    chain's GPS source makes, of the size authors-code.md gives (about 0.004 m)."""
    n = 50001
    e = sc.gps_per_axis(LOG, STATE, n)
    mav = np.abs(e).mean(axis=1)
    assert np.all(np.abs(mav / 0.004 - 1) < 0.05), mav
    assert max(np.abs(e[i] - e[j]).mean() for i, j in ((0, 1), (0, 2), (1, 2))) < mav.min() / 10
    held = sc.gps_source(e.mean(axis=0))[:n - 1].reshape(-1, 25)
    assert held.std(axis=1).mean() < 0.04 * held.mean(axis=1).std()
    assert abs(held.mean(axis=1).std() / math.sqrt(5e-4) - 1) < 0.05            # n_g: variance 5e-4
    g = sc.recover_gps(LOG, STATE, n)
    assert np.abs(g + e.mean(axis=0)).mean() < 0.05 * np.abs(g).mean()           # ours measured minus true
    errors = sc.columns(sc.authors_chain(n, 1 / FS, 0, LOG, replay_gps=STATE))
    assert all(np.array_equal(errors[x], g) for x in ("x_u", "y_u", "z_u"))


def test_bad_gps_recovery_settings(tmp_path):
    with pytest.raises(config.ConfigError, match="sensors.replay_gps = 'x.csv' needs sensors.replay"):
        config.load("C1", ["preset=authors", "sensors.replay_gps=x.csv"])
    log = _write(tmp_path / "log.csv", "t,e_r,e_alpha,e_varphi,e_x_b,e_y_b,e_z_b\n"
                 + "".join(f"{k / FS:g},0,0,0,0,0,0\n" for k in range(5)))
    state = tmp_path / "state.csv"
    state.write_text("t,r,alpha_deg\n0,7,45\n")
    with pytest.raises(ResultsFileError, match="state.csv: missing columns varphi_deg, x_u, y_u, z_u"):
        sc.recover_gps(log, state, 5)
    state.write_text("t,r,alpha_deg,varphi_deg,x_u,y_u,z_u\n0,7,45,0,0,0,5\n0.004,7,45,0,0,0,5\n")
    with pytest.raises(ResultsFileError, match="its t must increase from 0 to at least 0.008 s"):
        sc.recover_gps(log, state, 5)
