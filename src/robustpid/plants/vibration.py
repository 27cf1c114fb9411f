"""A gyro vibration model: rotor-speed-linked lines with harmonics, plus broadband noise.

What a multirotor's gyro sees on top of the body's motion: each rotor's imbalance (and, at twice
and three times its speed, the blade passing and the frame's response to it) shakes the frame at
the rotor's rotation frequency and its harmonics, and the airflow adds broadband noise. Give a
:class:`GyroVibration` to :class:`robustpid.plants.Quadrotor` (``Quadrotor(vibration=...)``) and
its gyro outputs ``wx``, ``wy``, ``wz`` carry it; the body's dynamics are not affected (the
vibration is structural: a sensor-mount motion, not a rigid-body rotation). Off unless given.

The model, rotor ``i`` at speed ``w_i`` [rad/s] with phase ``phi_i`` (``dphi_i/dt = |w_i|``),
harmonic ``h`` with amplitude ``a_h`` at the reference speed ``w_ref``::

    wx += sum_i sum_h a_h (w_i / w_ref)^2 cos(h phi_i + theta_ih)
    wy += sum_i sum_h a_h (w_i / w_ref)^2 sin(h phi_i + theta_ih) s_i
    wz += sum_i sum_h yaw_share a_h (w_i / w_ref)^2 cos(h phi_i + theta_ih + pi / 4)

(``s_i`` the rotor's spin, ``theta_ih`` fixed random phases from ``seed``): a force rotating with
the rotor, acting above or below the centre of mass, rocks the frame about ``x`` and ``y`` in
quadrature; the imbalance force grows as ``w^2``, and so do the lines. Broadband noise: white,
``noise_rad_s * (mean w / w_ref)^2`` rms on each axis. A line at or above half ``sample_hz``
(the gyro's sample rate) is left out: the gyro's anti-alias filter removes it.

The default amplitudes (per rotor, at hover: 0.1, 0.05 and 0.02 rad/s at 1x, 2x, 3x, i.e. 6, 3
and 1 deg/s; 0.02 rad/s broadband) are the order of magnitude of the unfiltered gyro of a small,
well-built quadrotor (a few to tens of deg/s of vibration in flight logs), not identified on a
particular vehicle.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence

from robustpid import _validate

__all__ = ["GyroVibration"]

_TWO_PI = 2.0 * math.pi


class GyroVibration:
    """Rotor-speed-linked gyro vibration (lines at 1x, 2x, ... the rotor speed) plus noise.

    Parameters
    ----------
    amplitudes_rad_s : sequence of float
        Amplitude of each rotor's line at 1x, 2x, ... its rotation frequency at the reference
        speed [rad/s], each finite and >= 0 (at least one). Default ``(0.1, 0.05, 0.02)``.
    noise_rad_s : float
        Broadband (white) noise at the reference speed [rad/s rms], finite and >= 0.
        Default 0.02.
    yaw_share : float
        The yaw axis's lines relative to roll and pitch, finite and >= 0. Default 0.3.
    sample_hz : float
        The gyro's sample rate [Hz], finite and > 0: lines at or above half of it are left out.
        Default 1000.
    reference_speed : float or None
        The rotor speed at which the amplitudes are given [rad/s], finite and > 0; ``None``: the
        vehicle's hover speed (set by the :class:`~robustpid.plants.Quadrotor`).
    seed : int
        Seed of the lines' phases and of the noise (>= 0).
    """

    def __init__(
        self,
        amplitudes_rad_s: Sequence[float] = (0.1, 0.05, 0.02),
        noise_rad_s: float = 0.02,
        yaw_share: float = 0.3,
        sample_hz: float = 1000.0,
        reference_speed: float | None = None,
        seed: int = 0,
    ) -> None:
        amps = _validate.sequence("amplitudes_rad_s", amplitudes_rad_s)
        if not amps:
            raise ValueError("amplitudes_rad_s must hold at least one amplitude (1x), got ()")
        self.amplitudes_rad_s = tuple(
            _validate.nonnegative(f"amplitudes_rad_s[{j}]", a) for j, a in enumerate(amps)
        )
        self.noise_rad_s = _validate.nonnegative("noise_rad_s", noise_rad_s)
        self.yaw_share = _validate.nonnegative("yaw_share", yaw_share)
        self.sample_hz = _validate.positive("sample_hz", sample_hz)
        self.reference_speed = _validate.optional_positive("reference_speed", reference_speed)
        self.seed = _validate.integer("seed", seed, minimum=0)
        self._spins: tuple[float, ...] = (1.0, -1.0, 1.0, -1.0)
        self.reset()

    def bind(self, reference_speed: float, spins: Sequence[int]) -> None:
        """Set the default reference speed and the rotors' spins (called by the vehicle).

        Parameters
        ----------
        reference_speed : float
            Used when the model was given none (the hover speed) [rad/s].
        spins : sequence of int
            +1 or -1 per rotor.
        """
        if self.reference_speed is None:
            self.reference_speed = _validate.positive("reference_speed", reference_speed)
        self._spins = tuple(float(s) for s in spins)
        self.reset()

    def reset(self) -> None:
        """Back to time 0: the phases and the noise start again from ``seed``."""
        rng = random.Random(self.seed)
        n = len(self._spins)
        self._theta = [[rng.uniform(0.0, _TWO_PI) for _ in self.amplitudes_rad_s] for _ in range(n)]
        self._phi = [0.0] * n
        self._rng = rng
        self._t = 0.0

    def sample(self, t: float, speeds: Sequence[float]) -> tuple[float, float, float]:
        """The vibration on ``(wx, wy, wz)`` at time ``t`` [s], the rotors at ``speeds`` [rad/s].

        The phases advance by ``speed * (t - t_previous)``; a ``t`` earlier than the previous
        call starts a new run (:meth:`reset`).

        Parameters
        ----------
        t : float
            Time [s].
        speeds : sequence of float
            The rotor speeds [rad/s], one per rotor.
        """
        if t < self._t:
            self.reset()
        step = t - self._t
        self._t = t
        ref = self.reference_speed or 1.0
        nyq = math.pi * self.sample_hz  # half the sample rate [rad/s]
        amps = self.amplitudes_rad_s
        yaw = self.yaw_share
        vx = vy = vz = 0.0
        mean_sq = 0.0
        for i, w in enumerate(speeds):
            w = abs(w)
            spin = self._spins[i]
            phi = self._phi[i] + w * step
            self._phi[i] = phi = math.fmod(phi, _TWO_PI)
            scale = (w / ref) ** 2
            mean_sq += scale
            theta = self._theta[i]
            for h, a in enumerate(amps, start=1):
                if a == 0.0 or h * w >= nyq:
                    continue
                arg = h * phi + theta[h - 1]
                amp = a * scale
                vx += amp * math.cos(arg)
                vy += spin * amp * math.sin(arg)
                vz += yaw * amp * math.cos(arg + 0.25 * math.pi)
        if self.noise_rad_s:
            sd = self.noise_rad_s * mean_sq / max(len(speeds), 1)
            gauss = self._rng.gauss
            vx += sd * gauss(0.0, 1.0)
            vy += sd * gauss(0.0, 1.0)
            vz += sd * gauss(0.0, 1.0)
        return vx, vy, vz

    def __repr__(self) -> str:
        return (
            f"GyroVibration(amplitudes_rad_s={self.amplitudes_rad_s!r}, "
            f"noise_rad_s={self.noise_rad_s!r}, yaw_share={self.yaw_share!r}, "
            f"sample_hz={self.sample_hz!r}, seed={self.seed!r})"
        )
