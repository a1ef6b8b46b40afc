"""Virtual sensor model of Section 4.1: the measurement errors, pre-drawn and seeded.

Section 4.1 of the paper feeds the controller "conditioned virtual measurements"
whose estimation errors have a prescribed mean absolute value ``mav``:

==========================  ===========
signal                      mav
==========================  ===========
phi_u, theta_u, psi_u       0.5 deg
x_u, y_u, z_u               0.02 m
psi_b                       5 deg
alpha, varphi               0.16 deg
r                           0.02 m
==========================  ===========

The paper does not say how the error is split between bias and noise.  The
model used here: for each signal, the error is

    e_k = b + n_k,   b = sign * bias_fraction * mav   (sign = +/-1, drawn once per run),
                     n_k ~ N(0, s^2) i.i.d. per sample,

with ``s`` chosen so that E|b + n| = mav exactly:

    E|b + n| = s*sqrt(2/pi)*exp(-b^2/(2 s^2)) + b*(1 - 2*Phi(-b/s)),

solved numerically (bisection; the left side is strictly increasing in s from
|b| at s = 0).  For ``bias_fraction = 0`` this reduces to s = mav*sqrt(pi/2).
``bias_fraction`` must lie in [0, 1).

Errors are pre-drawn (:func:`draw`) because the closed loop is compiled into a
single CasADi function that takes the error sequence as an input.

The buoy's translational states are then recovered from the measured UAV
position/velocity and tether coordinates via (9)-(10) (the generated ``buoy_from_uav``).
All angles are in radians, lengths in metres.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

SIGNALS: tuple[str, ...] = (
    "phi_u", "theta_u", "psi_u", "x_u", "y_u", "z_u", "psi_b", "alpha", "varphi", "r",
)
#: the errors of the rates the controller measures (the authors' chain forms them, ``sensor_chain``;
#: zero for the other models): r, alpha, varphi rates, the UAV's velocity, its body rates (rad/s), and the
#: second derivatives of r, alpha, varphi and the UAV's position
RATE_SIGNALS: tuple[str, ...] = ("r_d", "alpha_d", "varphi_d", "x_u_d", "y_u_d", "z_u_d", "p_u", "q_u", "r_u",
                                 "r_dd", "alpha_dd", "varphi_dd", "x_u_dd", "y_u_dd", "z_u_dd")
#: the columns of ``draw``
COLUMNS: tuple[str, ...] = SIGNALS + RATE_SIGNALS

_DEG = math.pi / 180.0

#: Paper Section 4.1 mean absolute errors, SI units (rad, m), ordered as SIGNALS.
PAPER_MAV: tuple[float, ...] = (
    0.5 * _DEG, 0.5 * _DEG, 0.5 * _DEG,   # phi_u, theta_u, psi_u
    0.02, 0.02, 0.02,                     # x_u, y_u, z_u
    5.0 * _DEG,                           # psi_b
    0.16 * _DEG, 0.16 * _DEG,             # alpha, varphi
    0.02,                                 # r
)


def _phi_cdf(x: float) -> float:
    """Standard normal CDF."""
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


def mean_abs_biased_normal(b: float, s: float) -> float:
    """E|b + n| for n ~ N(0, s^2) (folded-normal mean)."""
    b = abs(b)
    if s <= 0.0:
        return b
    return (s * math.sqrt(2.0 / math.pi) * math.exp(-b * b / (2.0 * s * s))
            + b * (1.0 - 2.0 * _phi_cdf(-b / s)))


def noise_std_for_mav(mav: float, bias: float) -> float:
    """Noise std ``s`` such that E|bias + N(0, s^2)| = mav (requires |bias| < mav)."""
    b = abs(bias)
    if mav <= 0.0:
        return 0.0
    if b >= mav:
        raise ValueError("|bias| must be smaller than mav")
    if b == 0.0:
        return mav * math.sqrt(math.pi / 2.0)
    lo, hi = 0.0, mav * math.sqrt(math.pi / 2.0)  # g(hi) >= sqrt(2/pi)*hi = mav
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mean_abs_biased_normal(b, mid) < mav:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-15 * mav:
            break
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class SensorSpec:
    """Virtual-sensor characteristics (paper Section 4.1).

    mav:            mean absolute error per signal (SI units), ordered as ``SIGNALS``.
    bias_fraction:  per-run constant bias magnitude as a fraction of mav, in [0, 1), one
                    number for all signals or one per signal; sign drawn per signal and seed.
                    The default has no psi_b bias (MODEL.md: the reference run rules it out).
    sample_rate_hz: measurement rate (default 50 Hz = controller rate).
    enabled:        if False, :func:`draw` returns zeros (ideal sensors).
    """

    mav: tuple[float, ...] = PAPER_MAV
    bias_fraction: float | tuple[float, ...] = tuple(0.0 if n == "psi_b" else 0.5 for n in SIGNALS)
    sample_rate_hz: float = 50.0
    enabled: bool = True
    model: str = "paper"
    rate_noise: float = 0.0          # the rates and UAV velocity get this times the derivative of their
                                     # signal's error (the authors' chain; 0: the true rates, MODEL.md)
    replay: str = ""                 # model "authors_chain": the authors' logged errors from this file ("": off)
    replay_gps: str = ""             # with replay: their run's state file, to recover the GPS errors ("": drawn)
    _std: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        mav = tuple(float(m) for m in self.mav)
        if len(mav) != len(SIGNALS):
            raise ValueError(f"mav needs {len(SIGNALS)} entries, got {len(mav)}")
        if any(m < 0.0 for m in mav):
            raise ValueError("mav must be non-negative")
        bf = np.broadcast_to(np.asarray(self.bias_fraction, float), (len(SIGNALS),))
        if not np.all((bf >= 0.0) & (bf < 1.0)):
            raise ValueError("bias_fraction must lie in [0, 1)")
        if self.sample_rate_hz <= 0.0:
            raise ValueError("sample_rate_hz must be positive")
        if self.model not in MODELS:
            raise ValueError(f"sensors.model {self.model!r} is unknown (known: {', '.join(MODELS)})")
        for key in ("replay", "replay_gps"):
            if not isinstance(getattr(self, key), str):
                raise ValueError(f"sensors.{key}: expected a file path (a string), got {getattr(self, key)!r}")
        if self.replay_gps and not self.replay:
            raise ValueError("sensors.replay_gps needs sensors.replay")
        if self.replay and self.model != "authors_chain":
            raise ValueError(f"sensors.replay needs sensors.model = 'authors_chain' (got {self.model!r})")
        object.__setattr__(self, "mav", mav)
        object.__setattr__(self, "_std", tuple(
            noise_std_for_mav(m, f * m) for m, f in zip(mav, bf)))

    @property
    def dt(self) -> float:
        """Sample period [s]."""
        return 1.0 / self.sample_rate_hz

    @property
    def bias_magnitude(self) -> np.ndarray:
        """|bias| per signal, shape (len(SIGNALS),)."""
        return np.asarray(self.bias_fraction, float) * np.asarray(self.mav)

    @property
    def noise_std(self) -> np.ndarray:
        """White-noise std per signal, shape (len(SIGNALS),)."""
        return np.asarray(self._std)

    def mav_of(self, name: str) -> float:
        """mav of one named signal."""
        return self.mav[SIGNALS.index(name)]


def draw_components(spec: SensorSpec, n_samples: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Seeded (bias, noise): bias shape (len(SIGNALS),), noise shape (n_samples, len(SIGNALS)).

    The bias signs are drawn first, so the bias does not depend on ``n_samples`` and
    the first m rows of the noise are the same for any n_samples >= m.
    """
    k = len(SIGNALS)
    if n_samples < 0:
        raise ValueError("n_samples must be non-negative")
    if not spec.enabled:
        return np.zeros(k), np.zeros((n_samples, k))
    rng = np.random.default_rng(seed)
    signs = np.where(rng.random(k) < 0.5, -1.0, 1.0)
    bias = signs * spec.bias_magnitude
    noise = rng.standard_normal((n_samples, k)) * spec.noise_std
    return bias, noise


def draw(spec: SensorSpec, n_samples: int, seed: int, dt: float | None = None) -> np.ndarray:
    """Pre-drawn measurement errors at every control period dt (default the spec's sample period),
    shape (n_samples, len(COLUMNS)); zeros if disabled. measured = true + error, column order
    ``COLUMNS`` (the rate errors zero but for "authors_chain"); angles in rad, lengths in m.
    ``spec.model`` "paper": Section 4.1's figures as above; "authors_run": an approximation of the
    errors the authors' own C1 run logged (``authors_run``); "authors_chain": their sensor chain as
    coded (``sensor_chain.authors_chain``, its errors of COLUMNS; ``spec.replay``: those of their log)."""
    if spec.model == "authors_chain":
        from . import sensor_chain
        # two periods beyond the run's ceil(t_end / dt) are drawn (DSVCS); a replay file need not cover them
        errors = sensor_chain.authors_chain(n_samples, spec.dt if dt is None else dt, seed, spec.replay or None,
                                            spec.enabled, pad=min(2, n_samples), replay_gps=spec.replay_gps or None)
        return sensor_chain.to_signals(errors, COLUMNS)
    if spec.model == "authors_run":
        out = authors_run(n_samples, spec.dt if dt is None else dt, seed, spec.enabled)
    else:
        bias, noise = draw_components(spec, n_samples, seed)
        out = noise + bias
    return np.hstack([out, np.zeros((len(out), len(RATE_SIGNALS)))])


# the authors' logged estimation errors of C1 (authors-code.md, "Sensors in their published run"):
# (signals, sample rate Hz, low-pass corner rad/s and count, mean absolute error); one sequence is
# shared by the signals of a group; psi_b reaches their controller without error
AUTHORS_RUN = ((("phi_u", "theta_u", "psi_u"), 500.0, 60.0, 1, 0.11 * _DEG),
               (("x_u", "y_u", "z_u"), 20.0, 15.0, 2, 0.004),
               (("alpha", "varphi"), 100.0, 15.0, 1, 0.038 * _DEG),
               (("r",), 100.0, 15.0, 1, 0.0065))
MODELS = ("paper", "authors_run", "authors_chain")


def authors_run(n_samples: int, dt: float, seed: int, enabled: bool = True) -> np.ndarray:
    """Errors like those of the authors' run: per group white noise sampled at its rate, held over
    the control periods, through first-order low-passes, scaled to the logged mean absolute error."""
    out = np.zeros((n_samples, len(SIGNALS)))
    if not enabled or n_samples == 0:
        return out
    rng = np.random.default_rng(seed)
    t = np.arange(n_samples) * dt
    for names, rate, corner, order, mav in AUTHORS_RUN:
        white = rng.standard_normal(int(np.ceil(t[-1] * rate)) + 1)[np.floor(t * rate + 1e-9).astype(int)]
        e = white
        for _ in range(order):
            e = _lag(e, dt, 1.0 / corner)
        e = e * mav / max(np.mean(np.abs(e)), 1e-300)
        for nme in names:
            out[:, SIGNALS.index(nme)] = e
    return out


def _lag(u: np.ndarray, dt: float, tau: float) -> np.ndarray:
    """A first-order lag tau y' = u - y, backward Euler (as filters.lowpass), from rest at u[0]."""
    y, k = np.empty_like(u), dt / (tau + dt)
    y[0] = u[0]
    for i in range(1, len(u)):
        y[i] = y[i - 1] + k * (u[i] - y[i - 1])
    return y
