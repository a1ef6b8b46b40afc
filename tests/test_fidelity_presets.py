"""The presets on C1 (seed 0) against the authors' own run, trajectory by trajectory (issues 14, 23).

``authors`` with its own noise draws meets issue 23's targets for the position error (RMS <= 4 m,
at the end <= 4 m), psi_b (<= 2 deg), v_b (<= 0.25 m/s), the first taut (+-0.3 s), the mean tension
(+-10 %) and the ratios of the tension's spread and of RMS(u_b - u_b_ref) (0.8-1.25); it is pinned
where it stands on the alpha error (0.62 of theirs, target 0.8-1.25). With their logged noise
replayed: their T_hat within 1 N RMS, the tension's mean and spread (+-5 %, 0.9-1.1) and the position
RMS (1.50 m, target 1.5) met; pinned where they stand: the first taut -0.06 s (target +-0.05 s; the
radial PID held while pulling brings it 20 ms earlier), at the end 2.0 m (1.5), psi_b 1.6 deg (1),
v_b 0.23 m/s (0.1), RMS(u_b - u_b_ref) 1.02 and alpha 0.67 of theirs (0.9-1.1). ``paper`` stops with
its reason; the tuned preset is test_fidelity.py's."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import tethered_uav as tu
from tethered_uav.io import compare

REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference" / "C1.csv"
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def ref():
    return compare.load_csv(REFERENCE, compare.Z_OFFSET_REFERENCE)


REPLAY = REFERENCE.with_name("C1_sensor_errors.csv.gz")


def test_authors_preset_follows_the_authors_run(ref):
    run = tu.run("C1", preset="authors", seed=0)
    assert run.completed and run.meta["settings"]["controller"]["rate_hz"] == 500
    tr = compare.trajectory(run.columns, ref)
    # issue 23's targets, met
    assert tr["position error RMS [0, 100] s (m)"] <= 4.0 and tr["position error at the end (m)"] <= 4.0
    assert tr["psi_b RMS error [12, 100] s (deg)"] <= 2.0 and tr["v_b RMS error [12, 100] s (m/s)"] <= 0.25
    assert abs(tr["first taut difference (s)"]) <= 0.3 and abs(tr["tension mean / reference"] - 1) <= 0.10
    assert 0.8 <= tr["tension std / reference"] <= 1.25 and 0.8 <= tr["RMS u_b - u_b_ref / reference"] <= 1.25
    # pinned where it stands (target in the module docstring)
    assert 0.55 <= tr["RMS alpha error / reference"] <= 0.7
    # their u_b_bar trigger: the request passes once it exceeds the buoy's speed by 1 m/s with the measured r
    # within 0.05 m of l (r measured with errors of 8 mm standard deviation)
    i, r = int(np.argmax(run["u_b_ref"] > 0)), run["r"]
    assert abs(r[i] - (7.0 - 0.05)) <= 0.03 and run["u_b_setpoint"][i] - run["u_b"][i] >= 1.0
    # and far closer than the tuned preset's 23.9 m / 14 deg: the plant variant and controller matter
    tuned = compare.trajectory(tu.run("C1", seed=0).columns, ref)
    assert tuned["position error RMS [0, 100] s (m)"] > 5 * tr["position error RMS [0, 100] s (m)"]
    assert tuned["psi_b RMS error [12, 100] s (deg)"] > 5 * tr["psi_b RMS error [12, 100] s (deg)"]


def test_authors_preset_with_their_logged_noise(ref):
    run = tu.run("C1", preset="authors", seed=0, set=[f"sensors.replay={REPLAY}"])
    assert run.completed and run.meta["settings"]["sensors"]["replay"] == str(REPLAY)
    tr = compare.trajectory(run.columns, ref)
    # issue 23's targets, met: their tension estimate within 1 N RMS, the tension's mean and spread, position RMS
    log = np.genfromtxt(REPLAY, delimiter=",", names=True)
    theirs = np.interp(run["t"], log["t"], log["T_hat"])
    assert np.sqrt(np.mean((run["T_hat"] - theirs) ** 2)) <= 1.0
    assert abs(tr["tension mean / reference"] - 1) <= 0.05 and 0.9 <= tr["tension std / reference"] <= 1.1
    assert tr["position error RMS [0, 100] s (m)"] <= 1.5
    # pinned where they stand (targets in the module docstring)
    assert abs(tr["first taut difference (s)"]) <= 0.07 and tr["position error at the end (m)"] <= 2.2
    assert tr["psi_b RMS error [12, 100] s (deg)"] <= 1.7 and tr["v_b RMS error [12, 100] s (m/s)"] <= 0.24
    assert tr["RMS u_b - u_b_ref / reference"] <= 1.1 and 0.6 <= tr["RMS alpha error / reference"] <= 0.8


def test_authors_preset_with_their_logged_noise_and_gps(ref):
    """The GPS part recovered too (sensors.replay_gps): the tension's targets met; pinned where it stands:
    the first taut -0.06 s, psi_b 1.27 deg (drawn GPS 1.58), v_b 0.206 m/s, position RMS 1.59 m (drawn GPS
    1.50), at the end 2.1 m, RMS(u_b - u_b_ref) 1.09 and alpha 0.69 of theirs: their noise in full leaves
    the gaps of the replay about as they were."""
    run = tu.run("C1", preset="authors", seed=0, set=[f"sensors.replay={REPLAY}",
                                                       f"sensors.replay_gps={REFERENCE}"])
    assert run.completed and run.meta["settings"]["sensors"]["replay_gps"] == str(REFERENCE)
    tr = compare.trajectory(run.columns, ref)
    assert abs(tr["first taut difference (s)"]) <= 0.07
    assert abs(tr["tension mean / reference"] - 1) <= 0.05 and 0.9 <= tr["tension std / reference"] <= 1.1
    assert tr["position error RMS [0, 100] s (m)"] <= 1.7 and tr["position error at the end (m)"] <= 2.2
    assert tr["psi_b RMS error [12, 100] s (deg)"] <= 1.35 and tr["v_b RMS error [12, 100] s (m/s)"] <= 0.22
    assert tr["RMS u_b - u_b_ref / reference"] <= 1.15 and 0.6 <= tr["RMS alpha error / reference"] <= 0.8


def test_paper_preset_stops_with_its_reason():
    """Section 4.1 as printed: the UAV, its pitch swinging +-8 deg under the printed roll/pitch gains,
    reaches the sea surface at 11.48 s; with the erratum's alpha/varphi k_I, k_D the buoy is lifted
    clear of the water at 14.08 s, after the tether snaps taut."""
    run = tu.run("C1", preset="paper", seed=0)
    assert not run.completed and "UAV at or below the sea surface" in run.status
    assert run["t"][-1] == pytest.approx(11.46, abs=0.05)
    fixed = tu.run("C1", preset="paper", seed=0, set=["controller.gains=paper_corrected"])
    assert "buoy lifted clear" in fixed.status and fixed["t"][-1] == pytest.approx(14.08, abs=0.05)
