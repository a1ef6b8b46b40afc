"""3D animation of a run: the UAV with its body axes, the tether, the buoy and the moving sea
surface (11) around the buoy, the view following the buoy.

The sea surface comes from the generated ``sea_surface`` function of the run's Plant; build that
Plant from a results JSON with ``plant_for_run``. The geometry of every frame is computed first
(``frames``), then drawn; GIF is written with pillow, MP4 with ffmpeg when it is installed.
"""
from __future__ import annotations

import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.animation import FFMpegWriter, PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..io.atomic import atomic_path
from ..scenarios import config
from ..sim.plant import Plant

ARM = 0.04         # drawn length of each UAV body axis, as a fraction of the view's width
N_GRID = 21        # sea-surface nodes per side (odd: the centre node is at the buoy)
# path over all 12 edges of a box whose corners are numbered bottom 0-3, top 4-7 (see _box)
_BOX_PATH = [0, 1, 2, 3, 0, 4, 5, 1, 5, 6, 2, 6, 7, 3, 7, 4]


def plant_for_run(meta: Mapping) -> Plant:
    """The Plant of a results JSON (``RunResult.meta``): its scenario's environment and parameters."""
    sc = config.from_data(meta["scenario_file"], f"results of {meta['scenario']}")
    return Plant(dict(meta["parameters"]), env=sc.env, coupling=meta.get("coupling", "paper"))


def body_to_world(plant: Plant, phi: float, theta: float, psi: float) -> np.ndarray:
    """(1): R_1, the body frame to W (Z-X-Y Euler order), from the generated ``body_rotation``."""
    return np.asarray(plant.model["body_rotation"]([phi, theta, psi]))


def sea_surface(plant: Plant, x: np.ndarray, y: np.ndarray, t: np.ndarray) -> np.ndarray:
    """zeta(x, y, t) of (11) at many points in one call of the generated function (``map``)."""
    x, y, t = (np.ravel(a).astype(float) for a in np.broadcast_arrays(x, y, t))
    times, inverse = np.unique(t, return_inverse=True)
    env = np.column_stack([plant.env_at(float(tk)) for tk in times])[:, inverse]
    fn = plant.model["sea_surface"].map(x.size)
    return np.asarray(fn(np.vstack([x, y, np.zeros_like(x)]), t[None, :], plant.p, env)).ravel()


@dataclass(frozen=True)
class Frame:
    """The geometry of one frame, in W (m)."""
    t: float
    uav: np.ndarray      # (3,) UAV position
    axes: np.ndarray     # (3, 3) columns: the UAV's body x, y, z axes, ARM * window long
    buoy: np.ndarray     # (3,) buoy position
    hull: np.ndarray     # (16, 3) the buoy's box along _BOX_PATH, yawed by psi_b
    taut: bool
    line: np.ndarray | None   # (3, N + 1) a lumped tether's polyline, buoy's hinge to UAV's (None: straight)
    sea_x: np.ndarray    # (N_GRID, N_GRID) sea-surface grid centred at the buoy ...
    sea_y: np.ndarray
    sea_z: np.ndarray    # ... and its elevation zeta (11)


def frame_indices(t: np.ndarray, fps: float, speedup: float) -> np.ndarray:
    """Sample indices of the frames: one every speedup / fps simulated seconds."""
    targets = np.arange(t[0], t[-1] + 1e-9, speedup / fps)
    return np.unique(np.clip(np.searchsorted(t, targets - 1e-9), 0, len(t) - 1))


def _box(plant: Plant, centre: np.ndarray, psi: float) -> np.ndarray:
    """The buoy as an l_b x h_b x h_b box turned by its yaw psi_b."""
    half = np.array([plant.params["l_b"], plant.params["h_b"], plant.params["h_b"]]) / 2
    corners = np.array([[sx, sy, sz] for sz in (-1, 1) for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]) * half
    return centre + corners[_BOX_PATH] @ body_to_world(plant, 0.0, 0.0, psi).T


def frames(cols: Mapping[str, np.ndarray], plant: Plant, fps: float = 10, speedup: float = 5.0,
           window: float = 30.0) -> list[Frame]:
    """The geometry of every frame; the sea patch is ``window`` m wide around the buoy."""
    idx = frame_indices(cols["t"], fps, speedup)
    offsets = np.linspace(-window / 2, window / 2, N_GRID)
    gx, gy = np.meshgrid(offsets, offsets)
    sx = cols["x_b"][idx, None, None] + gx
    sy = cols["y_b"][idx, None, None] + gy
    sz = sea_surface(plant, sx, sy, np.broadcast_to(cols["t"][idx, None, None], sx.shape)).reshape(sx.shape)
    out = []
    for j, i in enumerate(idx):
        uav = np.array([cols["x_u"][i], cols["y_u"][i], cols["z_u"][i]])
        buoy = np.array([cols["x_b"][i], cols["y_b"][i], cols["z_b"][i]])
        R = body_to_world(plant, cols["phi_u"][i], cols["theta_u"][i], cols["psi_u"][i])
        out.append(Frame(float(cols["t"][i]), uav, ARM * window * R, buoy, _box(plant, buoy, cols["psi_b"][i]),
                         bool(cols["coupled"][i] > 0.5), cols["line"][i] if "line" in cols else None,
                         sx[j], sy[j], sz[j]))
    return out


class Scene:
    """The 3D axes and artists of the animation; ``draw(frame)`` moves them to one frame.

    The vertical scale is stretched so that the box is at least MIN_HEIGHT as tall as wide."""
    MIN_HEIGHT = 0.4

    def __init__(self, cols: Mapping[str, np.ndarray], window: float, z_range: tuple[float, float]):
        self.fig = Figure(figsize=(7.0, 5.4), dpi=100)
        FigureCanvasAgg(self.fig)
        self.fig.subplots_adjust(left=0.1, right=1, bottom=0, top=1)
        self.ax = ax = self.fig.add_subplot(projection="3d")
        self.window, self.z_range = window, z_range
        self.path = np.column_stack([cols["t"], cols["x_b"], cols["y_b"], cols["z_b"]])
        height = (z_range[1] - z_range[0]) / window
        self.stretch = max(1.0, self.MIN_HEIGHT / height)
        ax.set_box_aspect((1, 1, height * self.stretch), zoom=1.0)
        ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
        ax.view_init(elev=22, azim=-120)
        self.trail, = ax.plot([], [], [], color="C0", lw=0.8, alpha=0.7)
        self.tether, = ax.plot([], [], [], color="k", lw=1.2)
        self.body = [ax.plot([], [], [], color=c, lw=2)[0] for c in ("C3", "C2", "C0")]
        self.uav, = ax.plot([], [], [], "o", color="k", ms=4)
        self.hull, = ax.plot([], [], [], color="C1", lw=1.5)
        self.buoy, = ax.plot([], [], [], "o", color="C1", ms=4)
        self.sea = None

    def draw(self, f: Frame) -> None:
        ax, half = self.ax, self.window / 2
        if self.sea is not None:
            self.sea.remove()
        self.sea = ax.plot_wireframe(f.sea_x, f.sea_y, f.sea_z, color="C9", lw=0.6, alpha=0.8)
        past = self.path[self.path[:, 0] <= f.t, 1:]
        past = past[np.all(np.abs(past[:, :2] - f.buoy[:2]) <= half, axis=1)]
        self.trail.set_data_3d(*past.T)
        self.tether.set_data_3d(*(np.column_stack([f.buoy, f.uav]) if f.line is None else f.line))
        self.tether.set_linestyle("-" if f.taut else "--")
        self.tether.set_color("k" if f.taut else "0.5")
        for k, (line, axis) in enumerate(zip(self.body, f.axes.T)):     # arms x, y both ways; z up
            line.set_data_3d(*np.column_stack([f.uav if k == 2 else f.uav - axis, f.uav + axis]))
        self.uav.set_data_3d(*f.uav[:, None])
        self.hull.set_data_3d(*f.hull.T)
        self.buoy.set_data_3d(*f.buoy[:, None])
        ax.set(xlim=(f.buoy[0] - half, f.buoy[0] + half), ylim=(f.buoy[1] - half, f.buoy[1] + half),
               zlim=self.z_range)
        ax.set_title(f"t = {f.t:5.1f} s, tether {'taut' if f.taut else 'slack'}"
                     f" (vertical scale x{self.stretch:.1f})", fontsize=10, y=0.92)


def _writer(path: Path, fps: float):
    if path.suffix == ".gif":
        return PillowWriter(fps=fps)
    if path.suffix == ".mp4":
        if shutil.which("ffmpeg") is None:
            raise ValueError(f"{path}: writing .mp4 needs ffmpeg, which is not installed; use a .gif path")
        return FFMpegWriter(fps=fps)
    raise ValueError(f"{path}: unknown animation format {path.suffix!r}; use .gif (or .mp4 with ffmpeg)")


def animate(cols: Mapping[str, np.ndarray], plant: Plant, path: Path | str, fps: float = 10,
            speedup: float = 5.0, window: float = 30.0) -> Path:
    """Write the run ``cols`` as an animation to ``path`` (.gif, or .mp4 with ffmpeg); returns ``path``.

    ``plant`` gives the sea surface (11) and the buoy's size (``plant_for_run(meta)`` for a results
    JSON); one frame every ``speedup / fps`` simulated seconds; the view and the sea patch are
    ``window`` m wide, centred on the buoy. The UAV's body axes are drawn red (x, forward, both
    ways), green (y, both ways) and blue (z, thrust); a slack tether is grey and dashed, a lumped tether's
    line (``cols["line"]``, rows x 3 x (N + 1)) drawn through its nodes.
    """
    path = Path(path)
    writer = _writer(path, fps)
    geometry = frames(cols, plant, fps, speedup, window)
    sea = np.concatenate([f.sea_z.ravel() for f in geometry])
    z_range = (min(sea.min(), np.min(cols["z_b"])) - 0.5, max(np.max(cols["z_u"]), sea.max()) + 1.0)
    scene = Scene(cols, window, z_range)
    with atomic_path(path) as tmp, writer.saving(scene.fig, str(tmp), dpi=scene.fig.dpi):
        for f in geometry:
            scene.draw(f)
            writer.grab_frame()
    return path
