"""The ``mlp`` controller: its config section, and its compiled decisions against a slow NumPy network.

The reference (:func:`numpy_inputs`, :func:`numpy_forward`, :func:`numpy_choice`) computes each
deciding robot's inputs from the simulation's public views alone (what the environments'
observation reads, docs/envs.md), with the run's random draws from the pure-Python
``tests/reference.RefRng``, evaluates the network with NumPy matrix products and takes the
argmaxes; the compiled controller's inputs, outputs and choices are read from its state
``cs`` after the step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmforage import ConfigError, SimConfig, simulate
from swarmforage.core import rng as krng
from swarmforage.controllers.mlp_config import (INPUT_FIELDS, N_INPUTS, N_OUTPUTS, MLPConfig, flatten, hand_weights, n_weights,
                                    unflatten)
from swarmforage.modes import ACQUIRE, AVOID, HOME, PICK, SEARCH
from swarmforage.simulation import Simulation

from .reference import RefRng


def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def random_config(seed: int, hidden: int = 6, scale: float = 1.0, **controller) -> SimConfig:
    g = np.random.default_rng(seed)
    w = g.normal(0.0, scale, n_weights(hidden))
    return SimConfig.from_dict({"controller": {"kind": "mlp", "hidden": hidden,
                                               "weights": [list(r) for r in unflatten(w, hidden)], **controller},
                                "comm": {"noise": 0.5, "queue": 4}, "run": {"max_time": 3600.0}})


def numpy_inputs(sim: Simulation, cfg: SimConfig, robots: np.ndarray, avoided: np.ndarray) -> np.ndarray:
    """(len(robots), N_INPUTS): mlp_config's input table, from the views before the act phase."""
    c = cfg.controller
    pos, heading, found = sim.positions, sim.headings, sim.found
    x = np.zeros((robots.size, N_INPUTS))
    tis = sim._run.st.tallies.tis  # the engine's steps-in-mode tally (RunResult.time_in_state)
    for r, i in enumerate(robots):
        x[r, 0:2] = np.tanh(sim.intensity_changes[i] / c.di_scale)
        x[r, 2:4] = sim.heard[i] > 0
        f = found[i]
        x[r, 4] = f / (1.0 + f)
        if f:
            seen = sim.seen_table[i, :f]
            rel = sim.targets[seen] - pos[i]
            q = np.argmin(rel[:, 0] ** 2 + rel[:, 1] ** 2)
            b = _wrap(math.atan2(rel[q, 1], rel[q, 0]) - heading[i])
            x[r, 5] = math.hypot(*rel[q]) / cfg.vision.range_m
            x[r, 6:8] = math.sin(b), math.cos(b)
        x[r, 8] = sim.carried[i] / cfg.swarm.capacity
        now = tis[i, AVOID] + (sim.modes[i] == AVOID)  # the act phase counts this step's mode first
        x[r, 9] = float(now != avoided[i])
        avoided[i] = now
        x[r, 10] = math.hypot(*pos[i]) / (cfg.world.arena_side / 2.0)
        b = _wrap(math.atan2(-pos[i, 1], -pos[i, 0]) - heading[i])
        x[r, 11:13] = math.sin(b), math.cos(b)
        draws = RefRng(sim.seed, sim.step_count, int(i))
        x[r, 13] = -math.log(1.0 - draws.uniform(krng.TUMBLE, 0)) / 4.0
        x[r, 14] = 2.0 * draws.uniform(krng.TUMBLE, 1) - 1.0
    return x


def numpy_forward(cfg: SimConfig, x: np.ndarray) -> np.ndarray:
    c = cfg.controller
    w_h = np.array(c.weights[:c.hidden])
    w_o = np.array(c.weights[c.hidden:])
    h = np.tanh(x @ w_h[:, :-1].T + w_h[:, -1])
    return h @ w_o[:, :-1].T + w_o[:, -1]


def rollout(cfg: SimConfig, seed: int, steps: int):
    """Yield ``(robots, x, o, cs, sim)`` for each step: the deciding robots, the reference's inputs and
    outputs, and the controller state after the step."""
    sim = Simulation(cfg, seed)
    avoided = np.zeros(cfg.swarm.n_robots, dtype=np.int64)
    sim.sense()
    for _ in range(steps):
        if sim.done:
            return
        robots = np.flatnonzero(sim.deciding)
        x = numpy_inputs(sim, cfg, robots, avoided)
        o = numpy_forward(cfg, x)
        before = {"carried": sim.carried.copy()}
        sim.advance(1, sense=False)
        yield robots, x, o, sim.controller_state, sim, before
        sim.sense()


def clear_argmax(v: np.ndarray) -> int | None:
    """The first argmax of ``v``, or ``None`` when the runner-up is within 1e-9 (a tie float rounding could flip)."""
    m = int(np.argmax(v))
    rest = np.delete(v, m)
    return None if rest.size and v[m] - rest.max() < 1e-9 else m


@pytest.mark.parametrize("wseed", [1, 2, 3])
def test_compiled_decisions_equal_a_numpy_network_on_random_rollouts(wseed):
    cfg = random_config(wseed, hidden=6, scale=1.5)
    motions = np.zeros(4, dtype=int)
    signals = np.zeros(3, dtype=int)
    decided = 0
    for robots, x, o, cs, sim, before in rollout(cfg, seed=10 + wseed, steps=1200):
        np.testing.assert_allclose(cs.x[robots], x, rtol=0, atol=1e-9)
        np.testing.assert_allclose(cs.o[robots], o, rtol=1e-9, atol=1e-9)
        for r, i in enumerate(robots):
            m = clear_argmax(o[r, :4])
            s = clear_argmax(o[r, 5:])
            if m is not None:
                assert cs.choice[i] == m
                motions[m] += 1
                mode = sim.modes[i]
                # what the choice did (module docstring of controllers.mlp)
                if m == 0 and x[r, 4] > 0 and before["carried"][i] < cfg.swarm.capacity:
                    assert mode in (ACQUIRE, PICK, AVOID)
                elif m == 1:
                    assert mode in (HOME, SEARCH, AVOID)  # SEARCH: it reached home and delivered
                else:
                    assert mode in (SEARCH, AVOID)
            if s is not None:
                assert cs.signal[i] == s
                signals[s] += 1
        decided += robots.size
    assert decided > 300
    assert motions.sum() > 0.9 * decided and signals.sum() > 0.9 * decided  # few near-ties were skipped


def test_random_networks_make_every_choice_and_signal():
    """The rollouts above are not vacuous: over the three weight seeds every motion and signal is chosen."""
    motions = np.zeros(4, dtype=int)
    signals = np.zeros(3, dtype=int)
    for wseed in (1, 2, 3):
        cfg = random_config(wseed, hidden=6, scale=1.5)
        for robots, x, o, cs, sim, before in rollout(cfg, seed=10 + wseed, steps=150):
            np.add.at(motions, cs.choice[robots], 1)
            np.add.at(signals, cs.signal[robots], 1)
    assert (motions > 0).all(), motions
    assert (signals > 0).all(), signals


def test_the_signal_chosen_is_broadcast_in_the_next_step():
    cfg = random_config(4, hidden=5, scale=2.0)
    sim = Simulation(cfg, 3)
    sim.sense()
    for _ in range(50):
        sim.advance(1)
        chosen = sim.controller_state.signal.copy()
        sim.sense()
        np.testing.assert_array_equal(sim.broadcasts, np.where(sim.modes == 5, 0, chosen))


def test_the_hand_set_default_network_forages_like_random_walk():
    """The default weights (mlp_config.hand_weights) collect 90 % of One50m, as Random Walk does."""
    cfg = SimConfig.from_dict({"controller": {"kind": "mlp"}})
    assert cfg.controller.weights == hand_weights(4)
    r = simulate(cfg, 7)
    assert r.t_90 is not None and r.t_90 < cfg.run.max_time


def test_config_round_trips_and_validates():
    cfg = random_config(5, hidden=3)
    again = SimConfig.loads(cfg.to_toml())
    assert again == cfg and again.key() == cfg.key()
    assert len(flatten(cfg.controller.weights)) == n_weights(3) == 3 * (N_INPUTS + 1) + N_OUTPUTS * 4
    assert unflatten(flatten(cfg.controller.weights), 3) == cfg.controller.weights
    assert len(INPUT_FIELDS) == N_INPUTS
    with pytest.raises(ConfigError, match=r"controller.weights = '3 rows'.*11 rows for hidden = 3"):
        MLPConfig(hidden=3, weights=((0.0,) * 16,) * 3)
    with pytest.raises(ConfigError, match=r"controller.weights\[0\].*16 numbers"):
        MLPConfig(hidden=3, weights=((0.0,) * 15,) + ((0.0,) * 16,) * 2 + ((0.0,) * 4,) * 8)
    with pytest.raises(ConfigError, match="controller.weights"):
        MLPConfig(hidden=3, weights=((math.nan,) * 16,) * 3 + ((0.0,) * 4,) * 8)
    with pytest.raises(ConfigError, match=r"controller.hidden = 0"):
        MLPConfig(hidden=0)
    with pytest.raises(ConfigError, match=r"controller.di_scale"):
        MLPConfig(di_scale=-1.0)
    with pytest.raises(ConfigError, match=r"controller.weights = '5 numbers'"):
        unflatten([0.0] * 5, 3)
    assert MLPConfig(hidden=2).weights == ((0.0,) * 16,) * 2 + ((0.0,) * 3,) * 8


def test_a_sparse_network_skips_its_zero_weights_and_unweighed_inputs_without_changing_a_decision():
    """The compiled forward pass sums only the nonzero weights (controllers.mlp, "Speed"); inputs no
    hidden unit weighs are not computed (they stay 0): outputs and choices equal the dense NumPy network."""
    g = np.random.default_rng(11)
    hidden = 5
    w = np.array(flatten(random_config(6, hidden=hidden, scale=1.5).controller.weights))
    rows = [list(r) for r in unflatten(w * (g.random(w.size) < 0.5), hidden)]
    for q in (0, 1, 6, 7, 11, 13):  # unweigh ΔI_r, ΔI_a, the bearings' sines and cosines' halves, rare
        for j in range(hidden):
            rows[j][q] = 0.0
    for m in range(N_OUTPUTS):
        rows[hidden + m][2] = 0.0  # hidden unit 2 feeds no output
    cfg = SimConfig.from_dict({"controller": {"kind": "mlp", "hidden": hidden, "weights": rows},
                               "comm": {"noise": 0.5, "queue": 4}, "run": {"max_time": 3600.0}})
    weighed = (np.array(rows[:hidden])[:, :N_INPUTS] != 0).any(axis=0)
    assert weighed.sum() >= 6
    skipped = np.zeros(N_INPUTS, dtype=bool)
    skipped[[0, 1, 13]] = True  # whole input groups no hidden unit weighs (6, 7, 11 are computed with their group)
    decided = 0
    for robots, x, o, cs, sim, before in rollout(cfg, seed=5, steps=800):
        np.testing.assert_allclose(cs.x[robots][:, ~skipped], x[:, ~skipped], rtol=0, atol=1e-9)
        assert (cs.x[robots][:, skipped] == 0.0).all()
        np.testing.assert_allclose(cs.o[robots], o, rtol=1e-9, atol=1e-9)
        for r, i in enumerate(robots):
            m = clear_argmax(o[r, :4])
            if m is not None:
                assert cs.choice[i] == m
        decided += robots.size
    assert decided > 300


def test_the_compiled_tanh_is_exactly_one_from_the_saturation_bound_on():
    """controllers.mlp.TANH_ONE: the forward pass writes ±1 without calling tanh for |a| ≥ TANH_ONE,
    exact only if the compiled tanh returns ±1 there (libm's does from ≈ 19.06; above 22 it is constant)."""
    from numba import njit

    from swarmforage.controllers.mlp import TANH_ONE

    @njit
    def off_one(lo, hi, n):
        bad = 0
        for k in range(n + 1):
            a = lo + (hi - lo) * k / n
            if math.tanh(a) != 1.0 or math.tanh(-a) != -1.0:
                bad += 1
        return bad

    assert off_one(TANH_ONE, 23.0, 1_000_000) == 0
    assert math.tanh(TANH_ONE - 0.1) != 1.0  # the bound is not far above where tanh saturates


def test_decide_every_k_evaluates_the_network_at_every_kth_decision_and_holds_the_choice_between():
    """controller.decide_every = 4: each robot's network is evaluated at its 1st, 5th, 9th … decision
    (cs.evals = ceil(decisions / 4)); between, its inputs, outputs and choice are those of the last evaluation."""
    base = random_config(2, hidden=6, scale=1.5)
    cfg = base.replace(controller={"decide_every": 4})
    n = cfg.swarm.n_robots
    decisions = np.zeros(n, dtype=np.int64)
    held = 0
    sim = Simulation(cfg, 12)
    sim.sense()
    for _ in range(600):
        robots = np.flatnonzero(sim.deciding)
        before = sim.controller_state.x.copy(), sim.controller_state.choice.copy()
        sim.advance(1)
        cs = sim.controller_state
        for i in robots:
            if decisions[i] % 4:  # a held decision: nothing re-evaluated
                assert (cs.x[i] == before[0][i]).all() and cs.choice[i] == before[1][i]
                held += 1
        decisions[robots] += 1
        np.testing.assert_array_equal(cs.evals, (decisions + 3) // 4)
        sim.sense()
    assert held > 300
    assert SimConfig.loads(cfg.to_toml()) == cfg


def test_decide_every_keeps_existing_keys_and_validates():
    cfg = SimConfig.from_dict({"controller": {"kind": "mlp"}})
    assert "decide_every" not in cfg.to_dict()["controller"]  # an added field: left out of the key at 1
    assert cfg.replace(controller={"decide_every": 1}).key() == cfg.key()
    assert cfg.replace(controller={"decide_every": 3}).key() != cfg.key()
    with pytest.raises(ConfigError, match=r"controller.decide_every = 0"):
        MLPConfig(decide_every=0)
    with pytest.raises(ConfigError, match=r"controller.decide_every"):
        MLPConfig(decide_every=1.5)
