"""The documentation's wiring, checked without building the site (``make docs`` builds it): every
tutorial is a notebook MyST-NB executes and is listed in the tutorials' toctree, every page is in
a toctree, every ``{include}`` points to a file that exists and each generated top-level file is
included by a page; the README's command table and test command match the program and CI."""
from __future__ import annotations

import argparse
import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
TUTORIALS = DOCS / "tutorials"
#: the top-level files the site shows through {include}, each rewritten by a make target
INCLUDED = ("MODEL.md", "FIDELITY.md", "BENCHMARKS.md", "generated/ERRATA.md")
FENCE = re.compile(r"^```\{(?P<name>[a-z-]+)\}[ \t]*(?P<arg>[^\n]*)\n(?P<body>.*?)^```", re.S | re.M)


def _directives(path: Path, name: str) -> list[tuple[str, str]]:
    """(argument, body) of each ``{name}`` fence of a MyST page."""
    return [(m["arg"].strip(), m["body"]) for m in FENCE.finditer(path.read_text()) if m["name"] == name]


def _toctree(path: Path) -> list[str]:
    """The entries of a page's toctrees, in order (options and blank lines skipped)."""
    return [line.strip() for _, body in _directives(path, "toctree") for line in body.splitlines()
            if line.strip() and not line.strip().startswith(":")]


def _excluded() -> list[str]:
    """conf.py's exclude_patterns, read without importing conf.py."""
    for node in ast.parse((DOCS / "conf.py").read_text()).body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "exclude_patterns" for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError("docs/conf.py sets no exclude_patterns")


def _tutorials() -> list[Path]:
    return sorted(p for p in TUTORIALS.glob("*.md") if p.name != "index.md")


def test_there_are_tutorials():
    assert len(_tutorials()) >= 5, [p.name for p in _tutorials()]


@pytest.mark.parametrize("path", _tutorials(), ids=lambda p: p.stem)
def test_tutorial_is_an_executed_notebook_in_the_toctree(path):
    text = path.read_text()
    front = re.match(r"---\n(.*?)\n---\n", text, re.S)
    assert front, f"{path.name}: no front matter; MyST-NB would render it as a page and never run it"
    assert "file_format: mystnb" in front[1] and "kernelspec:" in front[1], f"{path.name}: not a MyST-NB notebook"
    assert "```{code-cell}" in text, f"{path.name}: no code cells"
    assert path.stem in _toctree(TUTORIALS / "index.md"), f"{path.name} is not in docs/tutorials/index.md's toctree"


def test_toctree_entries_exist():
    for page in [*DOCS.glob("*.md"), TUTORIALS / "index.md"]:
        for entry in _toctree(page):
            assert (page.parent / f"{entry}.md").is_file() or (page.parent / f"{entry}.rst").is_file(), \
                f"{page.relative_to(ROOT)}: toctree entry {entry!r} has no page"


def test_every_page_is_in_a_toctree():
    listed = {(page.parent / e).resolve() for page in [*DOCS.glob("*.md"), TUTORIALS / "index.md"]
              for e in _toctree(page)}
    pages = {p.with_suffix("").resolve() for p in DOCS.glob("*.md")
             if p.name != "index.md" and p.name not in _excluded()}
    assert not pages - listed, f"pages in no toctree: {sorted(p.name for p in pages - listed)}"


def test_includes_point_to_files_and_cover_the_generated_files():
    targets = set()
    for page in DOCS.glob("*.md"):
        for arg, _ in _directives(page, "include"):
            target = (page.parent / arg).resolve()
            assert target.is_file(), f"{page.name}: {{include}} {arg} does not exist"
            targets.add(target)
    missing = [f for f in INCLUDED if (ROOT / f).resolve() not in targets]
    assert not missing, f"not on any page of the site: {missing}"


def test_readme_command_table_lists_every_subcommand():
    from tethered_uav import cli

    (action,) = [a for a in cli.parser()._actions if isinstance(a, argparse._SubParsersAction)]
    table = set(re.findall(r"^\| `tethered-uav ([a-z]+)` \|", (ROOT / "README.md").read_text(), re.M))
    assert table == set(action.choices), f"README's command table {sorted(table)} vs the parser {sorted(action.choices)}"


def test_readme_test_command_is_what_ci_runs():
    readme = (ROOT / "README.md").read_text()
    assert "The test command is `make test`" in readme
    steps = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()
             if line.strip() and not line.lstrip().startswith("#")]
    assert "make test" in steps and steps[-1] == "make docs", steps


def test_readme_images_exist():
    for link in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", (ROOT / "README.md").read_text()):
        assert (ROOT / link).is_file(), f"README.md shows {link}, which does not exist"
