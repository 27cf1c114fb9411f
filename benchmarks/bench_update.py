"""Cost of one PID update [ns]: robustpid against simple-pid, the write-up's class and a bare call.

Run ``python benchmarks/bench_update.py [--quick] [--json PATH]``. It is a report, not a test:
it always exits with status 0.

Every contender is fed the same pre-generated measurement sequence (a noisy sine around the
setpoint) with ``dt = 1 ms``. The contenders are timed in one process, interleaved round-robin
(the starting contender rotates at each repeat), each repeat on a fresh instance with the garbage
collector off, and the best repeat is kept: on a shared, noisy machine the minimum is the figure
that noise can only inflate. The figures include the Python ``for`` loop and the call itself,
which the bare-call baseline measures on its own ("net" subtracts it).

Contenders:

(a) a bare method call, ``update(self, sp, m, dt)`` returning ``sp``;
(b) simple-pid 2.0.1 with ``sample_time=None`` (its default returns a cached output when called
    faster than 100 Hz, which would time a no-op), called as ``pid(m, dt)`` through the bound
    ``pid.__call__``: the same dispatch as ``obj.update`` for the others, so (b) is the
    like-for-like reference of the ratios;
(b2) the same, called on the instance, ``pid(m, dt)``: CPython then dispatches through the type's
    ``__call__`` slot, which costs tens of ns more per call (shown for information);
(c) the write-up's ``RobustPID`` from ``../shared/reference`` (skipped when the folder is absent);
(d) robustpid in simple-pid's configuration (no anti-windup strategy, integral clamped to the
    output limits): it returns the same outputs as simple-pid, checked below the table (called
    the simple-pid way, ``pid(m, dt)`` with the setpoint stored on the controller);
(d2) the same, timed through that call form, ``pid.__call__(m, dt)``: like-for-like with (b);
(e) robustpid's defaults with output limits (clamp anti-windup);
(f) robustpid with every option on.

The cost of a gain schedule (``PID(..., schedule=GainSchedule(...))``), timed in the same rounds
and each against its own plain row, all three in the same loop over ``zip(ms, xs)``:

(g0) robustpid, defaults + output limits (as (e), in that loop), ``pid.update(sp, m, dt)``;
(g1) the same with a schedule, ``update(sp, m, dt, schedule_value=x)``, ``x`` constant;
(g2) the same with ``x`` changing at every tick (a ramp through the table: the normal case);
(h0), (h1), (h2): the same three with every option of (f) on (back-calculation included).
"""

from __future__ import annotations

import argparse
import gc
import importlib.metadata
import json
import math
import platform
import random
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve()
REFERENCE_DIR = HERE.parents[2] / "shared" / "reference"

try:
    import robustpid
except ImportError:  # run from a checkout without installing: use the src layout next door
    sys.path.insert(0, str(HERE.parents[1] / "src"))
    import robustpid

try:
    import simple_pid
except ImportError:
    simple_pid = None

KP, KI, KD = 1.0, 0.5, 0.01
SETPOINT = 1.0
DT = 0.001
LIMITS = (-2.0, 2.0)
TARGETS = {"d": 0.5, "f": 1.0}  # the largest ratio to simple-pid each contender should reach
# a scheduled update whose value changes every tick, against the plain update of the same settings
SCHEDULE_TARGET = 3.0
SCHEDULE_ROWS = {"g1": "g0", "g2": "g0", "h1": "h0", "h2": "h0"}  # row: its plain row


class BareCall:
    """The cheapest possible controller: one method call that returns its first argument."""

    __slots__ = ()

    def update(self, sp: float, m: float, dt: float) -> float:
        return sp


@dataclass(frozen=True)
class Contender:
    """One row of the table: how to build the controller and which call to time."""

    key: str
    label: str
    make: Callable[[], Any]
    # "update": obj.update(sp, m, dt); "call": obj.__call__(m, dt); "instance": obj(m, dt);
    # in the loop over zip(ms, xs): "plain": obj.update(sp, m, dt); "constant" and "ramp":
    # obj.update(sp, m, dt, schedule_value=x), x constant or changing at every tick
    style: str


def _time_update(update: Callable[[float, float, float], object], ms: Sequence[float]) -> int:
    sp, dt = SETPOINT, DT
    t0 = time.perf_counter_ns()
    for m in ms:
        update(sp, m, dt)
    return time.perf_counter_ns() - t0


def _time_call(call: Callable[[float, float], object], ms: Sequence[float]) -> int:
    dt = DT
    t0 = time.perf_counter_ns()
    for m in ms:
        call(m, dt)
    return time.perf_counter_ns() - t0


def _time_plain(update: Callable[[float, float, float], object], ms: Sequence[float]) -> int:
    sp, dt = SETPOINT, DT
    xs = schedule_values(len(ms), "constant")
    t0 = time.perf_counter_ns()
    for m, _ in zip(ms, xs, strict=True):
        update(sp, m, dt)
    return time.perf_counter_ns() - t0


def _time_scheduled(update: Callable[..., object], ms: Sequence[float], xs: Sequence[float]) -> int:
    sp, dt = SETPOINT, DT
    t0 = time.perf_counter_ns()
    for m, x in zip(ms, xs, strict=True):
        update(sp, m, dt, schedule_value=x)
    return time.perf_counter_ns() - t0


_values: dict[tuple[int, str], list[float]] = {}


def schedule_values(n: int, kind: str) -> list[float]:
    """The scheduling variable for ``n`` ticks: ``"constant"`` (0.9) or ``"ramp"`` (1 to 0.7)."""
    key = (n, kind)
    if key not in _values:
        if kind == "constant":
            _values[key] = [0.9] * n
        else:
            _values[key] = [1.0 - 0.3 * k / max(n - 1, 1) for k in range(n)]
    return _values[key]


def _run_once(contender: Contender, ms: Sequence[float]) -> int:
    """Time ``len(ms)`` updates of a fresh instance [ns in total]."""
    obj = contender.make()
    gc_was_on = gc.isenabled()
    gc.disable()
    try:
        style = contender.style
        if style == "call":
            return _time_call(obj.__call__, ms)
        if style == "instance":
            return _time_call(obj, ms)
        if style == "plain":
            return _time_plain(obj.update, ms)
        if style in ("constant", "ramp"):
            return _time_scheduled(obj.update, ms, schedule_values(len(ms), style))
        return _time_update(obj.update, ms)
    finally:
        if gc_was_on:
            gc.enable()


def measurements(n: int, seed: int = 1) -> list[float]:
    """A noisy 1 Hz sine around the setpoint, sampled every ``DT``: P, I, D and limits all act."""
    rng = random.Random(seed)
    w = 2.0 * math.pi * 1.0
    return [SETPOINT + 1.5 * math.sin(w * k * DT) + rng.gauss(0.0, 0.02) for k in range(n)]


def _load_writeup() -> type | None:
    if not (REFERENCE_DIR / "writeup_robust_pid.py").is_file():
        return None
    sys.path.insert(0, str(REFERENCE_DIR))
    try:
        from writeup_robust_pid import RobustPID
    finally:
        sys.path.remove(str(REFERENCE_DIR))
    return RobustPID


#: The options of (f) and (h0)-(h2): every feature on.
EVERY: dict[str, Any] = {
    "output_limits": LIMITS,
    "anti_windup": "back_calculation",
    "integral_limits": (-1.0, 1.0),
    "derivative_cutoff_hz": 50.0,
    "output_rate_limit": 1000.0,
    "feedforward": 0.1,
    "setpoint_weight": 0.8,
    "max_dt": 0.1,
    "dt_policy": "clamped",
    "dt_limits": (0.0005, 0.002),
}


def _maker(options: dict[str, Any], schedule: Any = None) -> Callable[[], Any]:
    def make() -> Any:
        if schedule is None:
            return robustpid.PID(KP, KI, KD, **options)
        return robustpid.PID(KP, KI, KD, schedule=schedule, **options)

    return make


def contenders(notes: list[str]) -> list[Contender]:
    """The rows that can run here; a missing contender adds a note instead of a row."""
    pid_cls = robustpid.PID
    rows = [Contender("a", "bare method call (baseline)", BareCall, "update")]
    if simple_pid is None:
        notes.append("(b) skipped: simple-pid is not installed (pip install simple-pid==2.0.1).")
    else:
        try:
            version = importlib.metadata.version("simple-pid")
        except importlib.metadata.PackageNotFoundError:
            version = "(version unknown)"

        def make_simple() -> Any:
            return simple_pid.PID(
                KP, KI, KD, setpoint=SETPOINT, sample_time=None, output_limits=LIMITS
            )

        rows.append(
            Contender("b", f"simple-pid {version}, pid.__call__(m, dt)", make_simple, "call")
        )
        rows.append(Contender("b2", f"simple-pid {version}, pid(m, dt)", make_simple, "instance"))
    writeup = _load_writeup()
    if writeup is None:
        where = f"{REFERENCE_DIR.parent.name}/{REFERENCE_DIR.name}/writeup_robust_pid.py"
        notes.append(f"(c) skipped: {where} not found beside the repository.")
    else:
        rows.append(
            Contender(
                "c",
                "write-up RobustPID",
                lambda: writeup(KP, KI, KD, output_limits=LIMITS),
                "update",
            )
        )

    def make_simple_config() -> Any:
        return pid_cls(
            KP,
            KI,
            KD,
            setpoint=SETPOINT,
            output_limits=LIMITS,
            anti_windup="none",
            integral_limits=LIMITS,
        )

    rows += [
        Contender("d", "robustpid, simple-pid's configuration", make_simple_config, "update"),
        Contender(
            "d2",
            "robustpid, simple-pid's configuration, pid.__call__(m, dt)",
            make_simple_config,
            "call",
        ),
        Contender(
            "e",
            "robustpid, defaults + output limits",
            lambda: pid_cls(KP, KI, KD, output_limits=LIMITS),
            "update",
        ),
        Contender(
            "f", "robustpid, every feature on", lambda: pid_cls(KP, KI, KD, **EVERY), "update"
        ),
    ]
    schedule = robustpid.GainSchedule(
        [0.7, 0.85, 1.0], kp=[1.5 * KP, 1.2 * KP, KP], ki=[1.5 * KI, 1.2 * KI, KI], kd=KD
    )
    for key, label, options in (
        ("g", "defaults + output limits", {"output_limits": LIMITS}),
        ("h", "every feature on", EVERY),
    ):
        rows += [
            Contender(
                f"{key}0",
                f"robustpid, {label}, no schedule",
                _maker(options),
                "plain",
            ),
            Contender(
                f"{key}1",
                f"robustpid, {label}, schedule_value constant",
                _maker(options, schedule),
                "constant",
            ),
            Contender(
                f"{key}2",
                f"robustpid, {label}, schedule_value changing every tick",
                _maker(options, schedule),
                "ramp",
            ),
        ]
    return rows


def same_outputs_as_simple_pid(ms: Sequence[float]) -> tuple[float, int] | None:
    """Largest |difference| between the commands of (d) and simple-pid over ``ms``, and len."""
    if simple_pid is None:
        return None
    ref = simple_pid.PID(KP, KI, KD, setpoint=SETPOINT, sample_time=None, output_limits=LIMITS)
    ours = robustpid.PID(
        KP,
        KI,
        KD,
        setpoint=SETPOINT,
        output_limits=LIMITS,
        anti_windup="none",
        integral_limits=LIMITS,
    )
    return max(abs(ref(m, DT) - ours(m, DT)) for m in ms), len(ms)


def benchmark(
    rows: list[Contender], ms: Sequence[float], repeats: int, notes: list[str]
) -> dict[str, float]:
    """Best ns per update of each row, over ``repeats`` interleaved rounds.

    A contender that raises during the warm-up is dropped from ``rows`` with a note.
    """
    warm = ms[: min(len(ms), 2000)]
    for row in list(rows):  # let the interpreter specialise every path before timing
        try:
            _run_once(row, warm)
        except Exception as exc:
            notes.append(f"({row.key}) dropped: it raised {exc!r}")
            rows.remove(row)
    best = {row.key: math.inf for row in rows}
    for rep in range(repeats):
        start = rep % len(rows)
        for row in [*rows[start:], *rows[:start]]:
            best[row.key] = min(best[row.key], _run_once(row, ms) / len(ms))
    return best


def report(
    rows: Sequence[Contender],
    best: dict[str, float],
    notes: Sequence[str],
    agreement: tuple[float, int] | None,
    n: int,
    repeats: int,
) -> dict[str, Any]:
    """Print the markdown table and the verdicts; return the same figures for ``--json``."""
    ref = best.get("b")
    base = best["a"]
    print(
        f"Python {platform.python_version()} ({platform.python_implementation()}), "
        f"{platform.machine()}: best of {repeats} x {n} updates, dt = {DT} s\n"
    )
    print("| contender | ns/update | net of call [ns] | ratio to simple-pid |")
    print("|---|---:|---:|---:|")
    results = []
    for row in rows:
        ns = best[row.key]
        ratio = None if ref is None else ns / ref
        shown = "n/a" if ratio is None else f"{ratio:.2f}x"
        net = ns - base
        print(f"| ({row.key}) {row.label} | {ns:.0f} | {net:.0f} | {shown} |")
        results.append(
            {
                "key": row.key,
                "contender": row.label,
                "ns_per_update": ns,
                "net_ns": net,
                "ratio_to_simple_pid": ratio,
            }
        )
    print()
    for note in notes:
        print(note)
    if agreement is not None:
        diff, count = agreement
        print(f"(d) vs simple-pid over {count} samples: max |command difference| = {diff:.3g}")
    verdicts = {}
    for key, target in TARGETS.items():
        if ref is None or key not in best:
            print(f"Target ({key}) <= {target}x simple-pid: not measured")
            verdicts[key] = None
            continue
        ratio = best[key] / ref
        ok = ratio <= target
        verdicts[key] = ok
        line = (
            f"Target ({key}) <= {target}x simple-pid (b): {ratio:.2f}x, {'MET' if ok else 'MISSED'}"
        )
        if "b2" in best:
            line += f" (against the instance call (b2): {best[key] / best['b2']:.2f}x)"
        print(line)
    schedule = {}
    if any(key in best for key in SCHEDULE_ROWS):
        print(f"\nGain schedule: each row against its own plain row (target <= {SCHEDULE_TARGET}x)")
    for key, plain in SCHEDULE_ROWS.items():
        if key not in best or plain not in best:
            continue
        ratio = best[key] / best[plain]
        schedule[key] = {"against": plain, "ratio": ratio}
        verdict = ""
        if key.endswith("2"):
            ok = ratio <= SCHEDULE_TARGET
            schedule[key]["met"] = ok
            verdict = f", {'MET' if ok else 'MISSED'}"
        print(f"({key}) / ({plain}) = {ratio:.2f}x{verdict}")
    return {
        "python": platform.python_version(),
        "implementation": platform.python_implementation(),
        "machine": platform.machine(),
        "updates_per_repeat": n,
        "repeats": repeats,
        "dt": DT,
        "gains": [KP, KI, KD],
        "results": results,
        "max_abs_difference_d_vs_simple_pid": None if agreement is None else agreement[0],
        "targets": {k: {"max_ratio": t, "met": verdicts[k]} for k, t in TARGETS.items()},
        "schedule": {"max_ratio": SCHEDULE_TARGET, "rows": schedule},
        "notes": list(notes),
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 repeats x 50k updates")
    parser.add_argument("--repeats", type=int, default=None, help="rounds (default 7)")
    parser.add_argument("--updates", type=int, default=None, help="per round (default 200000)")
    parser.add_argument("--json", type=Path, default=None, metavar="PATH", help="write figures")
    args = parser.parse_args(argv)
    repeats = args.repeats or (3 if args.quick else 7)
    n = args.updates or (50_000 if args.quick else 200_000)

    notes: list[str] = []
    rows = contenders(notes)
    ms = measurements(n)
    best = benchmark(rows, ms, repeats, notes)
    agreement = same_outputs_as_simple_pid(ms[:20_000])
    figures = report(rows, best, notes, agreement, n, repeats)
    if args.json is not None:
        try:
            args.json.write_text(json.dumps(figures, indent=2) + "\n")
        except OSError as exc:
            print(f"\ncould not write {args.json}: {exc}")
        else:
            print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
