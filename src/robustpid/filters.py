"""Small reusable signal parts: a dt-aware low-pass, a slew-rate limiter and a notch.

Every part takes ``dt`` (seconds) as an argument of ``apply`` and reads no clock, so the same
object gives the same answer in a simulation and on hardware, and its cutoff stays where it was
designed when the loop rate changes or jitters.

**Bad samples.** Like the PID, every part treats a sample that is not finite, a ``dt`` that is not
finite and > 0, or a sample whose update would overflow, as a fault: ``apply`` returns the
previous output, leaves the state untouched, increments ``fault_count`` and names the cause in
``last_fault`` (one of :data:`FAULT_SAMPLE`, :data:`FAULT_DT`, :data:`FAULT_OVERFLOW`). A part
never returns a non-finite value, and for a finite input its output stays bounded by a fixed
multiple of the largest input whatever the sequence of ``dt`` (1 for :class:`LowPass` and
:class:`SlewLimiter`; see :class:`Notch` for the notch's range of ``dt``).

**Porting a filter given as a time constant or a fixed alpha.** :func:`cutoff_from_time_constant`,
:func:`cutoff_from_alpha` and :func:`cutoff_from_euler_time_constant` convert the usual ways of
giving a first-order low-pass into the cutoff in Hz that these parts (and
``PID(derivative_cutoff_hz=...)``) take.
"""

from __future__ import annotations

import math

from robustpid import _validate
from robustpid._law import FAULT_DT, FAULT_NONE

__all__ = [
    "FAULT_CENTER",
    "FAULT_DT",
    "FAULT_NONE",
    "FAULT_OVERFLOW",
    "FAULT_SAMPLE",
    "AttitudeComplementaryFilter",
    "ComplementaryFilter",
    "DynamicNotch",
    "LowPass",
    "Notch",
    "RateEstimator",
    "SlewLimiter",
    "cutoff_from_alpha",
    "cutoff_from_euler_time_constant",
    "cutoff_from_time_constant",
    "lowpass_alpha",
    "wrap_angle",
]

#: Fault code: the sample (or target) was NaN or infinite.
FAULT_SAMPLE = "non-finite sample"
#: Fault code: the update would have overflowed to a non-finite state or output.
FAULT_OVERFLOW = "output not finite"

_TWO_PI = 2.0 * math.pi
_NAN = math.nan

_positive = _validate.positive
_finite = _validate.finite


def _cause(dt: float) -> str:
    # the fault code of a refused (sample, dt): the dt if it is bad, else the sample
    return FAULT_SAMPLE if dt > 0.0 and not dt - dt else FAULT_DT


def wrap_angle(angle: float) -> float:
    """Wrap an angle difference into ``(-pi, pi]`` [rad].

    Pass it as ``PID(error_map=wrap_angle)`` for a heading loop: the error takes the short way
    round, and the derivative on measurement sees the wrapped change of the measurement, so a
    heading that crosses +-pi makes no spike.

    Parameters
    ----------
    angle : float
        Any angle or angle difference [rad].

    Returns
    -------
    float
        The same direction expressed in ``(-pi, pi]`` [rad]; NaN for an infinite or NaN
        ``angle`` (an infinite angle has no direction). It never raises for a float, so a caller
        such as the PID can count a non-finite result as a fault.
    """
    try:
        wrapped = math.remainder(angle, _TWO_PI)
    except ValueError:  # remainder(+-inf, 2 pi): "math domain error"
        return _NAN
    if wrapped == -math.pi:
        return math.pi
    return wrapped


def lowpass_alpha(cutoff_hz: float, dt: float) -> float:
    """Return the smoothing factor of an exact first-order low-pass over one step.

    The continuous filter ``tau * dy/dt = x - y`` with ``tau = 1 / (2 pi cutoff_hz)`` is
    discretised by holding the input over the step, which gives
    ``alpha = 1 - exp(-dt / tau)`` and ``y += alpha * (x - y)``. The pole of the discrete filter is
    the exact image of the continuous pole for every ``dt``, so the cutoff does not move when the
    sample rate changes or jitters (a fixed alpha, by contrast, ties the cutoff to the loop rate).

    Parameters
    ----------
    cutoff_hz : float
        The -3 dB frequency of the continuous filter [Hz], finite and > 0.
    dt : float
        Step length [s], finite and >= 0.

    Returns
    -------
    float
        ``alpha`` in ``[0, 1]`` (1.0 only where ``exp(-dt / tau)`` underflows).

    See Also
    --------
    cutoff_from_alpha : the inverse, for a filter given as a fixed alpha at a known ``dt``.
    """
    cutoff_hz = _positive("cutoff_hz", cutoff_hz)
    dt = _validate.nonnegative("dt", dt)
    return -math.expm1(-_TWO_PI * cutoff_hz * dt)


def cutoff_from_time_constant(tau_s: float) -> float:
    """Return the cutoff [Hz] of a first-order low-pass with time constant ``tau_s``.

    ``cutoff_hz = 1 / (2 pi tau_s)``: the filter ``tau * dy/dt = x - y``. With this cutoff,
    :class:`LowPass` (and the PID's derivative filter) apply ``alpha = 1 - exp(-dt / tau_s)`` at
    every step, the exact response of that filter. A filter ported from code that applied the
    textbook ``alpha = dt / (tau_s + dt)`` smoothed more (0.333 against 0.393 at ``dt = 0.01``,
    ``tau_s = 0.02``); use :func:`cutoff_from_euler_time_constant` to keep its response at that
    ``dt``.

    Parameters
    ----------
    tau_s : float
        The time constant [s], finite and > 0.

    Returns
    -------
    float
        The -3 dB frequency [Hz].

    Examples
    --------
    >>> round(cutoff_from_time_constant(0.02), 4)
    7.9577
    """
    tau_s = _positive("tau_s", tau_s)
    cutoff = 1.0 / (_TWO_PI * tau_s)
    if not math.isfinite(cutoff):
        raise ValueError(f"tau_s is too small (the cutoff overflows), got {tau_s!r}")
    return cutoff


def cutoff_from_alpha(alpha: float, dt: float) -> float:
    """Return the cutoff [Hz] whose exact smoothing factor at ``dt`` equals ``alpha``.

    The inverse of :func:`lowpass_alpha`: ``cutoff_hz = -ln(1 - alpha) / (2 pi dt)``, so that
    ``lowpass_alpha(cutoff_from_alpha(alpha, dt), dt) == alpha`` (to rounding). Use it to port an
    exponential moving average ``y += alpha * (x - y)`` run at a fixed ``dt``: at that ``dt`` the
    filter is the same, and it keeps its cutoff in Hz when the rate changes or jitters.

    Parameters
    ----------
    alpha : float
        The weight of the new sample, in ``(0, 1)`` (1 would be no filter at all).
    dt : float
        The step at which that alpha was used [s], finite and > 0.

    Returns
    -------
    float
        The -3 dB frequency [Hz].

    Examples
    --------
    >>> round(cutoff_from_alpha(1.0 / 3.0, 0.01), 4)
    6.4532
    """
    alpha = _finite("alpha", alpha)
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha!r}")
    dt = _positive("dt", dt)
    cutoff = -math.log1p(-alpha) / (_TWO_PI * dt)
    if not math.isfinite(cutoff):
        raise ValueError(f"dt is too small for this alpha (the cutoff overflows), got {dt!r}")
    return cutoff


def cutoff_from_euler_time_constant(tau_s: float, dt: float) -> float:
    """Return the cutoff [Hz] that reproduces the textbook ``alpha = dt / (tau_s + dt)`` at ``dt``.

    The textbook discrete low-pass (the backward-Euler step of ``tau * dy/dt = x - y``, the
    "RC filter" ``y += dt / (RC + dt) * (x - y)``) smooths more than the exact
    ``1 - exp(-dt / tau_s)`` that :class:`LowPass` applies, the more so the larger ``dt / tau_s``.
    This returns ``ln(1 + dt / tau_s) / (2 pi dt)``: the cutoff whose exact alpha at ``dt`` is
    the textbook one, i.e. ``cutoff_from_alpha(dt / (tau_s + dt), dt)``.

    Parameters
    ----------
    tau_s : float
        The time constant the textbook filter was given [s], finite and > 0.
    dt : float
        The step at which it ran [s], finite and > 0.

    Returns
    -------
    float
        The -3 dB frequency [Hz] (below ``cutoff_from_time_constant(tau_s)``).

    Examples
    --------
    >>> round(cutoff_from_euler_time_constant(0.02, 0.01), 4)
    6.4532
    """
    tau_s = _positive("tau_s", tau_s)
    dt = _positive("dt", dt)
    cutoff = math.log1p(dt / tau_s) / (_TWO_PI * dt)
    if not math.isfinite(cutoff) or not cutoff > 0.0:
        raise ValueError(
            f"tau_s and dt are too far apart for a cutoff in floating point, got {tau_s!r}, {dt!r}"
        )
    return cutoff


class LowPass:
    """First-order low-pass filter with its cutoff in Hz, exact for any (varying) ``dt``.

    Parameters
    ----------
    cutoff_hz : float
        The -3 dB frequency [Hz], finite and > 0.
    initial : float or None, optional
        Starting output. ``None`` (default) starts the filter at its first good sample, with no
        start-up transient.

    Attributes
    ----------
    fault_count : int
        Samples refused since construction or the last :meth:`reset`.
    last_fault : str
        The cause of the last refused sample (:data:`FAULT_NONE` if none).

    Notes
    -----
    Each step is a convex combination of the last output and the sample, so the output never
    leaves the range of the samples (and the initial value): it cannot overflow, even for inputs
    near the largest float. A non-finite sample or a ``dt`` that is not finite and > 0 is a fault
    (see the module notes); a faulty first sample leaves the filter waiting for its first good one.

    Examples
    --------
    >>> lp = LowPass(cutoff_hz=20.0)
    >>> lp.apply(1.0, dt=0.001)  # the first sample initialises the output
    1.0
    """

    __slots__ = (
        "_alpha",
        "_cutoff_hz",
        "_initialized",
        "_last_dt",
        "_omega",
        "_value",
        "fault_count",
        "last_fault",
    )

    def __init__(self, cutoff_hz: float, initial: float | None = None) -> None:
        self._cutoff_hz = _positive("cutoff_hz", cutoff_hz)
        self._omega = _TWO_PI * self._cutoff_hz
        self._last_dt = -1.0
        self._alpha = 0.0
        self._value = 0.0
        self._initialized = False
        self.fault_count = 0
        self.last_fault = FAULT_NONE
        self.reset(None if initial is None else _finite("initial", initial))

    @property
    def cutoff_hz(self) -> float:
        """The -3 dB frequency [Hz], finite and > 0; may be changed at any time."""
        return self._cutoff_hz

    @cutoff_hz.setter
    def cutoff_hz(self, value: float) -> None:
        self._cutoff_hz = _positive("cutoff_hz", value)
        self._omega = _TWO_PI * self._cutoff_hz
        self._last_dt = -1.0

    @property
    def value(self) -> float:
        """The last output (0.0 before the first sample when no initial value was given)."""
        return self._value

    def reset(self, value: float | None = None) -> None:
        """Forget the history and the fault count.

        The next good sample initialises the output unless ``value`` (finite) is given.

        Parameters
        ----------
        value : float or None
            The output to restart from; ``None``: the next good sample.
        """
        if value is None:
            self._value = 0.0
            self._initialized = False
        else:
            self._value = _finite("value", value)
            self._initialized = True
        self.fault_count = 0
        self.last_fault = FAULT_NONE

    def _fault(self, reason: str) -> float:
        self.fault_count += 1
        self.last_fault = reason
        return self._value

    def apply(self, sample: float, dt: float) -> float:
        """Filter one sample.

        Parameters
        ----------
        sample : float
            The new input.
        dt : float
            Time since the previous sample [s]. A ``dt`` that is not finite and > 0, or a sample
            that is not finite, leaves the state untouched, counts a fault and returns the last
            output.

        Returns
        -------
        float
            The filtered value.
        """
        if dt.__class__ is not float or sample.__class__ is not float:
            # an int is converted, numpy's float32 too (it would make the state float32), a
            # bool or a non-number refused: TypeError naming it
            sample, dt = _validate.real("sample", sample), _validate.real("dt", dt)
        if not (dt > 0.0) or dt - dt or sample - sample:
            return self._fault(_cause(dt))
        if not self._initialized:
            self._initialized = True
            self._value = sample
            return sample
        if dt != self._last_dt:
            self._last_dt = dt
            self._alpha = -math.expm1(-self._omega * dt)
        value = self._value
        new = value + self._alpha * (sample - value)
        if new - new:
            # sample - value overflowed (both near the largest float, opposite signs): the same
            # step as a convex combination, which cannot overflow
            alpha = self._alpha
            new = (1.0 - alpha) * value + alpha * sample
        self._value = new
        return new

    def __repr__(self) -> str:
        return f"LowPass(cutoff_hz={self._cutoff_hz!r})"


class SlewLimiter:
    """Limit how fast a signal may change: ``|y[k] - y[k-1]| <= rate_limit * dt``.

    Parameters
    ----------
    rate_limit : float
        The largest rate of change [signal units / s], finite and > 0.
    initial : float or None, optional
        Starting output. ``None`` (default) lets the first good sample through unchanged.

    Attributes
    ----------
    fault_count : int
        Samples refused since construction or the last :meth:`reset`.
    last_fault : str
        The cause of the last refused sample (:data:`FAULT_NONE` if none).

    Notes
    -----
    The output moves from the last output towards the target and never past it, so it stays
    within the range of the targets (and the initial value) and cannot overflow. A non-finite
    target or a ``dt`` that is not finite and > 0 is a fault (see the module notes).
    """

    __slots__ = ("_initialized", "_limited", "_rate", "_value", "fault_count", "last_fault")

    def __init__(self, rate_limit: float, initial: float | None = None) -> None:
        self._rate = _positive("rate_limit", rate_limit)
        self._value = 0.0
        self._initialized = False
        self._limited = False
        self.fault_count = 0
        self.last_fault = FAULT_NONE
        self.reset(None if initial is None else _finite("initial", initial))

    @property
    def rate_limit(self) -> float:
        """The largest rate of change [units/s], finite and > 0."""
        return self._rate

    @rate_limit.setter
    def rate_limit(self, value: float) -> None:
        self._rate = _positive("rate_limit", value)

    @property
    def value(self) -> float:
        """The last output."""
        return self._value

    @property
    def limited(self) -> bool:
        """Whether the last call had to limit the change (False after a refused sample)."""
        return self._limited

    def reset(self, value: float | None = None) -> None:
        """Forget the history and the fault count.

        The next good sample passes unchanged unless ``value`` (finite) is given.

        Parameters
        ----------
        value : float or None
            The output to restart from; ``None``: the next good sample.
        """
        self._limited = False
        if value is None:
            self._value = 0.0
            self._initialized = False
        else:
            self._value = _finite("value", value)
            self._initialized = True
        self.fault_count = 0
        self.last_fault = FAULT_NONE

    def _fault(self, reason: str) -> float:
        self._limited = False
        self.fault_count += 1
        self.last_fault = reason
        return self._value

    def apply(self, target: float, dt: float) -> float:
        """Move towards ``target`` by at most ``rate_limit * dt``.

        A ``dt`` that is not finite and > 0, or a target that is not finite, holds the output and
        counts a fault.

        Parameters
        ----------
        target : float
            Where the output should go [signal units].
        dt : float
            Time since the previous call [s].
        """
        if dt.__class__ is not float or target.__class__ is not float:
            # an int is converted, numpy's float32 too (it would make the state float32), a
            # bool or a non-number refused: TypeError naming it
            target, dt = _validate.real("target", target), _validate.real("dt", dt)
        if not (dt > 0.0) or dt - dt or target - target:
            return self._fault(_cause(dt))
        if not self._initialized:
            self._initialized = True
            self._limited = False
            self._value = target
            return target
        value = self._value
        step = self._rate * dt  # may be inf: then no limit (value +- inf never passes a test)
        if target > value + step:
            value += step
            self._limited = True
        elif target < value - step:
            value -= step
            self._limited = True
        else:
            value = target
            self._limited = False
        self._value = value
        return value

    def __repr__(self) -> str:
        return f"SlewLimiter(rate_limit={self._rate!r})"


class Notch:
    """Second-order notch filter, e.g. against a motor or propeller frequency.

    At a fixed ``dt`` the filter is the bilinear (trapezoidal) image of the analogue notch
    ``(s^2 + w^2) / (s^2 + k w s + w^2)`` with ``w`` pre-warped so that the null is exactly at
    ``center_hz``, and ``k`` chosen so that the -3 dB points are exactly ``bandwidth_hz`` apart in
    the sampled frequency response, for any ``dt``: with ``g = tan(pi center_hz dt)``,
    ``k = 2 tan(pi bandwidth_hz dt) / sin(2 pi center_hz dt)``. It is realised as a
    trapezoidal-integrator state-variable filter (the "zero-delay feedback" / TPT form): its two
    states are the trapezoidal states of the analogue band-pass and low-pass integrators, and the
    state update is the Cayley transform of a dissipative matrix, a contraction in the Euclidean
    norm for every ``dt``. A ``dt`` that changes from sample to sample (jitter) therefore cannot
    inject energy: for any sequence of ``dt`` within a range ``[dt_min, dt_max]`` inside the one
    below, the output stays within a multiple of the largest input that depends only on
    ``center_hz``, ``bandwidth_hz``, ``dt_min`` and ``dt_max`` (the proof, a quadratic Lyapunov
    function common to every ``dt``, is in the tests; its multiple grows without limit as
    ``dt_max`` approaches the end of the range). Measured under adversarial ``dt`` sequences,
    up to the end of the range: at most 2.5 times. The coefficients are recomputed only when
    ``dt`` changes.

    **Range of dt.** The notch filters while ``center_hz * dt < 0.5`` and
    ``bandwidth_hz * dt < 0.5`` (the centre below the Nyquist frequency, where the pre-warp
    ``tan(pi center_hz dt)`` is finite, and a band narrower than the sampled spectrum). For a
    longer ``dt`` it cannot act: it passes the sample through unchanged, restarts at steady state
    on it (so it resumes without a start-up transient) and counts the sample in
    :attr:`passthrough_count`. That is not a fault.

    Parameters
    ----------
    center_hz : float
        The rejected frequency [Hz], finite and > 0.
    bandwidth_hz : float
        The -3 dB width of the notch [Hz], finite, > 0 and < ``2 * center_hz``
        (``Q = center_hz / bandwidth_hz > 0.5``). A wider band has no notch to speak of: the
        analogue filter's poles become real and its lower -3 dB point, ``center_hz -
        bandwidth_hz / 2`` for a narrow notch, would lie at or below 0 Hz.

    Attributes
    ----------
    fault_count : int
        Samples refused since construction or the last :meth:`reset`: a non-finite sample, a
        ``dt`` that is not finite and > 0, or a sample whose update would overflow (inputs near
        the largest float); each returns the last output and leaves the state untouched.
    last_fault : str
        The cause of the last refused sample (:data:`FAULT_NONE` if none).
    passthrough_count : int
        Samples passed through unfiltered because ``dt`` was beyond the range above.

    Notes
    -----
    The first good sample initialises the filter at steady state for a constant input equal to
    it (DC gain is 1), so it is returned unchanged and there is no start-up transient. Before
    it, the last output is 0.0.
    """

    __slots__ = (
        "_a1",
        "_a2",
        "_bandwidth_hz",
        "_c2",
        "_center_hz",
        "_initialized",
        "_k",
        "_last_dt",
        "_out",
        "_passthrough",
        "_ready",
        "_s1",
        "_s2",
        "fault_count",
        "last_fault",
        "passthrough_count",
    )

    def __init__(self, center_hz: float, bandwidth_hz: float) -> None:
        center = _positive("center_hz", center_hz)
        width = _positive("bandwidth_hz", bandwidth_hz)
        if not width < 2.0 * center:
            raise ValueError(
                f"bandwidth_hz must be < 2 * center_hz = {2.0 * center!r} (Q > 0.5: a wider "
                f"band would reach 0 Hz and the filter is no longer a notch), got {width!r}"
            )
        self._center_hz = center
        self._bandwidth_hz = width
        self._last_dt = -1.0
        self._a1 = self._a2 = self._c2 = self._k = 0.0
        self._passthrough = True
        self._s1 = self._s2 = 0.0
        self._out = 0.0
        self._initialized = False
        self._ready = False  # designed for this dt (not passing through) and initialised
        self.fault_count = 0
        self.last_fault = FAULT_NONE
        self.passthrough_count = 0

    @property
    def center_hz(self) -> float:
        """The rejected frequency [Hz]."""
        return self._center_hz

    @property
    def bandwidth_hz(self) -> float:
        """The -3 dB width [Hz]."""
        return self._bandwidth_hz

    @property
    def value(self) -> float:
        """The last output (0.0 before the first sample)."""
        return self._out

    def reset(self) -> None:
        """Forget the history and the counts.

        The next good sample initialises the filter at steady state.
        """
        self._s1 = self._s2 = 0.0
        self._out = 0.0
        self._initialized = False
        self._ready = False
        self.fault_count = 0
        self.last_fault = FAULT_NONE
        self.passthrough_count = 0

    def _design(self, dt: float) -> None:
        self._last_dt = dt
        half_w0 = math.pi * self._center_hz * dt
        half_wb = math.pi * self._bandwidth_hz * dt
        if not (half_w0 < 0.5 * math.pi and half_wb < 0.5 * math.pi):
            self._passthrough = True
            self._ready = False
            return
        self._passthrough = False
        self._ready = self._initialized
        # Pre-warped integrator gain: the null of the bilinear image lies exactly at center_hz.
        g = math.tan(half_w0)
        # Damping: tan(pi * bandwidth * dt) = k * g / (1 + g^2) (the allpass coefficient of the
        # digital notch) puts its -3 dB points exactly bandwidth_hz apart, i.e.
        # k = 2 tan(pi bandwidth dt) / sin(2 pi center dt); the cookbook's 1/Q only far below
        # Nyquist.
        k = math.tan(half_wb) * (1.0 + g * g) / g
        d = 1.0 / (1.0 + g * (g + k))
        self._k = k
        self._a1 = d
        self._a2 = g * d
        self._c2 = g + g

    def _biquad(self, dt: float) -> tuple[float, float, float, float, float]:
        # (b0, b1, b2, a1, a2) of the transfer function realised at this dt (a0 = 1), for tests
        # and analysis; a pass-through (1, 0, 0, 0, 0) outside the range of dt
        probe = Notch(self._center_hz, self._bandwidth_hz)
        probe._design(dt)
        if probe._passthrough:
            return (1.0, 0.0, 0.0, 0.0, 0.0)
        g = probe._a2 / probe._a1
        k = probe._k
        a0 = 1.0 + k * g + g * g
        b0 = (1.0 + g * g) / a0
        b1 = -2.0 * (1.0 - g * g) / a0
        return (b0, b1, b0, b1, (1.0 - k * g + g * g) / a0)

    def _fault(self, reason: str) -> float:
        self.fault_count += 1
        self.last_fault = reason
        return self._out

    def _start(self, sample: float) -> float:
        # Out of range, or the first sample: (re)start at steady state for a constant input equal
        # to this sample (band-pass state 0, low-pass state the sample).
        if self._passthrough:
            self.passthrough_count += 1
        else:
            self._ready = True
        self._initialized = True
        self._s1 = 0.0
        self._s2 = sample
        self._out = sample
        return sample

    def apply(self, sample: float, dt: float) -> float:
        """Filter one sample.

        Parameters
        ----------
        sample : float
            The new input.
        dt : float
            Time since the previous sample [s]. A ``dt`` that is not finite and > 0, a sample
            that is not finite, or one whose update would overflow (states or output beyond the
            largest float), leaves the state untouched, counts a fault and returns the last
            output.

        Returns
        -------
        float
            The filtered value.
        """
        if dt.__class__ is not float or sample.__class__ is not float:
            # an int is converted, numpy's float32 too (it would make the state float32), a
            # bool or a non-number refused: TypeError naming it
            sample, dt = _validate.real("sample", sample), _validate.real("dt", dt)
        if not (dt > 0.0) or dt - dt or sample - sample:
            return self._fault(_cause(dt))
        if dt != self._last_dt:
            self._design(dt)
        if not self._ready:
            return self._start(sample)
        # One trapezoidal step of the analogue state-variable filter, solved for its implicit
        # ("zero-delay") feedback: band-pass v1 = a1 s1 + a2 (x - s2), low-pass v2 = s2 + g v1,
        # new states 2 v - s (so s2 + 2 g v1 for the low-pass), notch = x - k v1.
        s1 = self._s1
        s2 = self._s2
        v1 = self._a1 * s1 + self._a2 * (sample - s2)
        s1 = v1 + v1 - s1
        s2 += self._c2 * v1
        out = sample - self._k * v1
        check = s1 + s2 + out  # inf or NaN if any of them is (or if they are near overflow)
        if check - check:
            return self._fault(FAULT_OVERFLOW)
        self._s1 = s1
        self._s2 = s2
        self._out = out
        return out

    def __repr__(self) -> str:
        return f"Notch(center_hz={self._center_hz!r}, bandwidth_hz={self._bandwidth_hz!r})"


# the estimators and the dynamic notch build on the parts above (their fault codes, wrap_angle,
# Notch): imported last
from robustpid._estimators import AttitudeComplementaryFilter, ComplementaryFilter, RateEstimator  # noqa: E402
from robustpid._notch import FAULT_CENTER, DynamicNotch  # noqa: E402
