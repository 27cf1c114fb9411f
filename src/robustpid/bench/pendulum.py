"""The controller-architecture benchmark on a pendulum rig defined here.

It reproduces, on a rig anyone can rerun, the table of the write-up this project started from
(a robust PID with a benchmark table measured on an unpublished pendulum rig).

**The rig** (:data:`RIG`, kept in :mod:`robustpid.sim.rigs`): a torque-driven inverted pendulum
on a pivot, point mass 0.5 kg at 0.30 m on a light rod, viscous friction 0.01 N m s/rad, motor
torque limit +-1.0 N m with a 5 ms first-order lag, an encoder of 4096 counts per revolution, a
gyro with Gaussian noise of 0.05 rad/s and a bias of 0.01 rad/s; physics at 2 kHz, control at
1 kHz.

**An episode** (:func:`episode_schedule`, seeded by its index, the same for every controller) lasts
30 s. It starts at a random angle within +-10 degrees. The setpoint steps between 0 and +-5
degrees every 4 to 7 s. Pushes (angular-velocity kicks of 1.5 to 3 rad/s, random sign) come every
3 to 5 s. Once, at a random time between 8 and 20 s, an obstacle holds the pendulum at 12
degrees for 2 s and lets go. Events are kept apart so that each response can be judged on its
own: no push within 1 s of a setpoint step, and no push or step from 1.5 s before the obstacle
takes hold until 2 s after it lets go.

**The controllers** (:func:`make_controller`), all placed on the linearised rig
``I theta'' = m g l theta + tau`` (``I = m l^2``):

- ``textbook``: PID with derivative on the (encoder) error, unfiltered, no anti-windup, no
  limits in software. Its PD part puts the poles at ``w_n = 15`` rad/s, ``zeta = 0.7``
  (``kp = I w_n^2 + m g l``, ``kd = 2 zeta w_n I``) and ``ki = kp w_n / 10``.
- ``anti_windup``: the same gains, derivative on measurement, output limits +-1 N m and the
  default clamp anti-windup (the write-up's ``RobustPID``, its clamp corrected to count D and
  feed-forward).
- ``anti_windup_lowpass``: the same plus a 20 Hz low-pass on the derivative (about 8x the
  closed-loop bandwidth).
- ``cascaded``: angle loop -> rate loop on the gyro -> torque
  (:func:`robustpid.controllers.pendulum_cascade`: rate loop at 80 rad/s, angle loop at 10 rad/s).
- ``lqr``: state feedback on (angle error, gyro rate, integral of the angle error), from the
  continuous Riccati equation with Bryson's weights (5 degrees, 2 rad/s, 0.05 rad s, 1 N m),
  saturated to +-1 N m, its integrator frozen while saturated.

**The metrics** are defined in :mod:`robustpid.bench.metrics`; each is computed per episode and
reported as the median over episodes with a 95 % bootstrap interval of the median.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from robustpid import _validate
from robustpid.analysis import integral_errors
from robustpid.bench.metrics import (
    bootstrap_median,
    max_overshoot_deg,
    oscillation_incidents,
    stabilization_times,
)
from robustpid.bench.pool import worker_pool
from robustpid.controllers import LQRController, pendulum_cascade
from robustpid.pid import PID
from robustpid.sim import (
    CascadeLoop,
    Hold,
    Kick,
    PIDLoop,
    SimResult,
    Simulator,
)
from robustpid.sim.rigs import RIG, Rig
from robustpid.sim.setups import steps as piecewise_constant

__all__ = [
    "CONTROLLERS",
    "GAIN_NAMES",
    "RIG",
    "Rig",
    "episode_metrics",
    "episode_schedule",
    "make_controller",
    "push_ceiling",
    "run_benchmark",
    "run_episode",
]

CONTROLLERS = ("textbook", "anti_windup", "anti_windup_lowpass", "cascaded", "lqr")


@dataclass
class Schedule:
    """One episode's random draws."""

    start_angle: float
    steps: list[tuple[float, float]]  # (time, new setpoint [rad])
    pushes: list[tuple[float, float]]  # (time, delta omega)
    hold_start: float


def episode_schedule(index: int, rig: Rig = RIG) -> Schedule:
    """The random content of episode ``index`` (the same for every controller)."""
    rng = np.random.default_rng(10_000 + index)
    start = math.radians(rng.uniform(-rig.start_angle_deg, rig.start_angle_deg))
    hold = float(rng.uniform(8.0, 20.0))
    quiet = (hold - 1.5, hold + rig.hold_s + 2.0)

    def free(t: float) -> bool:
        return not (quiet[0] <= t <= quiet[1])

    steps, sp = [], 0.0
    t = float(rng.uniform(*rig.step_interval_s))
    while t < rig.episode_s - 1.0:
        if free(t):
            choices = [v for v in (0.0, rig.setpoint_deg, -rig.setpoint_deg) if v != sp]
            sp = float(choices[rng.integers(len(choices))])
            steps.append((t, math.radians(sp)))
        t += float(rng.uniform(*rig.step_interval_s))
    pushes = []
    t = 1.0 + float(rng.uniform(0.0, 2.0))
    while t < rig.episode_s - 1.0:
        if free(t) and all(abs(t - s) > 1.0 for s, _ in steps):
            sign = 1.0 if rng.random() < 0.5 else -1.0
            pushes.append((t, sign * float(rng.uniform(*rig.push_rad_s))))
        t += float(rng.uniform(*rig.push_interval_s))
    return Schedule(start, steps, pushes, hold)


def lqr_gains(rig: Rig = RIG) -> list[float]:
    """``K`` of the continuous LQR on ``(e, omega, int e)`` with Bryson's weights (needs scipy)."""
    from scipy.linalg import solve_continuous_are

    p = rig.params
    i = p.mass * p.length**2
    a = np.array([[0.0, 1.0, 0.0], [p.gravity / p.length, -p.friction / i, 0.0], [1.0, 0, 0]])
    b = np.array([[0.0], [1.0 / i], [0.0]])
    q = np.diag([1 / math.radians(5) ** 2, 1 / 2.0**2, 1 / 0.05**2])
    r = np.array([[1.0 / rig.torque_limit**2]])
    s = solve_continuous_are(a, b, q, r)
    return (np.linalg.solve(r, b.T @ s)).ravel().tolist()


def pid_gains(rig: Rig = RIG) -> tuple[float, float, float]:
    """The single-loop PID gains: the rig's design, ``rig.pid_gains()``.

    :meth:`robustpid.sim.rigs.PendulumRig.pid_gains`: PD poles at 15 rad/s, damping 0.7 on the
    linearised rig ``I theta'' = m g l theta + tau``; ``ki = kp w_n / 10``.
    """
    return rig.pid_gains()


#: the settings each controller's ``gains`` may override (:func:`make_controller`)
GAIN_NAMES: dict[str, tuple[str, ...]] = {
    "textbook": ("kp", "ki", "kd"),
    "anti_windup": ("kp", "ki", "kd"),
    "anti_windup_lowpass": ("kp", "ki", "kd", "derivative_cutoff_hz"),
    "cascaded": ("rate_bandwidth", "angle_bandwidth", "max_rate"),
    "lqr": (),
}


def _gains(name: str, gains: Mapping[str, float] | None) -> dict[str, float]:
    if gains is None:
        return {}
    if not isinstance(gains, Mapping):
        raise TypeError(f"gains must be a mapping of setting name to value, not {gains!r}")
    allowed = GAIN_NAMES[name]
    out: dict[str, float] = {}
    for key, value in gains.items():
        if key not in allowed:
            raise ValueError(
                f"gains: {key!r} is not a setting of the {name!r} controller; "
                f"allowed: {', '.join(allowed) or 'none'}"
            )
        out[key] = _validate.positive(f"gains[{key!r}]", value)
    return out


def make_controller(
    name: str,
    setpoint: Callable[[float], float],
    rig: Rig = RIG,
    gains: Mapping[str, float] | None = None,
) -> Any:
    """The controller ``name`` (one of :data:`CONTROLLERS`) following ``setpoint``.

    Parameters
    ----------
    name : str
        One of :data:`CONTROLLERS`.
    setpoint : callable
        The angle setpoint [rad] as a function of time [s].
    rig : Rig
        The rig (its limits, rates and designed gains).
    gains : mapping or None
        Settings that replace the designed ones (the names in :data:`GAIN_NAMES` for the
        controller: ``kp``, ``ki``, ``kd`` of a PID, ``derivative_cutoff_hz`` of the low-passed
        one, ``rate_bandwidth``, ``angle_bandwidth`` [rad/s] and ``max_rate`` [rad/s] of the
        cascade); each > 0. ``None``: the rig's design.
    """
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; choose from {CONTROLLERS}")
    over = _gains(name, gains)
    kp, ki, kd = pid_gains(rig)
    kp, ki, kd = over.get("kp", kp), over.get("ki", ki), over.get("kd", kd)
    lim = rig.torque_limit
    loop = rig.loop("angle")
    y, u = loop.measurement, loop.command
    if name == "textbook":
        pid = PID(kp, ki, kd, anti_windup="none", derivative_on="error")
        return PIDLoop(pid, y, u, setpoint, rig.control_hz, name=name)
    if name == "anti_windup":
        pid = PID(kp, ki, kd, output_limits=(-lim, lim))
        return PIDLoop(pid, y, u, setpoint, rig.control_hz, name=name)
    if name == "anti_windup_lowpass":
        cutoff = over.get("derivative_cutoff_hz", 20.0)
        pid = PID(kp, ki, kd, output_limits=(-lim, lim), derivative_cutoff_hz=cutoff)
        return PIDLoop(pid, y, u, setpoint, rig.control_hz, name=name)
    if name == "cascaded":
        shape = {k: over[k] for k in ("rate_bandwidth", "angle_bandwidth", "max_rate") if k in over}
        cascade = pendulum_cascade(
            inertia=rig.params.inertia,
            torque_limit=lim,
            rate_hz=rig.control_hz,
            angle_hz=rig.control_hz,
            **shape,
        )
        return CascadeLoop(cascade, list(loop.outputs), u, setpoint, name=name)
    return LQRController(lqr_gains(rig), lim, setpoint, rate_hz=rig.control_hz)


def build_simulator(
    controller: str,
    schedule: Schedule,
    seed: int,
    rig: Rig = RIG,
    *,
    hold: bool = True,
    gains: Mapping[str, float] | None = None,
) -> Simulator:
    """The rig in closed loop with ``controller`` under ``schedule``.

    Parameters
    ----------
    controller : str
        One of :data:`CONTROLLERS`.
    schedule : Schedule
        The episode's start, steps, pushes and obstacle.
    seed : int
        The simulator's noise seed.
    rig : Rig
        The rig.
    hold : bool
        Whether the obstacle holds the pendulum.
    gains : mapping or None
        Settings that replace the designed ones (:func:`make_controller`).
    """
    sp = piecewise_constant((0.0, 0.0), *schedule.steps)
    disturbances: list[Any] = [
        Kick("omega", [t for t, _ in schedule.pushes], [d for _, d in schedule.pushes])
    ]
    if hold:
        disturbances.append(
            Hold("theta", math.radians(rig.hold_deg), schedule.hold_start, rig.hold_s, "omega")
        )
    return rig.simulator(
        [make_controller(controller, sp, rig, gains)],
        disturbances=disturbances,
        seed=seed,
        record_hz=rig.control_hz,
    )


def _fall_time(result: SimResult, rig: Rig) -> float | None:
    fallen = np.flatnonzero(np.abs(result.state("theta")) > math.radians(rig.fall_deg))
    return float(result.t[fallen[0]]) if len(fallen) else None


def run_episode(
    controller: str, index: int, rig: Rig = RIG, gains: Mapping[str, float] | None = None
) -> dict[str, Any]:
    """Run one episode and return its metrics (and nothing heavy, for the process pool).

    Parameters
    ----------
    controller : str
        One of :data:`CONTROLLERS`.
    index : int
        The episode: its schedule and its noise seed.
    rig : Rig
        The rig (its ``episode_s`` is the episode's length).
    gains : mapping or None
        Settings that replace the designed ones (:func:`make_controller`).
    """
    sched = episode_schedule(index, rig)
    sim = build_simulator(controller, sched, seed=index, rig=rig, gains=gains)
    res = sim.run(rig.episode_s, [sched.start_angle, 0.0])
    name = sim.controllers[0].name
    return episode_metrics(
        controller,
        index,
        rig,
        sched,
        res.t,
        res.signals[f"{name}.setpoint"],
        res.state("theta"),
        res.u_applied[:, 0],
    )


def episode_metrics(
    controller: str,
    index: int,
    rig: Rig,
    schedule: Schedule,
    t: np.ndarray,
    setpoint: np.ndarray,
    theta: np.ndarray,
    applied: np.ndarray,
) -> dict[str, Any]:
    """The figures of one episode from its recorded trace: what :func:`run_episode` returns.

    The one home of an episode's scoring: the scalar episode and the batched ones
    (:func:`robustpid.batch.pendulum.run_episodes`) both call it on their recordings.

    Parameters
    ----------
    controller : str
        The controller's name (copied into the result).
    index : int
        The episode's index (copied into the result).
    rig : Rig
        The rig: its fall angle, torque limit and control rate.
    schedule : Schedule
        The episode's schedule (its setpoint steps, pushes and obstacle).
    t : numpy.ndarray
        Sample times [s], at the control rate from 0.
    setpoint : numpy.ndarray
        The angle setpoint at each sample [rad].
    theta : numpy.ndarray
        The true angle at each sample [rad].
    applied : numpy.ndarray
        The torque applied at each sample [N m].
    """
    fallen = np.flatnonzero(np.abs(theta) > math.radians(rig.fall_deg))
    fall = float(t[fallen[0]]) if len(fallen) else None
    end = fall if fall is not None else float(t[-1])
    keep = t <= end
    t, e, u = t[keep], (setpoint - theta)[keep], applied[keep]
    sched = schedule
    events = [s for s, _ in sched.steps] + [s for s, _ in sched.pushes]
    cuts = [sched.hold_start]
    before = [ev for ev in events if ev < end]
    stab = stabilization_times(t, e, before, end=end, cuts=cuts)
    stab += [math.inf] * (len(events) - len(before))
    release = sched.hold_start + rig.hold_s
    recovery = stabilization_times(t, e, [release], end=end)[0] if release < end else math.inf
    dt = 1.0 / rig.control_hz
    return {
        "controller": controller,
        "episode": index,
        "fell": fall is not None,
        "stabilization_time_s": float(np.median(stab)) if stab else math.nan,
        "release_recovery_s": recovery,
        "max_overshoot_deg": max_overshoot_deg(t, e, before, cuts),
        "oscillation_incidents": oscillation_incidents(t, e, u, rig.torque_limit),
        "iae": integral_errors(e, dt=dt).iae if fall is None else math.inf,
        "effort": integral_errors(u, dt=dt).iae,  # the integral of |u|
        "saturated_share": float(np.mean(np.abs(u) >= 0.99 * rig.torque_limit)),
    }


def _survives(controller: str, kick: float, index: int, rig: Rig) -> bool:
    sign = 1.0 if index % 2 == 0 else -1.0
    sched = Schedule(0.0, [], [(0.25, sign * kick)], hold_start=math.inf)
    sim = build_simulator(controller, sched, seed=50_000 + index, rig=rig, hold=False)
    res = sim.run(2.0, [0.0, 0.0])
    return _fall_time(res, rig) is None


def push_ceiling(controller: str, episodes: int = 8, iterations: int = 7, rig: Rig = RIG) -> float:
    """The largest kick from upright that every one of ``episodes`` episodes survives [rad/s].

    Bisection over ``[0, 1.2 x physical limit]``; each episode kicks at 0.25 s (alternating
    signs) with its own sensor noise and is survived when the angle stays within the fall limit
    for 2 s.
    """
    lo, hi = 0.0, 1.2 * rig.physical_push_limit
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if all(_survives(controller, mid, i, rig) for i in range(episodes)):
            lo = mid
        else:
            hi = mid
    return lo


def _episode_task(args: tuple[str, int, Rig]) -> dict[str, Any]:
    return run_episode(*args)


def _ceiling_task(args: tuple[str, int, int, Rig]) -> tuple[str, float]:
    name, episodes, iterations, rig = args
    return name, push_ceiling(name, episodes, iterations, rig)


def run_benchmark(
    episodes: int = 50,
    *,
    controllers: Sequence[str] = CONTROLLERS,
    jobs: int | None = None,
    ceiling_episodes: int = 8,
    progress: Callable[[int, int], None] | None = None,
    rig: Rig = RIG,
) -> dict[str, Any]:
    """Run the whole benchmark; returns the JSON-ready report (``rig`` and ``rows``).

    Parameters
    ----------
    episodes : int
        Episodes per controller (the same seeds for all).
    controllers : sequence of str
        Which of :data:`CONTROLLERS`.
    jobs : int or None
        Worker processes (default: all cores).
    ceiling_episodes : int
        Episodes per bisection step of the push ceiling (0 skips it).
    progress : callable or None
        Called with ``(done, total)`` as tasks finish.

    On any exception, also ``KeyboardInterrupt`` (Ctrl-C, or SIGTERM in the ``robustpid``
    command), the queued tasks are cancelled and every worker process is ended before it
    propagates: no worker outlives the call. The workers ignore SIGINT (the caller handles it);
    on Linux they also end when the calling process dies without stopping them (SIGKILL).
    """
    episodes = _validate.integer("episodes", episodes, minimum=1)
    ceiling_episodes = _validate.integer("ceiling_episodes", ceiling_episodes, minimum=0)
    if jobs is not None:
        jobs = _validate.integer("jobs", jobs, minimum=1)
    controllers = _validate.sequence("controllers", controllers)  # a str is refused
    if not controllers or len(set(controllers)) != len(controllers):
        raise ValueError(f"controllers must name each controller once, got {controllers!r}")
    for c in controllers:
        _validate.choice("controllers[i]", c, CONTROLLERS)
    tasks: list[Any] = [(c, i, rig) for c in controllers for i in range(episodes)]
    ceilings_tasks = (
        [(c, ceiling_episodes, 7, rig) for c in controllers] if ceiling_episodes else []
    )
    total = len(tasks) + len(ceilings_tasks)
    done = 0
    results: list[dict[str, Any]] = []
    ceilings: dict[str, float] = {}
    workers = jobs or os.cpu_count() or 1
    with worker_pool(workers) as pool:
        futures: list[Future[Any]] = [pool.submit(_ceiling_task, t) for t in ceilings_tasks]
        futures += [pool.submit(_episode_task, t) for t in tasks]
        for fut in futures:  # in submission order: the report does not depend on the timing
            value = fut.result()
            if isinstance(value, tuple):
                ceilings[value[0]] = value[1]
            else:
                results.append(value)
            done += 1
            if progress is not None:
                progress(done, total)
    limit = rig.physical_push_limit
    rows = []
    for c in controllers:
        mine = [r for r in results if r["controller"] == c]
        row: dict[str, Any] = {"controller": c}
        for key in ("stabilization_time_s", "max_overshoot_deg", "oscillation_incidents", "iae"):
            row[key] = bootstrap_median([r[key] for r in mine])
        for key in ("release_recovery_s", "effort", "saturated_share"):
            row[key] = bootstrap_median([r[key] for r in mine])
        row["oscillation_incidents_total"] = sum(r["oscillation_incidents"] for r in mine)
        row["falls"] = sum(r["fell"] for r in mine)
        row["episodes"] = len(mine)
        ceiling = ceilings.get(c)
        row["push_ceiling_rad_s"] = ceiling
        row["push_ceiling_share"] = None if ceiling is None else ceiling / limit
        rows.append(row)
    rig_info = asdict(rig)
    rig_info["physical_push_limit_rad_s"] = limit
    return {"rig": rig_info, "episodes": episodes, "rows": rows}
