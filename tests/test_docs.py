"""The documentation stays true: the parameter page is what the declarations give, the README is
a short entry point whose links lead somewhere, and the examples exist for CI to run."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_parameter_page_is_current():
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "make_parameters.py"), "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_readme_is_short_and_its_links_resolve():
    text = (ROOT / "README.md").read_text()
    assert text.count("\n") < 250
    assert "bash scripts/setup.sh && .venv/bin/clumpcore demo" in text and "bash scripts/test.sh" in text
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text)
    assert len(links) > 10
    missing = [p for p in links if not (ROOT / p).exists()]
    assert not missing, f"README links to missing files: {missing}"


@pytest.mark.parametrize("page", sorted(p.name for p in (ROOT / "docs").glob("*.md")))
def test_doc_links_resolve(page):
    text = (ROOT / "docs" / page).read_text()
    links = [p for p in re.findall(r"\]\(([^)#:]+)(?:#[^)]*)?\)", text)]
    missing = [p for p in links if not (ROOT / "docs" / p).exists()]
    assert not missing, f"docs/{page} links to missing files: {missing}"


def test_examples_are_there():
    ex = sorted((ROOT / "examples").glob("[0-9]*.py"))
    assert len(ex) >= 5 and (ROOT / "examples" / "run_all.sh").exists()


def test_type_stub_matches_the_build():
    """python/clumpcore/_core.pyi is what pybind11-stubgen makes of the built module."""
    pytest.importorskip("pybind11_stubgen")
    r = subprocess.run(["bash", str(ROOT / "scripts" / "stubs.sh"), "--check"], capture_output=True, text=True,
                       env={**os.environ, "PYTHON": sys.executable})
    assert r.returncode == 0, r.stdout + r.stderr
