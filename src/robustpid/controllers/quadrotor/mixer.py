"""The mixer: X-frame allocation with PX4's sequential desaturation, rotor speeds out.

It runs at 1 kHz in :class:`~robustpid.controllers.QuadrotorCascade`, after the rate level, and
reports per axis what it could not deliver. Standard library only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from robustpid._law import FAULT_NONE
from robustpid._validate import flag, nonnegative
from robustpid.controllers.quadrotor._common import (
    _EPS,
    _NO_SATURATION,
    FAULT_INPUT,
    Quat,
    _params,
)
from robustpid.plants.quadrotor import ROTOR_POSITIONS, ROTOR_SPIN, QuadrotorParams

__all__ = ["Mixer", "MixerStatus"]


class MixerStatus(NamedTuple):
    """What :class:`Mixer` allocated last.

    Attributes
    ----------
    rotor_thrusts : (float, float, float, float)
        M1..M4 [N], within ``[0, thrust_max]``.
    rotor_speeds : (float, float, float, float)
        The speed commands [rad/s].
    demanded, achieved : (float, float, float, float)
        ``(T [N], tau_x, tau_y, tau_z [N m])`` asked for and delivered.
    saturation : (int, int, int, int)
        Per axis (collective, roll, pitch, yaw): +1 if less than demanded was delivered,
        -1 if more, 0 if all of it.
    """

    rotor_thrusts: tuple[float, ...]
    rotor_speeds: tuple[float, ...]
    demanded: Quat
    achieved: Quat
    saturation: tuple[int, int, int, int]


def _desaturate(u: list[float], v: Sequence[float], lo: float, hi: float, up: bool) -> None:
    # Shift u along v so that the rotors come back inside [lo, hi], PX4's compromise: the
    # largest shift either way is summed (both ways at once centres the spread), applied, then
    # half of the remaining one again (centring between the bounds). up=False: never along +v.
    for half in (1.0, 0.5):
        k_lo = k_hi = 0.0
        for ui, vi in zip(u, v, strict=True):
            if vi > _EPS or vi < -_EPS:
                if ui < lo:
                    k = (lo - ui) / vi
                elif ui > hi:
                    k = (hi - ui) / vi
                else:
                    continue
                if k < k_lo:
                    k_lo = k
                elif k > k_hi:
                    k_hi = k
        k = k_lo + k_hi
        if not up and k > 0.0:
            k = 0.0
        if k:
            k *= half
            for i in range(4):
                u[i] += k * v[i]


class Mixer:
    r"""X-frame allocation with PX4's sequential desaturation.

    Rotor thrusts ``F = M^-1 (T, tau_x, tau_y, tau_z)`` (:meth:`Quadrotor.mixer_matrix`'s
    allocation, rebuilt here from the rotor layout); when a rotor leaves ``[0, thrust_max]``:

    1. roll, pitch and collective only; shift the collective (down, or also up with
       ``airmode``) to fit, so roll and pitch are kept before the collective;
    2. if they still do not fit, shrink roll, then pitch;
    3. add yaw, desaturated along its own column against a ceiling raised by
       ``yaw_margin`` of the range (some yaw authority remains at full thrust): yaw is the
       first axis given up;
    4. the collective is shifted down once more for the real ceiling;
    5. if a rotor is still outside the range, the yaw demand is scaled down alone until all fit
       (so roll, pitch and collective keep what steps 1-2 gave them).

    Rotor speeds are ``sqrt(F / kf)``. :attr:`status` tells per axis and direction what was
    not delivered, for the rate loop's anti-windup.

    Parameters
    ----------
    params : QuadrotorParams or None
        The vehicle (Crazyflie 2.x by default); its mass, gravity, inertias, arm, ``kf``,
        ``torque_ratio`` (which gives the yaw authority) and ``omega_max`` must be finite and
        > 0, its ``motor_tau`` finite and >= 0.
    airmode : bool
        Allow raising the collective to keep roll/pitch authority near zero thrust (PX4's
        "airmode roll/pitch"). Default ``True``: a take-off from stopped rotors and the tilt
        recovery need the torque more than the collective.
    yaw_margin : float
        Share of the rotor range by which the ceiling is raised while fitting yaw (PX4: 0.15),
        in ``[0, 1]``.

    Attributes
    ----------
    fault_count : int
        Updates with a non-finite demand: each returned the previous rotor speeds (one bad
        sample must not cut the motors) and changed nothing.
    last_fault : str
        The cause of the last one (``""`` if none).
    """

    def __init__(
        self,
        params: QuadrotorParams | None = None,
        *,
        airmode: bool = True,
        yaw_margin: float = 0.15,
    ) -> None:
        p = _params(params)
        self.params = p
        self.airmode = flag("airmode", airmode)
        margin = nonnegative("yaw_margin", yaw_margin)
        if margin > 1.0:
            raise ValueError(f"yaw_margin must be in [0, 1], got {margin!r}")
        self.yaw_margin = margin
        self.thrust_max = p.thrust_max  # [N] per rotor
        d, k = p.arm_xy, p.torque_ratio
        # F_i = T/4 + tau_x y_i/(4 d^2) - tau_y x_i/(4 d^2) - tau_z spin_i/(4 k): the rows of M
        # are orthogonal with entries +-1 times d (or k), so M^-1 is M^T scaled per row
        self.columns = (
            (0.25, 0.25, 0.25, 0.25),
            tuple(ry / (4.0 * d) for _, ry in ROTOR_POSITIONS),
            tuple(-rx / (4.0 * d) for rx, _ in ROTOR_POSITIONS),
            tuple(-s / (4.0 * k) for s in ROTOR_SPIN),
        )
        #: [T, tau_x, tau_y, tau_z] per unit rotor thrust, M1..M4
        self.effectiveness = (
            (1.0, 1.0, 1.0, 1.0),
            tuple(d * ry for _, ry in ROTOR_POSITIONS),
            tuple(-d * rx for rx, _ in ROTOR_POSITIONS),
            tuple(-k * float(s) for s in ROTOR_SPIN),
        )
        self._torque_columns = self.columns[1:]
        self._inv_kf = 1.0 / p.kf
        self._w_max = p.omega_max
        self.reset()

    def reset(self) -> None:
        """Zero outputs, no saturation."""
        z4 = (0.0, 0.0, 0.0, 0.0)
        self._f: list[float] = [0.0] * 4
        self._w: list[float] = [0.0] * 4
        self._demand: Quat = z4
        self._sat = _NO_SATURATION
        self._fitted = True
        self.fault_count = 0
        self.last_fault = FAULT_NONE

    def allocate(self, thrust: float, tau_x: float, tau_y: float, tau_z: float) -> list[float]:
        """Rotor thrusts [N] for the collective [N] and torques [N m], desaturated.

        Parameters
        ----------
        thrust : float
            Collective thrust [N].
        tau_x, tau_y, tau_z : float
            Body torques about x, y and z [N m].
        """
        t = 0.25 * thrust
        (x1, x2, x3, x4), (y1, y2, y3, y4), (z1, z2, z3, z4) = self._torque_columns
        f1 = t + x1 * tau_x + y1 * tau_y + z1 * tau_z
        f2 = t + x2 * tau_x + y2 * tau_y + z2 * tau_z
        f3 = t + x3 * tau_x + y3 * tau_y + z3 * tau_z
        f4 = t + x4 * tau_x + y4 * tau_y + z4 * tau_z
        hi = self.thrust_max
        if (
            0.0 <= f1 <= hi and 0.0 <= f2 <= hi and 0.0 <= f3 <= hi and 0.0 <= f4 <= hi
        ):  # the common case: everything fits
            self._fitted = True
            return [f1, f2, f3, f4]
        c_t, c_x, c_y, c_z = self.columns
        self._fitted = False
        # 1-2: roll, pitch and collective; the collective gives way, then roll, then pitch
        u = [c_t[i] * thrust + c_x[i] * tau_x + c_y[i] * tau_y for i in range(4)]
        _desaturate(u, c_t, 0.0, hi, self.airmode)
        _desaturate(u, c_x, 0.0, hi, True)
        _desaturate(u, c_y, 0.0, hi, True)
        # 3: yaw, against a ceiling raised by the margin; 4: the collective for the real one
        base = list(u)
        for i in range(4):
            u[i] += c_z[i] * tau_z
        _desaturate(u, c_z, 0.0, hi * (1.0 + self.yaw_margin), True)
        _desaturate(u, c_t, 0.0, hi, False)
        if all(0.0 <= f <= hi for f in u):
            return u
        # 5: what still does not fit comes out of yaw alone: the largest share s of the yaw
        # demand that fits on top of roll, pitch and collective (which fit by steps 1-2)
        share = 1.0
        for i in range(4):
            y = c_z[i] * tau_z
            if y > _EPS:
                share = min(share, (hi - base[i]) / y)
            elif y < -_EPS:
                share = min(share, -base[i] / y)
        share = max(share, 0.0)
        u = [base[i] + share * c_z[i] * tau_z for i in range(4)]
        return [0.0 if f < 0.0 else hi if f > hi else f for f in u]

    def update(self, thrust: float, tau_x: float, tau_y: float, tau_z: float) -> list[float]:
        """Rotor-speed commands [rad/s] M1..M4 for the collective [N] and torques [N m].

        A non-finite demand returns the previous commands, changes nothing and is counted in
        :attr:`fault_count`.

        Parameters
        ----------
        thrust : float
            Collective thrust [N].
        tau_x, tau_y, tau_z : float
            Body torques about x, y and z [N m].
        """
        check = thrust + tau_x + tau_y + tau_z
        if check - check:  # NaN for any NaN or infinity among them
            self.fault_count += 1
            self.last_fault = FAULT_INPUT
            return list(self._w)
        f = self.allocate(thrust, tau_x, tau_y, tau_z)
        inv_kf, top, sqrt = self._inv_kf, self._w_max, math.sqrt
        w = [sqrt(fi * inv_kf) if fi > 0.0 else 0.0 for fi in f]
        if w[0] > top or w[1] > top or w[2] > top or w[3] > top:  # rounding at the ceiling
            w = [wi if wi < top else top for wi in w]
        self._f = f
        self._w = w
        self._demand = (thrust, tau_x, tau_y, tau_z)
        self._sat = _NO_SATURATION if self._fitted else self._saturation(f)
        return w

    def _saturation(self, f: Sequence[float]) -> tuple[int, int, int, int]:
        out = [0, 0, 0, 0]
        eff = self.effectiveness
        tol = (1e-6, 1e-8, 1e-8, 1e-9)  # [N], [N m]
        for j in range(4):
            e = eff[j]
            got = e[0] * f[0] + e[1] * f[1] + e[2] * f[2] + e[3] * f[3]
            miss = self._demand[j] - got
            out[j] = 1 if miss > tol[j] else -1 if miss < -tol[j] else 0
        return (out[0], out[1], out[2], out[3])

    def achieved(self) -> Quat:
        """``(T [N], tau_x, tau_y, tau_z [N m])`` of the last allocation."""
        f = self._f
        r = [sum(e[i] * f[i] for i in range(4)) for e in self.effectiveness]
        return (r[0], r[1], r[2], r[3])

    @property
    def rotor_speeds(self) -> tuple[float, ...]:
        """The last rotor-speed commands M1..M4 [rad/s] (read-only, a copy)."""
        return tuple(self._w)

    @property
    def saturation(self) -> tuple[int, int, int, int]:
        """Per axis (collective, roll, pitch, yaw) of the last allocation: +1, -1 or 0."""
        return self._sat

    @property
    def status(self) -> MixerStatus:
        """The last allocation (see :class:`MixerStatus`)."""
        return MixerStatus(tuple(self._f), tuple(self._w), self._demand, self.achieved(), self._sat)
