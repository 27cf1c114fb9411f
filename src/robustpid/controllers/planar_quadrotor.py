"""The planar quadrotor's hover controller: x and z PIDs -> pitch PID -> two rotors.

A small hand-written stack of :class:`~robustpid.PID` loops for
:class:`~robustpid.plants.PlanarQuadrotor`, with gains placed on the vehicle's linearisation
at hover: altitude ``w_n = 3 rad/s``, horizontal position ``w_n = 1.5 rad/s``, pitch
``w_n = 15 rad/s``, all with ``zeta = 0.8``, well below the rotors' lag pole (1 / motor_tau).
The altitude integral (``ki = 0.3 m w_n^2``) only trims within 0.1 m of the setpoint (held
beyond, so a take-off does not wind it up: 1.6 % overshoot instead of 15 %). Standard library
only; time enters as ``dt`` [s].
"""

from __future__ import annotations

import math

from robustpid.pid import PID
from robustpid.plants.planar_quadrotor import PlanarQuadrotorParams

__all__ = ["PlanarQuadrotorHover"]

#: Rate of the position loops [Hz].
OUTER_HZ = 100.0
_ALTITUDE_ZONE = 0.1  # [m] the altitude integral only trims within this band


def _integral_zone(pid: PID, error: float, zone: float) -> None:
    """Hold ``pid``'s integral while ``|error| > zone``: a climb does not wind it up."""
    pid.integrator_hold = abs(error) > zone


class PlanarQuadrotorHover:
    """Hover controller of the planar quadrotor: x and z PIDs -> pitch PID -> two rotors.

    Altitude: ``z`` PID with the vertical speed as its derivative, hover thrust ``m g`` as
    feed-forward, divided by ``cos(theta)`` (tilt compensation); on ``m s^2`` the gains give
    ``w_n = 3 rad/s, zeta = 0.8``, its integral held beyond 0.1 m of error. Position: ``x`` PID
    (``w_n = 1.5 rad/s``) gives a horizontal acceleration, limited to ``g tan(20 deg)``, flown as
    the pitch ``-atan(a / g)`` (positive pitch accelerates towards ``-x``). Pitch: PID with the
    gyro as derivative on ``I s^2``, ``w_n = 15 rad/s``. Mixer ``u1,2 = T / 2 +- tau / (2 r)``;
    when a rotor would leave ``[0, thrust_max]`` the collective gives way first, so the torque is
    kept, and the altitude integral is told (``set_saturation``).

    The pitch loop runs on every :meth:`update`; the position loops at :data:`OUTER_HZ`, on the
    first update at or after each of their ticks (the time ``t`` says when), integrating the sum
    of the ``dt`` since their last tick.

    Parameters
    ----------
    params : PlanarQuadrotorParams or None
        The vehicle (the default :class:`~robustpid.plants.PlanarQuadrotorParams` if ``None``).

    Raises
    ------
    TypeError
        For ``params`` that are not a :class:`~robustpid.plants.PlanarQuadrotorParams`.
    """

    record_names: tuple[str, ...] = ("x_sp", "z_sp", "theta_sp", "thrust", "torque", "saturated")

    def __init__(self, params: PlanarQuadrotorParams | None = None) -> None:
        if params is None:
            params = PlanarQuadrotorParams()
        if not isinstance(params, PlanarQuadrotorParams):
            raise TypeError(f"params must be a PlanarQuadrotorParams or None, got {params!r}")
        p = params
        self.params = p
        m, g = p.mass, p.gravity
        self._t_max = p.thrust_max
        self._tilt_max = math.radians(20.0)
        wz, wx, wth, zeta = 3.0, 1.5, 15.0, 0.8
        self.z_pid = PID(
            m * wz * wz,
            0.3 * m * wz * wz,
            2 * zeta * wz * m,
            output_limits=(0.0, 2 * p.thrust_max),
            feedforward=m * g,
        )
        a_max = g * math.tan(self._tilt_max)
        self.x_pid = PID(wx * wx, 0.05, 2 * zeta * wx, output_limits=(-a_max, a_max))
        tau_max = p.arm * p.thrust_max
        self.theta_pid = PID(
            p.inertia * wth * wth,
            0.0,
            2 * zeta * wth * p.inertia,
            output_limits=(-tau_max, tau_max),
            derivative_cutoff_hz=50.0,
        )
        self.reset()

    def reset(self) -> None:
        """Reset every loop."""
        for pid in (self.z_pid, self.x_pid, self.theta_pid):
            pid.reset()
        self._next_outer = 0.0
        self._outer_dt = 0.0
        self._thrust = 0.0
        self._theta_sp = 0.0
        self._sp = (0.0, 0.0)
        self._last: tuple[float, ...] = (0.0,) * len(self.record_names)

    def update(
        self,
        t: float,
        dt: float,
        x_setpoint: float,
        z_setpoint: float,
        x: float,
        z: float,
        theta: float,
        vx: float,
        vz: float,
        omega: float,
    ) -> tuple[float, float]:
        """One pitch-loop tick, and the position loops when due: the two rotor thrusts [N].

        Parameters
        ----------
        t : float
            Time [s]: the position loops run when it reaches their next tick.
        dt : float
            Time since the previous update [s].
        x_setpoint, z_setpoint : float
            Position setpoint [m] (read on the position loops' ticks).
        x, z : float
            Measured position [m].
        theta : float
            Measured pitch [rad].
        vx, vz : float
            Measured velocity [m/s].
        omega : float
            Measured pitch rate [rad/s].

        Returns
        -------
        (float, float)
            The thrust commands of rotors 1 and 2 [N].
        """
        self._outer_dt += dt
        if t >= self._next_outer - 1e-9:
            odt = self._outer_dt
            self._outer_dt = 0.0
            self._next_outer += 1.0 / OUTER_HZ
            xs, zs = x_setpoint, z_setpoint
            acc = self.x_pid.update(xs, x, odt, vx)
            self._theta_sp = -math.atan(acc / self.params.gravity)
            _integral_zone(self.z_pid, zs - z, _ALTITUDE_ZONE)
            c = math.cos(theta)
            self._thrust = self.z_pid.update(zs, z, odt, vz) / max(c, 0.5)
            self._sp = (xs, zs)
        torque = self.theta_pid.update(self._theta_sp, theta, dt, omega)
        # attitude first: the collective gives way to keep the differential
        half_diff = torque / (2.0 * self.params.arm)
        top = self._t_max
        spread = abs(half_diff)
        if spread > 0.5 * top:
            half_diff = math.copysign(0.5 * top, half_diff)
            spread = 0.5 * top
        half = 0.5 * self._thrust
        sat = 0
        if half + spread > top:
            half, sat = top - spread, 1
        elif half - spread < 0.0:
            half, sat = spread, -1
        self.z_pid.set_saturation(sat)
        xs, zs = self._sp
        self._last = (xs, zs, self._theta_sp, 2.0 * half, 2.0 * half_diff * self.params.arm, sat)
        return half + half_diff, half - half_diff

    def record(self) -> tuple[float, ...]:
        """Setpoints, the collective [N], the torque [N m], the mixer's saturation flag.

        In :attr:`record_names` order, of the last :meth:`update`.
        """
        return self._last
