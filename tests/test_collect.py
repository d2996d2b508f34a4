"""Per-step collection (swarmforage.collect): never changes a result; samples when documented; each
built-in reporter agrees with an independent computation from the run's recording or result."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmforage import ConfigError, SimConfig, Simulation, simulate
from swarmforage.collect import (BUILTIN, COLUMNS, Collect, columns_from_frame, decode_collected, encode_collected,
                                 frame_from_columns, register_reporter)
from swarmforage.modes import SIGNAL_NAMES, STATE_NAMES

# 9 robots for 120 s: a few picks and deliveries, both signals broadcast (RepAtt N100-Q40)
SMALL = SimConfig.from_profile("paper", swarm={"n_robots": 9}, run={"max_time": 120.0})


@pytest.mark.parametrize("config, every", [
    (SMALL, 40),
    (SMALL, 7),  # not a divisor of anything: samples never align with other chunking
    (SMALL.replace(controller={"kind": "rw"}), 1),
    (SimConfig.from_profile("original", world={"name": "Uniform50m"}, swarm={"n_robots": 6},
                            run={"max_time": 60.0}), 40),
])
def test_collecting_changes_no_result(config, every):
    plain = simulate(config, 11)
    collected = simulate(config, 11, collect=every)
    assert collected.to_json() == plain.to_json()
    assert collected.collected is not None and plain.collected is None
    # also combined with a recording and progress callbacks (three different chunkings at once)
    both = simulate(config, 11, collect=every, record_every=0.3, progress=lambda p: None, progress_every=2.5)
    assert both.to_json() == plain.to_json()
    assert both.collected.equals(collected.collected)


def test_samples_at_zero_every_k_and_last_step():
    r = simulate(SMALL.replace(run={"max_time": 10.0}), 3, collect=Collect(every=150))
    steps = sorted(r.collected["step"].unique())
    assert steps == [0, 150, 300, 400]  # 10 s = 400 steps at dt = 0.025 s: the last one is not a multiple
    df = r.collected
    assert list(df.columns) == list(COLUMNS)
    assert np.allclose(df["time"], df["step"] * 0.025)
    expected = (["picked", "delivered"] + [f"robots.{s}" for s in STATE_NAMES]
                + [f"broadcasting.{s}" for s in SIGNAL_NAMES] + [f"intensity.{s}" for s in SIGNAL_NAMES] + ["area"])
    assert list(df["reporter"].cat.categories) == expected
    assert (df.groupby("step").size() == len(expected)).all()
    assert df["robot"].isna().all()


def test_builtin_reporters_agree_with_the_recording_and_the_result():
    every = 40  # 1 s; the recording below snapshots at the same instants
    # 300 s: seed 3 picks 30 targets and delivers 25 (enough to see both counts move)
    r = simulate(SMALL.replace(run={"max_time": 300.0}), 3, collect=every, record_every=every * SMALL.run.dt)
    rec, df = r.recording, r.collected
    wide = df.pivot(index="step", columns="reporter", values="value")
    frame_steps = np.rint(rec.times / SMALL.run.dt).astype(int)
    assert list(wide.index) == list(frame_steps)
    n = SMALL.swarm.n_robots
    for k, name in enumerate(STATE_NAMES):
        assert (wide[f"robots.{name}"].to_numpy() == (rec.state == k).sum(axis=1)).all()
    for k, name in enumerate(SIGNAL_NAMES):
        assert (wide[f"broadcasting.{name}"].to_numpy() == (rec.broadcast == k + 1).sum(axis=1)).all()
    assert (wide["picked"].to_numpy() == rec.picked.sum(axis=1)).all()
    # final values are the result's
    assert wide["picked"].iloc[-1] == r.picked and wide["delivered"].iloc[-1] == r.delivered
    assert r.picked > 0 and r.delivered > 0  # the checks above saw real picks
    assert (np.diff(wide["delivered"].to_numpy()) >= 0).all()
    assert (wide["delivered"] <= wide["picked"]).all()
    # area: the fraction of 1 m cells that held a robot centre at one of these instants, recomputed here
    side = SMALL.world.arena_side
    cells = math.ceil(side)
    seen = np.zeros((cells, cells), bool)
    area = []
    for pos in rec.pos:
        ij = np.clip(np.floor(pos + side / 2).astype(int), 0, cells - 1)
        seen[ij[:, 0], ij[:, 1]] = True
        area.append(seen.mean())
    assert np.array_equal(wide["area"].to_numpy(), np.array(area))
    assert 0 < area[-1] <= 1
    # intensities: finite, non-negative means; RepAtt's robots broadcast, so some repulsion is heard
    for name in SIGNAL_NAMES:
        v = wide[f"intensity.{name}"].to_numpy()
        assert np.isfinite(v).all() and (v >= 0).all()
    assert wide["intensity.repulsion"].max() > 0
    assert (wide[[f"robots.{s}" for s in STATE_NAMES]].sum(axis=1) == n).all()


def test_intensity_is_the_mean_filtered_intensity_of_the_step_api():
    sim = Simulation(SMALL, 2, collect=Collect(every=10, reporters=("intensity",)))
    seen = {}
    while sim.step_count < 400:
        sim.advance(10)
        seen[sim.step_count] = sim.intensities.mean(axis=0).copy()
    df = sim.collected
    for name_k, name in enumerate(SIGNAL_NAMES):
        got = df[df.reporter == f"intensity.{name}"].set_index("step")["value"]
        for step, means in seen.items():
            # summed in robot order by the compiled pass, pairwise by numpy: equal to rounding
            assert got[step] == pytest.approx(means[name_k], rel=1e-13, abs=1e-300)


def test_step_api_collects_at_multiples_across_calls():
    sim = Simulation(SMALL, 1, collect=Collect(every=5, reporters=("picked",)))
    assert list(sim.collected["step"]) == [0]
    assert sim.advance(12) == 12
    assert list(sim.collected["step"]) == [0, 5, 10]
    sim.advance(3)
    assert list(sim.collected["step"]) == [0, 5, 10, 15]
    assert Simulation(SMALL, 1).collected is None


def _mean_x(sim):
    return float(sim.positions[:, 0].mean())


def test_user_reporters_by_name_and_inline_with_scalar_mapping_and_per_robot_values():
    register_reporter("test_mean_x", _mean_x)
    spec = Collect(every=40, reporters=("picked", "test_mean_x"),
                   extra={"carried": lambda sim: sim.carried.copy(),
                          "extent": lambda sim: {"min": sim.positions.min(), "max": sim.positions.max()}})
    r = simulate(SMALL.replace(run={"max_time": 20.0}), 4, collect=spec, record_every=1.0)
    df = r.collected
    assert set(df.reporter.cat.categories) == {"picked", "test_mean_x", "carried", "extent.min", "extent.max"}
    mean_x = df[df.reporter == "test_mean_x"]["value"].to_numpy()
    assert np.allclose(mean_x, r.recording.pos[:, :, 0].mean(axis=1), rtol=0, atol=0)
    carried = df[df.reporter == "carried"]
    assert list(carried["robot"].unique()) == list(range(SMALL.swarm.n_robots))
    assert (carried.groupby("step").size() == SMALL.swarm.n_robots).all()
    assert np.array_equal(carried.pivot(index="step", columns="robot", values="value").to_numpy(),
                          r.recording.carried.astype(float))


def test_bad_collect_options_and_reporters_name_the_field():
    with pytest.raises(ConfigError, match="collect.every"):
        Collect(every=0)
    with pytest.raises(ConfigError, match="collect.reporters"):
        Collect(reporters=("nonexistent",))
    with pytest.raises(ConfigError, match="collect"):
        simulate(SMALL, 1, collect=2.5)
    with pytest.raises(ConfigError, match="built-in"):
        register_reporter("picked", _mean_x)
    with pytest.raises(ConfigError, match="reporter bad"):
        simulate(SMALL.replace(run={"max_time": 1.0}), 1, collect=Collect(extra={"bad": lambda sim: "text"}))


def test_encoded_columns_round_trip_exactly():
    r = simulate(SMALL.replace(run={"max_time": 20.0}), 9, collect=Collect(every=40, extra={"x": lambda s: s.headings.copy()}))
    cols = columns_from_frame(r.collected, SMALL.run.dt)
    back = frame_from_columns(decode_collected(encode_collected(cols)))
    assert back.equals(r.collected)
    assert tuple(BUILTIN) == ("picked", "delivered", "robots", "broadcasting", "intensity", "area")


def _collected_both_ways(config, seed, spec, chunks=None):
    """The collected frame with the built-ins sampled inside the kernel, and by the Python loop
    that returns from the kernel at every sample (the reference)."""
    from swarmforage.collect import Collector

    frames = []
    for in_kernel in (True, False):
        sim = Simulation(config, seed)
        sim._collector = Collector(spec, sim, in_kernel=in_kernel)
        assert sim._collector.in_kernel is in_kernel
        sim._collector.sample(sim)
        for steps in (chunks or [10 ** 9]):
            sim.advance(steps)
        while not sim.done:
            sim.advance(10 ** 9)
        frames.append(sim.collected)
    return frames


@pytest.mark.parametrize("config, spec, chunks", [
    (SMALL, Collect(40), None),
    (SMALL, Collect(7), [1, 2, 30, 7, 100]),  # odd step-API calls across sample boundaries
    (SMALL.replace(controller={"kind": "rw"}), Collect(3, reporters=("area", "picked")), None),
    (SimConfig.from_profile("original", world={"name": "Uniform50m"}, swarm={"n_robots": 6},
                            run={"max_time": 60.0}), Collect(40, reporters=("intensity", "robots")), [399, 1]),
    (SimConfig().replace(run={"max_time": 60.0}, vision={"p_s2s": 0.9, "p_u2s": 0.3}), Collect(1), None),  # every step
])
def test_kernel_sampling_equals_the_python_reference(config, spec, chunks, monkeypatch):
    import swarmforage.collect as collect_module

    monkeypatch.setattr(collect_module, "_BUFFER_ROWS", 5)  # many buffer refills per run
    fast, slow = _collected_both_ways(config, 5, spec, chunks)
    assert len(fast) > 0
    assert fast.equals(slow), (fast.compare(slow) if fast.shape == slow.shape else (fast.shape, slow.shape))


def test_a_python_reporter_makes_the_run_sample_from_python_with_the_same_builtin_values():
    spec = Collect(40, extra={"clock": lambda sim: sim.time})
    sim = Simulation(SMALL, 2, collect=spec)
    assert not sim._collector.in_kernel
    mixed = simulate(SMALL, 2, collect=spec).collected
    builtins = simulate(SMALL, 2, collect=40).collected
    kept = mixed[mixed.reporter != "clock"].reset_index(drop=True)
    kept["reporter"] = kept["reporter"].cat.remove_unused_categories()
    assert kept.equals(builtins)
    clock = mixed[mixed.reporter == "clock"]
    assert np.array_equal(clock["value"].to_numpy(), clock["time"].to_numpy())
