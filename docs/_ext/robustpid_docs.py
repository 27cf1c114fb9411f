"""Sphinx extension of robustpid's site: the API pages, the figures and the examples.

**The API pages.** At ``builder-inited``, :func:`api_modules` walks the package: every public
module (no component of its name starts with an underscore) that has an ``__all__`` gets a page
under ``api/``, and each name of an ``__all__`` is documented once, on the page of the shallowest
module that exports it (``robustpid.PID``, not ``robustpid.pid.PID``); a deeper module's page
links to it. Moving a name between modules, or adding a module, needs no edit here; :data:`SKIP`
is the one list to adjust, for modules that must not be documented.

**The figures.** The ``command`` directive runs a ``robustpid`` command in a scratch folder while
the site builds and shows its output and the images it wrote: every plot of the site is made by
the command printed above it, so none can drift from the code::

    ```{command} robustpid sim quadrotor --scenario square --plot square.png
    :images: square.png
    ```

**The examples.** The ``example`` directive runs a script of ``examples/`` in its own process
(the checkout's ``src`` first on the path) and shows its source and its output::

    ```{example} cascade.py
    :args: --seconds 3
    ```

A command that exits with an error, or an example that does or writes to stderr, is a warning,
so a ``-W`` build fails on it; so is a reference to a name that does not exist
(:func:`resolve_reference`).
"""

from __future__ import annotations

import importlib
import inspect
import os
import pkgutil
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

from docutils import nodes
from docutils.parsers.rst import directives
from sphinx import addnodes
from sphinx.application import Sphinx
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import make_refnode

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
PACKAGE = "robustpid"
#: Public modules that get no API page (none today: the walk decides).
SKIP: frozenset[str] = frozenset()
#: Seconds an example may run at build time.
EXAMPLE_TIMEOUT_S = 300

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ModulePage:
    """One API page: a module, the names of its ``__all__`` documented on it, and the others.

    ``elsewhere`` maps each exported name documented on a shallower page to its full name there.
    """

    module: str
    names: tuple[str, ...]
    elsewhere: tuple[tuple[str, str], ...]
    summary: str


def _public(name: str) -> bool:
    return not any(part.startswith("_") for part in name.split("."))


def public_modules(package: str = PACKAGE) -> list[str]:
    """Every public module of ``package`` that has an ``__all__``, shallowest first."""
    pkg = importlib.import_module(package)
    names = [package] + [
        m.name for m in pkgutil.walk_packages(pkg.__path__, package + ".") if _public(m.name)
    ]
    found = []
    for name in names:
        if name in SKIP:
            continue
        module = importlib.import_module(name)
        if isinstance(getattr(module, "__all__", None), (list, tuple)):
            found.append(name)
    return sorted(found, key=lambda n: (n.count("."), n))


def _key(name: str, obj: Any) -> tuple[str, int]:
    # functions and classes are the same object wherever they are exported; a constant is
    # matched by its name too (two modules may hold equal small ints that are one object)
    if inspect.isclass(obj) or inspect.isroutine(obj):
        return ("", id(obj))
    return (name, id(obj))


def api_modules(package: str = PACKAGE) -> list[ModulePage]:
    """The API pages: each public name of ``package`` once, in the shallowest module with it."""
    home: dict[tuple[str, int], str] = {}
    pages = []
    for name in public_modules(package):
        module = importlib.import_module(name)
        own, elsewhere = [], []
        for attr in module.__all__:
            key = _key(attr, getattr(module, attr))
            if key in home:
                elsewhere.append((attr, home[key]))
            else:
                home[key] = f"{name}.{attr}"
                own.append(attr)
        doc = inspect.getdoc(module) or ""
        summary = re.sub(r":\w+:`~?([^`]+)`", r"``\1``", doc.split("\n\n")[0].replace("\n", " "))
        pages.append(ModulePage(name, tuple(own), tuple(elsewhere), summary))
    return pages


def documented_names(pages: list[ModulePage]) -> dict[int, str]:
    """The full name under which each documented function or class is documented, by its id."""
    out = {}
    for page in pages:
        module = importlib.import_module(page.module)
        for attr in page.names:
            obj = getattr(module, attr)
            if inspect.isclass(obj) or inspect.isroutine(obj):
                out[id(obj)] = f"{page.module}.{attr}"
    return out


def _directive(module: ModuleType, attr: str) -> str:
    obj = getattr(module, attr)
    target = f"{module.__name__}.{attr}"
    if inspect.isclass(obj):
        if issubclass(obj, BaseException):
            return f".. autoexception:: {target}\n"
        return f".. autoclass:: {target}\n"
    if inspect.isroutine(obj):
        return f".. autofunction:: {target}\n"
    return f".. autodata:: {target}\n" + ("" if _short_value(obj) else "   :no-value:\n")


def _short_value(obj: Any) -> bool:
    """Whether a constant's value is worth showing: a number, a string, or a few of them."""
    scalar = (int, float, str, bool, type(None))
    if isinstance(obj, scalar):
        return True
    return (
        isinstance(obj, (tuple, frozenset))
        and len(obj) <= 12
        and all(isinstance(x, scalar) for x in obj)
    )


def module_page(page: ModulePage) -> str:
    """The reStructuredText of one module's API page."""
    module = importlib.import_module(page.module)
    title = f"``{page.module}``"
    lines = [title, "=" * len(title), "", f".. automodule:: {page.module}", "   :no-members:", ""]
    if page.names:
        lines += [".. autosummary::", "", *(f"   {attr}" for attr in page.names), ""]
    if page.elsewhere:
        lines += [
            ".. rubric:: Also exported here, documented where a shorter import reaches them",
            "",
            *(f"- :py:obj:`{attr} <{full}>`" for attr, full in page.elsewhere),
            "",
        ]
    for attr in page.names:
        lines += [_directive(module, attr)]
    return "\n".join(lines)


def index_page(pages: list[ModulePage]) -> str:
    """The API reference's front page: a table of the modules and their first lines."""
    lines = [
        "API reference",
        "=============",
        "",
        "Generated from the docstrings: one page per public module, listing the names of its",
        "``__all__`` (a name re-exported by a package is documented with the package).",
        "",
        ".. list-table::",
        "   :header-rows: 1",
        "",
        "   * - module",
        "     - what it holds",
    ]
    for p in pages:
        lines += [f"   * - :doc:`{p.module}`", f"     - {p.summary or ' '}"]
    lines += ["", ".. toctree::", "   :hidden:", ""]
    lines += [f"   {p.module}" for p in pages]
    return "\n".join(lines) + "\n"


def _write(path: Path, text: str) -> None:
    if not path.exists() or path.read_text() != text:  # unchanged pages are not rebuilt
        path.write_text(text)


def write_api_pages(app: Sphinx) -> None:
    """Write ``api/*.rst`` from the package (``builder-inited``); remove pages of gone modules."""
    out = Path(app.srcdir) / "api"
    out.mkdir(exist_ok=True)
    pages = api_modules()
    app.robustpid_documented = documented_names(pages)  # type: ignore[attr-defined]
    wanted = {out / "index.rst"} | {out / f"{p.module}.rst" for p in pages}
    for stale in set(out.glob("*.rst")) - wanted:
        stale.unlink()
    _write(out / "index.rst", index_page(pages))
    for p in pages:
        _write(out / f"{p.module}.rst", module_page(p))


def run_example(script: str, args: list[str]) -> subprocess.CompletedProcess[str]:
    """Run ``examples/<script>`` as the tests do: its own process, the checkout's ``src`` first."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT / "src"), env.get("PYTHONPATH")]))
    return subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args],
        capture_output=True,
        text=True,
        timeout=EXAMPLE_TIMEOUT_S,
        env=env,
        cwd=ROOT,
    )


class ExampleDirective(SphinxDirective):
    """Show an example script's source and the output of a run made while the site builds."""

    required_arguments = 1
    option_spec = {"args": directives.unchanged}  # noqa: RUF012

    def run(self) -> list[nodes.Node]:
        """Run the script; its source and its output as literal blocks."""
        script = self.arguments[0]
        path = EXAMPLES / script
        if not path.is_file():
            raise self.error(f"no example {script!r} in examples/")
        self.env.note_dependency(str(path))
        args = shlex.split(self.options.get("args", ""))
        command = " ".join(["python3", f"examples/{script}", *args])
        try:
            proc = run_example(script, args)
        except subprocess.TimeoutExpired:
            logger.warning(
                "example %s ran longer than %d s",
                script,
                EXAMPLE_TIMEOUT_S,
                location=self.get_location(),
            )
            output = "(timed out)"
        else:
            output = proc.stdout
            if proc.returncode != 0 or proc.stderr:
                logger.warning(
                    "example %s exited with %d: %s",
                    script,
                    proc.returncode,
                    proc.stderr.strip()[-2000:],
                    location=self.get_location(),
                )
                output += proc.stderr
        source = path.read_text()
        code = nodes.literal_block(source, source, language="python")
        code["source"] = str(path)
        out = nodes.literal_block(output, output, language="text")
        container = nodes.container(classes=["robustpid-example"])
        container += nodes.paragraph("", "", nodes.strong("", f"examples/{script}"))
        container += code
        container += nodes.paragraph(
            "",
            "",
            nodes.Text("Its output, from a run made while this page was built: "),
            nodes.literal("", command),
        )
        container += out
        return [container]


def _import(dotted: str) -> Any:
    parts = dotted.split(".")
    if not all(parts):
        raise ImportError(dotted)
    for i in range(len(parts), 0, -1):
        try:
            obj: Any = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(dotted)


def resolve_reference(
    app: Sphinx, env: Any, node: addnodes.pending_xref, contnode: nodes.Element
) -> nodes.Element | None:
    """Resolve a Python reference the way its docstring means it (``missing-reference``).

    A docstring names an object as its own module sees it: ``rate_gains`` in
    ``robustpid.controllers.quadrotor.rate`` is documented as
    ``robustpid.controllers.rate_gains``, and ``robustpid.tuning.rules.ultimate_rule`` as
    ``robustpid.tuning.ultimate_rule``. The reference
    is resolved to the documented object that is the same object, or else to the one documented
    object whose name ends with the target, preferring the referring class and module. Anything
    else stays unresolved, and a nitpicky build warns.
    """
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip("~.")
    domain = env.get_domain("py")
    objects = domain.objects
    documented = getattr(app, "robustpid_documented", {})
    modname = node.get("py:module") or ""
    full = None
    for dotted in (f"{modname}.{target}" if modname else target, target):
        if dotted.startswith(PACKAGE):
            try:
                obj = _import(dotted)
            except (ImportError, AttributeError):
                continue
            full = documented.get(id(obj))
            if isinstance(obj, ModuleType) and obj.__name__ in objects:
                full = obj.__name__
            if full:
                break
    if full is None:
        parts = target.split(".")
        for i in range(len(parts)):  # the target, then shorter tails of it
            tail = ".".join(parts[i:])
            if i and "." not in tail and full is None and len(parts) > 1:
                break  # a qualified target is not matched by its last name alone
            matches = [
                n
                for n, entry in objects.items()
                if (n == tail or n.endswith("." + tail)) and not entry.aliased
            ]
            cls = node.get("py:class") or ""
            for prefix in (f"{modname}.{cls}." if cls else None, f"{modname}.", ""):
                if prefix is None:
                    continue
                narrowed = [n for n in matches if n.startswith(prefix)]
                if len(narrowed) == 1:
                    full = narrowed[0]
                    break
            if full is not None:
                break
    if full is not None and full in objects:
        entry = objects[full]
        return make_refnode(
            app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, full
        )
    if _exists(target, modname, node.get("py:class") or ""):
        return contnode  # a real name with no entry of its own (a constant, a builtin): no link
    return None


def _exists(target: str, modname: str, cls: str) -> bool:
    """Whether ``target`` names something, seen from module ``modname`` and class ``cls``.

    Module constants outside ``__all__``, private names, undocumented attributes, builtins, the
    standard library and type aliases have no API entry; a reference to one is shown unlinked. A
    name that does not exist at all stays a warning.
    """
    candidates = [target, f"builtins.{target}"]
    if modname:
        candidates = [
            f"{modname}.{cls}.{target}" if cls else "",
            f"{modname}.{target}",
            *candidates,
        ]
    for dotted in filter(None, candidates):
        try:
            _import(dotted)
        except (ImportError, AttributeError):
            pass
        else:
            return True
        head, _, attr = dotted.rpartition(".")
        try:  # an instance attribute: a slot, or a dataclass or NamedTuple field
            owner = _import(head)
        except (ImportError, AttributeError):
            continue
        if inspect.isclass(owner) and (
            attr in getattr(owner, "__annotations__", {})
            or any(attr in getattr(c, "__slots__", ()) for c in owner.__mro__)
            or re.search(rf"\bself\.{re.escape(attr)}\s*[:=]", _source(owner))
        ):
            return True
    # a module-level name of another module of the package (a constant outside ``__all__``, a
    # type alias such as ``Vec3``), named as its own module sees it
    if "." not in target:
        loaded = [m for n, m in list(sys.modules.items()) if n.startswith(PACKAGE + ".")]
        return any(target in vars(m) for m in loaded if m is not None)
    return False


def _source(obj: Any) -> str:
    try:
        return inspect.getsource(obj)
    except (OSError, TypeError):
        return ""


def clean_docstring(
    app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]
) -> None:
    """Prepare a docstring for napoleon (``autodoc-process-docstring``, before napoleon).

    A constant without a docstring of its own would show its type's (``dict``'s); it shows none.
    napoleon reads the first line of an attribute's docstring as ``type: description`` (Google
    style); in numpydoc it is a sentence, so a colon in it must not make a type.
    """
    if what in ("data", "attribute") and lines and not inspect.isclass(obj):
        type_doc = inspect.getdoc(type(obj)) or ""
        if type_doc and lines[0].strip() == type_doc.splitlines()[0].strip():
            lines[:] = []
    if what in ("attribute", "data", "property") and lines and ":" in lines[0]:
        lines[0:0] = ["..", ""]  # an empty comment: napoleon takes it for the inline type line


def clean_signature(
    app: Sphinx,
    what: str,
    name: str,
    obj: Any,
    options: Any,
    signature: str | None,
    return_annotation: str | None,
) -> tuple[str | None, str | None] | None:
    """Make a default that ``inspect`` shows as ``<...>`` Python (``autodoc-process-signature``).

    A function default is shown ``<built-in function monotonic>``, a dataclass field's
    ``default_factory`` ``<factory>``: neither is Python, and Sphinx would then fail to parse the
    whole signature and show it as raw text. A function becomes its name, anything else ``...``.
    """
    if not signature or "<" not in signature:
        return None
    function = r"<(?:built-in )?function ([\w.<>]+?)(?: at 0x[0-9a-f]+)?>"
    signature = re.sub(function, r"\1", signature)
    signature = re.sub(r"<[^<>()]*>", "...", signature)
    return signature, return_annotation


def run_command(words: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    """Run ``robustpid WORDS...`` as ``python -m robustpid`` in ``cwd``, the checkout's code."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT / "src"), env.get("PYTHONPATH")]))
    env["MPLBACKEND"] = "Agg"
    return subprocess.run(
        [sys.executable, "-m", PACKAGE, *words],
        capture_output=True,
        text=True,
        timeout=EXAMPLE_TIMEOUT_S,
        env=env,
        cwd=cwd,
    )


class CommandDirective(SphinxDirective):
    """Run a ``robustpid`` command; show the command, its output and the images it wrote."""

    required_arguments = 1
    final_argument_whitespace = True
    option_spec = {"images": directives.unchanged, "no-output": directives.flag}  # noqa: RUF012

    def run(self) -> list[nodes.Node]:
        """Run the command in a scratch folder; its output as text, its images as figures."""
        command = self.arguments[0]
        words = shlex.split(command)
        if words[:1] != [PACKAGE]:
            raise self.error(f"a command starts with {PACKAGE!r}: {command!r}")
        images = shlex.split(self.options.get("images", ""))
        out_dir = Path(self.env.srcdir) / "_generated"
        out_dir.mkdir(exist_ok=True)
        stem = self.env.docname.replace("/", "-")
        result: list[nodes.Node] = []
        with tempfile.TemporaryDirectory() as scratch:
            try:
                proc = run_command(words[1:], Path(scratch))
            except subprocess.TimeoutExpired:
                logger.warning(
                    "%r ran longer than %d s",
                    command,
                    EXAMPLE_TIMEOUT_S,
                    location=self.get_location(),
                )
                return []
            if proc.returncode != 0:
                logger.warning(
                    "%r exited with %d: %s",
                    command,
                    proc.returncode,
                    proc.stderr.strip()[-2000:],
                    location=self.get_location(),
                )
            shown = "$ " + command + "\n" + ("" if "no-output" in self.options else proc.stdout)
            result.append(nodes.literal_block(shown, shown, language="text"))
            for image in images:
                made = Path(scratch) / image
                if not made.is_file():
                    logger.warning("%r wrote no %s", command, image, location=self.get_location())
                    continue
                name = f"{stem}-{made.name}"
                shutil.copyfile(made, out_dir / name)
                figure = nodes.figure()
                figure += nodes.image(uri=f"/_generated/{name}", alt=f"{image}, made by {command}")
                figure += nodes.caption(
                    "",
                    "",
                    nodes.literal("", image),
                    nodes.Text(", from "),
                    nodes.literal("", command),
                )
                result.append(figure)
        return result


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the API page writer and the ``example`` directive."""
    app.connect("builder-inited", write_api_pages)
    app.connect("missing-reference", resolve_reference)
    app.connect("autodoc-process-docstring", clean_docstring, priority=400)
    app.connect("autodoc-process-signature", clean_signature)
    app.add_directive("example", ExampleDirective)
    app.add_directive("command", CommandDirective)
    return {"parallel_read_safe": True, "parallel_write_safe": True, "version": "1"}
