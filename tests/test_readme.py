"""Every Python example in the README and the guides runs as written; every name, import, path and
command they mention exists."""

from __future__ import annotations

import argparse
import contextlib
import io
import re
from pathlib import Path

import pytest

from docpages import PAGES, README, ROOT, command_directives, joined

BLOCKS = [
    (page, code)
    for page in PAGES
    for code in re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.S)
]


@pytest.mark.parametrize(
    ("page", "code"), BLOCKS, ids=[f"{p.stem}-block{i}" for i, (p, _) in enumerate(BLOCKS)]
)
def test_readme_example_runs(page: Path, code: str) -> None:
    pytest.importorskip("numpy")
    exec(compile(code, str(page), "exec"), {"__name__": "readme_example"})


def test_every_page_is_read() -> None:
    assert README in PAGES and len(PAGES) > 5  # the README and the guides
    assert len(BLOCKS) >= 8  # every example of the pages, wherever it lives


# --- every name, import, path and command the README and the guides mention exists ----------

TEXT = joined(PAGES)
PROSE = re.sub(r"```.*?```", "", TEXT, flags=re.S)  # the text outside the fenced blocks
SPANS = list(dict.fromkeys(re.findall(r"`([^`\n]+)`", PROSE)))
#: The modules whose public names the README may mention without their module.
PUBLIC = (
    "robustpid",
    "robustpid.sim",
    "robustpid.plants",
    "robustpid.tuning",
    "robustpid.realtime",
    "robustpid.controllers",
    "robustpid.analysis",
    "robustpid.batch",
    "robustpid.filters",
    "robustpid.sim.mujoco_bridge",
    "robustpid.telemetry",
    "robustpid.logs",
)
#: Code spans that look like names but are not robustpid's API (symbols, the write-up's and
#: simple-pid's names, Python's).
NOT_API = {
    "sqrt": "a formula: sqrt(Ti Td)",
    "Ti": "a symbol: the integral time",
    "Pu": "a symbol: the ultimate period",
    "RobustPID": "the write-up's class",
    "__call__": "simple-pid's call",
    "__slots__": "a Python feature",
    "obj.update": "any object's update",
    "LICENSE": "a file (test_readme_paths_exist)",
    "CHANGELOG.md": "a file (test_readme_paths_exist)",
    "control.step_info": "python-control's step_info, which robustpid.analysis agrees with",
    "inf": "a float value",
    "null": "JSON's null",
    "ln": "a formula: the natural logarithm",
    "exp": "a formula: the exponential",
    "L": "a symbol: a process's dead time",
    "T": "a symbol: a process's time constant",
    "TypeError": "Python's exception",
    "H": "a symbol: a frequency response",
    "K": "a symbol: a process's gain",
    "sample.ulg": "a file of ../shared/data/ulog, the shared PX4 logs",
    "sample_px4_events.ulg": "a file of ../shared/data/ulog, the shared PX4 logs",
    "quadrotor_gusts.png": "a file that bench quadrotor --plots writes",
    "quadrotor_gust_G.png": "the files that bench quadrotor --plots writes, one per gust level",
}
#: The header of the README's table of simple-pid's names (first column) beside robustpid's.
SIMPLE_PID_TABLE = "| simple-pid 2.0.1 | robustpid |"
NAME = re.compile(r"^([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*)(?:\(.*\)|=.*)?$")


def _resolve(dotted: str) -> object:
    """The object ``robustpid.a.b.c`` names: the longest importable module, then attributes."""
    import importlib

    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj: object = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)  # AttributeError names what is missing
        return obj
    raise ModuleNotFoundError(dotted)


def _public_names() -> tuple[dict[str, object], set[str]]:
    """The public names of :data:`PUBLIC`, and every attribute and parameter of those."""
    import inspect

    names: dict[str, object] = {}
    members: set[str] = set()
    for module in PUBLIC:
        mod = _resolve(module)
        for n in getattr(mod, "__all__", ()):
            names[n] = getattr(mod, n)
    for obj in list(names.values()):
        if callable(obj):
            members.update(n for n in dir(obj) if not n.startswith("_"))
            targets = [obj, *(getattr(obj, n) for n in dir(obj) if not n.startswith("_"))]
            for target in targets:
                with contextlib.suppress(TypeError, ValueError):  # no signature
                    members.update(inspect.signature(target).parameters)  # type: ignore[arg-type]
    return names, members


def _dotted_mentions() -> list[str]:
    imports = [  # one line, or a parenthesised list over several
        f"{module}.{name.strip()}"
        for module, names in re.findall(
            r"^from (robustpid[\w.]*) import (\([^)]*\)|.+)$", TEXT, flags=re.M
        )
        for name in names.strip("()").split(",")
        if name.strip()
    ]
    inline = [s for s in SPANS if re.fullmatch(r"robustpid(?:\.\w+)+(?:\(.*\))?", s)]
    return list(dict.fromkeys(imports + [re.sub(r"\(.*\)$", "", s) for s in inline]))


def test_readme_mentions_dotted_names_and_imports() -> None:
    found = _dotted_mentions()
    assert "robustpid.sim.simulate" in found  # the parser sees the imports
    assert "robustpid.controllers.quaternion_from_xyzw" in found  # also a parenthesised list
    pytest.importorskip("numpy")
    for dotted in found:
        _resolve(dotted)


def _simple_pid_spans() -> tuple[list[str], str]:
    """The code spans that name simple-pid's API, and the prose without them.

    They are the first column of the table :data:`SIMPLE_PID_TABLE` heads and every span right
    after the words "simple-pid's"; the other spans name robustpid's.
    """
    lines = PROSE.splitlines()
    start = lines.index(SIMPLE_PID_TABLE)
    spans = []
    for i in range(start + 2, len(lines)):
        if not lines[i].startswith("|"):
            break
        first = lines[i].split("|")[1]
        spans += re.findall(r"`([^`\n]+)`", first)
        lines[i] = lines[i].replace(first, " ", 1)
    prose = "\n".join(lines)
    after = r"simple-pid's\s+`([^`\n]+)`"
    spans += re.findall(after, prose)
    return list(dict.fromkeys(spans)), re.sub(after, "simple-pid's", prose)


def test_readme_simple_pid_names_are_simple_pids() -> None:
    import inspect

    simple_pid = pytest.importorskip("simple_pid")
    spans, _ = _simple_pid_spans()
    assert "time_fn=" in spans and "pid.Kp" in spans and "sample_time" in spans
    pid = simple_pid.PID()  # `pid` in the README: an instance
    objects = {"PID": simple_pid.PID, "pid": pid}
    params = set(inspect.signature(simple_pid.PID).parameters)
    missing = object()
    unknown = []
    for span in spans:
        m = NAME.match(span)
        if m is None or span in NOT_API:
            continue
        name = m.group(1)
        head, _, attr = name.partition(".")
        if attr:
            obj = getattr(objects.get(head), attr, missing)
        else:
            obj = objects.get(name, name if name in params else missing)
        call = re.fullmatch(r"[\w.]+\((.*)\)", span)
        if obj is missing:
            unknown.append(span)
        elif call and call.group(1) and callable(obj):  # the arguments it names are its own
            named = [a.split("=")[0].strip() for a in call.group(1).split(",")]
            accepted = inspect.signature(obj).parameters
            if any(a != "..." and a not in accepted for a in named):
                unknown.append(span)
    assert not unknown, f"the README names what simple-pid does not have: {unknown}"


def test_readme_bare_names_are_robustpid_names() -> None:
    pytest.importorskip("numpy")
    from robustpid import PID
    from robustpid.sim import PLANTS
    from robustpid.sim.vehicle_setups import SCENARIOS

    names, members = _public_names()
    _, prose = _simple_pid_spans()
    unknown = []
    for span in dict.fromkeys(re.findall(r"`([^`\n]+)`", prose)):
        m = NAME.match(span)
        if m is None or span.startswith("robustpid"):
            continue
        name = m.group(1)
        if name in NOT_API or name in PLANTS or name in SCENARIOS:
            continue
        head, _, attr = name.partition(".")
        if attr:
            if head in names and hasattr(names[head], attr):
                continue
            if head == "pid" and hasattr(PID, attr):  # `pid` in the README: a PID
                continue
        elif name in names or name in members:
            continue
        unknown.append(span)
    assert not unknown, f"the README names what robustpid does not have: {unknown}"


def test_readme_paths_exist() -> None:
    scripts = [w for s in SPANS if s.startswith("python") for w in s.split() if w.endswith(".py")]
    files = [s for s in SPANS if re.fullmatch(r"[\w.][\w./-]*(/[\w.-]*|\.py|\.md)|LICENSE", s)]
    paths = list(dict.fromkeys(scripts + files))
    assert "benchmarks/bench_loop.py" in paths and "LICENSE" in paths and "CHANGELOG.md" in paths
    assert "robustpid/_law.py" in paths and "tests/test_pid.py" in paths
    missing = []
    for p in paths:
        if p in ("bench-plots/", "../shared/reference"):  # output; beside the checkout
            continue
        where = ROOT / "src" / p if p.startswith("robustpid/") else ROOT / p
        if not where.exists():
            missing.append(p)
    assert not missing, f"the README names files that do not exist: {missing}"


#: Values for the README's placeholders, to parse its commands.
PLACEHOLDERS = {
    "NAME": "steps",
    "N": "1",
    "PATH": "out.json",
    "DIR": "plots",
    "CPU": "0",
    "US": "200",
    "COMMAND": "bench",
}


#: A PATH placeholder's value after each option (a plot is a PNG).
PATH_FOR = {"--plot": "out.png", "--markdown": "out.md"}


def _cli_words(command: str) -> list[str]:
    words = command.replace("[", " ").replace("]", " ").split()[1:]
    out = []
    for i, w in enumerate(words):
        if w == "PATH" and i and words[i - 1] in PATH_FOR:
            out.append(PATH_FOR[words[i - 1]])
        else:
            out.append("pendulum" if w == "PLANT" else PLACEHOLDERS.get(w, w))
    return out


def test_readme_commands_parse() -> None:
    pytest.importorskip("numpy")
    from robustpid.cli import build_parser

    shell = re.findall(r"```sh\n(.*?)```", TEXT, flags=re.S)
    commands = [
        part.strip()
        for block in shell
        for line in block.splitlines()
        for part in line.split("&&")
        if part.strip().startswith("robustpid ")
    ]
    built = command_directives(TEXT)  # the commands the site runs, with their figures
    assert "robustpid sim cartpole --plot cartpole.png" in built
    commands += built
    # in the pages' order: an option (at its first mention) belongs to the command named last
    # before it, so a command is kept at each mention
    ordered, options = [], set()
    for s in re.findall(r"`([^`\n]+)`", PROSE):
        if s.startswith("robustpid ") or (s.startswith("--") and s not in options):
            ordered.append(s)
            options.add(s)
    spans = ordered
    assert "robustpid bench" in commands and "--json PATH" in spans
    parser = build_parser()

    def parses(words: list[str]) -> argparse.Namespace | None:
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                return parser.parse_args(words)
        except SystemExit as end:
            if end.code == 0 and {"--help", "-h", "--version"} & set(words):
                return argparse.Namespace()  # it printed what was asked and ended: parsed
            return None
        except argparse.ArgumentError:
            return None

    prefix: list[str] = []
    for span in commands + spans:
        if span.startswith("robustpid "):
            words = _cli_words(span)
            options = [i for i, w in enumerate(words) if w.startswith("--")]
            prefix = words[: options[0]] if options else words
            tries = [words]
        else:  # an option of the command the README named last (its value may be left out)
            words = prefix + _cli_words("x " + span)
            tries = [words, [*words, "1"]]
        args = next((a for a in map(parses, tries) if a is not None), None)
        assert args is not None, f"the README's `{span}` does not parse: {' '.join(words)}"
        if words == ["bench"]:
            assert args.plots == "bench-plots"  # the Quickstart says where the plots go
