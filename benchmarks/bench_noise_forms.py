"""Noise-form speed: runs/s of RepAtt N100-Q40 (standard scenario) under the paper form and the dropout form.

    .venv/bin/python benchmarks/bench_noise_forms.py [--seconds 5] [--p 0.1]

In one process with a warm numba cache, complete simulations of RepAtt N100-Q40 (One50m,
36 robots, the paper profile) run for ``--seconds`` each under the paper form, the dropout
form (examples/plugins/dropout.py, a per-source ``heard`` hook) with ``p = 0`` (the hook's
cost alone: the same runs as the paper form) and with ``p = --p``, interleaved in two rounds.
Prints runs/s and robot-steps/s (a run under dropout is as long as its behaviour makes it,
so robot-steps/s is the speed of the engine) with the ratio to the paper form's (target:
>= 0.5). Prints figures; asserts nothing. Measure on an idle machine.
"""

from __future__ import annotations

import argparse
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

from sim_rate import sim_rate  # noqa: E402  (benchmarks/, the script's folder, is on sys.path)


def rate(config, seconds: float) -> tuple[float, float]:
    """(runs/s, robot-steps/s) of complete runs of ``config``, seeds 0, 1, ... for ``seconds``."""
    r = sim_rate(config, seconds)
    return r.runs_per_s, r.steps_per_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--p", type=float, default=0.1, help="dropout probability of the second dropout case")
    args = ap.parse_args()
    from swarmforage import SimConfig
    from swarmforage.core.imports import load_module

    load_module(str(ROOT / "examples" / "plugins" / "dropout.py"), "--plugin", "swarmforage_plugins")
    base = SimConfig.from_dict({"profile": "paper", "comm": {"noise": 1.0, "queue": 40}})
    cases = {
        "paper": base,
        "dropout p=0": base.replace(comm={"noise_form": "dropout", "noise_params": {"p": 0.0}}),
        f"dropout p={args.p:g}": base.replace(comm={"noise_form": "dropout", "noise_params": {"p": args.p}}),
    }
    rates: dict[str, list[tuple[float, float]]] = {k: [] for k in cases}
    for _ in range(2):
        for name, config in cases.items():
            rates[name].append(rate(config, args.seconds))
    ref_runs = max(r for r, _ in rates["paper"])
    ref_steps = max(s for _, s in rates["paper"])
    print(f"RepAtt N100-Q40, {base.world.name}, {base.swarm.n_robots} robots (best of 2 rounds of {args.seconds:g} s)")
    for name in cases:
        runs = max(r for r, _ in rates[name])
        steps = max(s for _, s in rates[name])
        print(f"{name:14s} {runs:7.2f} runs/s ({runs / ref_runs:4.2f} x paper)  "
              f"{steps / 1e6:6.2f} M robot-steps/s ({steps / ref_steps:4.2f} x paper)", flush=True)


if __name__ == "__main__":
    main()
