"""Gyro vibration on the 6-DOF quadrotor, and what the notches do about it.

Run ``python benchmarks/bench_vibration.py [--plots DIR] [--json PATH]``. A report, not a test:
it always exits with status 0 (tests/test_dynamic_notch.py pins its figures).

The Crazyflie (``robustpid.plants.Quadrotor``) under the full cascade flies a throttle sweep: a
vertical oscillation of 0.4 m amplitude and a 2.5 s period around 1 m (peak vertical
acceleration 2.5 m/s^2), whose changing thrust moves the rotor speeds, and with them the
vibration's fundamental, between about 250 and 335 Hz (hover: 296 Hz). The gyro carries
:class:`robustpid.plants.GyroVibration` (its defaults: per rotor 0.1 / 0.05 / 0.02 rad/s at 1x /
2x / 3x at hover speed, growing as the square of the speed; 0.02 rad/s broadband; lines at or
above 500 Hz, the gyro's Nyquist frequency, left out). Flights, each 10 s at 1 kHz:

- ``clean``: no vibration (the reference for tracking);
- ``none``: vibration, no notch;
- ``static``: a :class:`robustpid.filters.Notch` at the hover frequency (296 Hz, Q = 3) on each
  gyro axis, ahead of the rate loop;
- ``dynamic``: a :class:`robustpid.filters.DynamicNotch` per axis finding the peak in the
  spectrum (200 .. 450 Hz, Q = 3, 20 Hz bins: a 50 ms window, at most 500 Hz/s);
- ``motor``: the same notch placed from the mean rotor speed (ESC telemetry), two harmonics.

The four vibrating flights are flown again with the lines only (no broadband noise): what the
notches do to the lines themselves, without the floor that no notch removes.

Figures: the high-frequency part of the motor commands (the power of the four rotor-speed
commands above 100 Hz, their mean removed, summed over the motors, in dB re 1 (rad/s)^2), and
the tracking error (rms of the position error from 2.5 s on, after the start's transient),
and
the share of ticks with at least one rotor command at 0 or at its limit.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve()
try:
    import robustpid  # noqa: F401
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(HERE.parents[1] / "src"))

from robustpid.filters import DynamicNotch, Notch  # noqa: E402
from robustpid.plants import GyroVibration, Quadrotor  # noqa: E402
from robustpid.sim import Simulator  # noqa: E402
from robustpid.sim.vehicle_setups import QuadrotorCascadeLoop  # noqa: E402

SECONDS = 10.0
SETTLE_S = 2.5  # figures from here on
CUTOFF_HZ = 100.0
AMPLITUDE_M = 0.4
PERIOD_S = 2.5
Q = 3.0
FLIGHTS = ("clean", "none", "static", "dynamic", "motor")
LINES_ONLY = ("none", "static", "dynamic", "motor")


def sweep(t: float) -> tuple[tuple[float, float, float], tuple[float, float, float], Any]:
    """The throttle sweep's setpoint: position, velocity and acceleration feed-forward."""
    w = 2.0 * math.pi / PERIOD_S
    s, c = math.sin(w * t), math.cos(w * t)
    return (
        (0.0, 0.0, 1.0 + AMPLITUDE_M * s),
        (0.0, 0.0, AMPLITUDE_M * w * c),
        (0.0, 0.0, -AMPLITUDE_M * w * w * s),
    )


class GyroFilteredLoop(QuadrotorCascadeLoop):
    """The cascade with a filter on each gyro axis ahead of the rate loop (P and D)."""

    def __init__(
        self,
        plant: Quadrotor,
        setpoint: Callable[[float], tuple[Any, ...]],
        filters: Sequence[Callable[[float, float, float], float]] | None,
    ) -> None:
        super().__init__(plant, setpoint)
        self._filters = filters
        self.centers: list[float] = []

    def step(self, t: float, dt: float, y: Sequence[float], u: list[float]) -> None:
        """Filter the gyro, then the cascade's tick."""
        if self._filters is not None:
            y = list(y)
            motor_hz = sum(y[16:20]) / (4.0 * 2.0 * math.pi)
            g = self._gyro.start
            for j, f in enumerate(self._filters):
                y[g + j] = f(y[g + j], dt, motor_hz)
        super().step(t, dt, y, u)


def _filters(kind: str, hover_hz: float) -> tuple[list[Any], list[Callable[..., float]]] | None:
    if kind in ("clean", "none"):
        return None
    if kind == "static":
        notches: list[Any] = [Notch(hover_hz, hover_hz / Q) for _ in range(3)]
        return notches, [lambda x, dt, m, n=n: n.apply(x, dt) for n in notches]
    if kind == "dynamic":
        notches = [
            DynamicNotch(200.0, 450.0, q=Q, resolution_hz=20.0, initial_hz=hover_hz)
            for _ in range(3)
        ]
        return notches, [lambda x, dt, m, n=n: n.apply(x, dt) for n in notches]
    notches = [DynamicNotch(150.0, 450.0, q=Q, harmonics=2, initial_hz=hover_hz) for _ in range(3)]
    return notches, [lambda x, dt, m, n=n: n.apply(x, dt, center_hz=m) for n in notches]


def hf_power_db(u: np.ndarray, rate_hz: float, cutoff_hz: float = CUTOFF_HZ) -> float:
    """Power of the motor commands above ``cutoff_hz`` [dB re 1 (rad/s)^2], summed over motors.

    Parameters
    ----------
    u : numpy.ndarray
        Commands, one column per motor, sampled at ``rate_hz``.
    rate_hz : float
        Sample rate [Hz].
    cutoff_hz : float
        The lower edge of the band [Hz].
    """
    x = u - u.mean(axis=0)
    n = x.shape[0]
    window = np.hanning(n)[:, None]
    spec = np.abs(np.fft.rfft(x * window, axis=0)) ** 2
    freqs = np.fft.rfftfreq(n, 1.0 / rate_hz)
    # Parseval with the window's power: the mean power (variance) of the band
    scale = 2.0 / (n * np.sum(window**2))
    power = float(np.sum(spec[freqs >= cutoff_hz]) * scale)
    return 10.0 * math.log10(power)


def fly(kind: str, seed: int = 0, *, noise: bool = True) -> dict[str, Any]:
    """One flight of the sweep; its figures and the traces for the plots.

    Parameters
    ----------
    kind : str
        One of :data:`FLIGHTS`.
    seed : int
        Seed of the vibration's phases and noise.
    noise : bool
        Whether the vibration has its broadband noise (False: the lines only).
    """
    vib = None if kind == "clean" else GyroVibration(seed=seed, noise_rad_s=0.02 * noise)
    plant = Quadrotor(vibration=vib)
    hover_hz = plant.hover_rotor_speed / (2.0 * math.pi)
    made = _filters(kind, hover_hz)
    ctrl = GyroFilteredLoop(plant, sweep, None if made is None else made[1])
    notches = [] if made is None else made[0]
    centers: list[float] = []
    if notches and isinstance(notches[0], DynamicNotch):
        first = notches[0]
        base_step = ctrl.step

        def step(t: float, dt: float, y: Sequence[float], u: list[float]) -> None:
            base_step(t, dt, y, u)
            centers.append(first.center_hz)

        ctrl.step = step  # type: ignore[method-assign]
    sim = Simulator(plant, [ctrl], physics_hz=1000.0, seed=seed, record_hz=1000.0)
    x0 = plant.hover_state(1.0)
    result = sim.run(SECONDS, x0)
    t = result.t
    keep = t >= SETTLE_S
    u = result.u[keep]
    pos = result.x[keep][:, 0:3]
    sp = np.array([sweep(float(tt))[0] for tt in t[keep]])
    err = np.linalg.norm(pos - sp, axis=1)
    speeds = result.x[:, 13:17].mean(axis=1) / (2.0 * math.pi)
    top = plant.params.omega_max
    saturated = np.any((u <= 0.0) | (u >= top * (1.0 - 1e-9)), axis=1)
    return {
        "hf_power_db": hf_power_db(u, 1000.0),
        "rms_position_error_m": float(np.sqrt(np.mean(err**2))),
        "saturated_share": float(np.mean(saturated)),
        "motor_hz_range": (float(speeds[keep].min()), float(speeds[keep].max())),
        "faults": int(sum(n.fault_count for n in notches)),
        "_t": t,
        "_u": result.u,
        "_gyro": result.y[:, 13],
        "_motor_hz": speeds,
        "_centers": np.array(centers),
        "_err": err,
    }


def measure(seed: int = 0) -> dict[str, dict[str, Any]]:
    """Every flight's figures (and traces, under keys starting with ``_``).

    The lines-only flights are under ``"lines-only <kind>"``.
    """
    runs = {kind: fly(kind, seed) for kind in FLIGHTS}
    for kind in LINES_ONLY:
        runs[f"lines-only {kind}"] = fly(kind, seed, noise=False)
    return runs


def _plots(runs: dict[str, dict[str, Any]], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    paths = []
    fig, axes = plt.subplots(2, 1, figsize=(9, 7))
    for kind in ("none", "static", "dynamic", "motor"):
        r = runs[kind]
        keep = r["_t"] >= SETTLE_S
        x = r["_u"][keep, 0] - r["_u"][keep, 0].mean()
        n = len(x)
        spec = np.abs(np.fft.rfft(x * np.hanning(n))) ** 2 * 2.0 / (n * np.sum(np.hanning(n) ** 2))
        f = np.fft.rfftfreq(n, 1e-3)
        axes[0].semilogy(f, spec + 1e-12, label=kind, lw=0.8)
    axes[0].axvline(CUTOFF_HZ, color="k", ls=":", lw=0.8)
    axes[0].set_xlabel("frequency [Hz]")
    axes[0].set_ylabel("motor 1 command PSD [(rad/s)^2 per bin]")
    axes[0].set_title("Motor command spectrum (throttle sweep, vibrating gyro)")
    axes[0].legend()
    r = runs["dynamic"]
    axes[1].plot(r["_t"], r["_motor_hz"], label="mean rotor speed [Hz]", lw=1.0)
    if len(r["_centers"]):
        tc = np.arange(len(r["_centers"])) * 1e-3
        axes[1].plot(tc, r["_centers"], label="dynamic notch centre (spectrum)", lw=1.0)
    m = runs["motor"]
    if len(m["_centers"]):
        tc = np.arange(len(m["_centers"])) * 1e-3
        axes[1].plot(tc, m["_centers"], label="dynamic notch centre (motor speed)", lw=0.8, ls="--")
    hover = Quadrotor().hover_rotor_speed / (2.0 * math.pi)
    axes[1].axhline(hover, color="k", ls=":", lw=0.8, label="static notch")
    axes[1].set_xlabel("time [s]")
    axes[1].set_ylabel("[Hz]")
    axes[1].set_ylim(top=375.0)
    axes[1].legend(loc="upper center", ncol=2, fontsize=8)
    fig.tight_layout()
    p = out / "vibration.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    return paths


def main() -> int:
    """Fly the five flights, print the table, write the plots and the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plots", type=Path, default=Path("vibration-plots"), metavar="DIR")
    parser.add_argument("--json", type=Path, default=None, metavar="PATH")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    runs = measure(args.seed)
    clean = runs["clean"]["rms_position_error_m"]
    print(
        f"6-DOF quadrotor, throttle sweep {SECONDS:g} s at 1 kHz, figures from {SETTLE_S:g} s; "
        f"rotor speed {runs['none']['motor_hz_range'][0]:.0f} .. "
        f"{runs['none']['motor_hz_range'][1]:.0f} Hz\n"
    )
    print(
        f"| flight | motor commands above {CUTOFF_HZ:g} Hz | vs no notch | rms position error "
        "| vs no vibration | saturated ticks |"
    )
    print("|---|---:|---:|---:|---:|---:|")
    for kind in runs:
        r = runs[kind]
        base = runs["lines-only none" if kind.startswith("lines-only") else "none"]["hf_power_db"]
        print(
            f"| {kind} | {r['hf_power_db']:.1f} dB | {r['hf_power_db'] - base:+.1f} dB | "
            f"{1000 * r['rms_position_error_m']:.2f} mm | "
            f"{100 * (r['rms_position_error_m'] / clean - 1):+.1f} % | "
            f"{100 * r['saturated_share']:.1f} % |"
        )
    if args.plots and str(args.plots):
        for p in _plots(runs, args.plots):
            print(f"\nwrote {p}")
    if args.json:
        table = {k: {n: v for n, v in r.items() if not n.startswith("_")} for k, r in runs.items()}
        args.json.write_text(json.dumps(table, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
