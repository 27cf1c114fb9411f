"""The command line's one home for argument types, output paths and the user-error contract.

Every sub-command of ``robustpid`` builds its options from these, so each option is checked at
parse time, before any work, and a user error is always one line on stderr and exit status 2:

- :class:`Parser`: an ``argparse.ArgumentParser`` whose errors are one line (no usage block) and
  whose ``--help`` shows every default;
- :func:`number`: an argparse ``type`` for a finite number (or integer) in a range;
- :func:`output_file`, :func:`output_dir`: an argparse ``type`` that refuses, before any work, a
  path that cannot be written (a missing or read-only folder, a folder where a file is meant);
- :class:`UsageError`: raised by a command for an error found after parsing (an option that does
  not apply to this target); the entry point prints it as one line and returns 2;
- :func:`per_target`: options that apply to some targets only (refused elsewhere, with the
  targets they apply to) and their per-target defaults;
- :func:`interrupts`: SIGINT and SIGTERM raise :class:`Interrupted` in the main thread, so a
  command unwinds (its ``finally`` blocks run, its workers are stopped) and the entry point exits
  with ``128 + signal``;
- :func:`to_json`, :func:`write_json`: standard JSON only (no NaN or Infinity: ``null`` and a
  ``<key>_reason`` beside it);
- :func:`require`, :func:`install_hint`: the smallest extra that provides missing modules;
- :func:`exit_statuses`: the exit-status paragraph of a command's ``--help``.

Standard library only: building the parser must stay cheap.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path, PurePath
from types import FrameType
from typing import Any, NoReturn

from robustpid import _files

__all__ = [
    "EXIT_FAILED",
    "EXIT_USAGE",
    "EXTRAS",
    "IMAGE_SUFFIXES",
    "Examples",
    "Interrupted",
    "MissingExtraError",
    "Parser",
    "UsageError",
    "distinct_outputs",
    "exit_statuses",
    "image_file",
    "install_hint",
    "interrupts",
    "number",
    "output_dir",
    "output_file",
    "per_target",
    "require",
    "structured",
    "to_json",
    "write_json",
]

#: Exit status of a user error (as argparse's own).
EXIT_USAGE = 2
#: Exit status of a command that ran but failed: a goal not met, a file that could not be written.
EXIT_FAILED = 1


class UsageError(Exception):
    """A user error found after parsing: printed as one line, exit status 2."""


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    # descriptions and epilogs keep their line breaks (each line is filled on its own)
    def _fill_text(self, text: str, width: int, indent: str) -> str:
        import re
        import textwrap

        out = []
        for line in text.strip("\n").splitlines():
            # an indented line "  KEY  text" continues under its text
            hang = re.match(r"\s+\S.*?\s{2,}", line) if line[:1].isspace() else None
            more = indent + " " * (len(hang.group(0)) if hang else 0)
            out.append(
                textwrap.fill(line.rstrip(), width, initial_indent=indent, subsequent_indent=more)
            )
        return "\n".join(out)

    # "(default: ...)" only where there is a default worth showing
    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if "%(default)" in text or action.default in (None, False, argparse.SUPPRESS):
            return text
        if action.option_strings or action.nargs in (argparse.OPTIONAL, argparse.ZERO_OR_MORE):
            return text + " (default: %(default)s)"
        return text


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and whose help shows the defaults."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]

    def error(self, message: str) -> NoReturn:
        """Print ``PROG: error: MESSAGE`` as one line on stderr and exit with status 2."""
        one_line = " ".join(message.split())
        sys.stderr.write(f"{self.prog}: error: {one_line} (see {self.prog} --help)\n")
        raise SystemExit(EXIT_USAGE)


def number(
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    integer: bool = False,
) -> Callable[[str], float]:
    """An argparse ``type``: a finite number (an integer if ``integer``) in ``[low, high]``.

    ``low_open`` makes the lower bound strict (``> low``). NaN and infinity are always refused.
    """

    def shown(bound: float) -> str:  # an integer's bound exactly (2**32 - 1, not 4.29497e+09)
        return str(int(bound)) if integer else f"{bound:g}"

    def parse(text: str) -> float:
        try:
            value: float = int(text) if integer else float(text)
        except ValueError:
            kind = "an integer" if integer else "a number"
            raise argparse.ArgumentTypeError(f"must be {kind}, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
        if low is not None and (value <= low if low_open else value < low):
            raise argparse.ArgumentTypeError(
                f"must be {'>' if low_open else '>='} {shown(low)}, got {text}"
            )
        if high is not None and value > high:
            raise argparse.ArgumentTypeError(f"must be <= {shown(high)}, got {text}")
        return value

    parse.__name__ = "integer" if integer else "number"  # argparse names the type in messages
    return parse


def _writable_dir(folder: Path) -> bool:
    return folder.is_dir() and os.access(folder, os.W_OK | os.X_OK)


class Examples:
    """The ``choices`` of an option whose ``type`` parses and checks a structured value.

    Every value the type returned is accepted (the type is the check); iterating gives the
    examples that ``--help`` and the bad-input tests show.

    Parameters
    ----------
    *examples : str
        Valid values of the option, as typed.
    """

    def __init__(self, *examples: str) -> None:
        self.examples = examples

    def __contains__(self, value: object) -> bool:
        return True

    def __iter__(self) -> Iterator[str]:
        return iter(self.examples)


def structured(parse: Callable[[str], Any], name: str) -> Callable[[str], Any]:
    """An argparse ``type`` from ``parse``: its ``ValueError`` becomes the option's one-line error.

    Parameters
    ----------
    parse : callable
        ``(text) -> value``, raising ``ValueError`` with the message for a bad value.
    name : str
        The type's name (argparse prints it in some messages).
    """

    def check(text: str) -> Any:
        try:
            return parse(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    check.__name__ = name
    return check


def output_file(text: str) -> str:
    """An argparse ``type``: a file path whose folder exists and is writable, not a folder."""
    if not text:
        raise argparse.ArgumentTypeError("empty path")
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder, not a file")
    folder = path.parent
    if not folder.is_dir():
        raise argparse.ArgumentTypeError(f"folder {str(folder)!r} does not exist")
    if not _writable_dir(folder) or (path.exists() and not os.access(path, os.W_OK)):
        raise argparse.ArgumentTypeError(f"{text!r} is not writable")
    return text


#: The image formats a ``--plot PATH`` may name (matplotlib picks the format by the suffix).
IMAGE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")


def image_file(text: str) -> str:
    """An argparse ``type``: :func:`output_file` with an image suffix (:data:`IMAGE_SUFFIXES`).

    Checked before any work: a plot named ``out`` or ``out.xyz`` would otherwise fail after it.
    """
    path = output_file(text)
    if Path(path).suffix.lower() not in IMAGE_SUFFIXES:
        allowed = ", ".join(IMAGE_SUFFIXES)
        raise argparse.ArgumentTypeError(f"{text!r} must end in one of {allowed}")
    return path


def distinct_outputs(args: argparse.Namespace, *dests: str) -> None:
    """Refuse two output options that name the same file (one would overwrite the other).

    Raises
    ------
    UsageError
        Naming both options and the file.
    """
    seen: dict[str, str] = {}
    for dest in dests:
        value = getattr(args, dest, None)
        if not value:
            continue
        real = os.path.realpath(value)
        if real in seen:
            flag = "--" + dest.replace("_", "-")
            raise UsageError(f"{seen[real]} and {flag} name the same file {value!r}")
        seen[real] = "--" + dest.replace("_", "-")


def output_dir(text: str) -> str:
    """An argparse ``type``: a folder that exists and is writable, or can be created.

    The empty string is passed through (it means "none" where an option allows it).
    """
    if not text:
        return text
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} exists and is not a folder")
    existing = path
    while not existing.exists():
        if existing.parent == existing:
            break
        existing = existing.parent
    if not _writable_dir(existing):
        raise argparse.ArgumentTypeError(f"{text!r}: {str(existing)!r} is not a writable folder")
    return text


def per_target(
    args: argparse.Namespace,
    target: str,
    options: Mapping[str, tuple[str, tuple[str, ...], object]],
) -> None:
    """Refuse options given for a target they do not apply to; fill in the others' defaults.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments; every option named in ``options`` was added with ``default=None``
        (so ``None`` means "not given"), and is set here to its default when it applies.
    target : str
        The target chosen (e.g. the benchmark).
    options : mapping
        ``dest -> (flag, targets, default)``: the option's flag as the user types it, the
        targets it applies to, and its default there.

    Raises
    ------
    UsageError
        For an option given for a target not in its ``targets``, naming both.
    """
    for dest, (flag, targets, default) in options.items():
        given = getattr(args, dest) is not None
        if target not in targets:
            if given:
                where = " and ".join(targets)
                raise UsageError(f"{flag} applies to {where} only, not to {target}")
            continue
        if not given:
            setattr(args, dest, default)


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived: the command unwinds and exits with ``128 + signum``.

    A :class:`KeyboardInterrupt`, so code that already handles Ctrl-C handles SIGTERM the same.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    @property
    def exit_status(self) -> int:
        """``128 + signum``: 130 for SIGINT, 143 for SIGTERM (the shells' convention)."""
        return 128 + self.signum


#: A repeated signal within this many seconds of the first is ignored (the command is unwinding:
#: a second Ctrl-C must not cut its cleanup short, e.g. while it stops its worker processes).
REPEAT_GRACE_S = 1.0


@contextmanager
def interrupts() -> Iterator[None]:
    """While inside, SIGINT and SIGTERM raise :class:`Interrupted` in the main thread.

    Python checks for signals between bytecodes, also while the main thread waits on a lock or a
    future, so any command ends promptly: its ``finally`` blocks run on the way out. A repeat of
    the signal within :data:`REPEAT_GRACE_S` of the first is ignored. Outside the main thread,
    nothing is installed. The previous handlers are restored on exit.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    first: list[float] = []

    def handler(signum: int, frame: FrameType | None) -> None:
        now = time.monotonic()
        if first and now - first[0] < REPEAT_GRACE_S:
            return
        first[:] = [now]
        raise Interrupted(signum)

    old = {num: signal.signal(num, handler) for num in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for num, previous in old.items():
            signal.signal(num, previous)


def _not_finite(x: float) -> str:
    if math.isnan(x):
        return "not a number (NaN)"
    return "infinite" if x > 0 else "minus infinite"


def _as_float(value: object) -> float | None:
    # a float (numpy's float64 is one) or a 0-d numpy float: its value; anything else: None
    if isinstance(value, float):
        return value
    dtype = getattr(value, "dtype", None)
    if getattr(dtype, "kind", None) == "f" and getattr(value, "ndim", None) == 0:
        return float(value)  # type: ignore[arg-type]
    return None


def to_json(value: object, reasons: Mapping[str, str] | None = None) -> Any:
    """``value`` as plain JSON data: no NaN or infinity, only dicts, lists, str, numbers, None.

    A non-finite number becomes ``None``; inside a dict, a ``"<key>_reason"`` entry is added
    beside it (unless the dict has one): ``reasons[key]`` if given, else what the number was
    ("infinite", ...). Inside a list there is no room for a reason: only ``None``. Tuples become
    lists, dataclasses dicts, paths strings, numpy scalars and arrays numbers and lists.

    Raises
    ------
    TypeError
        For a value that has no JSON form.
    """
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, int):
        return int(value)
    number = _as_float(value)
    if number is not None:
        return number if math.isfinite(number) else None
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for key, item in value.items():
            if not isinstance(key, str):
                key = str(key)
            out[key] = to_json(item, reasons)
            x = _as_float(item)
            if x is not None and not math.isfinite(x) and f"{key}_reason" not in value:
                out[f"{key}_reason"] = (reasons or {}).get(key, _not_finite(x))
        return out
    if isinstance(value, (list, tuple)):
        return [to_json(item, reasons) for item in value]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return to_json(dataclasses.asdict(value), reasons)
    if isinstance(value, PurePath):
        return str(value)
    tolist = getattr(value, "tolist", None)
    if callable(tolist):  # numpy scalars and arrays
        return to_json(tolist(), reasons)
    raise TypeError(f"{type(value).__name__} has no JSON form: {value!r}")


def write_json(
    path: str | os.PathLike[str], value: object, reasons: Mapping[str, str] | None = None
) -> None:
    """Write ``value`` to ``path`` as standard JSON (see :func:`to_json`), indented, UTF-8.

    The file is whole or absent, also when the command is interrupted while it writes
    (:func:`robustpid._files.atomic_path`).
    """
    text = json.dumps(to_json(value, reasons), indent=2, allow_nan=False)
    _files.write_text(path, text + "\n")


#: The optional extras of the package and the modules each provides (as in pyproject.toml).
EXTRAS: dict[str, tuple[str, ...]] = {
    "sim": ("numpy",),
    "plot": ("numpy", "matplotlib"),
    "analysis": ("numpy", "scipy", "control"),
    "mujoco": ("numpy", "mujoco"),
    "bench": ("numpy", "scipy", "matplotlib", "tqdm"),
    "cluster": ("dask",),  # dask[distributed]
    "logs": ("numpy", "scipy", "control", "mcap", "pyulog", "rosbags"),
    "web": ("numpy", "scipy", "control", "starlette", "uvicorn", "plotly"),
}


def install_hint(modules: Iterable[str]) -> str:
    """The pip command that installs ``modules`` with the smallest extra that has them all.

    The smallest extra (fewest packages) that provides every module; when none does alone, the
    smallest extra for each. A module no extra provides: ``all``.
    """
    wanted = set(modules)
    whole = [name for name, mods in EXTRAS.items() if wanted <= set(mods)]
    if whole:
        names = [min(whole, key=lambda name: len(EXTRAS[name]))]
    else:
        chosen: set[str] = set()
        for module in sorted(wanted):
            having = [name for name, mods in EXTRAS.items() if module in mods]
            chosen.add(min(having, key=lambda name: len(EXTRAS[name])) if having else "all")
        names = sorted(chosen)
    extra = ",".join(names)
    return f"python3 -m pip install 'robustpid[{extra}]' (from a checkout: '.[{extra}]')"


class MissingExtraError(ImportError):
    """Modules of an optional extra are not installed; the message says what to install."""


def require(*modules: str) -> None:
    """Raise :class:`MissingExtraError` before any work if some of ``modules`` are missing.

    Name every module a command needs in one call (its options included, e.g. matplotlib for
    ``--plot``): the message names the missing ones and the one extra that installs them all.

    Parameters
    ----------
    *modules : str
        Top-level module names (``"numpy"``, ``"matplotlib"``, ...).
    """
    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise MissingExtraError(f"needs {', '.join(missing)}: {install_hint(missing)}")


def exit_statuses(*, goal: str | None = None, writes: bool = True) -> str:
    """The exit-status paragraph for a command's ``--help`` (its ``epilog``).

    ``goal`` says when the command exits 1 because its result failed (e.g. ``"a goal is NOT
    MET"``); ``None``: the command measures or shows, it has no pass/fail goal. ``writes``: the
    command can write output files (one that cannot be written after all exits 1).
    """
    failures = [goal] if goal is not None else []
    if writes:
        failures.append("an output file could not be written")
    if goal is None:
        lines = ["  0         done (this command measures or shows: it has no pass/fail goal)"]
    else:
        lines = ["  0         done, every goal met"]
    if failures:
        lines.append(f"  1         {', or '.join(failures)}")
    return "\n".join(
        [
            "exit status:",
            *lines,
            "  2         a usage error: a bad argument, an option that does not apply, a missing "
            "extra (one line on stderr)",
            "  130, 143  interrupted by SIGINT (Ctrl-C) or SIGTERM",
        ]
    )
