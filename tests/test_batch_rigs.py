"""The batched rigs against the scalar simulator: each episode equal to its scalar run.

Covered: the default closed loops of
- the cart-pole: its cascade (two levels at two rates, a reverse-acting inner level,
  saturation passed outwards), the quantising encoders, the force-limited drive;
- the altitude axis: the height PID with hover feed-forward, output and slew limits and the
  vertical speed as its derivative, the noisy range sensor, the lagged thrust motors;
- the DC motor: the position PID with output and slew limits and a derivative filter, the
  quantising encoder, the saturating driver, quasi-static and with an inductance;
with per-episode seeds, rig numbers, PID settings and setpoints, and an episode that diverges.
Every recorded array is compared bit for bit (the same operations in the same order), and the
figures with :func:`robustpid.sim.result_metrics`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pytest

from robustpid.batch import BatchPID
from robustpid.batch.plants import BatchAltitude
from robustpid.batch.sim import (
    BATCH_RIGS,
    BatchPIDLoop,
    BatchResult,
    BatchSimulator,
    reference_simulator,
    simulate_batch,
    vary_rig,
)
from robustpid.sim import SimResult, result_metrics, simulate
from robustpid.sim.rigs import ALTITUDE
from robustpid.sim.setups import default_simulator

ARRAYS = ("t", "x", "y", "u", "u_applied")


def _same_run(got: SimResult, want: SimResult) -> None:
    for name in ARRAYS:
        a, b = getattr(got, name), getattr(want, name)
        assert a.shape == b.shape, name
        assert np.array_equal(a, b), name  # bit for bit (NaN-free runs)
    assert got.signals.keys() == want.signals.keys()
    for key, b in want.signals.items():
        assert np.array_equal(got.signals[key], b), key
    assert got.diverged_at == want.diverged_at
    assert got.divergence == want.divergence


def _check(
    result: BatchResult,
    rig: str,
    seeds: Sequence[int],
    seconds: float,
    params: Sequence[Mapping[str, Any] | None] | None = None,
    gains: Sequence[Mapping[str, Any] | None] | None = None,
    setpoints: Sequence[float] | None = None,
    record_hz: float | None = None,
) -> None:
    metrics = result.metrics()
    assert result.n == len(seeds) == len(metrics)
    for j, seed in enumerate(seeds):
        sim, x0 = reference_simulator(
            rig,
            seed,
            None if params is None else params[j],
            None if gains is None else gains[j],
            None if setpoints is None else setpoints[j],
            record_hz,
        )
        want = sim.run(seconds, x0, on_divergence="stop")
        _same_run(result.episode(j), want)
        assert metrics[j] == result_metrics(sim, want)


@pytest.mark.parametrize("rig", BATCH_RIGS)
def test_default_loops_equal_robustpid_sim(rig: str) -> None:
    seeds = [0, 1, 7]
    seconds = 1.5
    result = simulate_batch(rig, seeds, seconds=seconds)
    for j, seed in enumerate(seeds):
        _same_run(result.episode(j), simulate(rig, seconds, seed=seed))
        sim, _ = default_simulator(rig, seed=seed)
        assert result.metrics()[j] == result_metrics(sim, simulate(rig, seconds, seed=seed))


@pytest.mark.parametrize("rig", BATCH_RIGS)
def test_the_reference_is_the_default_setup(rig: str) -> None:
    # reference_simulator without changes is robustpid.sim's default loop: the same run
    sim, x0 = reference_simulator(rig, 3)
    _same_run(sim.run(0.7, x0), simulate(rig, 0.7, seed=3))


def test_altitude_per_episode_rigs_and_gains() -> None:
    seeds = [0, 5, 9, 5]
    params: list[Mapping[str, Any] | None] = [
        None,
        {"mass": 0.03, "range_noise": 0.01, "motor_tau": 0.05},
        {"drag": 0.02, "thrust_max": 0.5},  # the motors saturate below the PID's limit
        {"range_noise": 0.0},  # no noise: draws nothing
    ]
    gains: list[Mapping[str, Any] | None] = [{"kp": 0.4}, None, {"kd": 0.2, "ki": 0.0}, None]
    result = simulate_batch("altitude", seeds, params, gains=gains, seconds=6.0, record_hz=50.0)
    assert result.t[1] == pytest.approx(0.02)
    _check(result, "altitude", seeds, 6.0, params, gains, record_hz=50.0)
    # the noise differs between episodes of different seeds, and is their own
    z = result.y[:, 0, :]
    assert not np.array_equal(z[:, 0], z[:, 1])


def test_dc_motor_per_episode_rigs_and_gains() -> None:
    seeds = [2, 4, 6]
    params: list[Mapping[str, Any] | None] = [
        {"encoder_counts": 24},
        {"resistance": 3.0, "voltage_limit": 9.0},
        None,
    ]
    gains: list[Mapping[str, Any] | None] = [None, {"kp": 35.0}, {"derivative_cutoff_hz": 40.0}]
    result = simulate_batch("dc_motor", seeds, params, gains=gains, seconds=1.0)
    _check(result, "dc_motor", seeds, 1.0, params, gains)


def test_a_diverging_episode_is_cut_where_the_scalar_run_stops() -> None:
    # with an inductance of 1 mH the 1 kHz RK4 step is unstable in the first episode: it
    # diverges (NaN) while the second runs on
    params = [{"inductance": 1e-3}, {"inductance": 2e-3, "resistance": 3.0}]
    result = simulate_batch("dc_motor", [0, 5], params, seconds=1.0)
    assert result.diverged_at[0] is not None and result.diverged_at[1] is None
    _check(result, "dc_motor", [0, 5], 1.0, params)
    assert result.metrics()[0]["diverged_at_s"] == result.diverged_at[0]


def test_per_episode_setpoints() -> None:
    sps = [0.5, 2.0]
    result = simulate_batch("altitude", [0, 1], seconds=2.0, setpoint=np.array(sps))
    _check(result, "altitude", [0, 1], 2.0, setpoints=sps)
    assert result.signals["height.setpoint"][-1].tolist() == sps


def test_the_simulator_with_a_hand_built_loop() -> None:
    # the generic simulator: no sensors, no actuators, a setpoint function, two rates
    n = 3
    plant = BatchAltitude([ALTITUDE.params] * n)
    pid = BatchPID(np.array([0.2, 0.3, 0.4]), 0.05, 0.1, output_limits=(0.0, 1.0))
    loop = BatchPIDLoop(pid, "z", "thrust", lambda t: 1.0 if t >= 0.1 else 0.0, rate_hz=200.0)
    sim = BatchSimulator(plant, [loop], physics_hz=1000.0, seeds=[0, 1, 2], name="altitude")
    result = sim.run(1.0, [0.0, 0.0])
    assert result.x.shape == (201, 2, n)
    # the columns differ by their gains only: a larger kp climbs sooner
    z = result.x[-1, 0, :]
    assert z[0] < z[1] < z[2]


def test_vary_rig() -> None:
    r = vary_rig(ALTITUDE, {"mass": 0.04, "range_noise": 0.02})
    assert r.params.mass == 0.04 and r.range_noise == 0.02
    assert r.params.drag == ALTITUDE.params.drag
    assert vary_rig(ALTITUDE, None) is ALTITUDE
    with pytest.raises(ValueError, match="no parameter 'wings'"):
        vary_rig(ALTITUDE, {"wings": 2})


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="unknown batched rig"):
        simulate_batch("pendulum_x", [0])
    with pytest.raises(ValueError, match="one entry per episode"):
        simulate_batch("altitude", [0, 1], [None], seconds=0.1)
    with pytest.raises(ValueError, match="cannot vary"):
        simulate_batch("altitude", [0], [{"control_hz": 50.0}], seconds=0.1)
    with pytest.raises(ValueError, match="same PID keywords"):
        simulate_batch("altitude", [0, 1], gains=[{"derivative_cutoff_hz": 9.0}, None], seconds=0.1)
    with pytest.raises(ValueError, match="setpoint"):
        simulate_batch("altitude", [0, 1], setpoint=np.array([1.0, 2.0, 3.0]), seconds=0.1)


def test_cartpole_cascade_per_episode_rigs_and_gains() -> None:
    # the cascade (position -> pole angle -> force, reverse-acting pole level, two rates,
    # saturation passed outwards) with per-episode plants, drives, encoders and level gains;
    # the tight force limit of episode 2 saturates the pole level, so the position level is
    # told not to wind its integral that way
    seeds = [0, 1, 2]
    params: list[Mapping[str, Any] | None] = [
        None,
        {"pole_mass": 0.15, "force_limit": 8.0},
        {"cart_friction": 0.3, "encoder_counts": 1024},
    ]
    gains: list[Mapping[str, Any] | None] = [
        None,
        {"pole.kd": 12.0},
        {"position.kp": 0.08, "position.ki": 0.02, "pole.output_limits": (-2.5, 2.5)},
    ]
    result = simulate_batch("cartpole", seeds, params, gains=gains, seconds=3.0)
    _check(result, "cartpole", seeds, 3.0, params, gains)
    figures = result.metrics()
    assert figures[2]["cart.pole.saturated_share"] > 0.0
    assert figures[0]["cart.pole.saturated_share"] == 0.0


def test_cascade_gains_name_their_level() -> None:
    with pytest.raises(ValueError, match=r"<level>\.<keyword>"):
        simulate_batch("cartpole", [0], gains=[{"kp": 1.0}], seconds=0.1)
