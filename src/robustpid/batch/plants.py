"""Batched plants: N copies of a plant, each with its own parameters, stepped at once.

A batched plant holds its state as one ``(n_states, N)`` array (a row per state, a column per
episode: each row is a contiguous array, so the arithmetic on a state runs over all episodes in
one numpy call). Its RK4 step does, per column, exactly the operations of the scalar plant's
``step`` in the same order, so each column equals the scalar plant stepped with that column's
parameters, bit for bit (``tests/test_batch_sim.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from robustpid.plants import (
    Altitude,
    AltitudeParams,
    CartPole,
    CartPoleParams,
    DCMotor,
    DCMotorParams,
    Pendulum,
    PendulumParams,
)

__all__ = ["BatchAltitude", "BatchCartPole", "BatchDCMotor", "BatchPendulum"]


def _params(name: str, plants: Sequence[object], kind: type) -> list[object]:
    # the parameters of each plant, each a plant of ``kind`` (or its parameter record)
    if isinstance(plants, (str, bytes)) or not isinstance(plants, Sequence) or not plants:
        raise TypeError(f"{name} must be a non-empty sequence of {kind.__name__}, got {plants!r}")
    out = []
    for i, p in enumerate(plants):
        params = getattr(p, "params", p)
        if not isinstance(params, kind):
            raise TypeError(f"{name}[{i}] must be a {kind.__name__} or its plant, got {p!r}")
        out.append(params)
    return out


class BatchPendulum:
    """N pivot pendulums (:class:`robustpid.plants.Pendulum`), one per column.

    Parameters
    ----------
    plants : sequence of Pendulum or PendulumParams
        One per episode; each column of the state is stepped with its plant's parameters.

    Attributes
    ----------
    n : int
        How many pendulums.
    state_names, input_names, disturbance_names, output_names : tuple of str
        As the scalar plant's.
    """

    state_names = Pendulum.state_names
    input_names = Pendulum.input_names
    disturbance_names = Pendulum.disturbance_names
    output_names = Pendulum.output_names

    def __init__(self, plants: Sequence[Pendulum | PendulumParams]) -> None:
        params = _params("plants", plants, PendulumParams)
        self.n = len(params)
        # the scalar plant's constants, computed by the scalar plant (the same floats)
        scalar = [Pendulum(p) for p in params]  # type: ignore[arg-type]
        self._g_over_l = np.array([s.params.gravity / s.params.length for s in scalar])
        self._b_over_i = np.array([s.params.friction / s.params.inertia for s in scalar])
        self._inv_i = np.array([1.0 / s.params.inertia for s in scalar])
        n = self.n
        self._z = [np.empty((3, n)) for _ in range(4)]
        self._acc = np.empty((2, n))
        self._drive, self._s, self._t = np.empty(n), np.empty(n), np.empty(n)
        # the views the step writes through, made once (a slice per ufunc call costs as much
        # as a small ufunc)
        z1, z2, z3, z4 = self._z
        self._z1_om, self._z1_acc, self._z1_d = z1[1], z1[2], z1[1:3]
        self._stages = [
            (z[0:2], z[0], z[1], z[2], prev[1:3]) for z, prev in ((z2, z1), (z3, z2), (z4, z3))
        ]
        self._d2, self._d3, self._d4 = z2[1:3], z3[1:3], z4[1:3]

    def derivatives(self, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        """``[omega, d omega/dt]`` per column, shape ``(2, N)``.

        Parameters
        ----------
        x : numpy.ndarray
            The states, ``(2, N)``.
        u : numpy.ndarray
            The applied torques [N m], ``(1, N)``.
        w : numpy.ndarray
            The disturbance torques [N m], ``(1, N)``.
        """
        theta, omega = x
        acc = self._g_over_l * np.sin(theta) - self._b_over_i * omega + (u[0] + w[0]) * self._inv_i
        return np.stack([omega, acc])

    def step(self, x: np.ndarray, u: np.ndarray, w: np.ndarray | None, h: float) -> None:
        """One RK4 step of ``h`` [s] of every column, in place.

        The operations of :meth:`robustpid.plants.Pendulum.step`, per column.

        Parameters
        ----------
        x : numpy.ndarray
            The states, ``(2, N)``, advanced in place.
        u : numpy.ndarray
            The applied torques [N m], ``(N,)``.
        w : numpy.ndarray or None
            The disturbance torques [N m], ``(N,)``; ``None`` for zero (the scalar plant
            still adds its 0.0, and so does this).
        h : float
            The step [s].
        """
        gl, bi = self._g_over_l, self._b_over_i
        sin, mul, add, sub = np.sin, np.multiply, np.add, np.subtract
        drive, s, t = self._drive, self._s, self._t
        if w is None:
            add(u, 0.0, out=drive)
        else:
            add(u, w, out=drive)
        mul(drive, self._inv_i, out=drive)
        # each stage's (theta, omega, acceleration) in one (3, N) array: its rows 1..2 are the
        # stage's derivative, so a stage's state is one operation on (2, N) rows; the first
        # stage's theta is x's own
        half = 0.5 * h
        # a = gl sin(theta) - bi omega + drive
        om1 = self._z1_om
        om1[:] = x[1]
        mul(gl, sin(x[0], out=s), out=s)
        sub(s, mul(bi, om1, out=t), out=s)
        add(s, drive, out=self._z1_acc)
        for (state, th, om, acc, prev), c in zip(self._stages, (half, half, h), strict=True):
            add(x, mul(c, prev, out=state), out=state)
            mul(gl, sin(th, out=s), out=s)
            sub(s, mul(bi, om, out=t), out=s)
            add(s, drive, out=acc)
        # x + h/6 (d1 + 2 (d2 + d3) + d4), on both rows at once
        acc2 = self._acc
        add(self._d2, self._d3, out=acc2)
        mul(2.0, acc2, out=acc2)
        add(self._z1_d, acc2, out=acc2)
        add(acc2, self._d4, out=acc2)
        add(x, mul(h / 6.0, acc2, out=acc2), out=x)

    def outputs(self, x: np.ndarray) -> np.ndarray:
        """``[theta, omega]`` per column (the state itself).

        Parameters
        ----------
        x : numpy.ndarray
            The states, ``(2, N)``.
        """
        return x


def _col(values: list[float]) -> np.ndarray:
    return np.array(values, dtype=float)


def _rk4(
    deriv: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    x: np.ndarray,
    u: np.ndarray,
    w: np.ndarray,
    h: float,
) -> None:
    # robustpid.plants.base.rk4_step per column: the same operations in the same order
    half = 0.5 * h
    k1 = deriv(x, u, w)
    k2 = deriv(x + half * k1, u, w)
    k3 = deriv(x + half * k2, u, w)
    k4 = deriv(x + h * k3, u, w)
    sixth = h / 6.0
    x += sixth * (k1 + 2.0 * (k2 + k3) + k4)


class BatchCartPole:
    """N cart-poles (:class:`robustpid.plants.CartPole`), one per column.

    Parameters
    ----------
    plants : sequence of CartPole or CartPoleParams
        One per episode.
    """

    state_names = CartPole.state_names
    input_names = CartPole.input_names
    disturbance_names = CartPole.disturbance_names
    output_names = CartPole.output_names

    def __init__(self, plants: Sequence[CartPole | CartPoleParams]) -> None:
        params: list[CartPoleParams] = _params("plants", plants, CartPoleParams)  # type: ignore[assignment]
        self.n = len(params)
        self._total = _col([p.cart_mass + p.pole_mass for p in params])
        self._ml = _col([p.pole_mass * p.half_length for p in params])
        self._pivot = _col([p.pivot_inertia for p in params])
        self._g = _col([p.gravity for p in params])
        self._fric = _col([p.cart_friction for p in params])

    def derivatives(self, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        """``[x_dot, x_ddot, theta_dot, theta_ddot]`` per column, ``(4, N)``.

        Parameters
        ----------
        x : numpy.ndarray
            The states, ``(4, N)``.
        u : numpy.ndarray
            The forces [N], ``(1, N)``.
        w : numpy.ndarray
            The disturbance force [N] and torque [N m], ``(2, N)``.
        """
        _, xd, th, thd = x
        s, c = np.sin(th), np.cos(th)
        ml = self._ml
        f = u[0] + w[0] + ml * s * thd * thd - self._fric * xd
        q = ml * self._g * s + w[1]
        det = self._total * self._pivot - (ml * c) ** 2
        xdd = (self._pivot * f - ml * c * q) / det
        thdd = (self._total * q - ml * c * f) / det
        return np.stack([xd, xdd, thd, thdd])

    def step(self, x: np.ndarray, u: np.ndarray, w: np.ndarray, h: float) -> None:
        """One RK4 step of ``h`` [s], in place: :meth:`robustpid.plants.CartPole.step` per column.

        Parameters
        ----------
        x : numpy.ndarray
            The states, ``(4, N)``.
        u : numpy.ndarray
            The forces [N], ``(1, N)``.
        w : numpy.ndarray
            The disturbance force [N] and torque [N m], ``(2, N)``.
        h : float
            The step [s].
        """
        ml, g, fric = self._ml, self._g, self._fric
        total, pivot = self._total, self._pivot
        force, torque = u[0] + w[0], w[1]

        def acc(xd: np.ndarray, th: np.ndarray, thd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            s, c = np.sin(th), np.cos(th)
            mlc = ml * c
            f = force + ml * s * thd * thd - fric * xd
            q = ml * g * s + torque
            det = total * pivot - mlc * mlc
            return (pivot * f - mlc * q) / det, (total * q - mlc * f) / det

        x0, v0, th0, w0 = x[0].copy(), x[1].copy(), x[2].copy(), x[3].copy()
        half = 0.5 * h
        a1, b1 = acc(v0, th0, w0)
        v2, w2 = v0 + half * a1, w0 + half * b1
        a2, b2 = acc(v2, th0 + half * w0, w2)
        v3, w3 = v0 + half * a2, w0 + half * b2
        a3, b3 = acc(v3, th0 + half * w2, w3)
        v4, w4 = v0 + h * a3, w0 + h * b3
        a4, b4 = acc(v4, th0 + h * w3, w4)
        sixth = h / 6.0
        x[0] = x0 + sixth * (v0 + 2.0 * (v2 + v3) + v4)
        x[1] = v0 + sixth * (a1 + 2.0 * (a2 + a3) + a4)
        x[2] = th0 + sixth * (w0 + 2.0 * (w2 + w3) + w4)
        x[3] = w0 + sixth * (b1 + 2.0 * (b2 + b3) + b4)


class BatchAltitude:
    """N vertical axes (:class:`robustpid.plants.Altitude`), one per column, with the ground.

    Parameters
    ----------
    plants : sequence of Altitude or AltitudeParams
        One per episode.
    """

    state_names = Altitude.state_names
    input_names = Altitude.input_names
    disturbance_names = Altitude.disturbance_names
    output_names = Altitude.output_names

    def __init__(self, plants: Sequence[Altitude | AltitudeParams]) -> None:
        params: list[AltitudeParams] = _params("plants", plants, AltitudeParams)  # type: ignore[assignment]
        self.n = len(params)
        self._drag = _col([p.drag for p in params])
        self._mass = _col([p.mass for p in params])
        self._g = _col([p.gravity for p in params])

    def derivatives(self, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        """``[vz, az]`` per column, ``(2, N)``.

        Parameters
        ----------
        x : numpy.ndarray
            The states, ``(2, N)``.
        u : numpy.ndarray
            The thrusts [N], ``(1, N)``.
        w : numpy.ndarray
            The disturbance forces [N], ``(1, N)``.
        """
        return np.stack([x[1], (u[0] + w[0] - self._drag * x[1]) / self._mass - self._g])

    def step(self, x: np.ndarray, u: np.ndarray, w: np.ndarray, h: float) -> None:
        """One RK4 step of ``h`` [s] (the generic RK4 per column), then the ground, in place.

        Parameters
        ----------
        x : numpy.ndarray
            The states, ``(2, N)``.
        u : numpy.ndarray
            The thrusts [N], ``(1, N)``.
        w : numpy.ndarray
            The disturbance forces [N], ``(1, N)``.
        h : float
            The step [s].
        """
        _rk4(self.derivatives, x, u, w, h)
        self.post_step(x)

    def post_step(self, x: np.ndarray) -> None:
        """The ground: no height below zero, no velocity into it (in place).

        Parameters
        ----------
        x : numpy.ndarray
            The states, ``(2, N)``.
        """
        below = x[0] < 0.0
        x[0][below] = 0.0
        x[1][below & (x[1] < 0.0)] = 0.0


class BatchDCMotor:
    """N geared DC motors (:class:`robustpid.plants.DCMotor`), one per column.

    Parameters
    ----------
    plants : sequence of DCMotor or DCMotorParams
        One per episode; all quasi-static (no inductance) or all with an inductance (the
        state has the same rows for all).
    """

    input_names = DCMotor.input_names
    disturbance_names = DCMotor.disturbance_names
    output_names = DCMotor.output_names

    def __init__(self, plants: Sequence[DCMotor | DCMotorParams]) -> None:
        params: list[DCMotorParams] = _params("plants", plants, DCMotorParams)  # type: ignore[assignment]
        electrical = {p.inductance is not None for p in params}
        if len(electrical) != 1:
            raise ValueError("BatchDCMotor: all motors with an inductance, or none")
        self.electrical = electrical.pop()
        self.state_names = DCMotor(params[0]).state_names
        self.n = len(params)
        self._n = _col([p.gear_ratio for p in params])
        self._k = _col([p.k for p in params])
        self._r = _col([p.resistance for p in params])
        self._l = _col([p.inductance or 1.0 for p in params])
        self._fric = _col([p.friction for p in params])
        self._inv_j = _col([1.0 / p.inertia_at_motor for p in params])
        self._load_scale = _col([1.0 / (p.efficiency * p.gear_ratio) for p in params])

    def derivatives(self, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Angle rate, speed rate (and current rate) per column.

        Parameters
        ----------
        x : numpy.ndarray
            The states, ``(2, N)`` or ``(3, N)`` with an inductance.
        u : numpy.ndarray
            The voltages [V], ``(1, N)``.
        w : numpy.ndarray
            The load torques [N m], ``(1, N)``.
        """
        n = self._n
        wm = x[1] * n
        if self.electrical:
            current = x[2]
            di = (u[0] - self._r * current - self._k * wm) / self._l
        else:
            current = (u[0] - self._k * wm) / self._r
        dwm = (self._k * current - self._fric * wm - w[0] * self._load_scale) * self._inv_j
        rows = [x[1], dwm / n]
        if self.electrical:
            rows.append(di)
        return np.stack(rows)

    def step(self, x: np.ndarray, u: np.ndarray, w: np.ndarray, h: float) -> None:
        """One RK4 step of ``h`` [s] in place: :meth:`robustpid.plants.DCMotor.step` per column.

        Parameters
        ----------
        x : numpy.ndarray
            The states.
        u : numpy.ndarray
            The voltages [V], ``(1, N)``.
        w : numpy.ndarray
            The load torques [N m], ``(1, N)``.
        h : float
            The step [s].
        """
        if self.electrical:
            _rk4(self.derivatives, x, u, w, h)
            return
        n = self._n
        k_over_r = self._k / self._r
        a = -(self._k * k_over_r + self._fric) * self._inv_j
        c = (k_over_r * u[0] - w[0] * self._load_scale) * self._inv_j / n
        th, om = x[0].copy(), x[1].copy()
        half = 0.5 * h
        a1 = a * om + c
        om2 = om + half * a1
        a2 = a * om2 + c
        om3 = om + half * a2
        a3 = a * om3 + c
        om4 = om + h * a3
        a4 = a * om4 + c
        sixth = h / 6.0
        x[0] = th + sixth * (om + 2.0 * (om2 + om3) + om4)
        x[1] = om + sixth * (a1 + 2.0 * (a2 + a3) + a4)

    def outputs(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``[angle, speed, current]`` per column, ``(3, N)``.

        Parameters
        ----------
        x : numpy.ndarray
            The states.
        u : numpy.ndarray
            The voltages [V], ``(1, N)``.
        """
        if self.electrical:
            return np.stack([x[0], x[1], x[2]])
        return np.stack([x[0], x[1], (u[0] - self._k * x[1] * self._n) / self._r])
