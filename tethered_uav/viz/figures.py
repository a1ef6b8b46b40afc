"""Result figures in the style of the paper's Section 4: states and inputs (Fig. 6), the buoy's
planar motion (Fig. 7) and an overlay of several runs' trajectories (Fig. 8).

Each ``*_figure`` function builds and returns a ``matplotlib.figure.Figure`` without pyplot (no
global state, nothing to close); the writers save it as ``<stem>.png`` and ``<stem>.pdf`` and
return both paths. ``cols`` is a run's columns as named in ``sim.columns.COLUMNS``.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from ..io.atomic import save_figure, write_all
from ..io.compare import load_csv

Cols = Mapping[str, np.ndarray]
SLACK_STYLE = {"color": "0.5", "alpha": 0.15, "lw": 0}
REF_STYLE = {"color": "k", "ls": "--", "lw": 0.9}


@dataclass(frozen=True)
class Panel:
    """One time-history panel: solid ``lines`` (named ``legend`` when there are several), dashed
    black ``refs``, all multiplied by ``scale``."""
    label: str
    lines: tuple[str, ...]
    refs: tuple[str, ...] = ()
    scale: float = 1.0
    legend: tuple[str, ...] = ()


DEG = 180.0 / np.pi
STATE_PANELS = (
    Panel(r"$u_b$ (m s$^{-1}$)", ("u_b",), ("u_b_ref",)),
    Panel(r"$r$ (m)", ("r",), ("r_ref",)),
    Panel(r"$\alpha$ (deg)", ("alpha_deg",), ("alpha_ref_deg",)),
    Panel(r"$\varphi$ (deg)", ("varphi_deg",), ("varphi_ref_deg",)),
    Panel(r"$z_b$ (m)", ("z_b",)),
    Panel(r"$\Upsilon_\mathrm{im}$ (m$^3$)", ("immersed_volume",)),
    Panel(r"$z_u$ (m)", ("z_u",), ("z_u_ref",)),
    Panel(r"$\phi_u$ (deg)", ("phi_u",), ("phi_u_cmd",), DEG),
    Panel(r"$\theta_u$ (deg)", ("theta_u",), ("theta_u_cmd",), DEG),
    Panel(r"$\psi_u$ (deg)", ("psi_u",), ("psi_u_cmd",), DEG),
    Panel(r"$T$ (N)", ("T",)),
    Panel(r"$u_1$ (N)", ("u1_cmd",)),
    Panel(r"$u_2, u_3, u_4$ (N m)", ("u2_cmd", "u3_cmd", "u4_cmd"), legend=("$u_2$", "$u_3$", "$u_4$")),
)


def slack_intervals(t: np.ndarray, coupled: np.ndarray) -> list[tuple[float, float]]:
    """Time intervals with a slack tether (coupled == 0): from the first slack sample to the
    next taut sample (or the last sample)."""
    slack = np.concatenate([[False], np.asarray(coupled) < 0.5, [False]])
    edges = np.flatnonzero(np.diff(slack.astype(int)))
    return [(float(t[a]), float(t[min(b, len(t) - 1)])) for a, b in zip(edges[::2], edges[1::2])]


def shade_slack(ax: Axes, cols: Cols) -> None:
    for a, b in slack_intervals(cols["t"], cols["coupled"]):
        ax.axvspan(a, b, **SLACK_STYLE)


def draw_panel(ax: Axes, cols: Cols, panel: Panel) -> None:
    """Lines solid, references dashed black, slack intervals shaded."""
    for i, key in enumerate(panel.lines):
        ax.plot(cols["t"], panel.scale * cols[key], color=f"C{i}", lw=1.0, gid=key)
    for key in panel.refs:
        ax.plot(cols["t"], panel.scale * cols[key], gid=key, **REF_STYLE)
    if panel.legend:
        ax.legend(ax.lines[:len(panel.legend)], panel.legend, fontsize=7, ncol=len(panel.legend))
    ax.set_ylabel(panel.label)
    ax.grid(alpha=0.3)
    shade_slack(ax, cols)


def states_figure(cols: Cols) -> Figure:
    """Fig. 6: states, references (dashed) and inputs against time; slack tether shaded."""
    fig = Figure(figsize=(10, 13), layout="constrained")
    axes = fig.subplots(-(-len(STATE_PANELS) // 2), 2, sharex=True).ravel()
    for ax, panel in zip(axes, STATE_PANELS):
        draw_panel(ax, cols, panel)
    for ax in axes[len(STATE_PANELS):]:
        fig.delaxes(ax)
    key = [Line2D([], [], color="C0", lw=1.0), Line2D([], [], **REF_STYLE), Patch(**SLACK_STYLE)]
    fig.legend(key, ["simulated", "reference", "slack tether"], loc="outside upper center", ncol=3)
    for ax in axes[len(STATE_PANELS) - 2:len(STATE_PANELS)]:
        ax.set_xlabel("t (s)")
        ax.xaxis.set_tick_params(labelbottom=True)
    return fig


def side_slip_deg(cols: Cols) -> np.ndarray:
    """The buoy's side-slip angle beta_b = atan2(v_b, u_b) in degrees (Fig. 7)."""
    return np.degrees(np.arctan2(cols["v_b"], cols["u_b"]))


def buoy_figure(cols: Cols) -> Figure:
    """Fig. 7: the buoy's path x_b-y_b, its surge, sway and speed, and its side-slip angle."""
    fig = Figure(figsize=(10, 7), layout="constrained")
    grid = fig.add_gridspec(2, 2)
    xy = fig.add_subplot(grid[:, 0])
    xy.plot(cols["x_b"], cols["y_b"], color="C0", lw=1.2, label="buoy")
    mark_ends(xy, cols)
    xy.set(xlabel=r"$x_b$ (m)", ylabel=r"$y_b$ (m)", aspect="equal", title="xy")
    xy.legend(fontsize=7)
    xy.grid(alpha=0.3)
    speed = dict(cols, V_b=np.hypot(cols["u_b"], cols["v_b"]), beta_deg=side_slip_deg(cols))
    vel, beta = fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1])
    draw_panel(vel, speed, Panel(r"velocity (m s$^{-1}$)", ("u_b", "v_b", "V_b"),
                                 legend=("$u_b$", "$v_b$", "$V_b$")))
    draw_panel(beta, speed, Panel(r"$\beta_b$ (deg)", ("beta_deg",)))
    vel.set_title("Vel.")
    vel.set_xlabel("t (s)")
    beta.set_xlabel("t (s)")
    return fig


def mark_ends(ax: Axes, cols: Cols, color: str = "k") -> None:
    """Start (circle) and end (square) of a buoy path."""
    ax.plot(cols["x_b"][0], cols["y_b"][0], "o", color=color, ms=5, label="start")
    ax.plot(cols["x_b"][-1], cols["y_b"][-1], "s", color=color, ms=5, label="end")


def trajectories_figure(runs: Mapping[str, Cols], baseline: str | None = None) -> Figure:
    """Fig. 8: the buoy paths of several runs overlaid, one colour each; ``baseline`` (a key of
    ``runs``) is drawn black and dashed underneath the others."""
    if baseline is not None and baseline not in runs:
        raise ValueError(f"baseline {baseline!r} is not one of the runs: {', '.join(runs)}")
    fig = Figure(figsize=(7, 6), layout="constrained")
    ax = fig.add_subplot()
    colours = iter(f"C{i}" for i in range(len(runs)))
    for name, cols in runs.items():
        style = {"color": "k", "ls": "--", "zorder": 1} if name == baseline else {"color": next(colours)}
        ax.plot(cols["x_b"], cols["y_b"], lw=1.2, label=name, **style)
        ax.plot(cols["x_b"][0], cols["y_b"][0], "o", ms=4, color=style["color"])
    ax.set(xlabel=r"$x_b$ (m)", ylabel=r"$y_b$ (m)", aspect="equal")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def save(fig: Figure, stem: Path | str) -> list[Path]:
    """Write ``<stem>.png`` and ``<stem>.pdf`` as a pair (both or neither replaced); returns their paths."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = figure_paths(stem)
    write_all([(p, lambda fh, fmt=p.suffix[1:]: fig.savefig(fh, format=fmt, dpi=120), True) for p in paths])
    return paths


def figure_paths(stem: Path | str) -> list[Path]:
    """``<stem>.png`` and ``<stem>.pdf``: what ``save`` writes."""
    stem = Path(stem)
    return [stem.with_name(stem.name + ext) for ext in (".png", ".pdf")]


def run_figure_paths(folder: Path | str, name: str, path: bool = False, line: bool = False) -> list[Path]:
    """What ``run_figures`` writes for the run ``name`` (``path``: a run on a world-frame path; ``line``: a run
    with a lumped tether's line)."""
    kinds = ("states", "buoy") + (("path",) if path else ()) + (("tether",) if line else ())
    return [p for k in kinds for p in figure_paths(Path(folder) / f"{name}_{k}")]


def states_and_inputs(cols: Cols, stem: Path | str) -> list[Path]:
    """Fig. 6 as PNG and PDF."""
    return save(states_figure(cols), stem)


def buoy_motion(cols: Cols, stem: Path | str) -> list[Path]:
    """Fig. 7 as PNG and PDF."""
    return save(buoy_figure(cols), stem)


def trajectories(runs: Mapping[str, Cols], stem: Path | str, baseline: str | None = None) -> list[Path]:
    """Fig. 8 as PNG and PDF."""
    return save(trajectories_figure(runs, baseline), stem)


def run_figures(folder: Path | str, name: str, cols: Cols | None = None, line: np.ndarray | None = None) -> list[Path]:
    """Figs. 6 and 7 of the run ``name`` in folder (its columns ``cols``, else those of
    ``folder/name.csv``, checked by ``load_csv``) as ``folder/name_states.*`` and ``folder/name_buoy.*``;
    for a run on a world-frame path also ``folder/name_path.*`` (``path_figure``), for a run with a lumped
    tether's ``line`` (rows, 3, N + 1) ``folder/name_tether.*`` (``tether_figure``)."""
    import json
    folder = Path(folder)
    cols = load_csv(folder / f"{name}.csv") if cols is None else cols
    out = states_and_inputs(cols, folder / f"{name}_states") + buoy_motion(cols, folder / f"{name}_buoy")
    meta_file = folder / f"{name}.json"
    meta = json.loads(meta_file.read_text()) if meta_file.is_file() else {}
    if "path" in meta:
        out += save(path_figure(cols, meta["path"]), folder / f"{name}_path")
    if line is not None:
        out += save(tether_figure(cols, line), folder / f"{name}_tether")
    return out


def tether_figure(cols: Cols, line: np.ndarray, shapes: int = 8) -> Figure:
    """A lumped tether: its shape at ``shapes`` instants in the vertical plane of the hinges' chord (the
    buoy's hinge at the origin, the sea's mean level dotted), and the tensions at both ends with the stretch."""
    fig = Figure(figsize=(11, 4.5))
    ax, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.3]})
    t = cols["t"]
    for k, i in enumerate(np.linspace(0, len(t) - 1, shapes).astype(int)):
        pts = line[i] - line[i][:, :1]
        chord = pts[:2, -1]
        ax.plot(np.hypot(*pts[:2]) * np.sign(pts[:2].T @ chord + 1e-12), line[i][2], "-o", ms=2, lw=1,
                color=f"C{k % 10}", label=f"t = {t[i]:.0f} s")
    ax.axhline(0.0, color="0.5", ls=":", lw=0.8)
    ax.set(xlabel="along the chord from the buoy's hinge (m)", ylabel=r"$z$ (m)")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    ax2.plot(t, cols["T"], lw=0.8, label=r"$T$ (UAV end)")
    ax2.plot(t, cols["T_b"], lw=0.8, label=r"$T_b$ (buoy end)")
    ax2.set(xlabel=r"$t$ (s)", ylabel="tension (N)")
    ax2.grid(alpha=0.3)
    ax3 = ax2.twinx()
    ax3.plot(t, 100 * cols["stretch"], color="0.4", lw=0.6, label="stretch")
    ax3.set(ylabel="stretch (%)", ylim=(-0.1, max(0.1, 1.2 * 100 * float(np.max(cols["stretch"])))))
    ax2.legend(handles=ax2.get_lines() + ax3.get_lines(), fontsize=8, loc="upper left")
    fig.tight_layout()
    return fig


def path_figure(cols: Cols, path: Mapping) -> Figure:
    """A world-frame path (survey legs bold), the buoy's track and the guidance's cross-track error."""
    fig = Figure(figsize=(11, 4.5))
    ax, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.3, 1]})
    pts, legs = np.asarray(path["points"]), np.asarray(path["legs"], bool)
    for i in range(len(legs)):
        ax.plot(pts[i:i + 2, 0], pts[i:i + 2, 1], color="0.3" if legs[i] else "0.7", lw=2.5 if legs[i] else 1)
    ax.plot(cols["x_b"], cols["y_b"], color="C0", lw=1, label="buoy")
    ax.plot(cols["x_u"], cols["y_u"], color="C1", lw=0.6, alpha=0.6, label="UAV")
    ax.set(xlabel=r"$x$ (m)", ylabel=r"$y$ (m)", aspect="equal")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    log = path["log"]
    t, e, leg = np.asarray(log["t"]), np.asarray(log["e"]), np.asarray(log["leg"], bool)
    ax2.plot(t, e, color="0.6", lw=0.8, label="off the legs")
    ax2.plot(t, np.where(leg, e, np.nan), color="C0", lw=1, label="on a leg")
    rms = path.get("cross_track_rms_legs")
    ax2.set(xlabel="t (s)", ylabel="cross-track error (m)",
            title=f"RMS on the legs {rms:.2f} m" if rms is not None else "")
    ax2.legend(fontsize=8)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def nmpc_comparison(runs: Mapping, path: Path) -> Path:
    """The NMPC against the DSVCS: u_b and its reference, the tension and the immersed volume, one
    column per case; ``runs[(case, controller)]`` has ``columns``."""
    cases = sorted({c for c, _ in runs})
    fig = Figure(figsize=(5.5 * len(cases), 8))
    axes = np.atleast_2d(fig.subplots(3, len(cases))).reshape(3, len(cases))
    for j, case in enumerate(cases):
        for ctl, color in (("dsvcs", "C1"), ("nmpc", "C0")):
            c = runs[case, ctl].columns
            axes[0, j].plot(c["t"], c["u_b"], color=color, lw=0.9, label=ctl)
            axes[1, j].plot(c["t"], c["T"], color=color, lw=0.7)
            axes[2, j].plot(c["t"], 1e3 * c["immersed_volume"], color=color, lw=0.7)
        c = runs[case, "nmpc"].columns
        axes[0, j].plot(c["t"], c["u_b_ref"], "k--", lw=0.8, label="u_b_ref")
        axes[0, j].set(title=case, ylabel="u_b (m/s)")
        axes[1, j].set(ylabel="T (N)")
        axes[2, j].set(ylabel="immersed volume (l)", xlabel="t (s)")
        axes[0, j].legend(fontsize=8)
    for a in axes.flat:
        a.grid(alpha=0.3)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    return save_figure(fig, path, dpi=110)


def compare_figure(ours: Mapping, ref: Mapping, path: Path) -> Path:
    """Ours over the reference run: six signals over time, the buoy's path and its sway."""
    return overlay_figure({"reference": ref, "ours": ours}, path, colors=("0.6", "C0"))


def overlay_figure(runs: Mapping[str, Mapping], path: Path, colors: tuple[str, ...] | None = None) -> Path:
    """Runs over each other, in order and labelled: six signals over time, the buoy's path and its sway."""
    panels = [("u_b", "u_b (m/s)"), ("alpha_deg", "alpha (deg)"), ("varphi_deg", "varphi (deg)"),
              ("T", "T (N)"), ("z_u", "z_u (m)"), ("theta_u", "theta_u (rad)")]
    colors = colors or tuple(f"C{i}" for i in range(len(runs)))
    fig = Figure(figsize=(11, 10))
    axes = fig.subplots(4, 2)
    for i, (label, d) in enumerate(runs.items()):
        style = {"color": colors[i], "lw": 1.5 if i == 0 else 1, "label": label}
        for ax, (k, _) in zip(axes.flat, panels):
            ax.plot(d["t"], d[k], **style)
        axes.flat[6].plot(d["x_b"], d["y_b"], **style)
        axes.flat[7].plot(d["t"], d["v_b"], **style)
    for ax, (_, ylabel) in zip(axes.flat, panels):
        ax.set_ylabel(ylabel)
        ax.set_xlabel("t (s)")
    axes.flat[0].legend()
    ax = axes.flat[6]
    ax.set_xlabel("x_b (m)")
    ax.set_ylabel("y_b (m)")
    ax.set_aspect("equal")
    axes.flat[7].set_ylabel("v_b (m/s)")
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)
