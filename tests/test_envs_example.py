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
