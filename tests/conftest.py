"""Shared fixtures: one fresh regeneration of generated/ per test session (or the one that
``make check-generated`` kept in ``$TETHERED_UAV_FRESH``, while the derivation is unchanged)."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

# every run's remembered closed loop is built again and checked against the library its memo names
# (tethered_uav.model.compiled.remembered): a memo that misses an input of the loop fails the suite
os.environ.setdefault("TETHERED_UAV_MEMO", "check")


@pytest.fixture(scope="session")
def verify_checks():
    """``derivation.verify.checks()``, built once per session (about a minute) for every test that needs it."""
    from derivation import verify
    return verify.checks()


@pytest.fixture(scope="session")
def fresh_generated(tmp_path_factory) -> Path:
    from derivation.generate import regenerate, sources_digest
    kept = os.environ.get("TETHERED_UAV_FRESH")
    if kept and (Path(kept) / ".sources").is_file() and (Path(kept) / ".sources").read_text() == sources_digest():
        return Path(kept)
    return regenerate(tmp_path_factory.mktemp("fresh_generated"))


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The tests marked slow first (otherwise in their order): under pytest-xdist the long ones start
    early and the short ones fill in at the end, so that no worker is left with one long test while
    the other idles."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
