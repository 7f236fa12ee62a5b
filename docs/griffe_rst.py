"""A griffe extension of the site: the docstrings' reStructuredText roles, read as Markdown.

elregion's docstrings are Google style with Sphinx roles (``:func:`~elregion.build```) and
``.. math::`` blocks, which Markdown would print as they are. Here a role becomes the name in
code, linked to its API page when that object is documented (an *optional* autoref: no warning
when it is not), and a ``.. math::`` block an indented block of its formula.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:py:)?(mod|func|class|meth|attr|data|exc|obj):`(~?)([^`]+)`")
_MATH_INLINE = re.compile(r"^(?P<indent>[ \t]*)\.\. math::[ \t]+(?P<formula>\S.*)$", re.M)
_MATH_BLOCK = re.compile(r"^[ \t]*\.\. math::[ \t]*$\n", re.M)
_LITERAL = re.compile(r"(?<=\S)::$", re.M)  # "calls::" before a literal block reads "calls:"
# Two bracketed groups side by side, "[v; ω] [m/s, rad/s]", would read as a Markdown reference link.
_ADJACENT_BRACKETS = re.compile(r"\](\s*)\[(?=[^\]`]*\])")
_CODE = re.compile(r"(``.*?``|`[^`]*`)", re.S)


def _target(name: str, obj: griffe.Object) -> str:
    """The dotted path a role names, relative names read from the object's module."""
    module = obj if obj.is_module else obj.module
    if name.startswith("."):
        base = module.path if module.is_package else module.path.rpartition(".")[0]
        return base + name
    if "." in name and name.split(".")[0] == "elregion":
        return name
    if obj.is_class or obj.is_function or obj.is_attribute:  # a method or field of this class
        parent = obj if obj.is_class else obj.parent
        if parent is not None and parent.is_class and name.split(".")[0] in parent.members:
            return f"{parent.path}.{name}"
    return f"{module.path}.{name}"


def _rewrite(text: str, obj: griffe.Object) -> str:
    def role(match: re.Match) -> str:
        kind, short, name = match.groups()
        name = name.strip()
        shown = name.rsplit(".", 1)[-1] if short else name.lstrip(".")
        if kind in ("func", "meth"):
            shown += "()"
        return (f'<autoref identifier="{_target(name, obj)}" optional>'
                f"<code>{shown}</code></autoref>")

    text = _ROLE.sub(role, text)
    text = "".join(part if i % 2 else _ADJACENT_BRACKETS.sub(r"]\1\\[", part)
                   for i, part in enumerate(_CODE.split(text)))
    text = _LITERAL.sub(":", text)
    text = _MATH_INLINE.sub(lambda m: f"\n{m['indent']}    {m['formula']}\n", text)
    return _MATH_BLOCK.sub("\n", text)


class RstRoles(griffe.Extension):
    """Rewrite every docstring's roles and math directives once its object is loaded."""

    def on_object(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        """Rewrite ``obj``'s docstring in place."""
        if obj.is_alias or obj.docstring is None:
            return
        obj.docstring.value = _rewrite(obj.docstring.value, obj)
