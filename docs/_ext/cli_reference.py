"""``{cli-reference}``: the command line's subcommands as one table, then each one's ``--help``,
read from ``tethered_uav.cli.parser()`` when the docs are built (so the page cannot go stale)."""
from __future__ import annotations

import argparse
import os

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective

WIDTH = "100"       # columns of the --help text, whatever the terminal of the build


def _subcommands(ap: argparse.ArgumentParser) -> list[tuple[str, str, argparse.ArgumentParser]]:
    (action,) = [a for a in ap._actions if isinstance(a, argparse._SubParsersAction)]
    helps = {c.dest: c.help or "" for c in action._choices_actions}
    return [(name, helps.get(name, ""), sub) for name, sub in action.choices.items()]


class CliReference(SphinxDirective):
    has_content = False

    def run(self) -> list[nodes.Node]:
        from tethered_uav import cli

        old = os.environ.get("COLUMNS")
        os.environ["COLUMNS"] = WIDTH
        try:
            ap = cli.parser()
            subs = _subcommands(ap)
            lines = [".. list-table::", "   :header-rows: 1", "   :widths: 15 85", "",
                     "   * - subcommand", "     - what it does"]
            for name, text, _ in subs:
                lines += [f"   * - :ref:`{name} <cli-{name}>`", f"     - {text}"]
            lines.append("")
            for name, text, sub in subs:
                lines += [f".. _cli-{name}:", "", f".. rubric:: tethered-uav {name}", "", ".. code-block:: text", ""]
                lines += ["   " + line if line else "" for line in sub.format_help().rstrip().splitlines()]
                lines.append("")
        finally:
            if old is None:
                os.environ.pop("COLUMNS", None)
            else:
                os.environ["COLUMNS"] = old
        node = nodes.container()
        self.state.nested_parse(StringList(lines, source="tethered_uav.cli.parser()"), self.content_offset, node)
        return node.children


def setup(app):
    app.add_directive("cli-reference", CliReference)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
