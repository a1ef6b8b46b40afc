"""A built wheel installs a working package outside the repository: the generated model and the
scenario files inside it, no top-level ``derivation``, the command line usable from any folder."""
from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


# what a wheel is built from: the checkout without its environments, caches and outputs
_NOT_SOURCES = shutil.ignore_patterns(".venv", ".cache", ".git", "out", "build", "*.egg-info", "__pycache__",
                                      ".pytest_cache")


def _check(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    """Run ``cmd``; on failure, fail with its exit code and everything it wrote."""
    done = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if done.returncode != 0:
        pytest.fail(f"{' '.join(cmd)} exited {done.returncode}\n--- stdout\n{done.stdout}\n--- stderr\n{done.stderr}")
    return done


@pytest.fixture(scope="module")
def venv(tmp_path_factory) -> Path:
    """A fresh virtual environment with the wheel installed (its dependencies lent, read-only, by
    the test's own environment through a .pth line, so that nothing is downloaded). The wheel is
    built from a copy of the sources, so that nothing is written into the checkout that other
    tests read while they run."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    shutil.copytree(ROOT, src, ignore=_NOT_SOURCES)
    _check([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "--no-build-isolation", "-q",
            "-w", str(tmp / "dist")], cwd=tmp)
    wheel = next((tmp / "dist").glob("tethered_uav-*.whl"))
    env = tmp / "venv"
    _check([sys.executable, "-m", "venv", "--without-pip", str(env)])
    purelib = Path(_check([str(env / "bin" / "python"), "-c",
                           "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip())
    (purelib / "lent_dependencies.pth").write_text("\n".join(site.getsitepackages() + [sysconfig.get_paths()["purelib"]]))
    _check([sys.executable, "-m", "pip", "--python", str(env / "bin" / "python"), "install", "-q", "--no-deps",
            str(wheel)])
    return env


def _in(env: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    clean = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "TETHERED_UAV_GENERATED")}
    return subprocess.run([str(env / "bin" / a) if i == 0 else a for i, a in enumerate(args)], cwd=cwd, env=clean,
                          capture_output=True, text=True, timeout=300)


def test_the_installed_package_is_the_wheels_and_carries_its_model(venv, tmp_path):
    code = ("import tethered_uav, importlib.util as u; from tethered_uav.model.generated import generated_dir; "
            "print(tethered_uav.__file__); print(generated_dir()); print(u.find_spec('derivation'))")
    out = _in(venv, tmp_path, "python", "-c", code)
    assert out.returncode == 0, out.stderr
    pkg, gen, derivation = out.stdout.split()
    assert pkg.startswith(str(venv)) and gen.startswith(str(venv)) and derivation == "None"
    assert not any(Path(pkg).parent.parent.glob("derivation*")), "the wheel installed the SymPy derivation"
    assert (Path(gen) / "manifest.json").is_file() and (Path(pkg).parent / "scenarios" / "files" / "C1.toml").is_file()


def test_list_and_run_from_any_folder(venv, tmp_path):
    listed = _in(venv, tmp_path, "tethered-uav", "list")
    assert listed.returncode == 0 and "C1" in listed.stdout and "E7" in listed.stdout, listed.stderr
    run = _in(venv, tmp_path, "tethered-uav", "run", "C1", "--out", "res", "--duration", "3")
    assert run.returncode == 0, run.stderr
    meta = json.loads((tmp_path / "res" / "C1.json").read_text())
    assert meta["status"] == "completed" and len((tmp_path / "res" / "C1.csv").read_text().splitlines()) == 151
