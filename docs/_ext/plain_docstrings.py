"""The code's docstrings are plain text that mostly happens to be reStructuredText (````code````,
``:func:`name```). Two habits of that plain text are not: ``|x|`` for an absolute value (a
substitution in reST) and column-aligned ``name:   text`` lists. This hook keeps both readable
without rewriting the docstrings: ``|`` is escaped, and a docstring that still does not parse as
reST is shown as written, in a literal block (``sphinx-build -v`` names each one)."""
from __future__ import annotations

import re

import docutils.core
import docutils.utils
from docutils import nodes
from sphinx.util import logging

logger = logging.getLogger(__name__)
ROLE = re.compile(r":(?:[a-z]+:)?[a-z]+:(?=`)")          # :func:`x` -> `x` for the trial parse only
LITERAL = re.compile(r"(``.+?``)")


def _escape(line: str) -> str:
    """``|`` escaped outside inline literals."""
    return "".join(p if i % 2 else p.replace("|", r"\|") for i, p in enumerate(LITERAL.split(line)))


def _parses(text: str) -> bool:
    """True if docutils reads the text with no message of level warning or above."""
    doc = docutils.core.publish_doctree(ROLE.sub("", text), settings_overrides={
        "report_level": docutils.utils.Reporter.SEVERE_LEVEL + 1, "halt_level": 5, "warning_stream": False})
    return not any(m["level"] >= docutils.utils.Reporter.WARNING_LEVEL for m in doc.findall(nodes.system_message))


def process(app, what, name, obj, options, lines: list[str]) -> None:
    if not lines:
        return
    escaped = [_escape(line) for line in lines]
    if _parses("\n".join(escaped)):
        lines[:] = escaped
        return
    logger.verbose("docstring of %s is shown as written (not reST)", name)
    lines[:] = ["::", ""] + ["    " + line if line else "" for line in lines] + [""]


def setup(app):
    app.connect("autodoc-process-docstring", process)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
