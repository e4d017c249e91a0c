"""MkDocs hooks for the docs build.

``<!-- docstring: osc.StepResult -->`` in a page becomes that object's runtime docstring (for the classes
of the compiled core, which griffe cannot read from source): its ``Attributes:`` section as a table, the
rest as text. One source: the docstring the extension module itself carries (``help()`` shows the same).
"""

from __future__ import annotations

import importlib
import inspect
import re

_MARK = re.compile(r"<!-- docstring: ([\w.]+) -->")


def _object(path: str):
    module, _, name = path.rpartition(".")
    return getattr(importlib.import_module(module), name)


def _markdown(doc: str) -> str:
    head, _, attrs = doc.partition("\nAttributes:\n")
    out = [head.strip(), ""]
    if attrs:
        rows, current = [], None
        for line in attrs.splitlines():
            m = re.match(r"\s{4}(\w[\w, ]*?): (.*)", line)
            if m and not line.startswith(" " * 8):
                current = [m.group(1), m.group(2)]
                rows.append(current)
            elif current is not None and line.strip():
                current[1] += " " + line.strip()
        out += ["| attribute | meaning |", "|---|---|"]
        out += [f"| `{name}` | {text.replace('|', '/')} |" for name, text in rows]
    return "\n".join(out) + "\n"


def on_page_markdown(markdown: str, **kwargs) -> str:
    return _MARK.sub(lambda m: _markdown(inspect.getdoc(_object(m.group(1))) or ""), markdown)
