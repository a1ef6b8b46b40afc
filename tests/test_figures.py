"""Figures (Figs. 6-8) and the 3D animation: the files are valid PNG/PDF/GIF, the drawn data are
the run's columns, references are dashed, slack shading and side-slip are right, and the animated
sea surface at the buoy is the simulator's own zeta_at_buoy."""
from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest
from PIL import Image

from tethered_uav.scenarios import run as scenarios
from tethered_uav.sim.columns import COLUMNS, table
from tethered_uav.viz import animation, figures

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def cols() -> dict[str, np.ndarray]:
    """Synthetic run: 10 s at 10 Hz, the tether slack on [0, 2) and [5, 6), the buoy moving
    backward (beta = 180 deg) at first, then forward and sideways."""
    t = np.round(np.arange(0, 10.01, 0.1), 10)
    c = {k: np.sin(0.3 * t + i) for i, k in enumerate(COLUMNS)}
    c["t"] = t
    c["coupled"] = np.where((t < 2) | ((t >= 5) & (t < 6)), 0.0, 1.0)
    c["u_b"] = np.where(t < 2, -1.0, 0.5 * t)
    c["v_b"] = np.where(t < 2, 0.0, np.sin(t))
    return c


def assert_valid(paths, stem):
    assert [p.name for p in paths] == [stem.name + ".png", stem.name + ".pdf"]
    assert paths[0].read_bytes()[:8] == PNG_MAGIC
    assert paths[1].read_bytes()[:5] == b"%PDF-"


def line(ax, gid):
    (found,) = [ln for ln in ax.lines if ln.get_gid() == gid]
    return found


def test_slack_intervals():
    t = np.arange(7.0)
    assert figures.slack_intervals(t, np.array([0, 0, 1, 1, 0, 1, 0])) == [(0, 2), (4, 5), (6, 6)]
    assert figures.slack_intervals(t, np.ones(7)) == []


def test_states_figure_lines_references_units_and_shading(cols, tmp_path):
    fig = figures.states_figure(cols)
    axes = fig.axes
    assert len(axes) == len(figures.STATE_PANELS)
    for ax, panel in zip(axes, figures.STATE_PANELS):
        assert ax.get_ylabel().endswith(")") and "(" in ax.get_ylabel()            # a unit
        for key in panel.lines:
            ln = line(ax, key)
            assert ln.get_linestyle() == "-"
            np.testing.assert_array_equal(ln.get_xdata(), cols["t"])
            np.testing.assert_allclose(ln.get_ydata(), panel.scale * cols[key])
        for key in panel.refs:
            assert line(ax, key).get_linestyle() == "--"
        spans = sorted((p.get_x(), p.get_x() + p.get_width()) for p in ax.patches)
        np.testing.assert_allclose(spans, [(0.0, 2.0), (5.0, 6.0)])
    assert {"u_b_ref", "r_ref", "alpha_ref_deg", "varphi_ref_deg", "z_u_ref", "phi_u_cmd", "theta_u_cmd",
            "psi_u_cmd"} <= {ln.get_gid() for ax in axes for ln in ax.lines if ln.get_linestyle() == "--"}
    theta = next(ax for ax in axes if "theta_u" in ax.get_ylabel())
    np.testing.assert_allclose(line(theta, "theta_u").get_ydata(), np.degrees(cols["theta_u"]))   # deg
    assert all(ax.get_xlabel() == "t (s)" for ax in axes[-2:])
    assert_valid(figures.states_and_inputs(cols, tmp_path / "s"), tmp_path / "s")


def test_buoy_figure_path_velocity_and_side_slip(cols, tmp_path):
    xy, vel, beta = figures.buoy_figure(cols).axes
    path = xy.lines[0]
    np.testing.assert_array_equal(path.get_xdata(), cols["x_b"])
    np.testing.assert_array_equal(path.get_ydata(), cols["y_b"])
    assert xy.get_aspect() == 1.0
    start, end = xy.lines[1:3]
    assert (start.get_xdata()[0], start.get_ydata()[0]) == (cols["x_b"][0], cols["y_b"][0])
    assert (end.get_xdata()[0], end.get_ydata()[0]) == (cols["x_b"][-1], cols["y_b"][-1])
    np.testing.assert_allclose(line(vel, "V_b").get_ydata(), np.hypot(cols["u_b"], cols["v_b"]))
    b = line(beta, "beta_deg").get_ydata()
    np.testing.assert_allclose(b, np.degrees(np.arctan2(cols["v_b"], cols["u_b"])))
    assert np.allclose(b[cols["t"] < 2], 180.0)                          # moving backward, no sway
    assert_valid(figures.buoy_motion(cols, tmp_path / "b"), tmp_path / "b")


def test_trajectories_one_colour_each_baseline_dashed(cols, tmp_path):
    runs = {f"E{k}": dict(cols, x_b=cols["x_b"] + k, y_b=cols["y_b"] * k) for k in (1, 2, 3)}
    ax = figures.trajectories_figure(runs, baseline="E1").axes[0]
    paths = {ln.get_label(): ln for ln in ax.lines if not ln.get_label().startswith("_")}
    assert list(paths) == ["E1", "E2", "E3"]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["E1", "E2", "E3"]
    np.testing.assert_array_equal(paths["E3"].get_ydata(), runs["E3"]["y_b"])
    assert paths["E1"].get_linestyle() == "--" and paths["E1"].get_color() == "k"
    assert len({ln.get_color() for ln in paths.values()}) == 3
    with pytest.raises(ValueError, match="E9"):
        figures.trajectories_figure(runs, baseline="E9")
    assert_valid(figures.trajectories(runs, tmp_path / "traj"), tmp_path / "traj")


def test_run_figures_from_csv(cols, tmp_path):
    with (tmp_path / "X.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        w.writerows(np.column_stack([cols[k] for k in COLUMNS]).tolist())
    paths = figures.run_figures(tmp_path, "X")
    assert [p.name for p in paths] == ["X_states.png", "X_states.pdf", "X_buoy.png", "X_buoy.pdf"]
    assert all(p.parent == tmp_path and p.stat().st_size > 1000 for p in paths)


@pytest.fixture(scope="module")
def wave_run():
    """15 s of C2 (one wave component), its plant and columns."""
    plant, ctl, res = scenarios.simulate("C2", duration=15)
    return plant, table(plant, ctl, res)


def test_animation_sea_surface_is_the_simulators(wave_run):
    plant, cols = wave_run
    frames = animation.frames(cols, plant, fps=2, speedup=1.0, window=20.0)
    idx = animation.frame_indices(cols["t"], 2, 1.0)
    assert len(frames) == len(idx) == 30                                 # t = 0, 0.5, ..., 14.5 s
    c = animation.N_GRID // 2
    for f, i in zip(frames, idx):
        assert f.t == cols["t"][i]
        assert (f.sea_x[c, c], f.sea_y[c, c]) == pytest.approx((cols["x_b"][i], cols["y_b"][i]), abs=1e-12)
        assert f.sea_x[c, -1] - f.sea_x[c, 0] == pytest.approx(20.0)
    at_buoy = np.array([f.sea_z[c, c] for f in frames])
    np.testing.assert_allclose(at_buoy, cols["zeta_at_buoy"][idx], atol=1e-6)
    assert np.ptp(at_buoy) > 0.5                                         # the wave is there (A = 0.75 m)
    assert np.ptp(frames[0].sea_z) > 0.1                                 # and varies across the patch
    from tethered_uav.scenarios import config
    meta = {"scenario": "C2", "parameters": plant.params, "scenario_file": config.load("C2").data}
    again = animation.plant_for_run(meta)
    np.testing.assert_array_equal(again.p, plant.p)
    np.testing.assert_array_equal(again.env_at(3.0), plant.env_at(3.0))


def test_uav_attitude_matches_generated_body_axis(wave_run):
    from formulas import R1
    plant, _ = wave_run
    ez = plant.model["body_z_axis"]
    for angles in np.random.default_rng(1).uniform(-1.2, 1.2, (5, 3)):
        R = animation.body_to_world(plant, *angles)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(R, R1(*angles), atol=1e-12)
        np.testing.assert_allclose(R[:, 2], np.asarray(ez(angles)).ravel(), atol=1e-12)


def test_animate_writes_gif_with_one_frame_per_step(wave_run, tmp_path):
    plant, cols = wave_run
    path = animation.animate(cols, plant, tmp_path / "a.gif", fps=1, speedup=6.0)   # t = 0, 6, 12 s
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == 3


def test_scene_draws_slack_tether_dashed(wave_run):
    plant, cols = wave_run
    f = animation.frames(cols, plant, fps=1, speedup=15.0)[0]
    scene = animation.Scene(cols, 30.0, (-1.0, 6.0))
    for taut, style in ((False, "--"), (True, "-")):
        scene.draw(dataclasses.replace(f, taut=taut))
        assert scene.tether.get_linestyle() == style
        np.testing.assert_allclose(np.array(scene.tether.get_data_3d()).T, [f.buoy, f.uav])


def test_mp4_without_ffmpeg_and_unknown_format_are_clear_errors(wave_run, tmp_path, monkeypatch):
    plant, cols = wave_run
    monkeypatch.setattr(animation.shutil, "which", lambda name: None)
    with pytest.raises(ValueError, match="ffmpeg.*gif"):
        animation.animate(cols, plant, tmp_path / "a.mp4")
    with pytest.raises(ValueError, match="unknown animation format"):
        animation.animate(cols, plant, tmp_path / "a.avi")
    assert not list(tmp_path.iterdir())
