"""The cascade: position (50 Hz) -> attitude (250 Hz) -> rate (1 kHz) -> mixer, one call per tick.

:class:`QuadrotorCascade` runs the laws of :mod:`robustpid.controllers.quadrotor` at their own
rates and passes each level's saturation outwards, reading it from each law's read-only status.
Standard library only; time enters as ``dt`` [s].
"""

from __future__ import annotations

from collections.abc import Sequence

from robustpid import _validate
from robustpid._law import FAULT_DT, FAULT_NONE
from robustpid._validate import positive, real
from robustpid.cascade import bad_interval
from robustpid.controllers.quadrotor._common import (
    _INF,
    _NO_SATURATION,
    FAULT_ATTITUDE,
    FAULT_INPUT,
    Vec3,
    _law,
    _params,
    _vector,
)
from robustpid.controllers.quadrotor.attitude import AttitudeControl
from robustpid.controllers.quadrotor.mixer import Mixer
from robustpid.controllers.quadrotor.position import PositionControl
from robustpid.controllers.quadrotor.quaternion import attitude_from_thrust
from robustpid.controllers.quadrotor.rate import RateControl, _default_rate_gains
from robustpid.plants.quadrotor import QuadrotorParams

__all__ = ["QuadrotorCascade"]


class QuadrotorCascade:
    """Position (50 Hz) -> attitude (250 Hz) -> rate (1 kHz) -> mixer, one call per fast tick.

    Each slower law runs on the ticks that are due and its output is held as the next level's
    setpoint in between; it integrates the sum of the ``dt`` since its own last tick. The
    saturation of each level passes outwards (see :mod:`robustpid.controllers.quadrotor`),
    read from each law's read-only properties. :meth:`record` gives every level's values for
    logging, in :attr:`record_names` order.

    Parameters
    ----------
    params : QuadrotorParams or None
        The vehicle (Crazyflie 2.x by default): mass, gravity, rotor limits (checked as by
        :class:`Mixer`); ``motor_tau = 0`` (a lag-free rotor, as in many simulators) is
        valid, see :func:`rate_gains`. Without a ``position`` law, its weight must lie inside
        the default thrust limits, 10 % to 90 % of its four rotors' thrust.
    rate_hz, attitude_hz, position_hz : float
        Loop rates [Hz], finite and > 0; ``rate_hz`` must be a whole multiple of the other
        two, and ``attitude_hz`` of ``position_hz``.
    position, attitude, rate, mixer : optional
        Laws to use instead of the defaults (a :class:`PositionControl`,
        :class:`AttitudeControl`, :class:`RateControl`, :class:`Mixer`); a mixer must be built
        for the same ``params``.

    Attributes
    ----------
    fault_count : int
        Ticks refused: a non-finite input (setpoint, estimate, attitude, gyro, feed-forward) or
        a ``dt`` that is not a finite number > 0. Such a tick returns the previous rotor
        commands, runs no law and adds nothing to the slower laws' intervals.
    last_fault : str
        The cause of the last refused tick (``""`` if none).

    Examples
    --------
    >>> c = QuadrotorCascade()
    >>> speeds = c.update((0.0, 0.0, 1.0), 0.0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0),
    ...                   (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), dt=0.001)
    >>> round(speeds[0])  # hover: every rotor near 1862 rad/s
    1862
    """

    record_names: tuple[str, ...] = (
        "vx_sp", "vy_sp", "vz_sp", "ax_sp", "ay_sp", "az_sp", "fx", "fy", "fz",
        "qw_sp", "qx_sp", "qy_sp", "qz_sp", "thrust",
        "wx_sp", "wy_sp", "wz_sp", "tau_x", "tau_y", "tau_z", "i_x", "i_y", "i_z",
        "sat_thrust", "sat_roll", "sat_pitch", "sat_yaw", "sat_vx", "sat_vy", "sat_vz",
    )  # fmt: skip

    def __init__(
        self,
        params: QuadrotorParams | None = None,
        *,
        rate_hz: float = 1000.0,
        attitude_hz: float = 250.0,
        position_hz: float = 50.0,
        position: PositionControl | None = None,
        attitude: AttitudeControl | None = None,
        rate: RateControl | None = None,
        mixer: Mixer | None = None,
    ) -> None:
        p = _params(params)
        self.params = p
        rate_hz = positive("rate_hz", rate_hz)
        attitude_hz = positive("attitude_hz", attitude_hz)
        position_hz = positive("position_hz", position_hz)
        _law("position", position, PositionControl)
        _law("attitude", attitude, AttitudeControl)
        _law("rate", rate, RateControl)
        _law("mixer", mixer, Mixer)
        if mixer is not None and mixer.params != p:
            raise ValueError(
                f"mixer was built for other params than the cascade's: {mixer.params!r} vs {p!r}"
            )
        self._att_div = self._divider(rate_hz, attitude_hz, "attitude_hz")
        self._pos_div = self._divider(rate_hz, position_hz, "position_hz")
        if self._pos_div % self._att_div:
            raise ValueError(
                f"position_hz = {position_hz:g} Hz must divide the attitude rate, attitude_hz = "
                f"{attitude_hz:g} Hz (at rate_hz = {rate_hz:g} Hz), by a whole number (each new "
                "thrust vector then meets an attitude tick)"
            )
        self.rate_hz = float(rate_hz)
        self.attitude_hz = float(attitude_hz)
        self.position_hz = float(position_hz)
        f4 = 4.0 * p.thrust_max
        self.position = (
            PositionControl(p.mass, p.gravity, thrust_limits=(0.1 * f4, 0.9 * f4))
            if position is None
            else position
        )
        self.attitude = AttitudeControl() if attitude is None else attitude
        self.rate = (
            RateControl(
                *_default_rate_gains(p),
                torque_limits=(
                    2.0 * p.arm_xy * p.thrust_max,
                    2.0 * p.arm_xy * p.thrust_max,
                    2.0 * p.torque_ratio * p.thrust_max,
                ),
            )
            if rate is None
            else rate
        )
        self.mixer = Mixer(p) if mixer is None else mixer
        self.reset()

    @staticmethod
    def _divider(fast: float, slow: float, what: str) -> int:
        return _validate.divider(what, slow, "the rate loop's rate_hz", fast)

    def reset(self) -> None:
        """Reset every law and the tick counter."""
        self.position.reset()
        self.attitude.reset()
        self.rate.reset()
        self.mixer.reset()
        self._count = 0
        self.fault_count = 0
        self.last_fault = FAULT_NONE
        self._pos_dt = 0.0
        self._att_dt = 0.0
        self._thrust = 0.0
        self._rate_sp: Vec3 = (0.0, 0.0, 0.0)
        self._xy_blocked = False
        self._z_blocked = 0
        self._last_mixer_sat = _NO_SATURATION
        self.position_ticks = self.attitude_ticks = 0

    def update(
        self,
        position_setpoint: Sequence[float],
        yaw_setpoint: float,
        position: Sequence[float],
        velocity: Sequence[float],
        attitude: Sequence[float],
        gyro: Sequence[float],
        dt: float,
        velocity_feedforward: Sequence[float] | None = None,
        acceleration_feedforward: Sequence[float] | None = None,
    ) -> list[float]:
        """One rate-loop tick, and every slower law that is due.

        Parameters
        ----------
        position_setpoint : (float, float, float)
            [m], world ENU.
        yaw_setpoint : float
            Heading [rad] (any value: the error is wrapped).
        position, velocity : (float, float, float)
            Estimates [m], [m/s], world frame.
        attitude : (float, float, float, float)
            Scalar-first unit quaternion, body to world.
        gyro : (float, float, float)
            Body rates [rad/s].
        dt : float
            Time since the last tick [s].
        velocity_feedforward : (float, float, float) or None
            A trajectory's velocity [m/s].
        acceleration_feedforward : (float, float, float) or None
            A trajectory's acceleration [m/s^2].

        Returns
        -------
        list of float
            Rotor-speed commands M1..M4 [rad/s], within ``[0, omega_max]``.

        Raises
        ------
        TypeError, ValueError
            For an input that is not a sequence of numbers of its length (a programming
            error, not a bad sample), naming it.

        Notes
        -----
        A tick with any non-finite input (NaN or infinite setpoint, estimate, attitude, gyro or
        feed-forward) or a ``dt`` that is not a finite number > 0 (NaN, inf, zero, negative, a
        bool) changes no state, adds nothing to the slower laws' intervals and returns the
        previous rotor commands, counted in :attr:`fault_count` with its cause in
        :attr:`last_fault`: one bad estimator sample or clock reading must not cut the motors.
        """
        try:
            check = (
                position_setpoint[0] + position_setpoint[1] + position_setpoint[2]
                + yaw_setpoint
                + position[0] + position[1] + position[2]
                + velocity[0] + velocity[1] + velocity[2]
                + attitude[0] + attitude[1] + attitude[2] + attitude[3]
                + gyro[0] + gyro[1] + gyro[2]
            )  # fmt: skip
            if velocity_feedforward is not None:
                v_ff = velocity_feedforward
                check += v_ff[0] + v_ff[1] + v_ff[2]
            if acceleration_feedforward is not None:
                a_ff = acceleration_feedforward
                check += a_ff[0] + a_ff[1] + a_ff[2]
        except (TypeError, IndexError, KeyError):
            raise self._unreadable(
                position_setpoint,
                yaw_setpoint,
                position,
                velocity,
                attitude,
                gyro,
                velocity_feedforward,
                acceleration_feedforward,
            ) from None
        if check - check:  # NaN for any NaN or infinity among them
            self.fault_count += 1
            self.last_fault = FAULT_INPUT
            return list(self.mixer.rotor_speeds)
        qw, qx, qy, qz = attitude[0], attitude[1], attitude[2], attitude[3]
        if not 0.5 < qw * qw + qx * qx + qy * qy + qz * qz < 2.0:
            # not an attitude (a zero or badly scaled quaternion from a failed estimator)
            self.fault_count += 1
            self.last_fault = FAULT_ATTITUDE
            return list(self.mixer.rotor_speeds)
        if not (dt.__class__ is float and 0.0 < dt < _INF) and bad_interval(dt):
            self.fault_count += 1
            self.last_fault = FAULT_DT
            return list(self.mixer.rotor_speeds)
        count = self._count
        self._count = count + 1
        self._pos_dt += dt
        self._att_dt += dt
        mixer_sat = self.mixer.saturation
        rate = self.rate
        # saturation outwards: the mixer's flags, collected between the slower ticks
        if mixer_sat is not _NO_SATURATION:
            if mixer_sat[0]:
                self._z_blocked = mixer_sat[0]
            if mixer_sat[1] or mixer_sat[2]:
                self._xy_blocked = True
        tx, ty, _ = rate.torque
        lx, ly, _ = rate.torque_limits
        if tx >= lx or tx <= -lx or ty >= ly or ty <= -ly:  # the rate loop at its own limit
            self._xy_blocked = True
        if count % self._pos_div == 0:
            pos = self.position
            pos.set_saturation(self._xy_blocked, self._z_blocked)
            self._xy_blocked = False
            self._z_blocked = 0
            f = pos.update(
                position_setpoint,
                position,
                velocity,
                self._pos_dt,
                velocity_feedforward,
                acceleration_feedforward,
            )
            self._pos_dt = 0.0
            self.attitude.set_attitude_setpoint(attitude_from_thrust(f, yaw_setpoint))
            self.position_ticks += 1
        if count % self._att_div == 0:
            self._rate_sp = self.attitude.update(attitude, self._att_dt)
            sat = self.attitude.saturated
            if sat[0] or sat[1]:  # the attitude level at its roll/pitch rate limit
                self._xy_blocked = True
            self._thrust = self.position.collective(attitude)
            self._att_dt = 0.0
            self.attitude_ticks += 1
        if mixer_sat is not self._last_mixer_sat:
            self._last_mixer_sat = mixer_sat
            rate.set_saturation(mixer_sat[1], mixer_sat[2], mixer_sat[3])
        tx, ty, tz = rate.update(self._rate_sp, gyro, dt)
        return self.mixer.update(self._thrust, tx, ty, tz)

    @staticmethod
    def _unreadable(
        position_setpoint: object,
        yaw_setpoint: object,
        position: object,
        velocity: object,
        attitude: object,
        gyro: object,
        velocity_feedforward: object,
        acceleration_feedforward: object,
    ) -> Exception:
        # why update could not read its inputs: the first one of the wrong kind or length
        vectors: list[tuple[str, object, int]] = [
            ("position_setpoint", position_setpoint, 3),
            ("position", position, 3),
            ("velocity", velocity, 3),
            ("attitude", attitude, 4),
            ("gyro", gyro, 3),
        ]
        if velocity_feedforward is not None:
            vectors.append(("velocity_feedforward", velocity_feedforward, 3))
        if acceleration_feedforward is not None:
            vectors.append(("acceleration_feedforward", acceleration_feedforward, 3))
        try:
            real("yaw_setpoint", yaw_setpoint)
            for name, value, size in vectors:
                for i, v in enumerate(_vector(name, value, size)):
                    real(f"{name}[{i}]", v)
        except (TypeError, ValueError) as e:
            return e
        return TypeError("QuadrotorCascade.update: its inputs could not be read")

    @property
    def thrust(self) -> float:
        """The collective sent to the mixer [N]."""
        return self._thrust

    def record(self) -> tuple[float, ...]:
        """Every level's values of the last tick, in :attr:`record_names` order."""
        pos = self.position
        v, a, f = pos.velocity_setpoint, pos.acceleration_setpoint, pos.thrust_vector
        q = self.attitude.attitude_setpoint
        r = self.rate
        w = r.rate_setpoint
        tau = r.torque
        px, py, pz = r.pids
        ms = self.mixer.saturation
        ps = pos.saturation
        return (
            v[0], v[1], v[2], a[0], a[1], a[2], f[0], f[1], f[2],
            q[0], q[1], q[2], q[3], self._thrust,
            w[0], w[1], w[2], tau[0], tau[1], tau[2], px.integral, py.integral, pz.integral,
            ms[0], ms[1], ms[2], ms[3], ps[0], ps[1], ps[2],
        )  # fmt: skip
