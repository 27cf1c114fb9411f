"""The package's layers, pinned: each module imports only from its own layer and those below.

From the bottom: the control law and its parts (standard library only), the plants, the
controllers built on the law, the response analysis (which the simulator scores its runs with),
the simulator, the batch layer (many controllers, and plants, in numpy arrays), the plots, the
tuning, the real-time runtime, the benchmarks, and the command line. A name with a leading
underscore is private to its package: another package may not import it
(``robustpid._validate``, ``_files`` and ``_law``, private modules of the core, are the core's
shared layer and are imported by name).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

#: (layer, module prefixes), from the bottom up; the first match of a module's name wins
LAYERS: list[tuple[str, tuple[str, ...]]] = [
    ("cli", ("robustpid.cli", "robustpid.__main__", "robustpid._cliargs", "*.command")),
    (
        "core",
        (
            "robustpid._validate",
            "robustpid._files",
            "robustpid._law",
            "robustpid.pid",
            "robustpid.filters",
            "robustpid.cascade",
            "robustpid.schedule",
            "robustpid.smith",
            "robustpid._estimators",
            "robustpid._notch",
            "robustpid._lazy",
        ),
    ),
    ("plants", ("robustpid.plants",)),
    ("plots", ("robustpid.plotting",)),
    ("controllers", ("robustpid.controllers",)),
    ("telemetry", ("robustpid.telemetry",)),
    ("logs", ("robustpid.logs",)),
    ("sim", ("robustpid.sim",)),
    ("bench", ("robustpid.batch.pendulum",)),  # the benchmark's episodes, batched
    ("batch", ("robustpid.batch",)),
    ("tuning", ("robustpid.tuning",)),
    ("analysis", ("robustpid.analysis",)),
    ("runtime", ("robustpid.realtime",)),
    ("web", ("robustpid.web",)),
    ("bench", ("robustpid.bench", "robustpid.demo")),
    ("sweep", ("robustpid.sweep",)),
]
ORDER = [
    "core",
    "plants",
    "controllers",
    "analysis",
    "telemetry",
    "logs",
    "sim",
    "batch",
    "plots",
    "tuning",
    "runtime",
    "web",
    "bench",
    "sweep",
    "cli",
]


def _module(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _layer(module: str) -> str:
    if module == "robustpid":
        return "core"  # the top level re-exports the law and its parts
    for layer, prefixes in LAYERS:
        for prefix in prefixes:
            if prefix.startswith("*"):
                if module.endswith(prefix[1:]):
                    return layer
            elif module == prefix or module.startswith(prefix + "."):
                return layer
    raise AssertionError(f"{module} is in no layer: add it to LAYERS")


def _package(module: str) -> str:
    # robustpid.sim.core -> robustpid.sim; the top-level modules form one package, the core
    parts = module.split(".")
    return (
        ".".join(parts[:2])
        if len(parts) > 2 or (len(parts) == 2 and _is_dir(parts))
        else "robustpid"
    )


def _is_dir(parts: list[str]) -> bool:
    return (SRC / Path(*parts)).is_dir()


def _imports(path: Path) -> list[tuple[str, str, int]]:
    # (module imported, name imported or "", line) of robustpid's own imports, outside
    # TYPE_CHECKING blocks (those run for the type checker only), lazy imports included
    tree = ast.parse(path.read_text())
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip.update(id(n) for n in ast.walk(node))
    found = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.split(".")[0] == "robustpid":
                found += [(node.module, a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.Import):
            found += [
                (a.name, "", node.lineno) for a in node.names if a.name.startswith("robustpid")
            ]
    return found


FILES = sorted((SRC / "robustpid").rglob("*.py"))


@pytest.mark.parametrize("path", FILES, ids=[_module(p) for p in FILES])
def test_a_module_imports_only_from_its_layer_and_below(path: Path) -> None:
    here = _module(path)
    mine = ORDER.index(_layer(here))
    for module, name, line in _imports(path):
        target = (
            f"{module}.{name}"
            if name and (SRC / Path(*module.split("."), name)).exists()
            else module
        )
        theirs = ORDER.index(_layer(target))
        assert theirs <= mine, (
            f"{here}:{line} imports {target} ({ORDER[theirs]}) from the {ORDER[mine]} layer"
        )


@pytest.mark.parametrize("path", FILES, ids=[_module(p) for p in FILES])
def test_no_private_name_crosses_a_package(path: Path) -> None:
    here = _module(path)
    for module, name, line in _imports(path):
        if not name.startswith("_") or name.startswith("__"):
            continue
        if module == "robustpid":  # `from robustpid import _validate`: the core's shared modules
            assert name in ("_validate", "_files", "_cliargs", "_lazy"), (
                f"{here}:{line} imports {name}"
            )
            continue
        assert _package(module) == _package(here), (
            f"{here}:{line} imports the private {module}.{name} from another package"
        )


def test_the_layers_name_every_module_and_the_order_is_complete() -> None:
    assert sorted(ORDER) == sorted({layer for layer, _ in LAYERS})
    for path in FILES:
        _layer(_module(path))


CONTROLLERS = sorted((SRC / "robustpid" / "controllers").rglob("*.py"))


@pytest.mark.parametrize("path", CONTROLLERS, ids=[_module(p) for p in CONTROLLERS])
def test_a_controller_reads_no_private_attribute_of_another_object(path: Path) -> None:
    # a law's state is read through its properties or status (the cascade reads the mixer's
    # saturation as ``mixer.saturation``, never ``mixer._sat``): ``x._name`` only for x = self
    for node in ast.walk(ast.parse(path.read_text())):
        if (
            isinstance(node, ast.Attribute)
            and node.attr.startswith("_")
            and not node.attr.startswith("__")
        ):
            owner = ast.unparse(node.value)
            assert owner in ("self", "cls"), (
                f"{_module(path)}:{node.lineno} reads {owner}.{node.attr}, a private attribute "
                "of another object"
            )
