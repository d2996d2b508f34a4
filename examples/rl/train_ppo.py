"""Train one PPO policy shared by every robot on the ``picks`` task, then evaluate it against random and RepAtt.

    PYTHONPATH=src python examples/rl/train_ppo.py --minutes 13          # writes examples/rl/results/
    PYTHONPATH=src python examples/rl/train_ppo.py --timesteps 3000 --eval-seeds 1 --out /tmp/x  # a smoke run

Needs the ``rl-train`` extra (Stable-Baselines3, which brings PyTorch). Training runs on
:class:`swarmforage.envs.SwarmForagingVectorEnv` with ``task="picks"`` (Uniform50m, 36 robots,
120 s episodes, decision-level steps, scaled observations, reward = own picks): ``--worlds``
worlds stepped in one compiled call, one learning robot in each among scripted RepAtt robots
(:class:`sb3_vecenv.LearnerVecEnv`), so every sample is a decision of a learner. The policy
is a robot rule: evaluated, it runs on *every* robot of the swarm (one policy shared by all).

Evaluation (the task's measure, team picks per simulated minute) on fixed seeds, one 120 s
episode each: the trained policy (greedy actions), uniformly random actions, and the study's
RepAtt swarm (``simulate`` of the same configuration). Writes ``curve.csv`` (samples, picks
per minute per rollout), ``eval.json``, ``ppo_picks.zip`` and ``learning_curve.png`` to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def evaluate(policy, seeds: list[int], n_actions: int) -> list[float]:
    """Team picks per minute of one episode per seed; ``policy(obs (B·n, F)) -> actions``, or None for random."""
    from swarmforage.envs import SwarmForagingBatchedParallelEnv

    env = SwarmForagingBatchedParallelEnv(len(seeds), task="picks")
    obs, _ = env.reset(seed=0)
    env.worlds.reset(dict(enumerate(seeds)))  # exactly these seeds
    obs = env.worlds.obs.copy()
    rng = np.random.default_rng(12345)
    B, n = obs.shape[:2]
    picks: dict[int, float] = {}  # world -> team picks of its first episode (worlds end at different env steps)
    while len(picks) < B:
        if policy is None:
            actions = rng.integers(0, n_actions, (B, n))
        else:
            actions = np.asarray(policy(obs.reshape(B * n, -1))).reshape(B, n)
        obs, _, term, trunc, infos = env.step(actions)
        for b, p in zip(infos.get("final_worlds", []), infos.get("final_picked", [])):
            picks.setdefault(int(b), float(p))
    minutes = env.config.run.max_time / 60.0
    return [picks[b] / minutes for b in range(B)]


def repatt(seeds: list[int]) -> list[float]:
    from swarmforage import simulate
    from swarmforage.envs.tasks import TASKS
    from swarmforage import SimConfig

    config = SimConfig.from_dict(dict(TASKS["picks"].sections))
    return [simulate(config, s).picked / (config.run.max_time / 60.0) for s in seeds]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=13.0, help="wall-time budget of the training")
    ap.add_argument("--timesteps", type=int, default=50_000_000, help="sample budget (whichever ends first)")
    ap.add_argument("--worlds", type=int, default=32, help="worlds stepped together (one learner in each)")
    ap.add_argument("--eval-seeds", type=int, default=5, help="evaluation seeds 1000, 1001, ...")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("examples/rl/results"))
    ap.add_argument("--replot", action="store_true", help="only redraw the figure from --out's files")
    args = ap.parse_args()
    if args.replot:
        replot(args.out)
        return

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    from sb3_vecenv import LearnerVecEnv

    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    venv = LearnerVecEnv(args.worlds, seed=args.seed, task="picks")
    curve: list[tuple[int, float, float]] = []
    t0 = time.perf_counter()

    class Budget(BaseCallback):
        def _on_step(self) -> bool:
            return time.perf_counter() - t0 < args.minutes * 60.0

        def _on_rollout_end(self) -> None:
            rate = venv.take_picks_per_minute()
            if rate is not None:
                curve.append((self.num_timesteps, time.perf_counter() - t0, rate))
                print(f"{self.num_timesteps:>9} samples {time.perf_counter() - t0:7.0f} s  "
                      f"learner picks/min x 36 {rate:6.1f}", flush=True)

    model = PPO("MlpPolicy", venv, n_steps=128, batch_size=min(1024, 128 * args.worlds), n_epochs=4,
                learning_rate=3e-4, gamma=0.99,
                gae_lambda=0.95, ent_coef=0.01, clip_range=0.2, policy_kwargs={"net_arch": [64, 64]},
                seed=args.seed, verbose=0, device="cpu")
    model.learn(total_timesteps=args.timesteps, callback=Budget())
    train_s = time.perf_counter() - t0
    model.save(args.out / "ppo_picks")

    seeds = [1000 + k for k in range(args.eval_seeds)]
    n_actions = venv.action_space.n
    greedy = lambda o: model.predict(o, deterministic=True)[0]  # noqa: E731
    result = {"train_wall_s": round(train_s, 1), "samples": int(model.num_timesteps), "worlds": args.worlds,
              "seeds": seeds, "ppo": evaluate(greedy, seeds, n_actions), "random": evaluate(None, seeds, n_actions),
              "repatt": repatt(seeds), "nice": os.nice(0), "cpus": len(os.sched_getaffinity(0))}
    for k in ("ppo", "random", "repatt"):
        v = np.array(result[k])
        result[f"{k}_mean"] = float(v.mean())
        result[f"{k}_sem"] = float(v.std(ddof=1) / np.sqrt(v.size)) if v.size > 1 else 0.0
        print(f"{k:7s} team picks per minute: {v.mean():6.1f} ± {result[f'{k}_sem']:.1f} (seeds {seeds})")
    (args.out / "eval.json").write_text(json.dumps(result, indent=1))
    with open(args.out / "curve.csv", "w") as f:
        f.write("samples,wall_s,learner_picks_per_min_x36\n")
        for row in curve:
            f.write(f"{row[0]},{row[1]:.1f},{row[2]:.3f}\n")
    plot(curve, result, args.out / "learning_curve.png")


def plot(curve, result: dict, path: Path) -> None:
    """The learning curve (per-rollout rate against samples) with the evaluation's three levels."""
    if not curve:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=110)
    xs = [r[0] / 1e6 for r in curve]
    ax.plot(xs, [r[2] for r in curve], color="#1f77b4", lw=0.8,
            label="training: learner's picks/min x 36 (per rollout)")
    ax.axhline(result["ppo_mean"], color="#1f77b4", ls="--", label="PPO policy on all 36 robots (eval seeds)")
    ax.axhline(result["repatt_mean"], color="#ff7f0e", ls="--", label="RepAtt (eval seeds)")
    ax.axhline(result["random_mean"], color="#7f7f7f", ls=":", label="random actions (eval seeds)")
    ax.set_xlabel("samples (learner decisions), millions")
    ax.set_ylabel("team picks per minute")
    ax.set_title(f"picks task: PPO, {result['train_wall_s'] / 60:.0f} min wall at nice {result['nice']} "
                 f"({result['cpus']}-core host)", fontsize=10)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)


def replot(out: Path) -> None:
    """Redraw ``out/learning_curve.png`` from ``out/curve.csv`` and ``out/eval.json``."""
    result = json.loads((out / "eval.json").read_text())
    rows = [line.split(",") for line in (out / "curve.csv").read_text().splitlines()[1:]]
    plot([(int(a), float(b), float(c)) for a, b, c in rows], result, out / "learning_curve.png")

if __name__ == "__main__":
    main()
