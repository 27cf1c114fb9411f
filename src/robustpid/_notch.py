"""The dynamic notch: notches that follow a vibration, from its spectrum or from the motor speed.

Standard library only (part of the core). Exported as :class:`robustpid.filters.DynamicNotch`.

Each stage is a :class:`robustpid.filters.Notch` (the same design, the same state-variable
realisation): moving the centre recomputes its coefficients and keeps its two states. That
realisation is what keeps a moving notch stable: its state update is the Cayley transform of a
dissipative matrix, a contraction of the Euclidean norm of the states for every centre, width and
``dt``; the norm does not depend on them, so no sequence of centres and ``dt`` can pump energy
into the filter (a direct-form biquad whose coefficients change under a stored state has no such
bound). The tests check the contraction and drive the filter with swept centres and jittered ``dt``.
"""

from __future__ import annotations

import cmath
import math

from robustpid import _validate
from robustpid._law import FAULT_DT, FAULT_NONE
from robustpid.filters import FAULT_OVERFLOW, FAULT_SAMPLE, Notch

__all__ = ["FAULT_CENTER", "DynamicNotch"]

#: Fault code of :class:`DynamicNotch`: a ``center_hz`` that was not finite and > 0 (the sample is
#: still filtered, with the centre held).
FAULT_CENTER = "center_hz not finite and > 0"

_TWO_PI = 2.0 * math.pi
_exp = cmath.exp
# A spectral peak is taken when its power is at least this multiple of the mean of the bins
# away from it (13 dB: white noise alone passed it in none of 1200 windows of 21 bins).
_PEAK_RATIO = 20.0


def _cause(dt: float) -> str:
    return FAULT_SAMPLE if dt > 0.0 and not dt - dt else FAULT_DT


class DynamicNotch:
    """A notch (and its harmonics) whose centre follows a moving vibration.

    The centre (the fundamental) comes from one of two sources, chosen per call:

    - **the spectrum of the signal itself** (``apply(sample, dt)``): a bank of DFT bins over
      ``[min_hz, max_hz]``, spaced ``resolution_hz`` apart, accumulates the Hann-windowed signal
      over consecutive windows of ``1 / resolution_hz`` seconds, sample by sample and at the true
      sample times (a changing ``dt`` is exact: each sample is weighted by its ``dt``). At the
      end of each window the strongest bin (when its power is at least 20 times the mean of the
      bins away from it: a peak rather than noise; and not in the band's first or last bin, where
      it may be a line outside the band) is refined between its neighbours (Gaussian
      interpolation on the log power) and becomes the target. Without a clear peak the target
      stays.
    - **the motor speed** (``apply(sample, dt, center_hz=motor_hz)``): the target is the given
      frequency, e.g. the mean rotor speed from the ESC telemetry in revolutions per second. The
      spectrum is not computed in this mode.

    The target is clamped to ``[min_hz, max_hz]``; the centre moves towards it by at most
    ``max_rate_hz_s * dt`` per sample. Stage ``h`` (1 .. ``harmonics``) sits at ``h`` times the
    centre with width ``h * center / q``; a stage whose centre passes the Nyquist frequency of
    the current ``dt`` passes the signal through (see :class:`robustpid.filters.Notch`).

    Parameters
    ----------
    min_hz, max_hz : float
        The range of the centre (the fundamental) [Hz], finite, ``0 < min_hz < max_hz``. In
        spectrum mode it is also the searched band: choose it to hold the fundamental over the
        whole throttle range, below the Nyquist frequency.
    q : float
        Quality factor ``center / bandwidth`` of every stage, finite and > 0.5. Default 3.
    harmonics : int
        Number of stages, at 1, 2, ... times the centre (>= 1). Default 1.
    max_rate_hz_s : float
        The fastest the centre moves [Hz/s], finite and > 0. Default 500.
    resolution_hz : float or None
        Spacing of the spectrum's bins [Hz] (the window is ``1 / resolution_hz`` s long); at most
        a third of ``max_hz - min_hz`` (at least 3 bins). ``None``: the band over 20.
    initial_hz : float or None
        The centre before any target [Hz], in ``[min_hz, max_hz]``; ``None``: the middle of the
        range.

    Attributes
    ----------
    fault_count : int
        Samples refused since construction or the last :meth:`reset`, plus bad ``center_hz``
        values (the sample is then filtered with the target held). A non-finite sample or a
        ``dt`` not finite and > 0 returns the previous output and leaves every state untouched;
        an update that would overflow (inputs near the largest float) returns the previous
        output, the stage that overflowed keeping its state.
    last_fault : str
        The cause of the last fault (:data:`~robustpid.filters.FAULT_NONE` if none):
        :data:`~robustpid.filters.FAULT_SAMPLE`, :data:`~robustpid.filters.FAULT_DT`,
        :data:`~robustpid.filters.FAULT_OVERFLOW` or :data:`~robustpid.filters.FAULT_CENTER`.

    Notes
    -----
    Cost (benchmarks/bench_notch.py): in spectrum mode the bank costs two complex operations per
    bin per sample. The first good sample initialises every stage at steady state (it is
    returned unchanged).

    Examples
    --------
    >>> notch = DynamicNotch(100.0, 400.0, harmonics=2)
    >>> notch.center_hz  # the middle of the range until told otherwise
    250.0
    >>> y = notch.apply(0.0, 0.001, center_hz=300.0)  # from the motor speed
    >>> notch.center_hz  # towards 300 Hz at 500 Hz/s: 0.5 Hz in this 1 ms
    250.5
    """

    __slots__ = (
        "_acc",
        "_bins",
        "_center",
        "_df",
        "_f0",
        "_initial",
        "_max_hz",
        "_min_hz",
        "_n",
        "_out",
        "_peak",
        "_q",
        "_range",
        "_rate",
        "_stages",
        "_target",
        "_tw",
        "_wdf",
        "_wf0",
        "_window_s",
        "fault_count",
        "last_fault",
    )

    def __init__(
        self,
        min_hz: float,
        max_hz: float,
        *,
        q: float = 3.0,
        harmonics: int = 1,
        max_rate_hz_s: float = 500.0,
        resolution_hz: float | None = None,
        initial_hz: float | None = None,
    ) -> None:
        lo = _validate.positive("min_hz", min_hz)
        hi = _validate.positive("max_hz", max_hz)
        if not hi > lo:
            raise ValueError(f"max_hz must be > min_hz = {lo!r}, got {hi!r}")
        q = _validate.finite("q", q)
        if not q > 0.5:
            raise ValueError(
                f"q must be > 0.5 (a wider band reaches 0 Hz and is no notch), got {q!r}"
            )
        n_stages = _validate.integer("harmonics", harmonics, minimum=1)
        self._rate = _validate.positive("max_rate_hz_s", max_rate_hz_s)
        if resolution_hz is None:
            df = (hi - lo) / 20.0
        else:
            df = _validate.positive("resolution_hz", resolution_hz)
            if not df <= (hi - lo) / 3.0:
                raise ValueError(
                    f"resolution_hz must be at most (max_hz - min_hz) / 3 = {(hi - lo) / 3.0!r} "
                    f"(at least 3 bins), got {df!r}"
                )
        if initial_hz is None:
            c0 = 0.5 * (lo + hi)
        else:
            c0 = _validate.finite("initial_hz", initial_hz)
            if not lo <= c0 <= hi:
                raise ValueError(
                    f"initial_hz must be in [min_hz, max_hz] = [{lo!r}, {hi!r}], got {c0!r}"
                )
        self._min_hz, self._max_hz, self._q = lo, hi, q
        self._initial = c0
        self._df = df
        self._window_s = 1.0 / df
        self._f0 = lo
        self._bins = math.floor((hi - lo) / df + 1e-9) + 1
        self._range = range(self._bins)
        self._wdf = -_TWO_PI * df
        self._wf0 = -_TWO_PI * lo
        self._stages = [Notch(h * c0, h * c0 / q) for h in range(1, n_stages + 1)]
        self._acc: list[complex] = [0j] * self._bins
        self._tw = 0.0
        self._n = 0
        self._center = self._target = c0
        self._peak: float | None = None
        self._out = 0.0
        self.fault_count = 0
        self.last_fault = FAULT_NONE

    # -- read-only views ------------------------------------------------------------------

    @property
    def min_hz(self) -> float:
        """The lowest centre [Hz]."""
        return self._min_hz

    @property
    def max_hz(self) -> float:
        """The highest centre [Hz]."""
        return self._max_hz

    @property
    def q(self) -> float:
        """The quality factor of every stage."""
        return self._q

    @property
    def harmonics(self) -> int:
        """The number of stages."""
        return len(self._stages)

    @property
    def max_rate_hz_s(self) -> float:
        """The fastest the centre moves [Hz/s]."""
        return self._rate

    @property
    def resolution_hz(self) -> float:
        """The spacing of the spectrum's bins [Hz]."""
        return self._df

    @property
    def center_hz(self) -> float:
        """The current centre of the first stage (the fundamental) [Hz]."""
        return self._center

    @property
    def centers_hz(self) -> tuple[float, ...]:
        """The current centres of all stages [Hz]: 1, 2, ... times :attr:`center_hz`."""
        return tuple(h * self._center for h in range(1, len(self._stages) + 1))

    @property
    def target_hz(self) -> float:
        """Where the centre is heading [Hz] (the last peak or ``center_hz`` given, clamped)."""
        return self._target

    @property
    def peak_hz(self) -> float | None:
        """The last peak the spectrum found [Hz], before clamping; ``None`` before the first."""
        return self._peak

    @property
    def value(self) -> float:
        """The last output (0.0 before the first sample)."""
        return self._out

    def reset(self) -> None:
        """Forget the history, the spectrum, the fault count; the centre back to its initial."""
        for s in self._stages:
            s.reset()
        self._acc = [0j] * self._bins
        self._tw = 0.0
        self._n = 0
        self._center = self._target = self._initial
        self._peak = None
        self._out = 0.0
        self.fault_count = 0
        self.last_fault = FAULT_NONE
        self._retune(self._initial)

    # -- internals ------------------------------------------------------------------------

    def _retune(self, center: float) -> None:
        # new centres and widths for every stage, their states kept; redesigned at the next dt
        q = self._q
        h = 1.0
        for s in self._stages:
            c = h * center
            s._center_hz = c
            s._bandwidth_hz = c / q
            s._last_dt = -1.0
            h += 1.0

    def _fault(self, reason: str) -> float:
        self.fault_count += 1
        self.last_fault = reason
        return self._out

    def _spectrum(self, sample: float, dt: float) -> None:
        # one sample into the bank: sum of x w(t) exp(-j 2 pi f_k t) dt over the window
        # (the window is 1 / df long: the Hann weight 0.5 - 0.5 cos(2 pi df tw) uses step.real)
        tw = self._tw
        step = _exp(complex(0.0, self._wdf * tw))
        e = sample * (0.5 - 0.5 * step.real) * dt * _exp(complex(0.0, self._wf0 * tw))
        acc = self._acc
        for k in self._range:
            acc[k] += e
            e *= step
        self._n += 1
        tw += dt
        if tw < self._window_s:
            self._tw = tw
            return
        self._peak_from(acc, tw)
        self._acc = [0j] * self._bins
        self._tw = 0.0
        self._n = 0

    def _peak_from(self, acc: list[complex], span: float) -> None:
        # the strongest bin below the window's Nyquist frequency, refined between its neighbours
        nyquist = 0.5 * self._n / span
        top = min(self._bins, int((nyquist - self._f0) / self._df))
        if top < 3:
            return
        power = [(a.real * a.real + a.imag * a.imag) for a in acc[:top]]
        k = max(range(top), key=power.__getitem__)
        if not 0 < k < top - 1:
            return  # at the band's edge: a line outside the band, or noise
        # the floor: the mean of the bins away from the peak (its main lobe left out)
        lobe = power[max(k - 2, 0) : k + 3]
        rest = top - len(lobe)
        floor = (sum(power) - sum(lobe)) / rest if rest > 0 else sum(power) / top
        if not power[k] > _PEAK_RATIO * floor:
            return
        offset = 0.0
        left, mid, right = power[k - 1], power[k], power[k + 1]
        if left > 0.0 and right > 0.0:
            # Gaussian interpolation on the log of the power
            la, lb, lc = math.log(left), math.log(mid), math.log(right)
            den = la - 2.0 * lb + lc
            if den < 0.0:
                offset = max(-0.5, min(0.5, 0.5 * (la - lc) / den))
        peak = self._f0 + (k + offset) * self._df
        self._peak = peak
        self._target = min(max(peak, self._min_hz), self._max_hz)

    # -- the filter -----------------------------------------------------------------------

    def apply(self, sample: float, dt: float, *, center_hz: float | None = None) -> float:
        """Filter one sample, moving the centre towards its target.

        Parameters
        ----------
        sample : float
            The new input (e.g. one gyro axis [rad/s]).
        dt : float
            Time since the previous sample [s]. A ``dt`` that is not finite and > 0, a sample
            that is not finite, or one whose update would overflow, returns the previous output,
            keeps the state and counts a fault.
        center_hz : float or None
            The target centre from the motor speed [Hz] (clamped to ``[min_hz, max_hz]``);
            ``None``: from the spectrum of the samples. A value that is not finite and > 0 keeps
            the previous target and counts a fault (:data:`~robustpid.filters.FAULT_CENTER`); the
            sample is filtered.

        Returns
        -------
        float
            The filtered value.
        """
        if dt.__class__ is not float or sample.__class__ is not float:
            sample, dt = _validate.real("sample", sample), _validate.real("dt", dt)
        if not (dt > 0.0) or dt - dt or sample - sample:
            return self._fault(_cause(dt))
        if center_hz is None:
            self._spectrum(sample, dt)
        else:
            if center_hz.__class__ is not float:
                center_hz = _validate.real("center_hz", center_hz)
            if center_hz > 0.0 and not center_hz - center_hz:
                self._target = min(max(center_hz, self._min_hz), self._max_hz)
            else:
                self.fault_count += 1
                self.last_fault = FAULT_CENTER
        center = self._center
        target = self._target
        if target != center:
            step = self._rate * dt
            if target > center + step:
                center += step
            elif target < center - step:
                center -= step
            else:
                center = target
            self._center = center
            self._retune(center)
        out = sample
        for s in self._stages:
            out = s.apply(out, dt)
            if s.fault_count:
                s.fault_count = 0
                return self._fault(FAULT_OVERFLOW)
        self._out = out
        return out

    def __repr__(self) -> str:
        return (
            f"DynamicNotch(min_hz={self._min_hz!r}, max_hz={self._max_hz!r}, q={self._q!r}, "
            f"harmonics={len(self._stages)!r}, max_rate_hz_s={self._rate!r})"
        )
