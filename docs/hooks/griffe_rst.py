r"""Griffe extension: show the reStructuredText markup of predik's docstrings on the docs site.

predik's docstrings follow the Google convention but use a few reStructuredText constructs
(``:class:`X```, ``:math:`x```, ``.. math::`` blocks), which mkdocstrings' Markdown would print
verbatim. Before the docstrings are parsed, this extension rewrites

- cross-reference roles (``:class:``, ``:func:``, ``:meth:``, …) as inline code, the last
  component only when the target starts with ``~`` (as Sphinx shows it);
- ``:math:`x``` as ``\(x\)`` and a ``.. math::`` block as ``\[ … \]``, which
  ``pymdownx.arithmatex`` hands to MathJax.

Only the docs build loads it (``mkdocs.yml``); the docstrings in ``src/`` stay as they are.
"""

from __future__ import annotations

import re
import textwrap
from typing import Any

import griffe

_ROLE = re.compile(r":(?:py:)?(?:class|func|meth|attr|mod|data|exc|obj|const|ref):`([^`]+)`")
_MATH = re.compile(r":math:`([^`]+)`")
_MATH_BLOCK = re.compile(
    r"^(?P<indent>[ \t]*)\.\. math::[ \t]*\n(?P<body>(?:[ \t]*\n|(?P=indent)[ \t]+\S.*\n)+)",
    re.MULTILINE,
)


def _role(match: re.Match[str]) -> str:
    target = match.group(1)
    title = re.fullmatch(r"(.*?)\s*<(.+)>", target)
    if title:
        return f"`{title.group(1)}`"
    if target.startswith("~"):
        target = target[1:].rsplit(".", 1)[-1]
    return f"`{target}`"


def _math_block(match: re.Match[str]) -> str:
    indent = match.group("indent")
    body = textwrap.dedent(match.group("body")).strip("\n")
    lines = [f"{indent}\\[", *(f"{indent}{line}" for line in body.splitlines()), f"{indent}\\]"]
    return "\n".join(lines) + "\n\n"


def rewrite(text: str) -> str:
    """The docstring ``text`` with its reStructuredText roles and math as Markdown."""
    text = _MATH_BLOCK.sub(_math_block, text if text.endswith("\n") else text + "\n")
    text = _MATH.sub(lambda m: f"\\({m.group(1)}\\)", text)
    return _ROLE.sub(_role, text).rstrip("\n")


class RstRoles(griffe.Extension):
    """Rewrite every docstring of the loaded package (see the module docstring)."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        """Walk the package once it is loaded; aliases share their target's docstring."""
        seen: set[int] = set()
        stack: list[griffe.Object] = [pkg]
        while stack:
            obj = stack.pop()
            if id(obj) in seen:
                continue
            seen.add(id(obj))
            if obj.docstring is not None:
                obj.docstring.value = rewrite(obj.docstring.value)
            stack.extend(member for member in obj.members.values() if not member.is_alias)
