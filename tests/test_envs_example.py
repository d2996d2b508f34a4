"""examples/rl/train_ppo.py runs: a few hundred PPO samples on the picks task, then its evaluation (needs rl-train)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3", reason="the rl-train extra (Stable-Baselines3, PyTorch) is not installed")

ROOT = Path(__file__).resolve().parents[1]


def test_ppo_example_trains_and_evaluates(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    run = subprocess.run([sys.executable, str(ROOT / "examples/rl/train_ppo.py"), "--timesteps", "512", "--worlds", "4",
                          "--eval-seeds", "1", "--out", str(tmp_path)], env=env, capture_output=True, text=True,
                         timeout=900)
    assert run.returncode == 0, run.stderr[-2000:]
    result = json.loads((tmp_path / "eval.json").read_text())
    assert result["samples"] >= 512
    # RepAtt's picks come from simulate itself: a 120 s run of the task's world picks dozens of targets
    assert result["repatt_mean"] > 20
    assert 0 <= result["random_mean"] < result["repatt_mean"]
    assert (tmp_path / "ppo_picks.zip").exists() and (tmp_path / "curve.csv").exists()
    assert "team picks per minute" in run.stdout


def test_shared_policy_vecenv_resets_a_world_with_its_terminal_observations():
    sys.path.insert(0, str(ROOT / "examples/rl"))
    import numpy as np
    from sb3_vecenv import SharedPolicyVecEnv

    from swarmforage import SimConfig

    config = SimConfig.from_dict({"world": {"name": "Uniform50m"}, "swarm": {"n_robots": 4},
                                  "run": {"max_time": 5.0, "stop_fraction": 1.0}})
    venv = SharedPolicyVecEnv(2, seed=3, config=config, task="picks")
    obs = venv.reset()
    assert obs.shape == (8, 12) and venv.num_envs == 8
    rng = np.random.default_rng(0)
    for _ in range(2000):
        venv.step_async(rng.integers(0, 12, 8))
        obs, rewards, dones, infos = venv.step_wait()
        assert obs.shape == (8, 12) and rewards.shape == (8,) and len(infos) == 8
        if dones.any():
            world = np.flatnonzero(dones) // 4
            assert dones.sum() % 4 == 0  # a world's robots end together
            for k in np.flatnonzero(dones):
                assert infos[k]["terminal_observation"].shape == (12,) and infos[k]["TimeLimit.truncated"]
            assert set(world.tolist()) <= {0, 1}
            break
    else:
        raise AssertionError("no world ended within 2000 steps of a 5 s episode")
