"""A linear plant from a transfer function: the rational part of a model, in canonical form.

The tuning experiments close their loops on it (:func:`robustpid.tuning.loops.model_loop` puts
the model's dead time in the sensor's latency). Plain floats, standard library only.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

from robustpid.plants.base import Plant

__all__ = ["LinearPlant"]


class _Rational(Protocol):
    # what LinearPlant reads of a model: its polynomials, highest power first
    @property
    def num(self) -> Sequence[float]: ...

    @property
    def den(self) -> Sequence[float]: ...


class LinearPlant(Plant):
    """The rational part of a transfer function as a plant (controllable canonical form).

    Input ``u``, disturbance ``load`` (added to the input), output ``y``. A dead time is not
    in the plant: :func:`robustpid.tuning.loops.model_loop` puts it in the sensor's latency.

    Parameters
    ----------
    model : Model
        The transfer function ``num(s) / den(s)``: any object with the coefficient sequences
        ``num`` and ``den`` (highest power first), such as a :class:`robustpid.tuning.Model`;
        its numerator's degree at most its denominator's, which is > 0, and ``den[0] != 0``.

    Raises
    ------
    ValueError
        For a static model (``den`` of degree 0): it has no state.
    """

    name = "linear"
    input_names = ("u",)
    disturbance_names = ("load",)
    output_names = ("y",)

    def __init__(self, model: _Rational) -> None:
        den = [float(c) for c in model.den]
        num = [float(c) for c in model.num]
        a0 = den[0]
        den, num = [c / a0 for c in den], [c / a0 for c in num]
        n = len(den) - 1
        if n == 0:
            raise ValueError("a static model has no state")
        num = [0.0] * (n + 1 - len(num)) + num
        self._d = num[0]
        # y = sum c_i x_i + d u with x1' = -a1 x1 - ... - an xn + u, x_{i+1}' = x_i
        self._a = [-c for c in den[1:]]
        self._c = [num[i + 1] - num[0] * den[i + 1] for i in range(n)]
        self._n = n
        self.state_names = tuple(f"x{i + 1}" for i in range(n))

    def derivatives(
        self, t: float, x: Sequence[float], u: Sequence[float], w: Sequence[float]
    ) -> list[float]:
        """The canonical form's derivatives.

        Parameters
        ----------
        t : float
            Time [s] (unused: the plant is time-invariant).
        x : sequence of float
            State.
        u : sequence of float
            ``[u]``.
        w : sequence of float
            ``[load]``, added to the input.
        """
        first = u[0] + w[0]
        for ai, xi in zip(self._a, x, strict=True):
            first += ai * xi
        return [first, *x[:-1]]

    def outputs(self, t: float, x: Sequence[float], u: Sequence[float]) -> list[float]:
        """``[y]``.

        Parameters
        ----------
        t : float
            Time [s] (unused).
        x : sequence of float
            State.
        u : sequence of float
            ``[u]``.
        """
        y = self._d * u[0]
        for ci, xi in zip(self._c, x, strict=True):
            y += ci * xi
        return [y]
