"""Noise forms with their own fields (``comm.noise_params``) and the per-source ``heard`` hook.

The form under test is the shipped plug-in ``examples/plugins/dropout.py``: each received
broadcast lost with probability ``comm.noise_params.p``, the heard terms with the paper
form's Gaussian noise.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from swarmforage import ConfigError, SimConfig, simulate
from swarmforage.core import rng
from swarmforage.core.imports import load_module
from swarmforage.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
DROPOUT_FILE = ROOT / "examples" / "plugins" / "dropout.py"
Z = 4.0  # tolerances: 4 standard errors (two-sided miss probability 6e-5 per check)


@pytest.fixture(scope="module")
def dropout():
    return load_module(str(DROPOUT_FILE), "--plugin", "swarmforage_plugins")[0]


def small(**comm) -> SimConfig:
    return SimConfig.from_dict({"swarm": {"n_robots": 12}, "run": {"max_time": 300.0}, "comm": comm})


def same_run(a, b) -> bool:
    return (a.pick_times.tobytes() == b.pick_times.tobytes()
            and a.robot_distance.tobytes() == b.robot_distance.tobytes() and a.steps == b.steps)


# --------------------------------------------------------------------------- the config field
def test_noise_params_are_the_forms_own_fields_and_enter_the_key_only_when_given(dropout):
    cfg = small(noise_form="dropout", noise_params={"p": 0.3})
    assert isinstance(cfg.comm.noise_params, dropout.DropoutConfig) and cfg.comm.noise_params.p == 0.3
    assert cfg.to_dict()["comm"]["noise_params"] == {"p": 0.3}
    assert SimConfig.from_toml(cfg.to_toml()) == cfg
    assert SimConfig.from_dict(cfg.to_dict()).key() == cfg.key()
    assert cfg.replace(comm={"noise_params": {"p": 0.4}}).key() != cfg.key()
    # the form's default fields when none are given
    assert small(noise_form="dropout").comm.noise_params == dropout.DropoutConfig()
    # a built-in form has none: the field stays out of the dict, the key is the old one
    paper = small()
    assert paper.comm.noise_params is None and "noise_params" not in paper.to_dict()["comm"]
    assert small(noise_params={}).key() == paper.key()


@pytest.mark.parametrize("params, field, allowed", [
    ({"p": 1.5}, "comm.noise_params.p", "must be a number in [0, 1]"),
    ({"p": "x"}, "comm.noise_params.p", "must be a number in [0, 1]"),
    ({"q": 0.1}, "comm.noise_params.q", "unknown field; allowed: p"),
    (3, "comm.noise_params", "must be a DropoutConfig or a table"),
])
def test_bad_noise_params_name_the_field_the_value_and_what_is_allowed(dropout, params, field, allowed):
    with pytest.raises(ConfigError) as exc:
        small(noise_form="dropout", noise_params=params)
    assert str(exc.value).startswith(field) and allowed in str(exc.value)


def test_a_form_without_fields_refuses_noise_params():
    with pytest.raises(ConfigError, match="comm.noise_params.*noise form paper has no own fields"):
        small(noise_params={"p": 0.1})


def test_cli_sets_noise_params_and_refuses_a_bad_one_in_one_line():
    base = [sys.executable, "-m", "swarmforage", "run", "--plugin", str(DROPOUT_FILE), "--world", "One50m",
            "--set", "comm.noise_form=\"dropout\"", "--set", "swarm.n_robots=6", "--set", "run.max_time=2"]
    bad = subprocess.run(base + ["--set", 'comm.noise_params={"p": 2}'], capture_output=True, text=True)
    assert bad.returncode == 2
    assert len(bad.stderr.strip().splitlines()) == 1 and "comm.noise_params.p" in bad.stderr and "Traceback" not in bad.stderr
    for form in ('comm.noise_params={"p": 0.25}', "comm.noise_params.p=0.25"):  # the table, or one field of it
        good = subprocess.run(base + ["--set", form, "--json"], capture_output=True, text=True)
        assert good.returncode == 0, good.stderr
        assert '"noise_params":{"p":0.25}' in good.stdout.replace(" ", "")
    bad = subprocess.run(base + ["--set", "comm.noise_params.q=0.1"], capture_output=True, text=True)
    assert bad.returncode == 2 and "comm.noise_params.q" in bad.stderr and "unknown field" in bad.stderr


def test_a_noise_params_field_is_a_sweep_axis(dropout):
    from swarmforage.batch import sweep

    base = small(noise_form="dropout")
    runs = sweep(base, {"comm.noise_params.p": [0.0, 0.5]}, reps=1, workers=1, max_time=5.0, progress=False)
    assert list(runs["comm.noise_params.p"]) == [0.0, 0.5]
    assert runs["run_key"].nunique() == 2
    assert runs.loc[0, "t_end"] == 5.0 and runs.loc[0, "comm.noise_form"] == "dropout"


# --------------------------------------------------------------------------- the hook in runs
def test_p0_is_the_paper_form_bit_for_bit(dropout):
    """``heard`` returning 1 for every term leaves the sums untouched: the same run as the paper form."""
    for seed in (3, 4):
        assert same_run(simulate(small(noise_form="dropout", noise_params={"p": 0.0}), seed), simulate(small(), seed))


def test_p1_hears_nothing_and_behaves_as_repatt_without_signals(dropout):
    """Nothing heard ⇒ ``cnt = 0``, so every RepAtt gain is 1 (``tumble_probability``): the run equals
    RepAtt with all gains 1 (A1m1d-R1m1d) under the paper form, which ignores what it hears."""
    deaf = small(noise_form="dropout", noise_params={"p": 1.0})
    sim = Simulation(deaf, 5)
    for _ in range(200):
        sim.advance(1, sense=True)
        assert sim.broadcasts.any()
        assert not sim.heard.any()
        assert not sim._run.st.senses.S.any() and not sim._run.st.senses.V.any()
    flat = SimConfig.from_dict({**small().to_dict(), "controller": {"a_m": 1.0, "a_d": 1.0, "r_m": 1.0, "r_d": 1.0}})
    assert same_run(simulate(deaf, 5), simulate(flat, 5))


def test_a_middle_p_changes_the_result(dropout):
    assert not same_run(simulate(small(noise_form="dropout", noise_params={"p": 0.5}), 3), simulate(small(), 3))


def test_dropped_terms_match_a_plain_reference_and_the_drop_rate_is_p(dropout):
    """Per sensed step, each listener's sums equal the sum over the terms its draws keep
    (``rng.uniform(robot_key(k_step, j), HEARD, i) >= p``), recomputed here in plain Python from
    positions and broadcasts; and the share of terms lost is ``p``.

    The drop draws are independent per (step, source, listener), each lost with probability
    ``p``; over ``N`` terms the lost share has standard error ``sqrt(p(1 − p)/N)``.
    """
    p = 0.3
    cfg = small(noise_form="dropout", noise_params={"p": p})
    cm = cfg.comm
    sim = Simulation(cfg, 8)
    terms = lost = 0
    for _ in range(300):
        sim.advance(1, sense=True)
        k = sim.step_count
        # the run's own seed (derived from the config); keys kept as uint64 (numba returns Python ints)
        ks = np.uint64(rng.step_key(sim._run.pr.world.seed, k))
        xy = sim.positions
        b = sim.broadcasts
        se = sim._run.st.senses
        n = len(b)
        S = np.zeros((2, n))
        V = np.zeros((2, n))
        cnt = np.zeros((2, n), dtype=np.int64)
        for j in range(n):
            if b[j] == 0:
                continue
            kj = np.uint64(rng.robot_key(ks, j))
            for i in range(n):
                if i == j:
                    continue
                terms += 1
                if rng.uniform(kj, dropout.HEARD, i) < p:
                    lost += 1
                    continue
                a = cm.A0 * math.exp(-cm.alpha * math.dist(xy[i], xy[j])) + cm.Ae
                S[b[j] - 1, i] += a
                V[b[j] - 1, i] += a * a
                cnt[b[j] - 1, i] += 1
        assert np.array_equal(cnt, se.cnt)
        assert np.allclose(se.S, S, rtol=1e-9, atol=1e-9)
        assert np.allclose(se.V, V, rtol=1e-9, atol=1e-6)
    assert terms > 10_000
    assert abs(lost / terms - p) < Z * math.sqrt(p * (1 - p) / terms)
