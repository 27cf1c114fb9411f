r"""6-DOF quadrotor: a rigid body with quaternion attitude and four rotors in an X frame.

Frames and conventions (used throughout robustpid)
--------------------------------------------------
- World frame ENU: ``x`` east, ``y`` north, ``z`` up; gravity along ``-z``. Position and velocity
  are in the world frame.
- Body frame FLU: ``x`` forward, ``y`` left, ``z`` up (the Crazyflie 2.x convention, Bitcraze,
  "Crazyflie 2.X coordinate system": ENU world and body frames). Rotors push along body ``+z``.
- Attitude: unit quaternion, scalar first, ``q = (qw, qx, qy, qz)``, rotating body vectors into
  the world: ``v_world = R(q) v_body``. Kinematics ``dq/dt = q (x) (0, omega) / 2`` with the
  angular velocity ``omega = (wx, wy, wz)`` [rad/s] in the body frame (what a gyro measures).
- Euler angles (outputs only): intrinsic Z-Y-X (yaw, then pitch, then roll), every angle by the
  right-hand rule about its axis. In FLU a positive ``pitch`` is nose *down* and a positive
  ``roll`` lowers the right side; the Crazyflie firmware's pitch has the opposite sign.

Rotors (Crazyflie 2.x numbering and spin, X frame, arm ``l = 0.046`` m to the centre, so
``d = l / sqrt(2)`` along each body axis)::

             front (+x)
        M4 (CW)    M1 (CCW)            M1 at (+d, -d)   front right   counter-clockwise
              \  /                    M2 at (-d, -d)   rear right    clockwise
    left       ><        right         M3 at (-d, +d)   rear left     counter-clockwise
    (+y)      /  \                    M4 at (+d, +d)   front left    clockwise
        M3 (CCW)   M2 (CW)

(spin seen from above). Rotor ``i`` at body ``(x_i, y_i, 0)`` with rotor speed ``w_i`` [rad/s]
gives the thrust ``F_i = kf w_i^2`` along body ``+z``, the torque ``(y_i F_i, -x_i F_i, 0)``,
and a drag reaction ``km w_i^2`` about body ``z`` *against* its spin: a counter-clockwise rotor
yaws the body clockwise (negative), a clockwise rotor counter-clockwise (positive). Hence, with
``k = km / kf``::

    T     =   F1 + F2 + F3 + F4
    tau_x = d (-F1 - F2 + F3 + F4)        (roll: the left rotors lift the left side)
    tau_y = d (-F1 + F2 + F3 - F4)        (pitch, positive nose down: the rear rotors)
    tau_z = k (-F1 + F2 - F3 + F4)        (yaw: the clockwise rotors M2, M4)

which is :meth:`Quadrotor.mixer_matrix`; the same allocation as the Crazyflie firmware's
force-based X-formation power distribution.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from robustpid import _validate
from robustpid.plants.base import Plant, _check_fields, _check_params
from robustpid.plants.vibration import GyroVibration

__all__ = [
    "ROTOR_POSITIONS",
    "ROTOR_SPIN",
    "Quadrotor",
    "QuadrotorParams",
    "quaternion_to_euler",
]

#: Rotor positions of M1..M4 in units of ``d`` (body FLU ``x``, ``y``).
ROTOR_POSITIONS: tuple[tuple[float, float], ...] = (
    (1.0, -1.0),
    (-1.0, -1.0),
    (-1.0, 1.0),
    (1.0, 1.0),
)
#: Spin of M1..M4 seen from above: +1 counter-clockwise (rotor angular velocity along body +z).
ROTOR_SPIN: tuple[int, ...] = (1, -1, 1, -1)


@dataclass(frozen=True)
class QuadrotorParams:
    """Physical parameters; the defaults are a Crazyflie 2.x (with its battery, no deck).

    Sources
    -------
    - J. Förster, "System Identification of the Crazyflie 2.0 Nano Quadrocopter", BSc thesis,
      ETH Zürich, 2015 (as transcribed by Bitcraze's documentation and several open-source
      simulators): the inertia tensor's diagonal ``Ixx = 16.571710e-6``, ``Iyy = 16.655602e-6``,
      ``Izz = 29.261652e-6`` kg m^2 (the products of inertia, at most 1.8e-6, are dropped); the
      thrust-to-torque ratio ``km / kf = 0.005964552`` m; the rotor-induced linear drag
      ``F = -K (w1 + w2 + w3 + w4) v_body`` with ``K = diag(9.1785e-7, 9.1785e-7, 10.311e-7)``
      kg/rad; and the PWM-to-thrust and PWM-to-speed polynomials from which ``kf`` and the speed
      limit are derived below.
    - Mass 0.027 kg and arm 0.046 m (motor to centre): the CrazyS / RotorS Crazyflie model
      (G. Silano et al., 2018), after Förster.
    - Motor lag 0.03 s: the UTIAS ``drone-models`` Crazyflie value (not identified); the same as
      :class:`robustpid.plants.AltitudeParams`.

    Why this ``kf``: a pure quadratic ``F = kf w^2`` cannot match Förster's two polynomials
    everywhere (``F / w^2`` runs from 2.09e-8 at PWM 10 000 to 1.71e-8 at full PWM); CrazyS's
    1.28e-8 matches neither. robustpid fits the quadratic where the controller lives and where
    its limit bites: ``kf = 1.909e-8`` N/(rad/s)^2 is Förster's ``F / w^2`` at hover (0.0662 N per
    rotor at 1862 rad/s for 27 g), and ``omega_max = 2892`` rad/s gives ``kf omega_max^2 =
    0.1597`` N, Förster's thrust at full PWM (0.639 N in all, the altitude plant's limit; a
    thrust-to-weight ratio of 2.4). The speed limit is thereby 5 % below Förster's measured
    3052 rad/s: the thrust, which is what the dynamics see, is right at both ends.

    Checked at construction: ``mass``, the inertias, ``arm``, ``kf``, ``torque_ratio`` (a rotor
    always has a drag torque; without it yaw cannot be mixed) and ``omega_max`` finite and > 0;
    ``gravity``, ``motor_tau`` and the drags finite and >= 0; each principal moment at most the
    sum of the other two (the triangle inequality of a rigid body's inertia). ``motor_tau = 0``
    means rotors without lag: :class:`Quadrotor` then has no rotor-speed states.

    Attributes
    ----------
    mass : float
        Vehicle mass [kg].
    gravity : float
        Gravitational acceleration [m/s^2].
    ixx, iyy, izz : float
        Principal moments of inertia about body x, y and z [kg m^2].
    arm : float
        Centre to each rotor [m].
    kf : float
        Thrust coefficient, ``F = kf w^2`` [N/(rad/s)^2].
    torque_ratio : float
        Drag torque over thrust of a rotor, ``km / kf`` [m].
    omega_max : float
        Rotor speed limit [rad/s].
    motor_tau : float
        First-order lag of the rotor speed [s]; 0: no lag (no rotor-speed states).
    drag_xy, drag_z : float
        Rotor-induced linear drag along body x and y, and along body z [kg/rad].
    """

    mass: float = 0.027  # [kg]
    gravity: float = 9.81  # [m/s^2]
    ixx: float = 16.571710e-6  # [kg m^2]
    iyy: float = 16.655602e-6  # [kg m^2]
    izz: float = 29.261652e-6  # [kg m^2]
    arm: float = 0.046  # [m] centre to each rotor
    kf: float = 1.909e-8  # [N/(rad/s)^2] thrust coefficient
    torque_ratio: float = 0.005964552  # [m] km / kf
    omega_max: float = 2892.0  # [rad/s] rotor speed limit
    motor_tau: float = 0.03  # [s] first-order lag of the rotor speed
    drag_xy: float = 9.1785e-7  # [kg/rad] rotor-induced drag, body x and y
    drag_z: float = 10.311e-7  # [kg/rad] rotor-induced drag, body z

    def __post_init__(self) -> None:
        _check_fields(
            self,
            positive=("mass", "ixx", "iyy", "izz", "arm", "kf", "torque_ratio", "omega_max"),
            nonnegative=("gravity", "motor_tau", "drag_xy", "drag_z"),
        )
        # principal moments of a rigid body: each at most the sum of the other two
        moments = {"ixx": self.ixx, "iyy": self.iyy, "izz": self.izz}
        for name, value in moments.items():
            others = sum(v for n, v in moments.items() if n != name)
            if value > others * (1.0 + 1e-9):
                raise ValueError(
                    f"QuadrotorParams.{name} = {value!r} exceeds the sum of the other two "
                    f"principal moments ({others!r}): no rigid body has that inertia"
                )

    @property
    def km(self) -> float:
        """Drag-torque coefficient ``km = torque_ratio * kf`` [N m/(rad/s)^2]."""
        return self.torque_ratio * self.kf

    @property
    def arm_xy(self) -> float:
        """Moment arm about the body ``x`` and ``y`` axes, ``arm / sqrt(2)`` [m]."""
        return self.arm / math.sqrt(2.0)

    @property
    def hover_thrust(self) -> float:
        """Thrust of each rotor in hover, ``m g / 4`` [N]."""
        return 0.25 * self.mass * self.gravity

    @property
    def hover_rotor_speed(self) -> float:
        """Rotor speed that holds a hover, ``sqrt(m g / (4 kf))`` [rad/s]."""
        return math.sqrt(self.hover_thrust / self.kf)

    @property
    def thrust_max(self) -> float:
        """Largest thrust of one rotor, ``kf omega_max^2`` [N]."""
        return self.kf * self.omega_max**2


def quaternion_to_euler(qw: float, qx: float, qy: float, qz: float) -> tuple[float, float, float]:
    """Roll, pitch, yaw [rad] (intrinsic Z-Y-X, right-hand rule) of a unit quaternion."""
    roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    s = 2.0 * (qw * qy - qz * qx)
    pitch = math.asin(1.0 if s > 1.0 else -1.0 if s < -1.0 else s)
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return roll, pitch, yaw


def _invert(m: list[list[float]]) -> list[list[float]]:
    """Inverse of a small square matrix by Gauss-Jordan elimination with partial pivoting."""
    n = len(m)
    a = [list(row) + [1.0 if i == j else 0.0 for j in range(n)] for i, row in enumerate(m)]
    for col in range(n):
        pivot = max(range(col, n), key=lambda r: abs(a[r][col]))
        if a[pivot][col] == 0.0:
            raise ValueError("singular matrix")
        a[col], a[pivot] = a[pivot], a[col]
        inv_p = 1.0 / a[col][col]
        a[col] = [v * inv_p for v in a[col]]
        for r in range(n):
            if r != col and a[r][col] != 0.0:
                f = a[r][col]
                a[r] = [v - f * pv for v, pv in zip(a[r], a[col], strict=True)]
    return [row[n:] for row in a]


class Quadrotor(Plant):
    r"""Quadrotor rigid body (Crazyflie 2.x by default); see the module for the frames and rotors.

    Equations (world ENU, body FLU, ``R = R(q)``, ``e3 = (0, 0, 1)``)::

        dp/dt = v
        m dv/dt = R (0, 0, T) + R F_drag + F_d - m g e3
        dq/dt = q (x) (0, omega) / 2
        J domega/dt = tau + tau_d - omega x (J omega)
        tau_m dw_i/dt = sat(w_cmd_i) - w_i,      sat = clip to [0, omega_max]

    with ``T``, ``tau`` from the rotor speeds as in the module docstring,
    ``F_drag = -diag(kxy, kxy, kz) (w1 + w2 + w3 + w4) R^T v`` (Förster's rotor-induced drag) and
    ``J = diag(Ixx, Iyy, Izz)``. The rotation ``R(q)`` is computed for ``q / |q|`` so that the
    dynamics are defined (and ``R`` orthogonal) off the unit sphere inside an RK4 step;
    :meth:`post_step` renormalises ``q``. Neglected: the rotors' inertia (gyroscopic and spin-up
    torques), blade flapping, ground effect.

    State (17): ``x, y, z`` [m], ``vx, vy, vz`` [m/s] (world), ``qw, qx, qy, qz``, ``wx, wy, wz``
    [rad/s] (body), ``omega1 .. omega4`` [rad/s] (rotor speeds, each ``>= 0``). With
    ``motor_tau = 0`` the rotors follow their saturated commands at once: the rotor speeds are
    then not states (13 states, as the DC motor drops its current without an inductance), and
    the outputs ``omega1 .. omega4`` are the saturated commands.

    Inputs (4): ``omega1_cmd .. omega4_cmd``, the rotor-speed commands [rad/s] (an ESC's speed
    loop), saturated in the plant to ``[0, omega_max]`` and followed with the lag ``motor_tau``.

    Disturbances (6): ``force_x, force_y, force_z`` [N], a world-frame force at the centre of
    mass (a gust), and ``torque_x, torque_y, torque_z`` [N m] about the body axes.

    Outputs (20): position, velocity, quaternion, ``roll, pitch, yaw`` [rad], body rates (the
    gyro) and the four rotor speeds.

    The ground is at ``z = 0``: after a step that ends below it, the vehicle is put on it with no
    velocity into it, and its legs stick (no sliding, no rotation while pressed on the ground).

    Parameters
    ----------
    params : QuadrotorParams or None
        Physical parameters; ``None`` for the Crazyflie 2.x.
    vibration : GyroVibration or None
        Vibration added to the gyro outputs ``wx``, ``wy``, ``wz`` (rotor-speed-linked lines and
        broadband noise, :mod:`robustpid.plants.vibration`); ``None`` (default): none.
    """

    name = "quadrotor"
    state_names: tuple[str, ...] = (
        "x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "wx", "wy", "wz",
        "omega1", "omega2", "omega3", "omega4",
    )  # fmt: skip
    input_names = ("omega1_cmd", "omega2_cmd", "omega3_cmd", "omega4_cmd")
    disturbance_names = ("force_x", "force_y", "force_z", "torque_x", "torque_y", "torque_z")
    output_names = (
        "x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "roll", "pitch", "yaw",
        "wx", "wy", "wz", "omega1", "omega2", "omega3", "omega4",
    )  # fmt: skip

    def __init__(
        self, params: QuadrotorParams | None = None, vibration: GyroVibration | None = None
    ) -> None:
        self.params = p = QuadrotorParams() if params is None else params
        _check_params(p, QuadrotorParams, "Quadrotor")
        if vibration is not None and not isinstance(vibration, GyroVibration):
            raise TypeError(f"vibration must be a GyroVibration or None, got {vibration!r}")
        self.vibration = vibration
        if vibration is not None:
            vibration.bind(p.hover_rotor_speed, ROTOR_SPIN)
        #: rotors without lag (``motor_tau = 0``): their speeds are the commands, not states
        self.instant_rotors = p.motor_tau == 0.0
        if self.instant_rotors:
            self.state_names = Quadrotor.state_names[:13]
        d = p.arm_xy
        #: rotor positions [m] in the body frame and yaw-torque signs (-spin), M1..M4
        self.rotor_positions = tuple((d * rx, d * ry) for rx, ry in ROTOR_POSITIONS)
        self.yaw_signs = tuple(-float(s) for s in ROTOR_SPIN)
        # coefficients of the fast step
        self._kf_m = p.kf / p.mass
        self._cx = p.kf * d / p.ixx
        self._cy = p.kf * d / p.iyy
        self._cz = p.km / p.izz
        self._ex = (p.iyy - p.izz) / p.ixx
        self._ey = (p.izz - p.ixx) / p.iyy
        self._ez = (p.ixx - p.iyy) / p.izz
        self._dxy = p.drag_xy / p.mass
        self._dz = (p.drag_z - p.drag_xy) / p.mass
        self._lag_h = -1.0
        self._lag = (0.0, 0.0, 0.0, 0.0)
        self._unmix = _invert(self.mixer_matrix())

    # -- helpers a controller needs --------------------------------------------------------

    @property
    def hover_rotor_speed(self) -> float:
        """Rotor speed that holds a hover [rad/s]."""
        return self.params.hover_rotor_speed

    def hover_state(self, height: float = 1.0) -> list[float]:
        """At rest, level, facing east, at ``height`` [m] (>= 0), the rotors at hover speed.

        Parameters
        ----------
        height : float
            Height above the ground [m].
        """
        height = _validate.nonnegative("height", height)
        x = [0.0, 0.0, height, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        if not self.instant_rotors:
            x += [self.hover_rotor_speed] * 4
        return x

    def initial_state(self) -> list[float]:
        """On the ground, level, the rotors stopped."""
        x = self.hover_state(0.0)
        if not self.instant_rotors:
            x[13:17] = [0.0, 0.0, 0.0, 0.0]
        return x

    def hover_input(self) -> list[float]:
        """Rotor-speed commands that hold a hover [rad/s]."""
        return [self.hover_rotor_speed] * 4

    def mixer_matrix(self) -> list[list[float]]:
        """``M`` with ``[T, tau_x, tau_y, tau_z] = M [F1, F2, F3, F4]`` ([N], [N m] from [N])."""
        k = self.params.torque_ratio
        return [
            [1.0, 1.0, 1.0, 1.0],
            [py for _, py in self.rotor_positions],
            [-px for px, _ in self.rotor_positions],
            [k * s for s in self.yaw_signs],
        ]

    def mixer_inverse(self) -> list[list[float]]:
        """``M^-1``: the rotor thrusts ``[F1 .. F4]`` [N] for ``[T, tau_x, tau_y, tau_z]``."""
        return [list(row) for row in self._unmix]

    def mix(self, thrust: float, tau_x: float, tau_y: float, tau_z: float) -> list[float]:
        """Rotor thrusts [N] giving the collective ``thrust`` [N] and body torques [N m].

        Unconstrained (a thrust may come out negative or above the limit: desaturation is the
        controller's business).

        Parameters
        ----------
        thrust : float
            Collective thrust [N].
        tau_x, tau_y, tau_z : float
            Body torques about x, y and z [N m].
        """
        return [r[0] * thrust + r[1] * tau_x + r[2] * tau_y + r[3] * tau_z for r in self._unmix]

    def rotor_speeds_for(self, thrusts: Sequence[float]) -> list[float]:
        """Rotor-speed commands [rad/s] for rotor thrusts [N], clipped to ``[0, omega_max]``.

        Parameters
        ----------
        thrusts : sequence of 4 float
            Thrust of each rotor [N].
        """
        kf, top = self.params.kf, self.params.omega_max
        return [min(math.sqrt(f / kf), top) if f > 0.0 else 0.0 for f in thrusts]

    # -- physics ---------------------------------------------------------------------------

    def rotation(self, x: Sequence[float]) -> list[list[float]]:
        """``R(q / |q|)``: body-to-world rotation matrix of state ``x`` (rows).

        Parameters
        ----------
        x : sequence of float
            The state, in ``state_names`` order.
        """
        qw, qx, qy, qz = x[6], x[7], x[8], x[9]
        s = 2.0 / (qw * qw + qx * qx + qy * qy + qz * qz)
        return [
            [1.0 - s * (qy * qy + qz * qz), s * (qx * qy - qw * qz), s * (qx * qz + qw * qy)],
            [s * (qx * qy + qw * qz), 1.0 - s * (qx * qx + qz * qz), s * (qy * qz - qw * qx)],
            [s * (qx * qz - qw * qy), s * (qy * qz + qw * qx), 1.0 - s * (qx * qx + qy * qy)],
        ]

    def derivatives(
        self, t: float, x: Sequence[float], u: Sequence[float], w: Sequence[float]
    ) -> list[float]:
        """``dx/dt``, written for reading (the fast :meth:`step` is checked against it)."""
        p = self.params
        vel = x[3:6]
        qw, qx, qy, qz = x[6], x[7], x[8], x[9]
        om = x[10:13]
        instant = self.instant_rotors
        top = p.omega_max
        rotors = [min(max(c, 0.0), top) for c in u] if instant else x[13:17]
        # rotors: thrust, torques, lag towards the saturated command
        thrusts = [p.kf * r * r for r in rotors]
        collective = sum(thrusts)
        tau = [
            sum(f * py for f, (_, py) in zip(thrusts, self.rotor_positions, strict=True)),
            sum(-f * px for f, (px, _) in zip(thrusts, self.rotor_positions, strict=True)),
            sum(s * p.km * r * r for s, r in zip(self.yaw_signs, rotors, strict=True)),
        ]
        rotor_dot = (
            []
            if instant
            else [(min(max(c, 0.0), top) - r) / p.motor_tau for c, r in zip(u, rotors, strict=True)]
        )
        # translation: thrust and drag in the body frame, rotated into the world
        rot = self.rotation(x)
        v_body = [sum(rot[i][j] * vel[i] for i in range(3)) for j in range(3)]
        spin = sum(rotors)
        k_drag = (p.drag_xy, p.drag_xy, p.drag_z)
        f_body = [-k_drag[j] * spin * v_body[j] for j in range(3)]
        f_body[2] += collective
        acc = [(sum(rot[i][j] * f_body[j] for j in range(3)) + w[i]) / p.mass for i in range(3)]
        acc[2] -= p.gravity
        # attitude: dq/dt = q (x) (0, omega) / 2
        wx, wy, wz = om
        q_dot = [
            0.5 * (-qx * wx - qy * wy - qz * wz),
            0.5 * (qw * wx + qy * wz - qz * wy),
            0.5 * (qw * wy - qx * wz + qz * wx),
            0.5 * (qw * wz + qx * wy - qy * wx),
        ]
        # Euler's equations: J domega/dt = tau - omega x J omega
        inertia = (p.ixx, p.iyy, p.izz)
        h_body = [inertia[i] * om[i] for i in range(3)]
        gyro = [
            wy * h_body[2] - wz * h_body[1],
            wz * h_body[0] - wx * h_body[2],
            wx * h_body[1] - wy * h_body[0],
        ]
        om_dot = [(tau[i] + w[3 + i] - gyro[i]) / inertia[i] for i in range(3)]
        return [*vel, *acc, *q_dot, *om_dot, *rotor_dot]

    def step(
        self, t: float, x: list[float], u: Sequence[float], w: Sequence[float], h: float
    ) -> None:
        """One RK4 step of ``h`` [s], unrolled on plain floats for speed.

        ``ValueError`` if ``h`` exceeds RK4's stability limit of the rotor lag,
        ``2.785 motor_tau`` (the rotor speeds would grow without bound).

        The same arithmetic as :func:`~robustpid.plants.rk4_step` on :meth:`derivatives`, with
        the linear parts done in closed form: the rotor lag towards a held command has RK4
        stages ``c + (w - c) g_k`` with polynomial ``g_k`` of ``h / tau``; the position, which
        feeds nothing back, is ``p + h v + h^2 (a1 + a2 + a3) / 6``.
        """
        p = self.params
        instant = self.instant_rotors
        if h != self._lag_h and not instant:
            r = h / p.motor_tau
            lag = (
                1.0 - 0.5 * r,
                1.0 - 0.5 * r + 0.25 * r * r,
                1.0 - r + 0.5 * r * r - 0.25 * r * r * r,
                1.0 - r + 0.5 * r * r - r * r * r / 6.0 + r * r * r * r / 24.0,
            )
            if not lag[3] <= 1.0:  # RK4 on the lag is unstable beyond h = 2.785 motor_tau
                raise ValueError(
                    f"the physics step h = {h:g} s is too long for motor_tau = {p.motor_tau:g} s: "
                    "RK4 on the rotor lag is unstable beyond h = 2.78 motor_tau (raise the "
                    "physics rate, or set motor_tau = 0 for rotors without lag)"
                )
            self._lag = lag
            self._lag_h = h
        g2, g3, g4, gf = self._lag
        top = p.omega_max
        c1, c2, c3, c4 = u[0], u[1], u[2], u[3]
        c1 = 0.0 if c1 < 0.0 else top if c1 > top else c1
        c2 = 0.0 if c2 < 0.0 else top if c2 > top else c2
        c3 = 0.0 if c3 < 0.0 else top if c3 > top else c3
        c4 = 0.0 if c4 < 0.0 else top if c4 > top else c4
        if instant:  # no lag: the rotors turn at their commands over the whole step
            (px, py, pz, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz) = x
            o1, o2, o3, o4 = c1, c2, c3, c4
        else:
            (px, py, pz, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz, o1, o2, o3, o4) = x
        e1, e2, e3, e4 = o1 - c1, o2 - c2, o3 - c3, o4 - c4
        inv_m = 1.0 / p.mass
        fx, fy, fz = w[0] * inv_m, w[1] * inv_m, w[2] * inv_m - p.gravity
        tx, ty, tz = w[3] / p.ixx, w[4] / p.iyy, w[5] / p.izz
        kf_m, cx, cy, cz = self._kf_m, self._cx, self._cy, self._cz
        ex, ey, ez = self._ex, self._ey, self._ez
        dxy, dz = self._dxy, self._dz
        half = 0.5 * h

        # stage 1 -------------------------------------------------------------------------
        s1, s2, s3, s4 = o1 * o1, o2 * o2, o3 * o3, o4 * o4
        spin = o1 + o2 + o3 + o4
        sc = 2.0 / (qw * qw + qx * qx + qy * qy + qz * qz)
        bx, by, bz = (
            sc * (qx * qz + qw * qy),
            sc * (qy * qz - qw * qx),
            1.0 - sc * (qx * qx + qy * qy),
        )
        k = kf_m * (s1 + s2 + s3 + s4) - dz * spin * (bx * vx + by * vy + bz * vz)
        d = dxy * spin
        ax1, ay1, az1 = k * bx - d * vx + fx, k * by - d * vy + fy, k * bz - d * vz + fz
        dqw1 = -0.5 * (qx * wx + qy * wy + qz * wz)
        dqx1 = 0.5 * (qw * wx + qy * wz - qz * wy)
        dqy1 = 0.5 * (qw * wy - qx * wz + qz * wx)
        dqz1 = 0.5 * (qw * wz + qx * wy - qy * wx)
        dwx1 = cx * (s3 + s4 - s1 - s2) + tx + ex * wy * wz
        dwy1 = cy * (s2 + s3 - s1 - s4) + ty + ey * wz * wx
        dwz1 = cz * (s2 + s4 - s1 - s3) + tz + ez * wx * wy

        # stage 2 -------------------------------------------------------------------------
        vx2, vy2, vz2 = vx + half * ax1, vy + half * ay1, vz + half * az1
        qw2, qx2, qy2, qz2 = qw + half * dqw1, qx + half * dqx1, qy + half * dqy1, qz + half * dqz1
        wx2, wy2, wz2 = wx + half * dwx1, wy + half * dwy1, wz + half * dwz1
        r1, r2, r3, r4 = c1 + e1 * g2, c2 + e2 * g2, c3 + e3 * g2, c4 + e4 * g2
        s1, s2, s3, s4 = r1 * r1, r2 * r2, r3 * r3, r4 * r4
        spin = r1 + r2 + r3 + r4
        sc = 2.0 / (qw2 * qw2 + qx2 * qx2 + qy2 * qy2 + qz2 * qz2)
        bx = sc * (qx2 * qz2 + qw2 * qy2)
        by = sc * (qy2 * qz2 - qw2 * qx2)
        bz = 1.0 - sc * (qx2 * qx2 + qy2 * qy2)
        k = kf_m * (s1 + s2 + s3 + s4) - dz * spin * (bx * vx2 + by * vy2 + bz * vz2)
        d = dxy * spin
        ax2, ay2, az2 = k * bx - d * vx2 + fx, k * by - d * vy2 + fy, k * bz - d * vz2 + fz
        dqw2 = -0.5 * (qx2 * wx2 + qy2 * wy2 + qz2 * wz2)
        dqx2 = 0.5 * (qw2 * wx2 + qy2 * wz2 - qz2 * wy2)
        dqy2 = 0.5 * (qw2 * wy2 - qx2 * wz2 + qz2 * wx2)
        dqz2 = 0.5 * (qw2 * wz2 + qx2 * wy2 - qy2 * wx2)
        dwx2 = cx * (s3 + s4 - s1 - s2) + tx + ex * wy2 * wz2
        dwy2 = cy * (s2 + s3 - s1 - s4) + ty + ey * wz2 * wx2
        dwz2 = cz * (s2 + s4 - s1 - s3) + tz + ez * wx2 * wy2

        # stage 3 -------------------------------------------------------------------------
        vx3, vy3, vz3 = vx + half * ax2, vy + half * ay2, vz + half * az2
        qw3, qx3, qy3, qz3 = qw + half * dqw2, qx + half * dqx2, qy + half * dqy2, qz + half * dqz2
        wx3, wy3, wz3 = wx + half * dwx2, wy + half * dwy2, wz + half * dwz2
        r1, r2, r3, r4 = c1 + e1 * g3, c2 + e2 * g3, c3 + e3 * g3, c4 + e4 * g3
        s1, s2, s3, s4 = r1 * r1, r2 * r2, r3 * r3, r4 * r4
        spin = r1 + r2 + r3 + r4
        sc = 2.0 / (qw3 * qw3 + qx3 * qx3 + qy3 * qy3 + qz3 * qz3)
        bx = sc * (qx3 * qz3 + qw3 * qy3)
        by = sc * (qy3 * qz3 - qw3 * qx3)
        bz = 1.0 - sc * (qx3 * qx3 + qy3 * qy3)
        k = kf_m * (s1 + s2 + s3 + s4) - dz * spin * (bx * vx3 + by * vy3 + bz * vz3)
        d = dxy * spin
        ax3, ay3, az3 = k * bx - d * vx3 + fx, k * by - d * vy3 + fy, k * bz - d * vz3 + fz
        dqw3 = -0.5 * (qx3 * wx3 + qy3 * wy3 + qz3 * wz3)
        dqx3 = 0.5 * (qw3 * wx3 + qy3 * wz3 - qz3 * wy3)
        dqy3 = 0.5 * (qw3 * wy3 - qx3 * wz3 + qz3 * wx3)
        dqz3 = 0.5 * (qw3 * wz3 + qx3 * wy3 - qy3 * wx3)
        dwx3 = cx * (s3 + s4 - s1 - s2) + tx + ex * wy3 * wz3
        dwy3 = cy * (s2 + s3 - s1 - s4) + ty + ey * wz3 * wx3
        dwz3 = cz * (s2 + s4 - s1 - s3) + tz + ez * wx3 * wy3

        # stage 4 -------------------------------------------------------------------------
        vx4, vy4, vz4 = vx + h * ax3, vy + h * ay3, vz + h * az3
        qw4, qx4, qy4, qz4 = qw + h * dqw3, qx + h * dqx3, qy + h * dqy3, qz + h * dqz3
        wx4, wy4, wz4 = wx + h * dwx3, wy + h * dwy3, wz + h * dwz3
        r1, r2, r3, r4 = c1 + e1 * g4, c2 + e2 * g4, c3 + e3 * g4, c4 + e4 * g4
        s1, s2, s3, s4 = r1 * r1, r2 * r2, r3 * r3, r4 * r4
        spin = r1 + r2 + r3 + r4
        sc = 2.0 / (qw4 * qw4 + qx4 * qx4 + qy4 * qy4 + qz4 * qz4)
        bx = sc * (qx4 * qz4 + qw4 * qy4)
        by = sc * (qy4 * qz4 - qw4 * qx4)
        bz = 1.0 - sc * (qx4 * qx4 + qy4 * qy4)
        k = kf_m * (s1 + s2 + s3 + s4) - dz * spin * (bx * vx4 + by * vy4 + bz * vz4)
        d = dxy * spin
        ax4, ay4, az4 = k * bx - d * vx4 + fx, k * by - d * vy4 + fy, k * bz - d * vz4 + fz
        dqw4 = -0.5 * (qx4 * wx4 + qy4 * wy4 + qz4 * wz4)
        dqx4 = 0.5 * (qw4 * wx4 + qy4 * wz4 - qz4 * wy4)
        dqy4 = 0.5 * (qw4 * wy4 - qx4 * wz4 + qz4 * wx4)
        dqz4 = 0.5 * (qw4 * wz4 + qx4 * wy4 - qy4 * wx4)
        dwx4 = cx * (s3 + s4 - s1 - s2) + tx + ex * wy4 * wz4
        dwy4 = cy * (s2 + s3 - s1 - s4) + ty + ey * wz4 * wx4
        dwz4 = cz * (s2 + s4 - s1 - s3) + tz + ez * wx4 * wy4

        # combine -------------------------------------------------------------------------
        sixth = h / 6.0
        hh = h * sixth
        x[0] = px + h * vx + hh * (ax1 + ax2 + ax3)
        x[1] = py + h * vy + hh * (ay1 + ay2 + ay3)
        x[2] = pz + h * vz + hh * (az1 + az2 + az3)
        x[3] = vx + sixth * (ax1 + 2.0 * (ax2 + ax3) + ax4)
        x[4] = vy + sixth * (ay1 + 2.0 * (ay2 + ay3) + ay4)
        x[5] = vz + sixth * (az1 + 2.0 * (az2 + az3) + az4)
        x[6] = qw + sixth * (dqw1 + 2.0 * (dqw2 + dqw3) + dqw4)
        x[7] = qx + sixth * (dqx1 + 2.0 * (dqx2 + dqx3) + dqx4)
        x[8] = qy + sixth * (dqy1 + 2.0 * (dqy2 + dqy3) + dqy4)
        x[9] = qz + sixth * (dqz1 + 2.0 * (dqz2 + dqz3) + dqz4)
        x[10] = wx + sixth * (dwx1 + 2.0 * (dwx2 + dwx3) + dwx4)
        x[11] = wy + sixth * (dwy1 + 2.0 * (dwy2 + dwy3) + dwy4)
        x[12] = wz + sixth * (dwz1 + 2.0 * (dwz2 + dwz3) + dwz4)
        if instant:
            return
        x[13] = c1 + e1 * gf
        x[14] = c2 + e2 * gf
        x[15] = c3 + e3 * gf
        x[16] = c4 + e4 * gf

    def post_step(self, x: list[float]) -> None:
        """Renormalise the quaternion; the ground at ``z = 0`` (no velocity into it, legs stick)."""
        qw, qx, qy, qz = x[6], x[7], x[8], x[9]
        inv = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        x[6], x[7], x[8], x[9] = qw * inv, qx * inv, qy * inv, qz * inv
        if x[2] < 0.0:
            x[2] = 0.0
            if x[5] < 0.0:
                x[5] = 0.0
            x[3] = x[4] = 0.0
            x[10] = x[11] = x[12] = 0.0

    def outputs(self, t: float, x: Sequence[float], u: Sequence[float]) -> list[float]:
        """Position, velocity, quaternion, roll/pitch/yaw, body rates, rotor speeds."""
        roll, pitch, yaw = quaternion_to_euler(x[6], x[7], x[8], x[9])
        if self.instant_rotors:
            top = self.params.omega_max
            y = [*x[0:10], roll, pitch, yaw, *x[10:13], *(min(max(c, 0.0), top) for c in u)]
        else:
            y = [*x[0:10], roll, pitch, yaw, *x[10:17]]
        if self.vibration is not None:
            vx, vy, vz = self.vibration.sample(t, y[16:20])
            y[13] += vx
            y[14] += vy
            y[15] += vz
        return y

    # -- invariants (for tests and diagnostics) ----------------------------------------------

    def angular_momentum_world(self, x: Sequence[float]) -> list[float]:
        """``R J omega``: the body's angular momentum in the world frame [kg m^2/s].

        Parameters
        ----------
        x : sequence of float
            The state, in ``state_names`` order.
        """
        p = self.params
        hb = (p.ixx * x[10], p.iyy * x[11], p.izz * x[12])
        rot = self.rotation(x)
        return [sum(rot[i][j] * hb[j] for j in range(3)) for i in range(3)]

    def rotational_energy(self, x: Sequence[float]) -> float:
        """``omega . J omega / 2`` [J].

        Parameters
        ----------
        x : sequence of float
            The state, in ``state_names`` order.
        """
        p = self.params
        return 0.5 * (p.ixx * x[10] ** 2 + p.iyy * x[11] ** 2 + p.izz * x[12] ** 2)
