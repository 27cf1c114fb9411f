"""Meta-test: every parameter of every public callable is documented (numpydoc).

Modelled on python-control's docstring test: walk the ``__all__`` of every public module, take
each function and class (a class's parameters are its constructor's) and look each parameter up
in the numpydoc ``Parameters`` / ``Other Parameters`` sections of its docstring (a class's and its
``__init__``'s). The fields of a dataclass or named tuple are its parameters and its attributes,
so for those an ``Attributes`` section counts too. Private parameters (a leading underscore) and
the ``*args, **kwargs`` of a constructor the package does not define are not public.

The public methods of those classes (those the package defines, properties aside) are checked
the same way; an override whose docstring has no ``Parameters`` section inherits its base's
(``Pendulum.step`` is documented by ``Plant.step``).
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import re
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

MODULES = [
    "robustpid",
    "robustpid.plants",
    "robustpid.sim",
    "robustpid.batch",
    "robustpid.controllers",
    "robustpid.realtime",
    "robustpid.tuning",
    "robustpid.analysis",
    "robustpid.bench",
    "robustpid.plotting",
    "robustpid.sweep",
    "robustpid.telemetry",
    "robustpid.logs",
    "robustpid.web",
]


_HEADER = re.compile(r"-{3,}\s*")
_NAME = r"\*{0,2}[A-Za-z_][A-Za-z_0-9]*"
_ENTRY = re.compile(rf"({_NAME}(?:\s*,\s*{_NAME})*)\s*(?::|$)")


def sections(doc: str) -> dict[str, list[str]]:
    """The numpydoc sections of a cleaned docstring: title -> its lines."""
    lines = doc.splitlines()
    found: dict[str, list[str]] = {}
    current: list[str] | None = None
    for i, line in enumerate(lines):
        if i + 1 < len(lines) and _HEADER.fullmatch(lines[i + 1]) and line.strip():
            current = found.setdefault(line.strip(), [])
            continue
        if current is not None and not _HEADER.fullmatch(line):
            current.append(line)
    return found


def documented(doc: str, titles: tuple[str, ...]) -> set[str]:
    """Names given an entry (``name : type`` or ``a, b : type``) in the named sections."""
    names: set[str] = set()
    for title, lines in sections(doc).items():
        if title not in titles:
            continue
        for line in lines:
            if not line or line[0].isspace():
                continue  # a description line
            m = _ENTRY.match(line)
            if m:
                names.update(n.strip().lstrip("*") for n in m.group(1).split(","))
    return names


def _is_record(cls: type) -> bool:
    return dataclasses.is_dataclass(cls) or (issubclass(cls, tuple) and hasattr(cls, "_fields"))


def _own_init(cls: type) -> bool:
    """Whether the package (or a dataclass/named tuple) defines the class's constructor."""
    if _is_record(cls):
        return True
    for klass in cls.__mro__:
        init = vars(klass).get("__init__") or vars(klass).get("__new__")
        if init is not None:
            return str(getattr(init, "__module__", "")).startswith("robustpid")
    return False


def missing_parameters(obj: Callable[..., object]) -> list[str]:
    """The public parameters of ``obj`` its docstring does not document."""
    titles: tuple[str, ...] = ("Parameters", "Other Parameters")
    doc = inspect.getdoc(obj) or ""
    if inspect.isclass(obj):
        if not _own_init(obj):
            return []
        init = vars(obj).get("__init__")
        if init is not None and init.__doc__:
            doc += "\n\n" + (inspect.getdoc(init) or "")
        if _is_record(obj):
            titles += ("Attributes",)
    try:
        params = inspect.signature(obj).parameters.values()
    except (TypeError, ValueError):  # a builtin without a signature
        return []
    names = documented(doc, titles)
    return [p.name for p in params if not p.name.startswith("_") and p.name not in names]


def public_callables() -> Iterator[tuple[str, Callable[..., object]]]:
    seen: set[int] = set()
    for module_name in MODULES:
        module = importlib.import_module(module_name)
        for name in module.__all__:
            obj = getattr(module, name)
            if not callable(obj) or id(obj) in seen:
                continue
            if not (inspect.isclass(obj) or inspect.isroutine(obj)):
                continue  # a type alias (``Step = Callable[[float], object]``) documents no call
            seen.add(id(obj))
            yield f"{module_name}.{name}", obj


def _owner(cls: type, attr: str) -> type:
    return next(klass for klass in cls.__mro__ if attr in vars(klass))


def _method_doc(cls: type, attr: str) -> str:
    """A method's docstring; an override without a Parameters section inherits its base's."""
    for klass in cls.__mro__[cls.__mro__.index(_owner(cls, attr)) :]:
        raw = vars(klass).get(attr)
        if raw is None or not klass.__module__.startswith("robustpid"):
            continue
        doc = inspect.getdoc(getattr(raw, "__func__", raw)) or ""
        if "Parameters" in sections(doc):
            return doc
    return inspect.getdoc(getattr(cls, attr)) or ""


def public_methods(cls: type, seen: set[int]) -> Iterator[tuple[str, Callable[..., object], str]]:
    """The public methods of a public class that the package defines, with their docstrings."""
    for attr in sorted(dir(cls)):
        if attr.startswith("_"):
            continue
        owner = _owner(cls, attr)
        raw = vars(owner)[attr]
        if not owner.__module__.startswith("robustpid") or id(raw) in seen:
            continue
        if isinstance(raw, (staticmethod, classmethod)) or inspect.isfunction(raw):
            seen.add(id(raw))
            name = f"{owner.__module__}.{owner.__qualname__}.{attr}"
            yield name, getattr(cls, attr), _method_doc(cls, attr)


def method_missing_parameters(method: Callable[..., object], doc: str) -> list[str]:
    """The public parameters of a method (``self``/``cls`` aside) ``doc`` does not document."""
    params = list(inspect.signature(method).parameters.values())
    if params and params[0].name in ("self", "cls"):
        params = params[1:]
    names = documented(doc, ("Parameters", "Other Parameters"))
    return [p.name for p in params if not p.name.startswith("_") and p.name not in names]


CALLABLES = list(public_callables())
_SEEN: set[int] = set()
METHODS = [m for _, obj in CALLABLES if inspect.isclass(obj) for m in public_methods(obj, _SEEN)]


def test_the_walk_finds_the_public_api() -> None:
    names = {name for name, _ in CALLABLES}
    assert {"robustpid.PID", "robustpid.sim.Simulator", "robustpid.tuning.simc"} <= names
    assert len(CALLABLES) > 100


@pytest.mark.parametrize(("name", "obj"), CALLABLES, ids=[name for name, _ in CALLABLES])
def test_every_parameter_is_documented(name: str, obj: Callable[..., object]) -> None:
    missing = missing_parameters(obj)
    assert missing == [], f"{name}: undocumented {missing}"


@pytest.mark.parametrize(("name", "method", "doc"), METHODS, ids=[m[0] for m in METHODS])
def test_every_method_parameter_is_documented(
    name: str, method: Callable[..., object], doc: str
) -> None:
    missing = method_missing_parameters(method, doc)
    assert missing == [], f"{name}: undocumented {missing}"


def _sample(a: int, b: float = 1.0, *rest: int, _private: int = 0, **options: object) -> None:
    """Sample.

    Parameters
    ----------
    a : int
        One.
    rest, options
        More.

    Returns
    -------
    b : float
        Not a parameter section.
    """


def test_the_check_can_fail() -> None:
    # b is documented only under Returns; _private is private
    assert missing_parameters(_sample) == ["b"]


def test_a_record_may_document_its_fields_as_attributes() -> None:
    @dataclasses.dataclass
    class Record:
        """A record.

        Attributes
        ----------
        x : float
            X [m].
        """

        x: float
        y: float

    assert missing_parameters(Record) == ["y"]


def test_every_public_package_is_walked() -> None:
    # a new public package (or a top-level module outside the core's re-exports) must join
    # MODULES, or its callables would escape the test above
    src = Path(__file__).resolve().parents[1] / "src" / "robustpid"
    packages = {f"robustpid.{p.parent.name}" for p in src.glob("*/__init__.py")}
    missing = sorted(name for name in packages if name not in MODULES)
    assert not missing, f"add to MODULES: {missing}"
