"""A griffe extension for the docs build: the library's docstrings use Sphinx cross-reference roles
(``:class:`~tasks.ForceTask```, ``:meth:`step```) and ``::`` before literal blocks, which Markdown
would show verbatim. This turns a role into inline code of the name it shows (``~`` keeps the last
component, as Sphinx does) and a paragraph's closing ``::`` into ``:``; the text is unchanged otherwise.
"""

from __future__ import annotations

import re

import griffe

_ROLE = re.compile(r":(?:class|meth|func|attr|mod|data|exc|obj|py:\w+):`(~?)([^`]+)`")
_LITERAL = re.compile(r"(?<=\S)::$", re.M)


def _show(match: re.Match) -> str:
    tilde, target = match.groups()
    name = target.rsplit(".", 1)[-1] if tilde else target
    return f"`{name}`"


def markdown(text: str) -> str:
    """The docstring ``text`` with its Sphinx roles and literal-block markers made Markdown."""
    return _LITERAL.sub(":", _ROLE.sub(_show, text))


class SphinxRoles(griffe.Extension):
    """Rewrites every docstring griffe loads (see :func:`markdown`)."""

    def on_instance(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = markdown(obj.docstring.value)
