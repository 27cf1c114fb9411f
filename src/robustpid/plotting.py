"""Plots of simulation results (needs matplotlib: ``pip install 'robustpid[plot]'``).

:func:`plot_result` draws any run's loops and commands; :func:`plot_quadrotor` a 6-DOF
quadrotor's position, tilt and rotor commands. matplotlib is imported when a plot is drawn.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from robustpid._files import atomic_path
from robustpid._validate import optional_positive

if TYPE_CHECKING:
    from robustpid.sim.core import SimResult

__all__ = ["plot_quadrotor", "plot_result"]


def pyplot() -> Any:
    """Matplotlib's pyplot on the Agg backend (files only): every plot of robustpid uses it.

    Raises
    ------
    ImportError
        When matplotlib is missing, saying which extra installs it.
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("plots need matplotlib: pip install 'robustpid[plot]'") from exc
    return plt


def plot_result(result: SimResult, path: str | Path, title: str | None = None) -> Path:
    """Write a PNG of a run: each loop's setpoint and measurement, then the commands.

    Parameters
    ----------
    result : SimResult
        A run of :class:`robustpid.sim.Simulator`.
    path : str or Path
        Where to write the PNG.
    title : str or None
        Figure title (default: the plant's name).

    Returns
    -------
    Path
        The file written.
    """
    plt = pyplot()
    sp_suffix, m_suffix = ".setpoint", ".measurement"
    loops = [
        k[: -len(sp_suffix)]
        for k in result.signals
        if k.endswith(sp_suffix) and k[: -len(sp_suffix)] + m_suffix in result.signals
    ]
    rows = max(1, len(loops)) + 1
    fig, axes = plt.subplots(rows, 1, sharex=True, figsize=(9, 2.4 * rows), squeeze=False)
    t = result.t
    for ax, loop in zip(axes[:-1, 0], loops, strict=False):
        ax.plot(t, result.signals[f"{loop}.setpoint"], "k--", lw=1, label="setpoint")
        ax.plot(t, result.signals[f"{loop}.measurement"], lw=1.2, label="measured")
        ax.set_ylabel(loop)
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    if not loops:
        for i, name in enumerate(result.state_names[:4]):
            axes[0, 0].plot(t, result.x[:, i], lw=1, label=name)
        axes[0, 0].legend(loc="upper right", fontsize=8)
        axes[0, 0].grid(alpha=0.3)
    ax = axes[-1, 0]
    for i, name in enumerate(result.input_names):
        ax.plot(t, result.u_applied[:, i], lw=1, label=f"{name} (applied)")
    ax.set_ylabel("command")
    ax.set_xlabel("time [s]")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle(title or result.plant)
    fig.tight_layout()
    out = Path(path)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return out


def _prefix(result: SimResult) -> str:
    for key in result.signals:
        if key.endswith(".x_sp") and f"{key[:-5]}.z_sp" in result.signals:
            return key[:-5]
    raise ValueError("no quadrotor controller (signals '<name>.x_sp', ...) in this result")


def plot_quadrotor(
    result: SimResult,
    path: str | Path,
    title: str | None = None,
    omega_max: float | None = None,
) -> Path:
    """Write a PNG of a quadrotor run: position against setpoint per axis, tilt, rotor commands.

    Parameters
    ----------
    result : SimResult
        A run of a quadrotor closed loop (signals ``<name>.x_sp``, ``.y_sp``, ``.z_sp``).
    path : str or Path
        Where to write the PNG.
    title : str or None
        Figure title (default: the plant's name and the run's length).
    omega_max : float or None
        Rotor speed limit to draw [rad/s], finite and > 0 (default: the Crazyflie 2.x's).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    TypeError, ValueError
        For a title that is not a str or an ``omega_max`` that is not a finite number > 0
        (checked before anything is drawn), or a result without a quadrotor controller.
    """
    if title is not None and not isinstance(title, str):
        raise TypeError(f"title must be a str or None, got {title!r} ({type(title).__name__})")
    omega_max = optional_positive("omega_max", omega_max)
    import numpy as np

    from robustpid.sim.vehicle_setups import tilt_angles

    plt = pyplot()
    name = _prefix(result)
    if omega_max is None:
        from robustpid.plants.quadrotor import QuadrotorParams

        omega_max = QuadrotorParams().omega_max
    t = result.t
    fig, axes = plt.subplots(5, 1, figsize=(9.0, 11.0), sharex=True)
    for ax, axis in zip(axes[:3], ("x", "y", "z"), strict=True):
        ax.plot(t, result.signals[f"{name}.{axis}_sp"], "k--", lw=1.0, label="setpoint")
        ax.plot(t, result.state(axis), "C0", lw=1.3, label="position")
        ax.set_ylabel(f"{axis} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    qx, qy = result.state("qx"), result.state("qy")
    tilt = np.degrees(tilt_angles(qx, qy))
    axes[3].plot(t, tilt, "C3", lw=1.2, label="tilt")
    if f"{name}.qx_sp" in result.signals:
        sx, sy = result.signals[f"{name}.qx_sp"], result.signals[f"{name}.qy_sp"]
        tilt_sp = np.degrees(tilt_angles(sx, sy))
        axes[3].plot(t, tilt_sp, "k--", lw=1.0, label="tilt setpoint")
    axes[3].set_ylabel("tilt [deg]")
    axes[3].legend(loc="best", fontsize=8)
    axes[3].grid(alpha=0.3)
    for i, label in enumerate(result.input_names):
        axes[4].plot(t, result.u[:, i], lw=0.9, label=label.replace("_cmd", ""))
    axes[4].axhline(omega_max, color="k", ls=":", lw=1.0, label="limit")
    axes[4].axhline(0.0, color="k", ls=":", lw=1.0)
    axes[4].set_ylim(-0.05 * omega_max, 1.08 * omega_max)
    axes[4].set_ylabel("rotor command [rad/s]")
    axes[4].set_xlabel("time [s]")
    axes[4].legend(loc="lower right", fontsize=7, ncol=5)
    axes[4].grid(alpha=0.3)
    if title is None:
        title = f"{result.plant}: {result.simulated_s:.0f} s"
    if not math.isfinite(result.simulated_s):  # pragma: no cover - defensive
        title = result.plant
    fig.suptitle(title)
    fig.tight_layout()
    out = Path(path)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)
    return out
