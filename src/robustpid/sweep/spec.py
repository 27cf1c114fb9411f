"""What a sweep varies, and each episode's draw from the seed and the episode's number alone.

A :class:`Vary` is a rig field drawn per episode (uniform between two values, or a normal
truncated to the field's valid range); a :class:`Grid` is a controller setting swept over evenly
spaced values (every grid point sees the same episodes). :func:`draw` gives episode ``e``'s
values from ``(seed, e, field)`` only, so the draw does not depend on the backend, the chunking,
the order of the ``--vary`` options or which other fields are varied.
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from robustpid import _validate
from robustpid.sim.rigs import PendulumRig

__all__ = [
    "FIELDS",
    "MAX_EPISODES",
    "Grid",
    "Vary",
    "bench_index",
    "draw",
    "grid_points",
    "make_rig",
    "parse_grid",
    "parse_vary",
]

#: The most episodes of one sweep; also the stride of :func:`bench_index` between seeds.
MAX_EPISODES = 1_000_000

#: The pendulum rig's fields a sweep may vary, each with its valid range ``(low, low_open,
#: high)`` (``None``: unbounded). The rates and the episode length are not varied (all episodes
#: of a chunk share them); the ranges of the schedule (push sizes, intervals) are pairs, not
#: varied either.
FIELDS: dict[str, tuple[float | None, bool, float | None]] = {
    "mass": (0.0, True, None),
    "length": (0.0, True, None),
    "friction": (0.0, False, None),
    "torque_limit": (0.0, True, None),
    "motor_lag_s": (0.0, False, None),
    "gyro_noise": (0.0, False, None),
    "gyro_bias": (None, False, None),
    "start_angle_deg": (0.0, False, 90.0),
    "setpoint_deg": (0.0, False, 90.0),
    "hold_deg": (-90.0, False, 90.0),
    "hold_s": (0.0, False, None),
    "fall_deg": (0.0, True, 180.0),
}

_NORMAL_TRIES = 1000  # redraws of a truncated normal before giving up


def _inside(name: str, value: float) -> bool:
    low, low_open, high = FIELDS[name]
    if low is not None and (value <= low if low_open else value < low):
        return False
    return high is None or value <= high


def _range_text(name: str) -> str:
    low, low_open, high = FIELDS[name]
    parts = []
    if low is not None:
        parts.append(f"{'>' if low_open else '>='} {low:g}")
    if high is not None:
        parts.append(f"<= {high:g}")
    return " and ".join(parts) or "any finite number"


@dataclass(frozen=True)
class Vary:
    """A rig field drawn per episode.

    Attributes
    ----------
    name : str
        The field (a key of :data:`FIELDS`).
    distribution : str
        ``"uniform"`` (between ``a`` and ``b``) or ``"normal"`` (mean ``a``, standard deviation
        ``b``, truncated to the field's valid range by redrawing).
    a, b : float
        Low and high, or mean and standard deviation.
    """

    name: str
    distribution: str
    a: float
    b: float

    def __post_init__(self) -> None:
        _validate.choice("name", self.name, tuple(FIELDS))
        _validate.choice("distribution", self.distribution, ("uniform", "normal"))
        _validate.finite("a", self.a)
        _validate.finite("b", self.b)
        if self.distribution == "uniform":
            if self.b < self.a:
                raise ValueError(f"{self.name}: the high end {self.b:g} is below {self.a:g}")
            for end in (self.a, self.b):
                if not _inside(self.name, end):
                    raise ValueError(f"{self.name} must be {_range_text(self.name)}, got {end:g}")
        else:
            if self.b < 0:
                raise ValueError(f"{self.name}: the standard deviation must be >= 0")
            if not _inside(self.name, self.a):
                raise ValueError(
                    f"{self.name}: the mean must be {_range_text(self.name)}, got {self.a:g}"
                )

    def sample(self, rng: np.random.Generator) -> float:
        """One value drawn with ``rng``.

        Parameters
        ----------
        rng : numpy.random.Generator
            The episode's generator for this field.
        """
        if self.distribution == "uniform":
            return float(rng.uniform(self.a, self.b))
        for _ in range(_NORMAL_TRIES):
            value = float(rng.normal(self.a, self.b))
            if _inside(self.name, value):
                return value
        return self.a  # pragma: no cover - a mean inside the range is drawn within 1000 tries

    def describe(self) -> str:
        """The option's text: ``"uniform 0.4:0.6"`` or ``"normal 0.5:0.05"``."""
        return f"{self.distribution} {self.a:g}:{self.b:g}"


@dataclass(frozen=True)
class Grid:
    """A controller setting swept over ``count`` evenly spaced values from ``low`` to ``high``.

    Attributes
    ----------
    name : str
        The setting (a name of :data:`robustpid.bench.pendulum.GAIN_NAMES`).
    low, high : float
        The first and the last value (both > 0).
    count : int
        How many values (1: ``low`` alone).
    """

    name: str
    low: float
    high: float
    count: int

    def __post_init__(self) -> None:
        _validate.positive(f"{self.name} low", self.low)
        _validate.positive(f"{self.name} high", self.high)
        _validate.integer("count", self.count, minimum=1)
        if self.high < self.low:
            raise ValueError(f"{self.name}: the high end {self.high:g} is below {self.low:g}")

    @property
    def values(self) -> list[float]:
        """The grid's values, ``low`` first."""
        if self.count == 1:
            return [self.low]
        return [float(v) for v in np.linspace(self.low, self.high, self.count)]


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{what} must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{what} must be finite, got {text!r}")
    return value


def _split(text: str, form: str) -> tuple[str, list[str]]:
    name, sep, rest = text.partition("=")
    if not sep or not name:
        raise ValueError(f"expected {form}, got {text!r}")
    return name.strip(), rest.split(":")


def parse_vary(text: str) -> Vary:
    """``NAME=LO:HI`` (uniform) or ``NAME=normal:MEAN:STD`` as a :class:`Vary`.

    Parameters
    ----------
    text : str
        The option's value.
    """
    form = "NAME=LO:HI or NAME=normal:MEAN:STD"
    name, parts = _split(text, form)
    if name not in FIELDS:
        raise ValueError(f"cannot vary {name!r}; choose from {', '.join(FIELDS)}")
    if len(parts) == 3 and parts[0] in ("normal", "uniform"):
        kind, parts = parts[0], parts[1:]
    elif len(parts) == 2:
        kind = "uniform"
    else:
        raise ValueError(f"expected {form}, got {text!r}")
    a, b = (
        _number(p, f"{name}'s {w}")
        for p, w in zip(parts, ("first value", "second value"), strict=True)
    )
    return Vary(name, kind, a, b)


#: The most values of one grid axis.
MAX_GRID_COUNT = 1000


def parse_grid(text: str) -> Grid:
    """``NAME=LO:HI:COUNT`` as a :class:`Grid`.

    Parameters
    ----------
    text : str
        The option's value.
    """
    name, parts = _split(text, "NAME=LO:HI:COUNT")
    if len(parts) != 3:
        raise ValueError(f"expected NAME=LO:HI:COUNT, got {text!r}")
    low, high = _number(parts[0], f"{name}'s low"), _number(parts[1], f"{name}'s high")
    try:
        count = int(parts[2])
    except ValueError:
        raise ValueError(f"{name}'s count must be an integer, got {parts[2]!r}") from None
    if not 1 <= count <= MAX_GRID_COUNT:
        raise ValueError(f"{name}'s count must be 1 to {MAX_GRID_COUNT}, got {count}")
    if low <= 0 or high <= 0:
        raise ValueError(f"{name}'s values must be > 0, got {low:g}:{high:g}")
    return Grid(name, low, high, count)


def grid_points(grids: Sequence[Grid]) -> list[dict[str, float]]:
    """Every combination of the grids' values (the last axis fastest); ``[{}]`` without grids.

    Parameters
    ----------
    grids : sequence of Grid
        The axes.
    """
    points: list[dict[str, float]] = [{}]
    for grid in grids:
        points = [{**p, grid.name: v} for p in points for v in grid.values]
    return points


def _field_key(name: str) -> int:
    return zlib.crc32(name.encode())


def draw(varies: Sequence[Vary], seed: int, episode: int) -> dict[str, float]:
    """Episode ``episode``'s values of the varied fields, from ``(seed, episode, field)`` alone.

    Parameters
    ----------
    varies : sequence of Vary
        What is varied.
    seed : int
        The sweep's seed.
    episode : int
        The episode's number in the sweep.
    """
    return {
        v.name: v.sample(np.random.default_rng([seed, episode, _field_key(v.name)])) for v in varies
    }


def bench_index(seed: int, episode: int) -> int:
    """The benchmark episode (schedule and noise seed) of a sweep's episode.

    ``seed * MAX_EPISODES + episode``: seed 0's episodes are the benchmark's episodes 0, 1, ...;
    another seed gives other schedules and noise.

    Parameters
    ----------
    seed : int
        The sweep's seed.
    episode : int
        The episode's number in the sweep.
    """
    return seed * MAX_EPISODES + episode


def make_rig(base: PendulumRig, values: Mapping[str, Any], episode_s: float) -> PendulumRig:
    """``base`` with the drawn ``values`` and the episode length ``episode_s``.

    Parameters
    ----------
    base : PendulumRig
        The rig's design.
    values : mapping
        Field values (from :func:`draw`).
    episode_s : float
        The episode's length [s].
    """
    return dataclasses.replace(base, episode_s=episode_s, **values)
