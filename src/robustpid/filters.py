"""Small reusable signal parts: a dt-aware low-pass, a slew-rate limiter and a notch.

Every part takes ``dt`` (seconds) as an argument of ``apply`` and reads no clock, so the same
object gives the same answer in a simulation and on hardware, and its cutoff stays where it was
designed when the loop rate changes or jitters.
"""

from __future__ import annotations

import math

from robustpid.pid import _finite as _check_finite

__all__ = ["LowPass", "Notch", "SlewLimiter", "lowpass_alpha", "wrap_angle"]

_TWO_PI = 2.0 * math.pi
_INF = math.inf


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
        The same direction expressed in ``(-pi, pi]`` [rad].
    """
    wrapped = math.remainder(angle, _TWO_PI)
    if wrapped == -math.pi:
        return math.pi
    return wrapped


def _check_positive(name: str, value: object) -> float:
    v = _check_finite(name, value)
    if not v > 0.0:
        raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    return v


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
        The -3 dB frequency of the continuous filter [Hz], > 0.
    dt : float
        Step length [s], >= 0.

    Returns
    -------
    float
        ``alpha`` in ``[0, 1)``.
    """
    return -math.expm1(-_TWO_PI * cutoff_hz * dt)


class LowPass:
    """First-order low-pass filter with its cutoff in Hz, exact for any (varying) ``dt``.

    Parameters
    ----------
    cutoff_hz : float
        The -3 dB frequency [Hz], finite and > 0.
    initial : float or None, optional
        Starting output. ``None`` (default) starts the filter at its first sample, with no
        start-up transient.

    Examples
    --------
    >>> lp = LowPass(cutoff_hz=20.0)
    >>> lp.apply(1.0, dt=0.001)  # the first sample initialises the output
    1.0
    """

    __slots__ = ("_alpha", "_cutoff_hz", "_initialized", "_last_dt", "_omega", "_value")

    def __init__(self, cutoff_hz: float, initial: float | None = None) -> None:
        self._cutoff_hz = _check_positive("cutoff_hz", cutoff_hz)
        self._omega = _TWO_PI * self._cutoff_hz
        self._last_dt = -1.0
        self._alpha = 0.0
        self._value = 0.0
        self._initialized = False
        self.reset(initial)

    @property
    def cutoff_hz(self) -> float:
        """The -3 dB frequency [Hz]; may be changed at any time."""
        return self._cutoff_hz

    @cutoff_hz.setter
    def cutoff_hz(self, value: float) -> None:
        self._cutoff_hz = _check_positive("cutoff_hz", value)
        self._omega = _TWO_PI * self._cutoff_hz
        self._last_dt = -1.0

    @property
    def value(self) -> float:
        """The last output (0.0 before the first sample when no initial value was given)."""
        return self._value

    def reset(self, value: float | None = None) -> None:
        """Forget the history; the next sample initialises the output unless ``value`` is given."""
        if value is None:
            self._value = 0.0
            self._initialized = False
        else:
            self._value = _check_finite("value", value)
            self._initialized = True

    def apply(self, sample: float, dt: float) -> float:
        """Filter one sample.

        Parameters
        ----------
        sample : float
            The new input.
        dt : float
            Time since the previous sample [s]. A ``dt`` that is not finite and > 0, or a sample
            that is not finite, leaves the state untouched and returns the last output.

        Returns
        -------
        float
            The filtered value.
        """
        if not (dt > 0.0) or dt - dt or sample - sample:
            return self._value
        if not self._initialized:
            self._initialized = True
            self._value = sample
            return sample
        if dt != self._last_dt:
            self._last_dt = dt
            self._alpha = -math.expm1(-self._omega * dt)
        value = self._value
        value += self._alpha * (sample - value)
        self._value = value
        return value

    def __repr__(self) -> str:
        return f"LowPass(cutoff_hz={self._cutoff_hz!r})"


class SlewLimiter:
    """Limit how fast a signal may change: ``|y[k] - y[k-1]| <= rate_limit * dt``.

    Parameters
    ----------
    rate_limit : float
        The largest rate of change [signal units / s], finite and > 0.
    initial : float or None, optional
        Starting output. ``None`` (default) lets the first sample through unchanged.
    """

    __slots__ = ("_initialized", "_limited", "_rate", "_value")

    def __init__(self, rate_limit: float, initial: float | None = None) -> None:
        self._rate = _check_positive("rate_limit", rate_limit)
        self._value = 0.0
        self._initialized = False
        self._limited = False
        self.reset(initial)

    @property
    def rate_limit(self) -> float:
        """The largest rate of change [units/s]."""
        return self._rate

    @rate_limit.setter
    def rate_limit(self, value: float) -> None:
        self._rate = _check_positive("rate_limit", value)

    @property
    def value(self) -> float:
        """The last output."""
        return self._value

    @property
    def limited(self) -> bool:
        """Whether the last call had to limit the change."""
        return self._limited

    def reset(self, value: float | None = None) -> None:
        """Forget the history; the next sample passes unchanged unless ``value`` is given."""
        self._limited = False
        if value is None:
            self._value = 0.0
            self._initialized = False
        else:
            self._value = _check_finite("value", value)
            self._initialized = True

    def apply(self, target: float, dt: float) -> float:
        """Move towards ``target`` by at most ``rate_limit * dt``.

        A ``dt`` that is not finite and > 0, or a target that is not finite, holds the output.
        """
        if not (dt > 0.0) or dt - dt or target - target:
            self._limited = False
            return self._value
        if not self._initialized:
            self._initialized = True
            self._limited = False
            self._value = target
            return target
        value = self._value
        step = self._rate * dt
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
    """Second-order (biquad) notch filter, e.g. against a motor or propeller frequency.

    The null is exactly at ``center_hz`` and the -3 dB points are exactly ``bandwidth_hz`` apart
    in the sampled frequency response, for any ``dt``: the poles are placed for the digital filter
    (the allpass form of the notch), not carried over from an analogue design. The coefficients
    are recomputed only when ``dt`` changes. At or above the Nyquist frequency the notch cannot
    act and passes the signal through unchanged; so does a notch whose band would reach Nyquist.

    Parameters
    ----------
    center_hz : float
        The rejected frequency [Hz], > 0.
    bandwidth_hz : float
        The -3 dB width of the notch [Hz], > 0 (``Q = center_hz / bandwidth_hz``).
    """

    __slots__ = (
        "_a1",
        "_a2",
        "_b0",
        "_b1",
        "_b2",
        "_bandwidth_hz",
        "_center_hz",
        "_initialized",
        "_last_dt",
        "_out",
        "_passthrough",
        "_z1",
        "_z2",
    )

    def __init__(self, center_hz: float, bandwidth_hz: float) -> None:
        self._center_hz = _check_positive("center_hz", center_hz)
        self._bandwidth_hz = _check_positive("bandwidth_hz", bandwidth_hz)
        self._last_dt = -1.0
        self._b0 = self._b1 = self._b2 = self._a1 = self._a2 = 0.0
        self._passthrough = True
        self._z1 = self._z2 = 0.0
        self._out = 0.0
        self._initialized = False

    @property
    def center_hz(self) -> float:
        """The rejected frequency [Hz]."""
        return self._center_hz

    @property
    def bandwidth_hz(self) -> float:
        """The -3 dB width [Hz]."""
        return self._bandwidth_hz

    def reset(self) -> None:
        """Forget the history; the next sample initialises the filter at steady state."""
        self._z1 = self._z2 = 0.0
        self._out = 0.0
        self._initialized = False

    def _design(self, dt: float) -> None:
        self._last_dt = dt
        w0 = _TWO_PI * self._center_hz * dt
        if w0 >= math.pi or self._bandwidth_hz * dt >= 0.5:
            self._passthrough = True
            return
        self._passthrough = False
        # alpha = tan(pi * bandwidth * dt) puts the -3 dB points of the digital notch exactly
        # bandwidth_hz apart (the cookbook's sin(w0)/(2Q) is right only far below Nyquist)
        alpha = math.tan(math.pi * self._bandwidth_hz * dt)
        cos_w0 = math.cos(w0)
        a0 = 1.0 + alpha
        self._b0 = 1.0 / a0
        self._b1 = -2.0 * cos_w0 / a0
        self._b2 = 1.0 / a0
        self._a1 = -2.0 * cos_w0 / a0
        self._a2 = (1.0 - alpha) / a0

    def apply(self, sample: float, dt: float) -> float:
        """Filter one sample.

        A ``dt`` that is not finite and > 0, or a non-finite sample, leaves the state untouched
        and returns the last output.
        """
        if not (dt > 0.0) or dt - dt or sample - sample:
            return self._out
        if dt != self._last_dt:
            self._design(dt)
        if self._passthrough:
            self._out = sample
            return sample
        b0 = self._b0
        if not self._initialized:
            # Start at steady state for a constant input (DC gain is 1): no start-up transient.
            self._initialized = True
            self._z1 = sample * (1.0 - b0)
            self._z2 = sample * (self._b2 - self._a2)
        # Direct form II transposed.
        out = b0 * sample + self._z1
        self._z1 = self._b1 * sample - self._a1 * out + self._z2
        self._z2 = self._b2 * sample - self._a2 * out
        self._out = out
        return out

    def __repr__(self) -> str:
        return f"Notch(center_hz={self._center_hz!r}, bandwidth_hz={self._bandwidth_hz!r})"
