"""Section 4.4's grid: every case runs to its end (195 s), through the buoy's exits from the water
in E3 and E5, one results file each, and the waves' added drift relative to the current-only case
grows E3 < E5 < E7 at the end, as the paper reports (Fig. 8)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from tethered_uav import cli
from tethered_uav.io import compare


@pytest.mark.slow
def test_sweep_writes_every_case_and_reproduces_the_drift_ordering(tmp_path):
    assert cli.main(["sweep", "--out", str(tmp_path), "--quiet", "--no-run-figures"]) == 0
    summary = json.loads((tmp_path / "sweep.json").read_text())
    runs = {f"E{i}": compare.load_csv(tmp_path / f"E{i}.csv") for i in range(1, 8)}
    for name, cols in runs.items():
        meta = json.loads((tmp_path / f"{name}.json").read_text())
        assert meta["status"] == "completed" and meta["scenario"] == name
        assert meta["system"] == ("S2" if name in ("E6", "E7") else "S1")
        assert cols["t"][-1] > 194.9
        assert meta["excursions"] == summary["excursions"][name]
        assert meta["excursions"]["water_exits"] >= (1 if name in ("E3", "E5") else 0)
    assert (tmp_path / "trajectories.png").stat().st_size > 10_000
    assert not list(tmp_path.glob("E*_*.p*")), "--no-run-figures drew a run's figures"   # drawn by test_figures
    end = {n: np.array([c["x_b"][-1], c["y_b"][-1]]) for n, c in runs.items()}
    added = [np.linalg.norm(end[w] - end[c]) for w, c in (("E3", "E2"), ("E5", "E4"), ("E7", "E6"))]
    assert added[0] < added[1] < added[2]
    recorded = summary["added_drift_m"]
    np.testing.assert_allclose([recorded[k] for k in ("E3", "E5", "E7")], added, rtol=1e-6)
    # without current, the buoy circles near its start; with a current it drifts downstream
    assert np.linalg.norm(end["E2"] - end["E1"]) > 20
