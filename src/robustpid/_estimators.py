"""State estimators for a control loop: complementary filters and a rate estimator.

Exported from :mod:`robustpid.filters`. Like the other parts there, each takes ``dt`` (seconds)
as an argument and reads no clock, each is exact for a changing ``dt`` (its per-step gains are
derived from its time constant or bandwidth at every ``dt``, never fixed per sample), and each
follows the PID's fault policy: a sample that is not finite, or a ``dt`` that is not finite and
> 0, or an update that would overflow, leaves the state untouched, returns the previous estimate,
increments ``fault_count`` and names the cause in ``last_fault`` (the fault codes of
:mod:`robustpid.filters`). A wrong kind of value (a string, a bool) is a programming error and
raises ``TypeError``.

- :class:`ComplementaryFilter`: one angle from an absolute but noisy angle (an accelerometer's
  tilt, a magnetometer's heading) and a rate (a gyro), with an optional gyro-bias estimate;
- :class:`AttitudeComplementaryFilter`: the attitude quaternion from a 3-axis accelerometer and
  a 3-axis gyro (roll and pitch observed through gravity, yaw integrated);
- :class:`RateEstimator`: the rate of a measured signal (an encoder's angle), a second-order
  tracking filter whose gains are matched to a continuous tracker at every ``dt``.

Standard library only (the core).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from robustpid import _validate
from robustpid._law import FAULT_DT, FAULT_NONE
from robustpid.filters import FAULT_OVERFLOW, FAULT_SAMPLE, wrap_angle

__all__ = ["AttitudeComplementaryFilter", "ComplementaryFilter", "RateEstimator"]

_TWO_PI = 2.0 * math.pi
_Quaternion = tuple[float, float, float, float]


def _number(name: str, value: object) -> float:
    # a float as it is (the fast path), another real number converted, a non-number refused
    if value.__class__ is float:
        return value  # type: ignore[return-value]
    return _validate.real(name, value)


def _bad_dt(dt: float) -> bool:
    return not (dt > 0.0) or dt - dt != 0.0


def _vector(name: str, value: object) -> tuple[float, float, float]:
    # three real numbers (any sequence of three); non-finite ones are for the caller to judge
    if value.__class__ is tuple and len(value) == 3:  # type: ignore[arg-type]
        x, y, z = value  # type: ignore[misc]
        if x.__class__ is float and y.__class__ is float and z.__class__ is float:
            return (x, y, z)
    items = _validate.sequence(name, value, 3)
    return (
        _number(f"{name}[0]", items[0]),
        _number(f"{name}[1]", items[1]),
        _number(f"{name}[2]", items[2]),
    )


class ComplementaryFilter:
    r"""One angle from an angle measurement and a rate: a complementary filter, exact for any dt.

    Each step predicts with the rate and corrects towards the angle measurement::

        predicted = angle_estimate + (rate - bias) * dt
        angle_estimate = predicted + (1 - exp(-dt / time_constant)) * (angle - predicted)

    The correction is the exact first-order relaxation towards the measurement over ``dt``
    (``alpha = exp(-dt / tau)`` is the weight of the prediction), so the blend follows from the
    time constant at every ``dt`` rather than from a fixed per-sample weight: the filter is the
    continuous ``x' = rate + (angle - x) / tau``, which passes the angle measurement below
    ``1 / (2 pi tau)`` Hz and the integrated rate above it. The textbook blend
    ``alpha = tau / (tau + dt)`` is its first-order approximation (0.99010 against 0.99005 at
    ``dt = 1 ms``, ``tau = 0.1 s``, but 0.5 against 0.37 at ``dt = tau``).

    With a perfect rate and angle the estimate is exact after the start: a ramp (a constant
    rate) is tracked without lag for any sequence of ``dt``, because the prediction integrates a
    constant rate exactly and the blend of two equal values is that value.

    Parameters
    ----------
    time_constant : float
        ``tau`` [s], finite and > 0: the crossover between trusting the angle measurement
        (slower) and the rate (faster). The cutoff is ``1 / (2 pi tau)`` Hz.
    bias_time_constant : float or None
        ``None`` (default): no bias estimate; a constant rate bias ``b`` [rad/s] then leaves a
        steady-state angle offset of ``b dt / expm1(dt / tau)`` (about ``b tau`` for
        ``dt << tau``: see :meth:`bias_offset`). A time constant [s] (finite and > 0, several
        ``tau``: 10 ``tau`` and more is usual) estimates the bias as well, from the corrections
        the measurement keeps making (the rate's share of each correction, low-passed over
        ``bias_time_constant``), and the steady-state angle then equals the true one.
    wrap : bool
        Whether the angle is a heading on a circle: the correction takes the short way round
        (:func:`~robustpid.filters.wrap_angle`) and the estimate stays in ``(-pi, pi]``.
    initial : float or None
        Starting estimate [rad]; ``None`` (default): the first good angle measurement.

    Attributes
    ----------
    fault_count : int
        Updates refused since construction or the last :meth:`reset`.
    last_fault : str
        The cause of the last refused update (``FAULT_NONE`` if none).

    Notes
    -----
    **Bias handling.** The bias estimate's discrete loop (prediction, correction, then
    ``bias -= (1 - exp(-dt / bias_time_constant)) * correction / dt``) is stable for every
    ``dt``, ``tau`` and ``bias_time_constant``: its error transition has determinant
    ``exp(-dt / tau) < 1`` and satisfies Jury's conditions. For ``dt`` much longer than both
    time constants it settles in one step.

    **Missing samples.** ``update(None, rate, dt)`` (no angle measurement this tick, e.g. an
    accelerometer slower than the gyro) predicts with the rate only.

    Examples
    --------
    >>> cf = ComplementaryFilter(time_constant=0.5)
    >>> cf.update(0.1, 0.0, dt=0.01)  # the first angle initialises the estimate
    0.1
    """

    __slots__ = (
        "_a_dt",
        "_alpha",
        "_b_dt",
        "_bias",
        "_bias_tau",
        "_initialized",
        "_lam",
        "_tau",
        "_value",
        "_wrap",
        "fault_count",
        "last_fault",
    )

    def __init__(
        self,
        time_constant: float,
        *,
        bias_time_constant: float | None = None,
        wrap: bool = False,
        initial: float | None = None,
    ) -> None:
        self._tau = _validate.positive("time_constant", time_constant)
        self._bias_tau = _validate.optional_positive("bias_time_constant", bias_time_constant)
        self._wrap = _validate.flag("wrap", wrap)
        self._a_dt = self._b_dt = -1.0
        self._alpha = self._lam = 0.0
        self._value = 0.0
        self._bias = 0.0
        self._initialized = False
        self.fault_count = 0
        self.last_fault = FAULT_NONE
        self.reset(None if initial is None else _validate.finite("initial", initial))

    @property
    def time_constant(self) -> float:
        """``tau`` [s]."""
        return self._tau

    @property
    def bias_time_constant(self) -> float | None:
        """The bias estimate's time constant [s], or ``None`` (no bias estimate)."""
        return self._bias_tau

    @property
    def value(self) -> float:
        """The angle estimate [rad] (0.0 before the first angle when no initial was given)."""
        return self._value

    @property
    def bias(self) -> float:
        """The rate bias estimate [rad/s] (0.0 without a bias estimate)."""
        return self._bias

    def bias_offset(self, bias: float, dt: float) -> float:
        """The steady-state angle offset a constant rate ``bias`` leaves without a bias estimate.

        ``bias * dt / expm1(dt / tau)`` [rad] at a fixed ``dt`` (``bias * tau`` as ``dt -> 0``):
        the prediction overshoots by ``bias * dt`` every step and the correction takes back
        the share ``1 - exp(-dt / tau)`` of the offset.

        Parameters
        ----------
        bias : float
            The rate's constant error [rad/s], finite.
        dt : float
            The step [s], finite and > 0.

        Returns
        -------
        float
            The offset of the estimate [rad] (the sign of ``bias``).
        """
        bias = _validate.finite("bias", bias)
        dt = _validate.positive("dt", dt)
        return bias * dt / math.expm1(dt / self._tau)

    def reset(self, value: float | None = None) -> None:
        """Forget the history, the bias estimate and the fault count.

        Parameters
        ----------
        value : float or None
            The estimate to restart from [rad]; ``None``: the next good angle measurement.
        """
        if value is None:
            self._value = 0.0
            self._initialized = False
        else:
            value = _validate.finite("value", value)
            self._value = wrap_angle(value) if self._wrap else value
            self._initialized = True
        self._bias = 0.0
        self.fault_count = 0
        self.last_fault = FAULT_NONE

    def _fault(self, reason: str) -> float:
        self.fault_count += 1
        self.last_fault = reason
        return self._value

    def update(self, angle: float | None, rate: float, dt: float) -> float:
        """Fuse one angle measurement and one rate sample.

        Parameters
        ----------
        angle : float or None
            The absolute angle measurement [rad]; ``None``: none this tick (predict only).
        rate : float
            The measured rate [rad/s] (a gyro), taken as constant over the step.
        dt : float
            Time since the previous update [s]. A ``dt`` that is not finite and > 0, or a
            non-finite ``angle`` or ``rate``, leaves the state untouched, counts a fault and
            returns the last estimate.

        Returns
        -------
        float
            The angle estimate [rad].
        """
        rate = _number("rate", rate)
        dt = _number("dt", dt)
        if angle is not None:
            angle = _number("angle", angle)
        if _bad_dt(dt):
            return self._fault(FAULT_DT)
        if rate - rate != 0.0 or (angle is not None and angle - angle != 0.0):
            return self._fault(FAULT_SAMPLE)
        if not self._initialized:
            if angle is None:
                return self._value  # nothing to start from yet (not a fault)
            self._initialized = True
            self._value = wrap_angle(angle) if self._wrap else angle
            return self._value
        predicted = self._value + (rate - self._bias) * dt
        if angle is None:
            new = wrap_angle(predicted) if self._wrap else predicted
            if new - new != 0.0:
                return self._fault(FAULT_OVERFLOW)
            self._value = new
            return new
        if dt != self._a_dt:
            self._a_dt = dt
            self._alpha = -math.expm1(-dt / self._tau)  # the share of the innovation taken
        innovation = angle - predicted
        if self._wrap:
            innovation = wrap_angle(innovation)
        correction = self._alpha * innovation
        new = predicted + correction
        if self._wrap:
            new = wrap_angle(new)
        bias = self._bias
        if self._bias_tau is not None:
            if dt != self._b_dt:
                self._b_dt = dt
                self._lam = -math.expm1(-dt / self._bias_tau)
            bias -= self._lam * correction / dt
        if new - new != 0.0 or bias - bias != 0.0:
            return self._fault(FAULT_OVERFLOW)
        self._value = new
        self._bias = bias
        return new

    def __repr__(self) -> str:
        extra = ""
        if self._bias_tau is not None:
            extra += f", bias_time_constant={self._bias_tau!r}"
        if self._wrap:
            extra += ", wrap=True"
        return f"ComplementaryFilter(time_constant={self._tau!r}{extra})"


def _qmul(a: _Quaternion, b: _Quaternion) -> _Quaternion:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def _rotation(x: float, y: float, z: float, angle: float) -> _Quaternion:
    # the rotation by ``angle`` [rad] about the unit axis (x, y, z)
    h = 0.5 * angle
    s = math.sin(h)
    return (math.cos(h), s * x, s * y, s * z)


def _normalised(q: _Quaternion) -> _Quaternion:
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    w, x, y, z = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    if w < 0.0:  # one of the two quaternions of a rotation: w >= 0
        return (-w, -x, -y, -z)
    return (w, x, y, z)


def _from_gravity(fx: float, fy: float, fz: float) -> _Quaternion:
    # roll and pitch from a specific force at rest (body FLU: (-sin p, sin r cos p, cos r cos p)
    # times g), yaw 0
    roll = math.atan2(fy, fz)
    pitch = math.atan2(-fx, math.hypot(fy, fz))
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    return _normalised((cp * cr, cp * sr, sp * cr, -sp * sr))


class AttitudeComplementaryFilter:
    r"""The attitude quaternion from a 3-axis accelerometer and gyro: a complementary filter.

    Frames as in :mod:`robustpid.plants.quadrotor`: world ENU (``z`` up), body FLU, the unit
    quaternion ``q = (qw, qx, qy, qz)`` (scalar first) rotating body vectors into the world;
    roll, pitch and yaw are intrinsic Z-Y-X. Each step:

    1. **Gyro**: ``q <- q (x) exp(omega dt / 2)``, the exact rotation for a body rate
       ``omega`` constant over the step (no first-order ``q + q omega dt / 2`` with its drift
       off the unit sphere).
    2. **Gravity**: the accelerometer's specific force at rest is ``g R(q)^T e_z`` (up in the
       body frame). The estimate is rotated about ``v x a`` (``v`` the predicted up, ``a`` the
       measured direction, both in the body frame) by the share ``1 - exp(-dt / tau)`` of the
       angle between them: the exact first-order relaxation of the tilt error over ``dt``, so
       the blend follows from the time constant at every ``dt``. The correction is a tilt only:
       it never turns the estimate about the measured vertical, so yaw is the gyro's alone (and
       drifts with its bias).
    3. The quaternion is normalised (and kept with ``qw >= 0``).

    Parameters
    ----------
    time_constant : float
        ``tau`` [s], finite and > 0: tilt from the accelerometer below ``1 / (2 pi tau)`` Hz,
        from the gyro above. Linear accelerations shorter than ``tau`` are filtered out; longer
        ones tilt the estimate (see ``acceleration_tolerance``).
    gravity : float
        The magnitude of gravity [m/s^2] (finite and > 0), for ``acceleration_tolerance``.
    acceleration_tolerance : float or None
        ``None`` (default): every accelerometer sample corrects. A fraction (finite and > 0):
        a sample whose magnitude differs from ``gravity`` by more than this share (the vehicle
        is accelerating) does not correct the tilt, and is counted in :attr:`rejected_count`.
    initial : sequence of four floats or None
        The starting quaternion (normalised here; not all zero); ``None`` (default): roll and
        pitch from the first good accelerometer sample, yaw 0.

    Attributes
    ----------
    fault_count : int
        Updates refused since construction or the last :meth:`reset`.
    last_fault : str
        The cause of the last refused update (``FAULT_NONE`` if none).
    rejected_count : int
        Accelerometer samples that did not correct (beyond ``acceleration_tolerance``, or of
        zero magnitude: no direction).

    Examples
    --------
    >>> f = AttitudeComplementaryFilter(time_constant=1.0)
    >>> q = f.update((0.0, 0.0, 9.81), (0.0, 0.0, 0.0), dt=0.01)  # level: the identity
    >>> [round(c, 6) + 0.0 for c in q]
    [1.0, 0.0, 0.0, 0.0]
    """

    __slots__ = (
        "_a_dt",
        "_alpha",
        "_gravity",
        "_initial",
        "_initialized",
        "_q",
        "_tau",
        "_tolerance",
        "fault_count",
        "last_fault",
        "rejected_count",
    )

    def __init__(
        self,
        time_constant: float,
        *,
        gravity: float = 9.80665,
        acceleration_tolerance: float | None = None,
        initial: Sequence[float] | None = None,
    ) -> None:
        self._tau = _validate.positive("time_constant", time_constant)
        self._gravity = _validate.positive("gravity", gravity)
        self._tolerance = _validate.optional_positive(
            "acceleration_tolerance", acceleration_tolerance
        )
        self._initial: _Quaternion | None = None
        if initial is not None:
            items = _validate.sequence("initial", initial, 4)
            q = tuple(_validate.finite(f"initial[{i}]", v) for i, v in enumerate(items))
            norm = math.sqrt(sum(c * c for c in q))
            if not norm > 0.0 or not math.isfinite(norm):
                raise ValueError(f"initial must be a non-zero quaternion, got {initial!r}")
            self._initial = _normalised((q[0], q[1], q[2], q[3]))
        self._a_dt = -1.0
        self._alpha = 0.0
        self._q: _Quaternion = (1.0, 0.0, 0.0, 0.0)
        self._initialized = False
        self.fault_count = 0
        self.last_fault = FAULT_NONE
        self.rejected_count = 0
        self.reset()

    @property
    def time_constant(self) -> float:
        """``tau`` [s]."""
        return self._tau

    @property
    def quaternion(self) -> tuple[float, float, float, float]:
        """The attitude estimate ``(qw, qx, qy, qz)``, unit, ``qw >= 0``."""
        return self._q

    @property
    def roll(self) -> float:
        """Roll [rad] of the estimate (intrinsic Z-Y-X)."""
        w, x, y, z = self._q
        return math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))

    @property
    def pitch(self) -> float:
        """Pitch [rad] of the estimate (intrinsic Z-Y-X), in ``[-pi/2, pi/2]``."""
        w, x, y, z = self._q
        return math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))

    @property
    def yaw(self) -> float:
        """Yaw [rad] of the estimate (intrinsic Z-Y-X): the gyro's integral only."""
        w, x, y, z = self._q
        return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))

    def reset(self) -> None:
        """Restart from ``initial`` (or the next good accelerometer sample); clear the counts."""
        if self._initial is None:
            self._q = (1.0, 0.0, 0.0, 0.0)
            self._initialized = False
        else:
            self._q = self._initial
            self._initialized = True
        self.fault_count = 0
        self.rejected_count = 0
        self.last_fault = FAULT_NONE

    def _fault(self, reason: str) -> _Quaternion:
        self.fault_count += 1
        self.last_fault = reason
        return self._q

    def update(
        self, accel: Sequence[float] | None, gyro: Sequence[float], dt: float
    ) -> tuple[float, float, float, float]:
        """Integrate one gyro sample and correct the tilt towards one accelerometer sample.

        Parameters
        ----------
        accel : sequence of three floats or None
            The specific force in the body frame [m/s^2] (at rest: ``+g`` along body up);
            ``None``: no accelerometer sample this tick (gyro only).
        gyro : sequence of three floats
            The body rates ``(p, q, r)`` [rad/s], taken as constant over the step.
        dt : float
            Time since the previous update [s]. A ``dt`` that is not finite and > 0, or a
            non-finite component, leaves the estimate untouched, counts a fault and returns the
            last estimate. (A sequence of the wrong length, or a component that is not a
            number, raises: a programming error.)

        Returns
        -------
        tuple of four floats
            The attitude quaternion ``(qw, qx, qy, qz)``.
        """
        gx, gy, gz = _vector("gyro", gyro)
        dt = _number("dt", dt)
        a = None if accel is None else _vector("accel", accel)
        if _bad_dt(dt):
            return self._fault(FAULT_DT)
        total = gx + gy + gz + (0.0 if a is None else a[0] + a[1] + a[2])
        if total - total != 0.0:
            # (a sum of finite values can overflow: then check each)
            values = (gx, gy, gz) + (() if a is None else a)
            if not all(math.isfinite(v) for v in values):
                return self._fault(FAULT_SAMPLE)
        if not self._initialized:
            if a is None:
                return self._q
            fx, fy, fz = a
            if fx == 0.0 and fy == 0.0 and fz == 0.0:
                self.rejected_count += 1
                return self._q
            self._q = _from_gravity(fx, fy, fz)
            self._initialized = True
            return self._q
        # 1. the gyro: q (x) exp(omega dt / 2)
        rate = math.sqrt(gx * gx + gy * gy + gz * gz)
        q = self._q
        if rate > 0.0:
            angle = rate * dt
            if not math.isfinite(angle):
                return self._fault(FAULT_OVERFLOW)
            q = _qmul(q, _rotation(gx / rate, gy / rate, gz / rate, angle))
        # 2. the tilt towards gravity
        if a is not None:
            q = self._corrected(q, a, dt)
        q = _normalised(q)
        if not all(math.isfinite(c) for c in q):
            return self._fault(FAULT_OVERFLOW)
        self._q = q
        return q

    def _corrected(self, q: _Quaternion, a: tuple[float, float, float], dt: float) -> _Quaternion:
        fx, fy, fz = a
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        if not norm > 0.0 or not math.isfinite(norm):
            if norm > 0.0:  # finite components whose norm overflows: scale first
                m = max(abs(fx), abs(fy), abs(fz))
                fx, fy, fz = fx / m, fy / m, fz / m
                norm = math.sqrt(fx * fx + fy * fy + fz * fz) * m
            else:
                self.rejected_count += 1
                return q
        tol = self._tolerance
        if tol is not None and abs(norm / self._gravity - 1.0) > tol:
            self.rejected_count += 1
            return q
        scale = math.sqrt(fx * fx + fy * fy + fz * fz)
        ax, ay, az = fx / scale, fy / scale, fz / scale
        w, x, y, z = q
        s = 2.0 / (w * w + x * x + y * y + z * z)
        # the predicted up in the body frame: R(q)^T e_z, the third row of R(q)
        vx, vy, vz = s * (x * z - w * y), s * (y * z + w * x), 1.0 - s * (x * x + y * y)
        nx, ny, nz = vy * az - vz * ay, vz * ax - vx * az, vx * ay - vy * ax  # v x a
        sin_e = math.sqrt(nx * nx + ny * ny + nz * nz)
        cos_e = vx * ax + vy * ay + vz * az
        if sin_e < 1e-12:
            if cos_e > 0.0:
                return q  # aligned: nothing to correct
            # upside down: any axis at right angles to v turns it towards a
            nx, ny, nz = (0.0, -vz, vy) if abs(vx) < 0.9 else (vz, 0.0, -vx)
            sin_e = math.sqrt(nx * nx + ny * ny + nz * nz)
        error = math.atan2(sin_e, cos_e)
        if dt != self._a_dt:
            self._a_dt = dt
            self._alpha = -math.expm1(-dt / self._tau)
        # q (x) delta turns v by R(delta)^T: rotate by -share about v x a to move v towards a
        return _qmul(q, _rotation(nx / sin_e, ny / sin_e, nz / sin_e, -self._alpha * error))

    def __repr__(self) -> str:
        extra = ""
        if self._gravity != 9.80665:
            extra += f", gravity={self._gravity!r}"
        if self._tolerance is not None:
            extra += f", acceleration_tolerance={self._tolerance!r}"
        return f"AttitudeComplementaryFilter(time_constant={self._tau!r}{extra})"


class RateEstimator:
    r"""The rate of a measured signal: a second-order tracking filter, exact for any dt.

    An alpha-beta tracker with per-step gains matched to a continuous tracking differentiator.
    Each step predicts and corrects::

        predicted = position + rate * dt
        residual = sample - predicted
        position = predicted + alpha * residual
        rate = rate + beta * residual / dt

    The gains are chosen at every ``dt`` so that the poles of the discrete error dynamics
    (``z^2 - (2 - alpha - beta) z + (1 - alpha)``) are the exact images ``exp(s dt)`` of the
    continuous tracker's poles, the roots of ``s^2 + 2 zeta w s + w^2`` with
    ``w = 2 pi bandwidth_hz``::

        alpha = 1 - exp(-2 zeta w dt)
        beta  = (1 - exp(-zeta w dt))^2 + 2 exp(-zeta w dt) (1 - c)

    with ``c = cos(w sqrt(1 - zeta^2) dt)`` (``zeta < 1``), 1 (``zeta = 1``) or
    ``cosh(w sqrt(zeta^2 - 1) dt)`` (``zeta > 1``); for ``zeta = 1``, ``beta = (1 -
    exp(-w dt))^2``. So the estimator settles the same in seconds at every rate, and stays
    stable for every ``dt`` (the poles have modulus ``exp(-zeta w dt) < 1``).

    **What it gives.** For a slowly varying signal the rate estimate is the derivative seen
    through a second-order low-pass, ``s w^2 / (s^2 + 2 zeta w s + w^2)``: a ramp's rate is
    exact after the transients, for any sequence of ``dt`` (the prediction of a constant rate is
    exact, so the residual is zero); a sinusoid's is attenuated and delayed as
    :meth:`response` gives (the exact discrete response at a fixed ``dt``; the continuous one
    to within about ``pi f dt`` relative). White position noise of rms ``sigma`` reaches the rate
    as about ``sigma sqrt(w^3 dt / 4)`` (``zeta = 1``, ``w dt << 1``), against
    ``sigma sqrt(2) / dt`` for a finite difference: ``(w dt)^1.5 / sqrt(8)`` of it.

    **Quantised signals** (an encoder's counts) need nothing more: the quantiser's error is
    noise of rms ``step / sqrt(12)`` while the signal moves (and none at rest), which the tracker
    filters like any other (on the pendulum rig's 4096-count encoder at 1 kHz, a 20 Hz estimator
    cuts the rate noise of finite differences 13-fold; ``benchmarks/bench_estimators.py``).

    Parameters
    ----------
    bandwidth_hz : float
        The tracking loop's natural frequency ``w / (2 pi)`` [Hz], finite and > 0.
    damping : float
        ``zeta``, finite and > 0 (default 1: critically damped, no overshoot of the rate after a
        change of slope).

    Attributes
    ----------
    fault_count : int
        Samples refused since construction or the last :meth:`reset`.
    last_fault : str
        The cause of the last refused sample (``FAULT_NONE`` if none).

    Notes
    -----
    The first good sample initialises the position (the rate starts at 0). A non-finite sample,
    a ``dt`` that is not finite and > 0, or an update that would overflow is a fault (the
    module's policy).

    Examples
    --------
    >>> est = RateEstimator(bandwidth_hz=20.0)
    >>> for k in range(2000):
    ...     rate = est.update(0.5 * k * 0.001, dt=0.001)  # a ramp of 0.5 units/s
    >>> round(rate, 9)
    0.5
    """

    __slots__ = (
        "_alpha",
        "_beta_dt",
        "_bw",
        "_initialized",
        "_last_dt",
        "_position",
        "_rate",
        "_zeta",
        "fault_count",
        "last_fault",
    )

    def __init__(self, bandwidth_hz: float, damping: float = 1.0) -> None:
        self._bw = _validate.positive("bandwidth_hz", bandwidth_hz)
        self._zeta = _validate.positive("damping", damping)
        if not math.isfinite(_TWO_PI * self._bw * self._zeta):
            raise ValueError(f"bandwidth_hz * damping overflows, got {bandwidth_hz!r}, {damping!r}")
        self._last_dt = -1.0
        self._alpha = self._beta_dt = 0.0
        self._position = self._rate = 0.0
        self._initialized = False
        self.fault_count = 0
        self.last_fault = FAULT_NONE

    @property
    def bandwidth_hz(self) -> float:
        """The natural frequency of the tracking loop [Hz]."""
        return self._bw

    @property
    def damping(self) -> float:
        """``zeta``."""
        return self._zeta

    @property
    def value(self) -> float:
        """The rate estimate [signal units / s] (0.0 before the second sample)."""
        return self._rate

    @property
    def position(self) -> float:
        """The filtered signal [signal units]."""
        return self._position

    def gains(self, dt: float) -> tuple[float, float]:
        """``(alpha, beta)`` at ``dt``: the per-step gains of the tracker (see the class notes).

        Parameters
        ----------
        dt : float
            The step [s], finite and > 0.

        Returns
        -------
        (float, float)
            ``alpha`` (the position's share of the residual) and ``beta`` (the rate's, times
            ``dt``), each in ``(0, 2)``.
        """
        dt = _validate.positive("dt", dt)
        return self._gains(dt)

    def _gains(self, dt: float) -> tuple[float, float]:
        w = _TWO_PI * self._bw
        zeta = self._zeta
        a = zeta * w * dt
        decay = math.exp(-a)
        alpha = -math.expm1(-2.0 * a)
        one_minus_c = 0.0
        if zeta < 1.0:
            half = 0.5 * w * math.sqrt(1.0 - zeta * zeta) * dt
            one_minus_c = 2.0 * math.sin(half) ** 2  # 1 - cos(2 half)
        elif zeta > 1.0:
            half = 0.5 * w * math.sqrt(zeta * zeta - 1.0) * dt
            one_minus_c = -2.0 * math.sinh(half) ** 2 if half < 350.0 else -math.inf
        if one_minus_c == -math.inf:
            beta = 1.0  # the overdamped tracker's fast pole is gone at such a dt: deadbeat rate
        else:
            beta = math.expm1(-a) ** 2 + 2.0 * decay * one_minus_c
        return alpha, beta

    def response(self, frequency_hz: float, dt: float) -> complex:
        """The complex gain from the signal to the rate estimate at ``frequency_hz``, fixed ``dt``.

        The exact response of the filter run at a fixed ``dt`` to a sinusoid, after its
        transients: a signal ``A sin(2 pi f t)`` gives the rate ``|G| A sin(2 pi f t + arg G)``.
        The ideal derivative is ``j 2 pi f``; the ratio ``G / (j 2 pi f)`` is the attenuation
        and the phase lag.

        Parameters
        ----------
        frequency_hz : float
            The signal's frequency [Hz], finite and >= 0 (below the Nyquist frequency).
        dt : float
            The step [s], finite and > 0.

        Returns
        -------
        complex
            ``G`` [1/s].
        """
        f = _validate.nonnegative("frequency_hz", frequency_hz)
        dt = _validate.positive("dt", dt)
        if not f * dt < 0.5:
            raise ValueError(
                f"frequency_hz must be below the Nyquist frequency 1 / (2 dt) = {0.5 / dt:g} Hz, "
                f"got {f!r}"
            )
        alpha, beta = self._gains(dt)
        zi = complex(math.cos(_TWO_PI * f * dt), -math.sin(_TWO_PI * f * dt))  # z^-1
        # X = (1 - alpha) zi (X + V dt) + alpha Y;  V = zi V + (beta / dt) (Y - zi (X + V dt))
        a11 = 1.0 - (1.0 - alpha) * zi
        a12 = -(1.0 - alpha) * zi * dt
        a21 = beta / dt * zi
        a22 = 1.0 - zi + beta * zi
        b1, b2 = alpha, beta / dt
        det = a11 * a22 - a12 * a21
        return (a11 * b2 - a21 * b1) / det

    def reset(self) -> None:
        """Forget the history and the fault count: the next good sample starts it again."""
        self._position = self._rate = 0.0
        self._initialized = False
        self.fault_count = 0
        self.last_fault = FAULT_NONE

    def _fault(self, reason: str) -> float:
        self.fault_count += 1
        self.last_fault = reason
        return self._rate

    def update(self, sample: float, dt: float) -> float:
        """Take one sample of the signal and return the rate estimate.

        Parameters
        ----------
        sample : float
            The measured signal [signal units].
        dt : float
            Time since the previous sample [s]. A ``dt`` that is not finite and > 0, or a
            sample that is not finite, leaves the state untouched, counts a fault and returns
            the last estimate.

        Returns
        -------
        float
            The rate estimate [signal units / s].
        """
        if dt.__class__ is not float or sample.__class__ is not float:
            sample, dt = _validate.real("sample", sample), _validate.real("dt", dt)
        if _bad_dt(dt):
            return self._fault(FAULT_DT)
        if sample - sample != 0.0:
            return self._fault(FAULT_SAMPLE)
        if not self._initialized:
            self._initialized = True
            self._position = sample
            self._rate = 0.0
            return 0.0
        if dt != self._last_dt:
            self._last_dt = dt
            alpha, beta = self._gains(dt)
            self._alpha = alpha
            self._beta_dt = beta / dt
        predicted = self._position + self._rate * dt
        residual = sample - predicted
        position = predicted + self._alpha * residual
        rate = self._rate + self._beta_dt * residual
        if position - position != 0.0 or rate - rate != 0.0:
            return self._fault(FAULT_OVERFLOW)
        self._position = position
        self._rate = rate
        return rate

    def __repr__(self) -> str:
        extra = "" if self._zeta == 1.0 else f", damping={self._zeta!r}"
        return f"RateEstimator(bandwidth_hz={self._bw!r}{extra})"
