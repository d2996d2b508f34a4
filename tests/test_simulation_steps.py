"""The step API: ``simulate`` is a loop of ``Simulation.advance`` (bit for bit), the views are read-only,
and a decision override changes only the overridden robot's path, and nothing before it."""

from __future__ import annotations

import numpy as np
import pytest

from swarmforage import ConfigError, SimConfig, Simulation, simulate
from swarmforage.modes import DRIVE, HOLD, STATE_NAMES

CONFIGS = {
    "repatt": SimConfig().replace(swarm={"n_robots": 12}, run={"max_time": 120.0}),
    "rw-original": SimConfig.from_profile("original", controller={"kind": "rw"}, swarm={"n_robots": 12},
                                          run={"max_time": 120.0}),
}


@pytest.mark.parametrize("name", list(CONFIGS))
def test_simulate_equals_a_loop_of_advance(name):
    cfg = CONFIGS[name]
    whole = simulate(cfg, 5)
    sim = Simulation(cfg, 5)
    sizes = [1, 7, 40, 333]
    k = 0
    while not sim.done:
        sim.advance(sizes[k % len(sizes)])
        k += 1
    assert sim.result().to_json() == whole.to_json()


def test_fingerprint_through_the_step_api():
    sim = Simulation(SimConfig(), 7)
    while not sim.done:
        sim.advance(400)
    assert sim.result().t_90 == pytest.approx(431.525, abs=1e-9)  # docs/performance.md fingerprints


def test_views_are_read_only_and_shaped():
    cfg = CONFIGS["repatt"]
    sim = Simulation(cfg, 1)
    sim.advance(200)
    n, T = cfg.swarm.n_robots, len(sim.targets)
    assert sim.positions.shape == (n, 2) and sim.headings.shape == (n,) and sim.modes.shape == (n,)
    assert sim.intensities.shape == (n, 2) and sim.intensity_changes.shape == (n, 2) and sim.picked.shape == (T,)
    assert len(sim.seen) == n and sim.time == pytest.approx(200 * cfg.run.dt)
    assert set(np.unique(sim.modes)) <= set(range(len(STATE_NAMES)))
    with pytest.raises(ValueError):
        sim.positions[0, 0] = 1.0
    with pytest.raises(ValueError):
        sim.modes[0] = 2


def test_override_changes_that_robot_only_and_nothing_before():
    cfg = SimConfig().replace(controller={"kind": "rw"}, swarm={"n_robots": 12}, run={"max_time": 60.0})
    a, b = Simulation(cfg, 3), Simulation(cfg, 3)
    a.advance(100)
    b.advance(100)
    np.testing.assert_array_equal(a.positions, b.positions)  # nothing before the override differs
    # a robot that will decide in the next step: searching, no committed motion
    sw = b._run.st.swarm
    free = [i for i in range(12) if sw.mode[i] == 0 and sw.turn_left[i] == 0 and sw.pause_left[i] == 0]
    r = free[0]
    b.override([r], DRIVE, heading=float(a.headings[r]) + 1.0)
    before = a.positions.copy()
    a.advance(1)
    b.advance(1)
    changed = np.flatnonzero(np.any(a.positions != b.positions, axis=1) | (a.headings != b.headings))
    assert list(changed) == [r]
    assert not np.array_equal(b.positions[r], before[r])  # it drove on the new heading
    b.override([r], HOLD)  # overrides are for one step: HOLD now keeps it in place for this step only
    p = b.positions[r].copy()
    b.advance(1)
    np.testing.assert_array_equal(b.positions[r], p)


def test_override_validates():
    sim = Simulation(CONFIGS["repatt"], 0)
    with pytest.raises(ConfigError, match="decision"):
        sim.override([0], 10_000)
    with pytest.raises(ConfigError, match="robots"):
        sim.override([99], DRIVE)
    with pytest.raises(ConfigError, match="steps"):
        sim.advance(-1)
