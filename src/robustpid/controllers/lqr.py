"""State feedback with integral action for the pendulum: the benchmark's LQR controller.

Its gains come from the rig (:func:`robustpid.bench.pendulum.lqr_gains` solves the Riccati
equation); the law itself is standard library only and speaks the simulator's record protocol
(``bind``, ``reset``, ``step``, ``record``) directly, reading the plant's ``theta`` and ``omega``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from robustpid import _validate
from robustpid.plants.base import Plant

__all__ = ["LQRController"]


class LQRController:
    """State feedback with integral action on the pendulum: ``tau = -K [e, omega, int e]``.

    ``e = theta - theta_sp`` from the encoder, ``omega`` from the gyro. The integrator is frozen
    while the torque is saturated in the direction it would push (conditional integration).

    Parameters
    ----------
    gains : sequence of 3 float
        ``K = (k_e [N m/rad], k_omega [N m s/rad], k_int [N m/(rad s)])``, each finite.
    limit : float
        Torque limit [N m], finite and > 0: the command stays within ``[-limit, limit]``.
    setpoint : callable
        ``setpoint(t)``: the angle setpoint [rad] at time ``t`` [s].
    rate_hz : float
        Tick rate [Hz], finite and > 0.
    name : str
        Prefix of the recorded signals.

    Raises
    ------
    TypeError, ValueError
        For an argument of the wrong kind or out of its range, naming it.
    """

    record_names = ("setpoint", "measurement", "command", "p", "i", "d", "ff", "saturated")

    def __init__(
        self,
        gains: Sequence[float],
        limit: float,
        setpoint: Callable[[float], float],
        rate_hz: float = 1000.0,
        name: str = "lqr",
    ) -> None:
        self.k = [
            _validate.finite(f"gains[{i}]", g)
            for i, g in enumerate(_validate.sequence("gains", gains, 3))
        ]
        self.limit = _validate.positive("limit", limit)
        self.setpoint = _validate.unary_callable("setpoint", setpoint)
        self.rate_hz = _validate.positive("rate_hz", rate_hz)
        self.name = _validate.name("name", name)
        self._z = 0.0
        self._last = (0.0,) * 8

    def bind(self, plant: Plant) -> None:
        """Check that the plant has the outputs ``theta`` and ``omega``.

        Parameters
        ----------
        plant : Plant
            The plant the controller will run against.
        """
        plant.index("output", "theta")
        plant.index("output", "omega")

    def reset(self) -> None:
        """Clear the integrator."""
        self._z = 0.0

    def step(self, t: float, dt: float, y: Sequence[float], u: list[float]) -> None:
        """One tick: the torque for the measured angle and rate.

        Parameters
        ----------
        t : float
            Time [s].
        dt : float
            Time since the previous tick [s].
        y : sequence of float
            The plant's measured outputs: ``theta`` [rad], then ``omega`` [rad/s].
        u : list of float
            The plant's inputs; the torque [N m] is written to ``u[0]``.
        """
        sp = self.setpoint(t)
        e = y[0] - sp
        k1, k2, k3 = self.k
        z = self._z + e * dt
        v = -(k1 * e + k2 * y[1] + k3 * z)
        out = min(max(v, -self.limit), self.limit)
        if out == v or (v > out) == (k3 * e > 0):  # not saturated, or integrating unwinds
            self._z = z
        u[0] = out
        sat = 0 if out == v else (1 if v > out else -1)
        self._last = (sp, y[0], out, -k1 * e, -k3 * self._z, -k2 * y[1], 0.0, float(sat))

    def record(self) -> Sequence[float]:
        """As a PID loop's record: setpoint, measurement, command, P, I, D, feed-forward, sat."""
        return self._last
