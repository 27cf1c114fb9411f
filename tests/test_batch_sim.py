"""The batched rig against the scalar simulator: each episode equal to its scalar run."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest

from robustpid.batch.parts import BatchActuator, BatchHold, BatchKicks, BatchSensor, draw_noise
from robustpid.batch.pendulum import run_episodes
from robustpid.batch.plants import BatchPendulum
from robustpid.bench.pendulum import CONTROLLERS, RIG, run_episode
from robustpid.plants import Pendulum, PendulumParams
from robustpid.sim.parts import Actuator, Hold, Kick, Sensor


def _same(batch: dict[str, Any], scalar: dict[str, Any]) -> None:
    assert batch.keys() == scalar.keys()
    for key, want in scalar.items():
        got = batch[key]
        if isinstance(want, float) and math.isfinite(want):
            assert isinstance(got, float), key
            assert got == pytest.approx(want, rel=1e-9, abs=1e-12), key
        elif isinstance(want, float):  # inf or NaN: the same
            assert isinstance(got, float) and (got == want or (got != got and want != want)), key
        else:  # bools, ints, None, names: exactly
            assert type(got) is type(want) and got == want, key


# a short episode keeps the scalar reference quick; one episode of every controller runs the
# full 30 s (the obstacle and the steps all happen)
SHORT = dataclasses.replace(RIG, episode_s=12.0)

#: per episode a rig with other numbers: plant, motor, encoder, gyro
VARIED = [
    SHORT,
    dataclasses.replace(SHORT, mass=0.42, friction=0.02, motor_lag_s=0.009, gyro_noise=0.12),
    dataclasses.replace(SHORT, mass=0.58, length=0.33, gyro_bias=-0.03, encoder_counts=1024),
    dataclasses.replace(SHORT, torque_limit=1.2, gyro_noise=0.0, motor_lag_s=0.002),
]


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_each_batched_episode_equals_its_scalar_episode(controller: str) -> None:
    indices = [0, 3, 7, 11]
    got = run_episodes(controller, VARIED, indices)
    for rig, index, batch in zip(VARIED, indices, got, strict=True):
        _same(batch, run_episode(controller, index, rig))


@pytest.mark.slow
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_a_full_episode_equals_the_scalar_one(controller: str) -> None:
    # episode 3: the textbook PID falls in it (the fall time cuts the trace)
    (got,) = run_episodes(controller, [RIG], [3])
    want = run_episode(controller, 3, RIG)
    _same(got, want)


GAINS: dict[str, list[dict[str, float] | None]] = {
    "textbook": [{"kp": 6.0, "kd": 0.3}, None, {"ki": 20.0}],
    "anti_windup": [{"kp": 9.0, "ki": 5.0, "kd": 0.5}, {"kd": 0.2}, None],
    "anti_windup_lowpass": [{"derivative_cutoff_hz": 40.0}, {"kp": 5.0}, None],
    "cascaded": [{"rate_bandwidth": 60.0}, {"angle_bandwidth": 14.0, "max_rate": 6.0}, None],
}


@pytest.mark.parametrize("controller", sorted(GAINS))
def test_per_episode_gains_equal_the_scalar_episode(controller: str) -> None:
    rigs = VARIED[:3]
    indices = [5, 2, 9]
    gains = GAINS[controller]
    got = run_episodes(controller, rigs, indices, gains, chunk=2)  # two chunks
    for rig, index, g, batch in zip(rigs, indices, gains, got, strict=True):
        _same(batch, run_episode(controller, index, rig, g))


def test_the_rigs_of_one_call_share_rates_and_length() -> None:
    with pytest.raises(ValueError, match="episode_s"):
        run_episodes("lqr", [RIG, SHORT], [0, 1])
    with pytest.raises(ValueError, match="control_hz"):
        run_episodes("lqr", [RIG, dataclasses.replace(RIG, control_hz=500.0)], [0, 1])
    with pytest.raises(ValueError, match="one rig per index"):
        run_episodes("lqr", [RIG], [0, 1])
    with pytest.raises(ValueError, match="lqr"):
        run_episodes("lqr", [SHORT], [0], [{"kp": 1.0}])
    with pytest.raises(ValueError, match="controller"):
        run_episodes("pid", [SHORT], [0])
    assert run_episodes("lqr", [], []) == []


def test_progress_is_reported_per_chunk() -> None:
    seen: list[tuple[int, int]] = []
    rig = dataclasses.replace(RIG, episode_s=2.0)
    run_episodes("anti_windup", [rig] * 3, [0, 1, 2], chunk=2, progress=lambda *a: seen.append(a))
    assert seen == [(2, 3), (3, 3)]


def test_the_batched_pendulum_steps_as_the_scalar_one() -> None:
    rng = np.random.default_rng(1)
    m, ln, f = rng.uniform(0.2, 1, 6), rng.uniform(0.1, 1, 6), rng.uniform(0, 0.1, 6)
    columns = zip(m, ln, f, strict=True)
    params = [PendulumParams(mass=a, length=b, friction=c) for a, b, c in columns]
    batch = BatchPendulum(params)
    x = rng.uniform(-3, 3, (2, 6))
    u = rng.uniform(-1, 1, 6)
    w = rng.uniform(-1, 1, 6)
    want = []
    for col, p in enumerate(params):
        xs = [float(x[0, col]), float(x[1, col])]
        Pendulum(p).step(0.0, xs, [float(u[col])], [float(w[col])], 1e-3)
        want.append(xs)
    deriv = batch.derivatives(x, u[None, :], w[None, :])
    for col, p in enumerate(params):
        d = Pendulum(p).derivatives(0.0, x[:, col].tolist(), [u[col]], [w[col]])
        assert deriv[:, col].tolist() == pytest.approx(d, rel=1e-12)
    batch.step(x, u, w, 1e-3)
    assert x.T.ravel().tolist() == pytest.approx(np.ravel(want).tolist(), rel=1e-12, abs=1e-15)


def test_batched_parts_equal_the_scalar_parts() -> None:
    rng = np.random.default_rng(2)
    acts = [
        Actuator(limits=(-1.0, 2.0), lag_s=0.01, rate_limit=50.0, dead_zone=0.1),
        Actuator(limits=(None, 0.5)),
        Actuator(lag_s=0.003, dead_zone=0.05),
    ]
    sensors = [
        Sensor(noise_std=0.1, bias=0.2, resolution=0.01, delay_samples=2),
        Sensor(),
        Sensor(bias=-0.1, delay_samples=1),
    ]
    h, reads = 1e-3, 50
    noise = np.zeros((reads, 3))
    for col, s in enumerate(sensors):
        drawn = draw_noise(np.random.default_rng(col), s, reads)
        if drawn is not None:
            noise[:, col] = drawn
        s.reset(np.random.default_rng(col), reads)
    ba, bs = BatchActuator(acts, h), BatchSensor(sensors, noise)
    for a in acts:
        a.reset(0.0)
    ba.reset(0.0)
    for _ in range(40):
        cmd = rng.uniform(-3, 3, 3)
        sig = rng.uniform(-1, 1, 3)
        got_a = ba.apply(cmd).tolist()
        got_s = bs.read(sig).tolist()
        assert got_a == [a.apply(float(c), h) for a, c in zip(acts, cmd, strict=True)]
        assert got_s == [s.read(0.0, float(v)) for s, v in zip(sensors, sig, strict=True)]


def test_batched_kicks_and_holds_follow_the_scalar_schedule() -> None:
    h, n_steps = 0.01, 100
    kicks = [Kick("omega", [0.05, 0.05, 0.304], [1.0, 2.0, -1.0]), Kick("omega", [], [])]
    holds = [Hold("theta", 0.2, 0.3, 0.2, "omega"), Hold("theta", -0.1, 0.0, math.inf, "omega")]
    bk = BatchKicks(kicks, h, n_steps)
    bh = BatchHold(holds, h, n_steps)
    before, after = bh.schedule()
    plant = Pendulum()
    for k in kicks:
        k.reset(np.random.default_rng(0), plant, h, n_steps)
    for hd in holds:
        hd.reset(np.random.default_rng(0), plant, h, n_steps)
    row = np.zeros(2)
    xs = [[1.0, 0.0], [1.0, 0.0]]
    pin_b = pin_a = None
    for k in range(n_steps):
        t = k * h
        for kick, x in zip(kicks, xs, strict=True):
            kick.apply(t, x, [0.0])
        bk.apply(k, row)
        assert row.tolist() == [xs[0][1], xs[1][1]]
        pin_b = before.get(k, pin_b)
        pin_a = after.get(k, pin_a)
        for col, hd in enumerate(holds):
            xb, xa = [1.0, 1.0], [1.0, 1.0]
            hd.apply(t, xb, [0.0])
            hd.after_step(t, xa)
            assert (xb[0] == hd.value) == (pin_b is not None and col in pin_b)
            assert (xa[0] == hd.value) == (pin_a is not None and col in pin_a)
    # every kick was applied once: the row holds their sum
    assert row.tolist() == [2.0, 0.0]


def test_noise_drawn_in_blocks_is_the_noise_drawn_at_once() -> None:
    from robustpid.batch.parts import NoiseBlocks

    sensors = [Sensor(noise_std=0.3), Sensor(), Sensor(noise_std=0.05)]
    reads = 50
    blocks = NoiseBlocks([np.random.default_rng(s) for s in (4, 5, 6)], [0.3, 0.0, 0.05], reads, 7)
    pairs = zip((4, 5, 6), sensors, strict=True)
    want = [draw_noise(np.random.default_rng(s), sn, reads) for s, sn in pairs]
    got = np.array([blocks.row(i).copy() for i in range(reads)])
    assert want[1] is None and not got[:, 1].any()
    assert got[:, 0].tolist() == want[0].tolist()  # type: ignore[union-attr]
    assert got[:, 2].tolist() == want[2].tolist()  # type: ignore[union-attr]


def _scalar_columns(
    plants: list[Any], x: np.ndarray, u: np.ndarray, w: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray]:
    deriv, stepped = [], []
    for col, p in enumerate(plants):
        xs = x[:, col].tolist()
        us, ws = u[:, col].tolist(), w[:, col].tolist()
        deriv.append(p.derivatives(0.0, xs, us, ws))
        p.step(0.0, xs, us, ws, h)
        p.post_step(xs)
        stepped.append(xs)
    return np.array(deriv).T, np.array(stepped).T


def _random_plants(kind: str, rng: np.random.Generator, n: int) -> tuple[list[Any], Any, int]:
    from robustpid import plants as rp
    from robustpid.batch import plants as bpl

    if kind == "cartpole":
        ps = [
            rp.CartPoleParams(cart_mass=a, pole_mass=b, cart_friction=c)
            for a, b, c in zip(
                rng.uniform(0.5, 2, n),
                rng.uniform(0.05, 0.5, n),
                rng.uniform(0, 0.3, n),
                strict=True,
            )
        ]
        return [rp.CartPole(p) for p in ps], bpl.BatchCartPole(ps), 2
    if kind == "altitude":
        ps = [
            rp.AltitudeParams(mass=a, drag=b)
            for a, b in zip(rng.uniform(0.02, 0.05, n), rng.uniform(0, 0.1, n), strict=True)
        ]
        return [rp.Altitude(p) for p in ps], bpl.BatchAltitude(ps), 1
    inductance = None if kind == "dc_motor" else 1e-3
    ps = [
        rp.DCMotorParams(k=a, resistance=b, inductance=inductance)
        for a, b in zip(rng.uniform(0.01, 0.05, n), rng.uniform(1, 8, n), strict=True)
    ]
    return [rp.DCMotor(p) for p in ps], bpl.BatchDCMotor(ps), 1


@pytest.mark.parametrize("kind", ["cartpole", "altitude", "dc_motor", "dc_motor_electrical"])
def test_the_batched_plants_step_as_the_scalar_ones(kind: str) -> None:
    rng = np.random.default_rng(3)
    n = 7
    scalar, batch, n_w = _random_plants(kind, rng, n)
    nx = len(scalar[0].state_names)
    x = rng.uniform(-2, 2, (nx, n))
    if kind == "altitude":
        x[0, :3] = [-0.01, 1e-6, 0.0]  # the ground: below it, and just above it
        x[1, :3] = [-1.0, -5.0, -0.1]
    u = rng.uniform(-1, 1, (1, n))
    w = rng.uniform(-0.5, 0.5, (n_w, n))
    h = 1e-3
    want_d, want_x = _scalar_columns(scalar, x, u, w, h)
    got_d = batch.derivatives(x, u, w)
    assert got_d.ravel().tolist() == pytest.approx(want_d.ravel().tolist(), rel=1e-12, abs=1e-15)
    if kind.startswith("dc_motor"):
        want_y = [p.outputs(0.0, x[:, c].tolist(), u[:, c].tolist()) for c, p in enumerate(scalar)]
        got_y = batch.outputs(x, u).T.ravel().tolist()
        assert got_y == pytest.approx(np.ravel(want_y).tolist(), rel=1e-12, abs=1e-15)
    batch.step(x, u, w, h)
    assert x.ravel().tolist() == pytest.approx(want_x.ravel().tolist(), rel=1e-12, abs=1e-15)
    if kind == "altitude":
        assert want_x[0, 0] == 0.0 and x[0, 0] == 0.0


def test_an_episode_whose_state_turns_non_finite_is_the_scalar_episode(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # a column that turns NaN is run by the scalar simulator (which says how it diverged; here
    # it does not diverge, so its figures are the scalar episode's); the others stay batched
    from robustpid.batch import plants as bpl

    step = bpl.BatchPendulum.step
    calls = []

    def broken(self: Any, x: np.ndarray, u: np.ndarray, w: Any, h: float) -> None:
        step(self, x, u, w, h)
        calls.append(1)
        if len(calls) == 100:
            x[1, 1] = math.nan

    monkeypatch.setattr(bpl.BatchPendulum, "step", broken)
    rig = dataclasses.replace(RIG, episode_s=3.0)
    got = run_episodes("anti_windup", [rig, rig], [4, 6])
    for index, batch in zip((4, 6), got, strict=True):
        _same(batch, run_episode("anti_windup", index, rig))


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_each_batched_episode_is_its_scalar_episode_bit_for_bit(controller: str) -> None:
    # the same operations in the same order: every figure the same float, not only close
    rigs = [dataclasses.replace(r, episode_s=6.0) for r in VARIED]
    indices = [1, 4, 8, 2]
    got = run_episodes(controller, rigs, indices, chunk=3)
    for rig, index, batch in zip(rigs, indices, got, strict=True):
        want = run_episode(controller, index, rig)
        assert batch.keys() == want.keys()
        for key, value in want.items():
            if isinstance(value, float) and value != value:
                assert batch[key] != batch[key], key
            else:
                assert type(batch[key]) is type(value) and batch[key] == value, key


def test_the_episodes_noise_and_motor_equal_the_batched_parts() -> None:
    from robustpid.batch import pendulum as bp_batch
    from robustpid.batch.parts import NoiseBlocks

    stds = [0.05, 0.0, 0.12]
    reads = 700  # several of the episodes' blocks, the last one short
    fast = bp_batch._Noise([np.random.default_rng(s) for s in (3, 4, 5)], stds, reads)
    ref = NoiseBlocks([np.random.default_rng(s) for s in (3, 4, 5)], stds, reads, block=100)
    for i in range(reads):
        assert np.array_equal(fast.row(i), ref.row(i)), i
    acts = [
        Actuator((-1.0, 1.0), lag_s=0.005),
        Actuator((-0.5, 2.0), lag_s=0.02),
        Actuator((-3.0, 3.0), lag_s=0.001),
    ]
    assert bp_batch._Motor.fits(acts)
    assert not bp_batch._Motor.fits([Actuator((-1.0, 1.0))])
    h = 5e-4
    motor, batch = bp_batch._Motor(acts, h), BatchActuator(acts, h)
    batch.reset(0.0)
    rng = np.random.default_rng(0)
    for _ in range(200):
        command = rng.normal(0.0, 2.0, 3)
        assert np.array_equal(motor.apply(command), batch.apply(command))
