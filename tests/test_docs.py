"""The documentation site builds with warnings as errors, and its task pages' examples run.

``mkdocs build --strict`` fails on a broken link, a page missing from the navigation, or a docstring
mkdocstrings cannot parse (griffe's warnings). Each page under ``docs/tasks/`` runs its ``python``
code blocks in order in one namespace, as a reader would paste them; a block's ``assert`` lines are
the page's claims (a closed form against MuJoCo), so a page whose numbers stopped being true fails.
"""

from __future__ import annotations

import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
TASK_PAGES = sorted((ROOT / "docs" / "tasks").glob("*.md"))
_BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def code_blocks(page: pathlib.Path) -> list[str]:
    """The ``python`` fenced blocks of a Markdown page, in order."""
    return _BLOCK.findall(page.read_text())


def test_site_builds_strict(tmp_path):
    out = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(tmp_path / "site")],
                         cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    api = (tmp_path / "site" / "api" / "osc" / "index.html").read_text()
    assert "time_budget" in api and "disturbance_observer" in api  # the Controller's Args were rendered


def test_every_task_page_has_an_example():
    assert TASK_PAGES, "docs/tasks/ has no pages"
    assert not [p.name for p in TASK_PAGES if p.name != "index.md" and not code_blocks(p)]


@pytest.mark.slow
def test_readme_example_runs(capsys):
    blocks = code_blocks(ROOT / "README.md")
    assert len(blocks) == 1, "the README has one Python example"
    exec(compile(blocks[0], "README.md", "exec"), {"__name__": "readme"})
    assert "median tick" in capsys.readouterr().out


def test_readme_is_short():
    words = len((ROOT / "README.md").read_text().split())
    assert words <= 1200, f"README.md has {words} words; the details belong in docs/"


@pytest.mark.slow
@pytest.mark.parametrize("page", TASK_PAGES, ids=[p.stem for p in TASK_PAGES])
def test_task_page_examples_run(page, monkeypatch, capsys):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict = {"__name__": f"docs_{page.stem}"}
    for i, block in enumerate(code_blocks(page)):
        try:
            exec(compile(block, f"{page.relative_to(ROOT)} block {i + 1}", "exec"), namespace)
        except Exception as exc:  # the page and block in the failure, with the original below
            raise AssertionError(f"{page.name}, code block {i + 1} failed: {exc!r}") from exc
