"""Sphinx configuration of the tethered-uav documentation (``make docs``).

Sphinx with MyST (markdown pages, the repository's own MODEL.md, FIDELITY.md, BENCHMARKS.md and
generated/ERRATA.md included from their files), autodoc/autosummary (the API reference from the
docstrings) and MyST-NB (the tutorials, MyST markdown notebooks executed at every build, each in
a fresh kernel; a cell error fails the build). Built with ``-W --keep-going``: warnings are errors.
"""
from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))                    # derivation/ and tethered_uav/ from this checkout
sys.path.insert(0, str(Path(__file__).parent / "_ext"))

from tethered_uav import __version__  # noqa: E402

project = "tethered-uav"
author = "the tethered-uav authors"
copyright = "the tethered-uav authors, MIT licence"
release = version = __version__

extensions = [
    "myst_nb",                       # markdown pages (myst-parser) and executed notebooks
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "cli_reference",                 # _ext/cli_reference.py: the command line from its argparse parser
    "plain_docstrings",              # _ext/plain_docstrings.py: |x| and aligned lists in docstrings
]

# The pages are markdown; the tutorials are MyST markdown notebooks (jupytext front matter).
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb"}   # .rst first: autosummary writes its stubs as .rst
exclude_patterns = [
    "_build", "README.md",
    "nmpc_benchmark.md",             # written by benchmarks.nmpc; included by nmpc.md
    "hydro_runs.md",                 # written by benchmarks.hydro_bem; included by hydro.md
]
templates_path = ["_templates"]
# FIDELITY.md shows each run's JSON, where Python writes an infinite setting as Infinity (not JSON):
# Pygments then highlights the block in its relaxed mode, which is right; the warning says only that.
# FIDELITY.md (written by `tethered-uav compare`) puts its presets under ### right below its # title.
suppress_warnings = ["misc.highlighting_failure", "myst.header"]

myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]   # dollarmath: ERRATA.md's $...$ terms
myst_heading_anchors = 3

# ---- notebooks: run every build, each from a fresh kernel, a failing cell fails the build ----
nb_execution_mode = "force"
nb_execution_timeout = 300          # s per cell (nbclient's timeout); a cell compiling on a cold cache stays well under it
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_merge_streams = True
nb_render_markdown_format = "myst"        # a cell's Markdown output: tables and $...$ maths as on the pages

# ---- API reference ----
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_preserve_defaults = True

# ---- HTML ----
html_theme = "furo"
html_title = f"tethered-uav {release}"
html_static_path: list[str] = []
