"""swarmforage.envs, issue 24: the picks task, decision-level steps, bounds, masks, rewards, plumbing, batched worlds."""

from __future__ import annotations

import pickle
import time
import warnings

import numpy as np
import pytest

pytest.importorskip("gymnasium", reason="the rl extra is not installed")
pytest.importorskip("pettingzoo", reason="the rl extra is not installed")

import gymnasium as gym  # noqa: E402
from pettingzoo.test import api_test, parallel_seed_test, render_test  # noqa: E402
from pettingzoo.utils.conversions import parallel_to_aec  # noqa: E402

from swarmforage import ConfigError, SimConfig, simulate  # noqa: E402
from swarmforage.envs import (GO_HOME, KEEP, OBS_FIELDS, TARGET, SwarmForagingBatchedParallelEnv,  # noqa: E402
                              SwarmForagingEnv, SwarmForagingParallelEnv, SwarmForagingVectorEnv, encode_action)
from swarmforage.envs.render import LEARNER_COLOUR  # noqa: E402

F = {name: j for j, name in enumerate(OBS_FIELDS)}
SMALL = SimConfig.from_dict({"swarm": {"n_robots": 6}, "run": {"max_time": 5.0}})
PICKS_SHORT = SimConfig.from_dict({"world": {"name": "Uniform50m"}, "run": {"max_time": 20.0, "stop_fraction": 1.0}})


def greedy(obs: np.ndarray, mask: np.ndarray, signals: int = 1) -> int:
    """A simple forager on scaled observations: full → home, a target it may pick → acquire, else drive on
    (``signals``: 3 for ``a = 3·motion + signal``, silent; 1 for scripted signals, ``a = motion``)."""
    if obs[F["carried"]] >= 1.0:
        return signals * GO_HOME
    if mask[signals * TARGET]:
        return signals * TARGET
    return signals * KEEP


# --------------------------------------------------------------------------- the checkers
def test_pettingzoo_seed_render_and_aec_api_tests_pass():
    parallel_seed_test(lambda: SwarmForagingParallelEnv(SMALL), num_cycles=50)
    render_test(lambda render_mode=None: parallel_to_aec(SwarmForagingParallelEnv(SMALL, render_mode=render_mode)))
    api_test(parallel_to_aec(SwarmForagingParallelEnv(SMALL)), num_cycles=50)
    api_test(parallel_to_aec(SwarmForagingParallelEnv(PICKS_SHORT, task="picks")), num_cycles=50)


def test_stable_baselines3_check_env_passes_without_warnings():
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker", reason="the rl-train extra is not installed")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3.check_env(SwarmForagingEnv(task="picks"))
        sb3.check_env(SwarmForagingEnv(SMALL))


# --------------------------------------------------------------------------- the picks task
def test_the_picks_task_is_one_argument_and_a_registered_id():
    env = gym.make("swarmforage/ForagingPicks-v0")
    inner = env.unwrapped
    assert isinstance(inner, SwarmForagingEnv) and inner.options.task == "picks"
    assert inner.config.world.name == "Uniform50m" and inner.config.run.max_time == 120.0
    assert inner.options.stepping == "decision" and inner.options.weights == {"picks": 1.0}
    assert SwarmForagingParallelEnv(task="picks").config == inner.config
    # an explicit option wins over the task's
    assert SwarmForagingEnv(task="picks", stepping="sim", reward="deliveries").options.weights == {"deliveries": 1.0}
    with pytest.raises(ConfigError, match="task"):
        SwarmForagingEnv(task="chess")


def test_decision_level_steps_skip_only_steps_where_the_learner_cannot_act():
    """Each step ends where the learner's action takes effect again (``deciding``); the skipped steps are reported
    and add up, with the steps made, to the simulated time."""
    env = SwarmForagingEnv(PICKS_SHORT, task="picks")
    obs, info = env.reset(seed=3)
    rng = np.random.default_rng(0)
    steps = skipped = 0
    elapsed = 0.0
    while True:
        obs, _, term, trunc, info = env.step(int(rng.choice(np.flatnonzero(info["action_mask"]))))
        steps += 1
        skipped += info["skipped"]
        elapsed += info["elapsed"]
        if term or trunc:
            break
        assert info["deciding"] and obs[F["deciding"]] == 1.0
    assert trunc and env.sim.time == pytest.approx(20.0)
    assert steps + skipped == env.sim.step_count == 800
    assert elapsed == pytest.approx(20.0)
    assert skipped > steps  # turns, pick stops, 1 s runs: far fewer decisions than simulation steps


def test_decision_level_steps_are_the_same_run_as_holding_each_action_step_by_step():
    """Decision-level stepping only cuts the run differently: a 25 ms-step episode that repeats each chosen motion
    until the decision-level one would choose again gives the same run, bit for bit."""
    config = SimConfig.from_dict({"world": {"name": "Uniform50m"}, "run": {"max_time": 90.0, "stop_fraction": 1.0}})
    coarse = SwarmForagingEnv(config, task="picks", broadcast="scripted", learner=2)
    obs, info = coarse.reset(seed=8)
    chosen = []  # (simulation step, action) of each decision
    while True:
        a = greedy(obs, info["action_mask"])
        chosen.append((info["step"], a))
        obs, _, term, trunc, info = coarse.step(a)
        if term or trunc:
            break
    fine = SwarmForagingEnv(config, task="picks", broadcast="scripted", learner=2, stepping="sim")
    fine.reset(seed=8)
    held = dict(chosen)
    a = chosen[0][1]
    while True:  # the held TARGET / GO_HOME / KEEP is what the decision-level env carries out between decisions
        a = held.get(fine.sim.step_count, a)
        _, _, term, trunc, _ = fine.step(a)
        if term or trunc:
            break
    got, expected = fine.sim.result(), coarse.sim.result()
    np.testing.assert_array_equal(got.pick_times, expected.pick_times)
    np.testing.assert_array_equal(got.robot_distance, expected.robot_distance)
    assert expected.robot_picks[2] > 0  # the learner did pick: the options were exercised


def test_observations_stay_in_their_finite_bounds():
    env = SwarmForagingParallelEnv(PICKS_SHORT, task="picks")
    obs, _ = env.reset(seed=1)
    space = env.observation_space("robot_0")
    assert np.isfinite(space.low).all() and np.isfinite(space.high).all()
    rng = np.random.default_rng(2)
    seen = []
    while env.agents:
        obs, *_ = env.step(dict(zip(env.agents, rng.integers(0, 12, 36).tolist())))
        seen.append(np.stack(list(obs.values())))
    seen = np.concatenate(seen)
    assert (seen >= space.low).all() and (seen <= space.high).all()
    assert np.abs(seen[:, F["d_repulsion"]]).max() > 0.3  # the squashing keeps the signal, not just its sign


def test_masks_follow_deciding():
    env = SwarmForagingParallelEnv(PICKS_SHORT, task="picks")
    obs, infos = env.reset(seed=4)
    rng = np.random.default_rng(3)
    keep_only = np.array([m == KEEP for m in range(4) for _ in range(3)])
    busy = 0
    while env.agents:
        for a in env.agents:
            mask = infos[a]["action_mask"]
            assert mask.dtype == np.int8 and mask[keep_only].all()
            if obs[a][F["deciding"]] == 0:
                assert not mask[~keep_only].any()
                busy += 1
            elif obs[a][F["found"]] == 0:
                assert not mask[3 * TARGET:3 * TARGET + 3].any()  # TARGET with nothing seen would be KEEP
        obs, _, _, _, infos = env.step(dict(zip(env.agents, rng.integers(0, 12, 36).tolist())))
    assert busy > 100


# --------------------------------------------------------------------------- rewards
def test_reward_terms_add_up_to_the_runs_counts():
    config = SimConfig.from_dict({"world": {"name": "Uniform50m"}, "swarm": {"capacity": 1},
                                  "run": {"max_time": 60.0, "stop_fraction": 0.02}})  # 4 targets, home after each
    reward = {"picks": 1.0, "deliveries": 10.0, "team_picks": 100.0, "team_deliveries": 1000.0, "time": 1.0}
    env = SwarmForagingParallelEnv(config, reward=reward, stepping="decision", broadcast="scripted")
    obs, infos = env.reset(seed=5)
    totals = {a: 0.0 for a in env.agents}
    while env.agents:
        obs, rewards, term, trunc, infos = env.step({a: greedy(obs[a], infos[a]["action_mask"]) for a in env.agents})
        for a, r in rewards.items():
            totals[a] += r
    res = env.sim.result()
    assert all(term.values()) and res.t_90 == res.t_end  # the time term's sum is −t_90 at the stopping rule
    team = 100.0 * res.picked + 1000.0 * res.delivered - res.t_90
    for i, a in enumerate(env.possible_agents):
        # own deliveries: capacity 1, so a robot delivers what it picked unless it still carries it
        own = res.robot_picks[i] + 10.0 * (res.robot_picks[i] - env.sim.carried[i])
        assert totals[a] == pytest.approx(own + team, abs=1e-6)
    with pytest.raises(ConfigError, match="reward"):
        SwarmForagingEnv(SMALL, reward="smiles")
    with pytest.raises(ConfigError, match=r"reward\['time'\]"):
        SwarmForagingEnv(SMALL, reward={"time": float("inf")})


# --------------------------------------------------------------------------- plumbing
def test_state_is_in_the_state_space():
    env = SwarmForagingParallelEnv(SMALL)
    env.reset(seed=0)
    for _ in range(20):
        env.step({a: encode_action(KEEP, 1) for a in env.agents})
    s = env.state()
    assert env.state_space.contains(s)
    assert s.shape == (6 * 7 + 200 + 1,)


def test_envs_pickle_before_and_after_reset():
    for env in (SwarmForagingEnv(SMALL), SwarmForagingParallelEnv(SMALL), SwarmForagingVectorEnv(2, SMALL)):
        env.reset(seed=1)
        copy = pickle.loads(pickle.dumps(env))
        obs, _ = copy.reset(seed=1)
        again, _ = env.reset(seed=1)
        np.testing.assert_array_equal(obs if not isinstance(obs, dict) else obs["robot_0"],
                                      again if not isinstance(again, dict) else again["robot_0"])


def test_steps_after_the_end_are_refused_saying_how_it_ended():
    env = SwarmForagingEnv(SMALL)
    env.reset(seed=0)
    while True:
        *_, term, trunc, _ = env.step(0)
        if term or trunc:
            break
    with pytest.raises(ConfigError, match=r"after the episode ended \(truncated at t = 5 s"):
        env.step(0)
    par = SwarmForagingParallelEnv(SMALL)
    with pytest.raises(ConfigError, match="before reset"):
        par.step({})
    par.reset(seed=0)
    while par.agents:
        par.step({a: 0 for a in par.agents})
    with pytest.raises(ConfigError, match="after the episode ended.*run.max_time"):
        par.step({a: 0 for a in par.possible_agents})


@pytest.mark.parametrize("bad", [None, 2**70, np.array([1, 2]), 1.5, "3", True, -1, 12])
def test_bad_actions_are_one_line_errors_naming_the_action(bad):
    env = SwarmForagingEnv(SMALL)
    env.reset(seed=0)
    with pytest.raises(ConfigError, match=r"^action = .*: must be an integer action code in \[0, 12\)$"):
        env.step(bad)
    par = SwarmForagingParallelEnv(SMALL)
    par.reset(seed=0)
    with pytest.raises(ConfigError, match=r"^actions\['robot_0'\] = "):
        par.step({a: bad for a in par.agents})
    vec = SwarmForagingVectorEnv(2, SMALL)
    vec.reset(seed=0)
    with pytest.raises(ConfigError, match="actions"):
        vec.step(np.array([bad, 0], dtype=object))
    env.step(np.int64(3))  # NumPy integers and one-element integer arrays are actions
    env.step(np.array([5]))


def test_rgb_frames_mark_the_learner_and_render_human_is_handled():
    env = SwarmForagingEnv(SMALL, learner=2, render_mode="rgb_array")
    env.reset(seed=1)
    frame = env.render()
    assert frame.shape == (480, 480, 3) and frame.dtype == np.uint8
    magenta = (frame == np.array([int(LEARNER_COLOUR[k:k + 2], 16) for k in (1, 3, 5)])).all(axis=2)
    assert magenta.sum() > 20
    t0 = time.perf_counter()
    for _ in range(10):
        env.step(0)
        env.render()
    print(f"rendering: {(time.perf_counter() - t0) / 10 * 1e3:.1f} ms per frame (benchmarks/bench_envs.py measures it)")
    par = SwarmForagingParallelEnv(SMALL, render_mode="rgb_array")
    par.reset(seed=1)
    f2 = par.render()
    assert not (f2 == np.array([int(LEARNER_COLOUR[k:k + 2], 16) for k in (1, 3, 5)])).all(axis=2).any()
    human = SwarmForagingEnv(SMALL, render_mode="human")  # headless (Agg): shows nothing, returns None
    human.reset(seed=0)
    assert human.render() is None


# --------------------------------------------------------------------------- batched worlds
def test_vector_env_is_made_by_make_vec_and_equals_single_envs():
    vec = gym.make_vec("swarmforage/Foraging-v0", num_envs=3, config=SMALL, stepping="decision")
    assert isinstance(vec, SwarmForagingVectorEnv)
    obs, infos = vec.reset(seed=20)
    singles = [SwarmForagingEnv(SMALL, stepping="decision") for _ in range(3)]
    single_obs = [e.reset(seed=20 + b)[0] for b, e in enumerate(singles)]
    np.testing.assert_array_equal(obs, np.stack(single_obs))
    rng = np.random.default_rng(5)
    ended = np.zeros(3, dtype=bool)
    for _ in range(400):
        actions = rng.integers(0, 12, 3)
        obs, rewards, term, trunc, infos = vec.step(actions)
        for b, e in enumerate(singles):
            if ended[b]:
                continue
            o, r, t1, t2, info = e.step(int(actions[b]))
            assert r == rewards[b] and t1 == term[b] and t2 == trunc[b]
            if t1 or t2:
                ended[b] = True
                np.testing.assert_array_equal(infos["final_obs"][b], o)  # the world was reset in the same step
            else:
                np.testing.assert_array_equal(obs[b], o)
                assert info["skipped"] == infos["skipped"][b]
        if ended.all():
            break
    assert ended.all()


def test_batched_parallel_env_equals_parallel_envs():
    batch = SwarmForagingBatchedParallelEnv(2, PICKS_SHORT, task="picks")
    obs, infos = batch.reset(seed=30)
    envs = [SwarmForagingParallelEnv(PICKS_SHORT, task="picks") for _ in range(2)]
    for b, e in enumerate(envs):
        o, _ = e.reset(seed=30 + b)
        np.testing.assert_array_equal(obs[b], np.stack(list(o.values())))
    rng = np.random.default_rng(6)
    while any(e.agents for e in envs):
        actions = rng.integers(0, 12, (2, 36))
        obs, rewards, term, trunc, infos = batch.step(actions)
        for b, e in enumerate(envs):
            if not e.agents:
                continue
            o, r, t1, t2, _ = e.step(dict(zip(e.agents, actions[b].tolist())))
            last = np.stack(list(o.values()))
            if all(t1.values()) or all(t2.values()):
                k = list(infos["final_worlds"]).index(b)  # reset in the same step: its last observation is kept
                np.testing.assert_array_equal(infos["final_obs"][k], last)
                assert infos["final_picked"][k] == e.sim.picked_count
            else:
                np.testing.assert_array_equal(obs[b], last)
            np.testing.assert_array_equal(rewards[b], list(r.values()))
    with pytest.raises(ConfigError, match="actions"):
        batch.step(np.zeros((2, 35), dtype=np.int64))
    with pytest.raises(ConfigError, match="num_envs"):
        SwarmForagingBatchedParallelEnv(0, SMALL)


def test_scripted_repatt_through_scaled_observations_gives_simulate():
    """The default (scaled) observations keep what RepAtt's rule reads: its run through them is simulate's."""
    from tests.test_envs import scripted_parallel_run

    config = SimConfig.from_dict({"comm": {"queue": 1}, "run": {"stop_fraction": 0.1}})
    expected = simulate(config, 11)
    got = scripted_parallel_run(config, 11, observation="scaled")
    assert got.t_90 == expected.t_90
    np.testing.assert_array_equal(got.pick_times, expected.pick_times)
