"""Batched plants: N copies of a plant, each with its own parameters, stepped at once.

A batched plant holds its state as one ``(n_states, N)`` array (a row per state, a column per
episode: each row is a contiguous array, so the arithmetic on a state runs over all episodes in
one numpy call). Its RK4 step does, per column, exactly the operations of the scalar plant's
``step`` in the same order, so each column equals the scalar plant stepped with that column's
parameters, bit for bit (``tests/test_batch_sim.py``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from robustpid.plants import Pendulum, PendulumParams

__all__ = ["BatchPendulum"]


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
        self._buf = [np.empty(n) for _ in range(10)]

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
        b = self._buf
        sin, mul, add, sub = np.sin, np.multiply, np.add, np.subtract
        drive = b[0]
        if w is None:
            add(u, 0.0, out=drive)
        else:
            add(u, w, out=drive)
        mul(drive, self._inv_i, out=drive)
        th, om = x[0], x[1]
        half = 0.5 * h
        a1, a2, a3, a4, th2, om2, s, t = b[1], b[2], b[3], b[4], b[5], b[6], b[7], b[8]
        # a1 = gl sin(th) - bi om + drive
        mul(gl, sin(th, out=s), out=s)
        sub(s, mul(bi, om, out=t), out=s)
        add(s, drive, out=a1)
        # th2, om2 = th + half om, om + half a1
        add(th, mul(half, om, out=th2), out=th2)
        add(om, mul(half, a1, out=om2), out=om2)
        mul(gl, sin(th2, out=s), out=s)
        sub(s, mul(bi, om2, out=t), out=s)
        add(s, drive, out=a2)
        # th3, om3 = th + half om2, om + half a2 (into th2 after a3 is known: keep om2)
        th3, om3 = b[9], a4
        add(th, mul(half, om2, out=th3), out=th3)
        add(om, mul(half, a2, out=om3), out=om3)
        mul(gl, sin(th3, out=s), out=s)
        sub(s, mul(bi, om3, out=t), out=s)
        add(s, drive, out=a3)
        # the sums om + 2 (om2 + om3) + om4 and a1 + 2 (a2 + a3) + a4 need om2, om3, a2, a3
        vs = th2  # th2 is no longer needed: om + 2 (om2 + om3), without om4 yet
        add(om2, om3, out=vs)
        mul(2.0, vs, out=vs)
        add(om, vs, out=vs)
        # th4, om4 = th + h om3, om + h a3
        th4 = th3
        add(th, mul(h, om3, out=th4), out=th4)
        om4 = om2  # om2 is folded into vs
        add(om, mul(h, a3, out=om4), out=om4)
        mul(gl, sin(th4, out=s), out=s)
        sub(s, mul(bi, om4, out=t), out=s)
        a4 = add(s, drive, out=a4)  # om3 is folded into vs
        sixth = h / 6.0
        add(vs, om4, out=vs)
        add(th, mul(sixth, vs, out=vs), out=th)
        add(a2, a3, out=t)
        mul(2.0, t, out=t)
        add(a1, t, out=t)
        add(t, a4, out=t)
        add(om, mul(sixth, t, out=t), out=om)

    def outputs(self, x: np.ndarray) -> np.ndarray:
        """``[theta, omega]`` per column (the state itself).

        Parameters
        ----------
        x : numpy.ndarray
            The states, ``(2, N)``.
        """
        return x
