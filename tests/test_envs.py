"""swarmforage.envs: the API checkers, RepAtt reproduced through the actions, seeding, episode ends, rendering."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

pytest.importorskip("gymnasium", reason="the rl extra is not installed")
pytest.importorskip("pettingzoo", reason="the rl extra is not installed")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from pettingzoo.test import parallel_api_test  # noqa: E402

from swarmforage import ConfigError, SimConfig, Simulation, simulate  # noqa: E402
from swarmforage.controllers.repatt import tumble_probability  # noqa: E402
from swarmforage.core import rng  # noqa: E402
from swarmforage.envs import (GO_HOME, KEEP, OBS_FIELDS, TARGET, TUMBLE, SwarmForagingEnv,  # noqa: E402
                              SwarmForagingParallelEnv, encode_action)
from swarmforage.modes import ATTRACTION, REPULSION  # noqa: E402

F = {name: j for j, name in enumerate(OBS_FIELDS)}
SMALL = SimConfig.from_dict({"swarm": {"n_robots": 6}, "run": {"max_time": 5.0}})


def repatt_motion(obs: np.ndarray, robot: int, step_key: np.uint64, config: SimConfig, scaled: bool = False) -> int:
    """Algorithm 1's decision of one robot, from its observation and the run's tumble draw (SPEC §5).

    Full → home (delivering there); a target seen → acquire it; else tumble with
    ``P_t = min(1, P_b·G_r·G_a)``, the gains by the signs of ΔI_r, ΔI_a and whether each
    signal is heard, compared with ``rng.uniform(robot_key(step_key(seed, k), i), TUMBLE, 0)``
    — the draw the engine's RepAtt makes for robot i in step k.
    """
    c = config.controller
    if obs[F["carried"]] >= (1.0 if scaled else config.swarm.capacity):  # scaled: carried / capacity
        return GO_HOME
    if obs[F["found"]] > 0:
        return TARGET
    a_m, a_d, r_m, r_d = (c.a_m, c.a_d, c.r_m, c.r_d) if c.kind == "repatt" else (1.0, 1.0, 1.0, 1.0)  # RW: all 1
    p_t = tumble_probability(c.base_tumble, float(obs[F["d_repulsion"]]), float(obs[F["d_attraction"]]),
                             obs[F["hears_repulsion"]] > 0, obs[F["hears_attraction"]] > 0, a_m, a_d, r_m, r_d)
    u = rng.uniform(np.uint64(rng.robot_key(step_key, robot)), rng.TUMBLE, 0)
    return TUMBLE if u < p_t else KEEP


def key_of(seed: int, k: int) -> np.uint64:
    return np.uint64(rng.step_key(np.uint64(seed), np.uint64(k)))


def scripted_parallel_run(config: SimConfig, seed: int, observation: str = "raw"):
    env = SwarmForagingParallelEnv(config, broadcast="scripted", observation=observation)
    obs, _ = env.reset(seed=seed)
    while env.agents:
        ks = key_of(seed, env.step_count)
        obs, *_ = env.step({a: repatt_motion(obs[a], i, ks, config, observation == "scaled")
                            for i, a in enumerate(env.agents)})
    return env.sim.result()


# --------------------------------------------------------------------------- the API checkers
def test_parallel_api_test_passes():
    parallel_api_test(SwarmForagingParallelEnv(SMALL), num_cycles=300)
    parallel_api_test(SwarmForagingParallelEnv(SMALL, broadcast="scripted", pick_reward=0.1), num_cycles=100)


def test_gymnasium_check_env_passes_without_warnings():
    """Scaled observations have finite bounds: the checker has nothing to warn about (made by gym.make)."""
    import gymnasium as gym

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make("swarmforage/Foraging-v0", config=SMALL, render_mode="rgb_array").unwrapped,
                  skip_render_check=False)
        check_env(gym.make("swarmforage/Foraging-v0", config=SMALL, learner=5, broadcast="scripted").unwrapped)
        check_env(gym.make("swarmforage/ForagingPicks-v0").unwrapped)


def test_raw_observations_have_infinite_bounds_only_on_delta_i():
    space = SwarmForagingEnv(SMALL, observation="raw").observation_space
    assert np.isinf(space.high[:2]).all() and np.isfinite(space.high[2:]).all()


# --------------------------------------------------------------------------- RepAtt through the actions
@pytest.mark.parametrize("sections", [
    {"comm": {"queue": 1}},  # ΔI changes sign every step: every decision depends on this step's hearing
    {},  # the study's N100-Q40
    {"controller": {"kind": "rw"}},
], ids=["repatt-N100-Q1", "repatt-N100-Q40", "rw"])
def test_scripted_repatt_through_the_env_gives_the_same_run(sections):
    config = SimConfig.from_dict({**sections, "run": {"stop_fraction": 0.1}})
    seed = 11
    expected = simulate(config, seed)
    got = scripted_parallel_run(config, seed)
    assert not expected.censored and expected.t_90 is not None
    assert got.t_90 == expected.t_90  # identical, not close
    np.testing.assert_array_equal(got.pick_times, expected.pick_times)
    np.testing.assert_array_equal(got.picked_by, expected.picked_by)
    np.testing.assert_array_equal(got.robot_distance, expected.robot_distance)
    assert got.steps == expected.steps and got.delivered == expected.delivered


def test_one_learner_acting_as_repatt_among_scripted_robots_gives_the_same_run():
    config = SimConfig.from_dict({"run": {"stop_fraction": 0.1}})
    seed, learner = 4, 7
    expected = simulate(config, seed)
    env = SwarmForagingEnv(config, learner=learner, broadcast="scripted", observation="raw")
    obs, info = env.reset(seed=seed)
    deliveries = 0
    while True:
        obs, reward, term, trunc, info = env.step(repatt_motion(obs, learner, key_of(seed, info["step"]), config))
        deliveries += reward
        if term or trunc:
            break
    got = env.sim.result()
    assert term and not trunc
    assert got.t_90 == expected.t_90
    np.testing.assert_array_equal(got.pick_times, expected.pick_times)
    assert info["picked"] == expected.picked and info["delivered"] == expected.delivered


def test_no_learner_episode_is_simulate_bit_for_bit():
    """The split step (sense, then act) is the engine's step: a run of scripted robots stepped so equals simulate."""
    config = SimConfig.from_dict({"run": {"max_time": 60.0}})
    expected = simulate(config, 3)
    sim = Simulation(config, 3)
    sim.sense()
    while not sim.done:
        sim.advance(1, sense=True)
    got = sim.result()
    np.testing.assert_array_equal(got.pick_times, expected.pick_times)
    np.testing.assert_array_equal(got.time_in_state, expected.time_in_state)
    np.testing.assert_array_equal(got.broadcast_time, expected.broadcast_time)
    # advancing several steps from a sensed state finishes that step first, then goes on
    sim = Simulation(config, 3)
    sim.advance(17)
    sim.sense()
    sim.sense()  # a second sense before acting does nothing
    sim.advance(10_000)
    np.testing.assert_array_equal(sim.result().pick_times, expected.pick_times)


# --------------------------------------------------------------------------- actions, rewards
def test_chosen_signals_are_broadcast_and_heard():
    env = SwarmForagingParallelEnv(SMALL)
    env.reset(seed=2)
    obs, *_ = env.step({a: encode_action(KEEP, REPULSION) for a in env.agents})
    sim = env.sim
    assert (sim.broadcasts == REPULSION).all()  # this step's hearing phase used the chosen signals
    assert all(o[F["hears_repulsion"]] == 1 and o[F["hears_attraction"]] == 0 for o in obs.values())
    np.testing.assert_array_equal(sim.heard[:, 0], 5)  # each robot hears the 5 others
    obs, *_ = env.step({a: encode_action(KEEP, ATTRACTION) for a in env.agents})
    assert all(o[F["hears_attraction"]] == 1 and o[F["hears_repulsion"]] == 0 for o in obs.values())


def test_rewards_sum_to_the_deliveries_and_shaping_adds_the_picks():
    config = SimConfig.from_dict({"swarm": {"capacity": 1}, "run": {"stop_fraction": 0.05}})  # home after each pick
    for pick_reward in (0.0, 0.5):
        env = SwarmForagingParallelEnv(config, broadcast="scripted", pick_reward=pick_reward, observation="raw")
        obs, _ = env.reset(seed=4)
        total = 0.0
        while env.agents:
            ks = key_of(4, env.step_count)
            obs, rewards, *_ = env.step({a: repatt_motion(obs[a], i, ks, config) for i, a in enumerate(env.agents)})
            total += sum(rewards.values())
        result = env.sim.result()
        assert result.delivered > 0
        assert total == pytest.approx(result.delivered + pick_reward * result.picked)


def test_go_home_delivers_at_the_nest_and_is_keep_when_empty():
    config = SimConfig.from_dict({"world": {"name": "Uniform50m"}, "swarm": {"n_robots": 1}, "run": {"max_time": 300.0}})
    envs = [SwarmForagingParallelEnv(config, observation="raw") for _ in range(2)]
    first = [e.reset(seed=0)[0]["robot_0"] for e in envs]
    assert first[0][F["nest_distance"]] < 1.0 and first[0][F["carried"]] == 0  # starts next to the nest, empty
    a = envs[0].step({"robot_0": encode_action(GO_HOME)})[0]["robot_0"]
    b = envs[1].step({"robot_0": encode_action(KEEP)})[0]["robot_0"]
    np.testing.assert_array_equal(a, b)  # nothing to deliver: it drives on
    env, obs = envs[0], a
    while obs[F["carried"]] == 0:  # drive and acquire until it carries a target
        obs, *_ = env.step({"robot_0": encode_action(TARGET if obs[F["found"]] else KEEP)})
        obs = obs["robot_0"]
    delivered = 0.0
    while env.agents and delivered == 0:
        obs, rewards, *_ = env.step({"robot_0": encode_action(GO_HOME)})
        delivered = rewards["robot_0"]
    assert delivered == 1 and env.sim.carried[0] == 0 and env.sim.delivered_count == 1


def test_actions_of_robots_that_do_not_decide_change_nothing():
    """``deciding == 0`` (pick stop, turn, escape run, pause) means the motion is ignored: two episodes whose
    non-deciding robots get different motions (same signals) stay identical."""
    config = SimConfig.from_dict({"swarm": {"n_robots": 12}, "run": {"max_time": 30.0}})
    envs = [SwarmForagingParallelEnv(config), SwarmForagingParallelEnv(config)]
    obs = [e.reset(seed=5)[0] for e in envs]
    draws = np.random.default_rng(1)
    ignored = 0
    while envs[0].agents:
        base = draws.integers(0, 12, 12)
        other = draws.integers(0, 4, 12)
        busy = np.array([obs[0][a][F["deciding"]] == 0 for a in envs[0].agents])
        ignored += int(busy.sum())
        second = np.where(busy, 3 * other + base % 3, base)  # another motion, the same signal
        obs = [envs[0].step(dict(zip(envs[0].agents, base.tolist())))[0],
               envs[1].step(dict(zip(envs[1].agents, second.tolist())))[0]]
        for a in obs[0]:
            np.testing.assert_array_equal(obs[0][a], obs[1][a])
    assert ignored > 1000  # random actions tumble and turn often: the case is well exercised


# --------------------------------------------------------------------------- seeding, ends, rendering
def rollout(env, seed, steps, action_seed=0):
    draws = np.random.default_rng(action_seed)
    obs, _ = env.reset(seed=seed)
    seq = [np.stack(list(obs.values()))]
    for _ in range(steps):
        if not env.agents:
            break
        obs, *_ = env.step(dict(zip(env.agents, draws.integers(0, 12, len(env.agents)).tolist())))
        seq.append(np.stack(list(obs.values())))
    return np.stack(seq)


def test_reset_seed_gives_the_same_episode():
    env = SwarmForagingParallelEnv(SMALL)
    a = rollout(env, 9, 150)
    b = rollout(env, 9, 150)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, rollout(env, 10, 150))
    # plain resets after a seeded one continue one sequence of seeds, the same each time
    env.reset(seed=3)
    env.reset()
    first = env.episode_seed
    env.reset(seed=3)
    env.reset()
    assert env.episode_seed == first != 3


def test_truncation_at_the_time_limit_and_termination_at_the_stopping_rule():
    env = SwarmForagingParallelEnv(SMALL)  # 5 s: 200 steps, far too short to pick 90 %
    env.reset(seed=1)
    steps = 0
    while env.agents:
        _, _, term, trunc, _ = env.step({a: encode_action(KEEP) for a in env.agents})
        steps += 1
    assert steps == 200 and all(trunc.values()) and not any(term.values())
    config = SimConfig.from_dict({"run": {"stop_fraction": 0.02}})  # 4 of 200 targets
    env = SwarmForagingEnv(config, broadcast="scripted", observation="raw")
    obs, info = env.reset(seed=1)
    while True:
        obs, _, term, trunc, info = env.step(repatt_motion(obs, 0, key_of(1, info["step"]), config))
        if term or trunc:
            break
    assert term and not trunc and info["picked"] == 4
    assert env.sim.time == simulate(config, 1).t_end


def test_rgb_array_frames():
    env = SwarmForagingParallelEnv(SMALL, render_mode="rgb_array", render_size=240)
    env.reset(seed=1)
    first = env.render()
    assert first.shape == (240, 240, 3) and first.dtype == np.uint8
    for _ in range(40):
        env.step({a: encode_action(KEEP) for a in env.agents})
    assert not np.array_equal(env.render(), first)  # the robots moved
    assert SwarmForagingParallelEnv(SMALL).render() is None


def test_bad_options_name_the_field():
    with pytest.raises(ConfigError, match="broadcast"):
        SwarmForagingParallelEnv(SMALL, broadcast="loud")
    with pytest.raises(ConfigError, match="render_mode"):
        SwarmForagingEnv(SMALL, render_mode="ansi")
    with pytest.raises(ConfigError, match="learner"):
        SwarmForagingEnv(SMALL, learner=6)
    env = SwarmForagingParallelEnv(SMALL)
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="action"):
        env.step({a: 12 for a in env.agents})
    with pytest.raises(ConfigError, match="actions"):
        env.step({"robot_0": 0})
    with pytest.raises(ConfigError, match="seed"):
        SwarmForagingEnv(SMALL).reset(seed=-1)
    with pytest.raises(ConfigError, match="pick_reward"):
        SwarmForagingParallelEnv(SMALL, pick_reward=float("nan"))
