"""MkDocs hooks of the elregion site: pages made from the code at build time.

* ``reference/scenario-keys.md`` is :func:`elregion.scenario.keydoc.keys_markdown`, made from the
  parameter declarations, so a new key is on the site once it is declared;
* the ``<!-- cli-help -->`` marker of ``reference/cli.md`` becomes every sub-command's
  ``--help``, from the parser itself;
* ``changelog.md`` is the repository's CHANGELOG.md.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("MPLBACKEND", "Agg")  # the gallery's figures, headless


def on_files(files: Files, config) -> Files:
    """Add the generated pages to the site's files."""
    from elregion.scenario.keydoc import keys_markdown

    files.append(File.generated(config, "reference/scenario-keys.md", content=keys_markdown()))
    changelog = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    files.append(File.generated(config, "changelog.md", content=changelog))
    return files


def _cli_help() -> str:
    from elregion.cli import build_parser

    os.environ["COLUMNS"] = "100"  # argparse wraps its help to the terminal's width
    parser = build_parser()
    out = ["```text", parser.format_help().rstrip(), "```"]
    for action in parser._subparsers._group_actions:  # the sub-commands, in their order
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                out += ["", f"### `{name}`", "", "```text", sub.format_help().rstrip(), "```"]
    return "\n".join(out)


def on_page_markdown(markdown: str, page, config, files) -> str:
    """Fill the command line page's marker with the parser's help."""
    if page.file.src_uri == "reference/cli.md" and "<!-- cli-help -->" in markdown:
        markdown = markdown.replace("<!-- cli-help -->", _cli_help())
    return markdown
