"""The public API is documented: every class and function a package exports (``__all__``) has a
Google-style docstring whose ``Args:`` section names every parameter of its signature (a class: of
its ``__init__``), as the API reference (``mkdocs build``, mkdocstrings) renders it.

The docstrings are read by griffe, the parser mkdocstrings uses, so what is checked is what the site shows.
"""

from __future__ import annotations

import importlib
import inspect

import griffe
import pytest

#: the modules whose ``__all__`` is the public API the reference documents
PUBLIC = ["osc", "tasks", "robots", "osc.validation.harness", "osc.validation.metrics"]


@pytest.fixture(scope="module")
def loader():
    ld = griffe.GriffeLoader(docstring_parser=griffe.Parser.google)
    for pkg in ("osc", "tasks", "robots"):
        ld.load(pkg)
    ld.resolve_aliases(implicit=True, external=False)
    return ld


def _documented(obj) -> set[str] | None:
    if obj is None or obj.docstring is None:
        return None
    names: set[str] = set()
    for section in obj.docstring.parse(griffe.Parser.google, warnings=False):
        if section.kind.value in ("parameters", "other parameters"):
            names |= {p.name for p in section.value}
    return names


def _target(obj):
    return obj.final_target if obj.is_alias else obj


def _public(modname: str):
    mod = importlib.import_module(modname)
    for name in getattr(mod, "__all__", []):
        value = getattr(mod, name)
        if inspect.isclass(value) or inspect.isfunction(value):
            yield name, value


def _griffe_object(loader, modname: str, name: str, value):
    try:
        return _target(loader.modules_collection[modname][name])
    except KeyError:  # exported lazily (a module __getattr__): found where it is defined
        return _target(loader.modules_collection[value.__module__][value.__qualname__])


def _parameters(func) -> list[str]:
    skip = ("variadic positional", "variadic keyword")
    return [p.name for p in func.parameters
            if p.name not in ("self", "cls") and not p.name.startswith("_") and p.kind.value not in skip]


@pytest.mark.parametrize("modname", PUBLIC)
def test_every_public_object_documents_its_parameters(loader, modname):
    problems = []
    for name, value in _public(modname):
        if getattr(value, "__module__", "").startswith("osc._core"):  # a class of the compiled core: griffe
            if not (inspect.getdoc(value) or "").strip():                # cannot read it; the site shows its
                problems.append(f"{name}: no docstring")                 # runtime docstring (docs/hooks.py)
            continue
        obj = _griffe_object(loader, modname, name, value)
        if obj.is_class:
            init = obj.all_members.get("__init__")
            func = _target(init) if init is not None else None
            documented = _documented(obj)
            if func is not None and (init_doc := _documented(func)) is not None:
                documented = (documented or set()) | init_doc
            params = _parameters(func) if func is not None else []
        else:
            documented, params = _documented(obj), _parameters(obj)
        if documented is None:
            problems.append(f"{name}: no docstring")
            continue
        missing = [p for p in params if p not in documented]
        if missing:
            problems.append(f"{name}: Args: lacks {', '.join(missing)}")
    assert not problems, f"{modname}: " + "; ".join(problems)
