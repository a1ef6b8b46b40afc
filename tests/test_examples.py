"""The examples/ scripts run as a user runs them, and say what they are meant to show."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
pytestmark = pytest.mark.slow


def _run(name: str, *args: str) -> str:
    done = subprocess.run([sys.executable, str(EXAMPLES / name), *args], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_plug_in_controller_holds_the_uav_altitude():
    out = _run("plug_in_controller.py", "6")
    assert out.startswith("completed: 300 steps")
    assert float(re.search(r"max \|z_u - z_u_ref\| = ([\d.]+) m", out).group(1)) < 0.01


def test_custom_scenario_then_read_results(tmp_path):
    assert "steep_C2: completed; seed 1" in _run("custom_scenario.py", str(tmp_path), "8")
    assert (tmp_path / "steep_C2.csv").is_file() and (tmp_path / "steep_C2.json").is_file()
    out = _run("read_results.py", str(tmp_path))
    assert out.startswith("steep_C2 (seed 1, version ") and "400 rows to t = 7.98 s" in out


def test_parameter_study_tension_grows_with_the_towing_speed():
    rows = [line.split() for line in _run("parameter_study.py", "22").splitlines()[1:]]
    assert [float(r[0]) for r in rows] == [3.0, 4.0, 5.0] and all(r[-1] == "(completed)" for r in rows)
    T = [float(r[2]) for r in rows]
    assert T[0] < T[1] < T[2]
