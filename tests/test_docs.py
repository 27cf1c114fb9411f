"""The documentation site: its pages link to what exists, it shows every example and every public
name, and it builds with warnings as errors (nitpicky: every reference resolves)."""

from __future__ import annotations

import importlib
import os
import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

from docpages import (
    GUIDE_ORDER,
    GUIDES,
    PAGES,
    README,
    ROOT,
    SITE_PAGES,
    command_directives,
    example_directives,
    joined,
)

DOCS = ROOT / "docs"
LINK = re.compile(r"\[[^\]\n]*\]\(([^)\s]+)\)")


def _extension() -> ModuleType:
    pytest.importorskip("sphinx")
    pytest.importorskip("numpy")
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        return importlib.import_module("robustpid_docs")
    finally:
        sys.path.remove(str(DOCS / "_ext"))


def test_every_relative_link_of_the_pages_names_a_file() -> None:
    links = [(page, target) for page in SITE_PAGES for target in LINK.findall(page.read_text())]
    assert (README, "docs/guides/tuning.md") in links  # the README's tour links into the guides
    broken = []
    for page, target in links:
        if re.match(r"[a-z]+://", target):
            continue  # another site (the changelog's format); the site is built offline
        path = target.split("#", 1)[0]
        if not (page.parent / path).is_file():
            broken.append(f"{page.relative_to(ROOT)}: {target}")
    assert not broken, f"links to files that do not exist: {broken}"


def test_every_guide_is_in_the_table_of_contents() -> None:
    assert sorted(GUIDE_ORDER) == sorted(p.stem for p in GUIDES.glob("*.md"))
    assert len(GUIDE_ORDER) == len(set(GUIDE_ORDER))
    index = (DOCS / "index.md").read_text()
    assert "{include} ../README.md" in index  # the README is the front page
    for page in ("develop", "changelog", "api/index"):
        assert re.search(rf"^{re.escape(page)}$", index, flags=re.M), page


def test_the_site_runs_every_example() -> None:
    shown = example_directives(joined(PAGES))
    scripts = sorted(p.name for p in (ROOT / "examples").glob("*.py"))
    assert sorted(shown) == scripts  # each once, none missing, none that does not exist


def test_the_site_draws_its_figures_with_commands() -> None:
    # every image of the pages is made by a command while the site builds: none is committed
    text = joined(SITE_PAGES)
    assert not re.findall(r"!\[[^\]]*\]\(", text), "an image committed by hand"
    commands = command_directives(text)
    assert len(commands) >= 5 and all(c.startswith("robustpid ") for c in commands)
    for block in re.findall(r"^```\{command\} (.+)\n((?::.*\n)*)", text, flags=re.M):
        images = re.findall(r"^:images: (.+)$", block[1], flags=re.M)
        for image in " ".join(images).split():
            assert Path(image).name in block[0] or Path(image).parent.name in block[0], block


def test_the_benchmark_guide_shows_the_readmes_table() -> None:
    guide = (GUIDES / "benchmark.md").read_text()
    for marker in re.findall(r"^:(?:start-after|end-before): (.+)$", guide, flags=re.M):
        assert README.read_text().count(marker) == 1, marker


def test_the_api_pages_document_every_public_name_once() -> None:
    ext = _extension()
    pages = ext.api_modules()
    modules = [p.module for p in pages]
    assert modules[0] == "robustpid" and "robustpid.sim" in modules
    documented = [f"{p.module}.{n}" for p in pages for n in p.names]
    assert len(documented) == len(set(documented))
    homes = {full for p in pages for _, full in p.elsewhere}
    assert homes <= set(documented)  # a re-exported name links to where it is documented
    for name in ext.public_modules():
        module = importlib.import_module(name)
        (page,) = [p for p in pages if p.module == name]
        listed = set(page.names) | {n for n, _ in page.elsewhere}
        assert listed == set(module.__all__), name
    assert "robustpid.PID" in documented and "robustpid.pid.PID" not in documented


def test_a_reference_resolves_as_its_docstring_means_it() -> None:
    ext = _extension()
    # exists: a constant outside __all__, an instance attribute, a builtin, a type alias
    assert ext._exists("MAX_STEPS", "robustpid.sim.core", "")
    assert ext._exists("fault_count", "robustpid", "PID")
    assert ext._exists("print", "robustpid.tuning", "")
    assert ext._exists("Vec3", "robustpid.controllers.quadrotor", "")
    # does not exist: stays a warning
    assert not ext._exists("no_such_name", "robustpid", "PID")
    assert not ext._exists("robustpid.sim.default_setup", "robustpid.plants", "")


@pytest.mark.slow
def test_the_site_builds_without_a_warning(tmp_path: Path) -> None:
    for module in ("sphinx", "myst_parser", "furo", "numpy", "matplotlib", "scipy", "control"):
        pytest.importorskip(module)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT / "src"), env.get("PYTHONPATH")]))
    proc = subprocess.run(
        [
            *(sys.executable, "-m", "sphinx", "-W", "--keep-going", "-n", "-q", "-E", "-b", "html"),
            *("-d", str(tmp_path / "doctrees"), str(DOCS), str(tmp_path / "html")),
        ],
        capture_output=True,
        text=True,
        timeout=900,
        env=env,
        cwd=ROOT,
    )
    assert proc.returncode == 0 and "WARNING" not in proc.stderr, proc.stderr[-5000:]
    html = tmp_path / "html"
    index = (html / "index.html").read_text()
    assert "Quickstart" in index and 'href="guides/benchmark.html"' in index
    assert (html / "api" / "robustpid.html").read_text().count('id="robustpid.PID"') == 1
    examples = (html / "guides" / "examples.html").read_text()
    assert "final angle" in examples  # the output of examples/cascade.py, run while building
    assert len(list((html / "_images").glob("*.png"))) >= 5  # the commands' figures
