"""A notebook-style session: sweep two parameters, get a DataFrame, plot per-step data.

    .venv/bin/python examples/sweep_notebook.py [OUT.png]

Sweeps the swarm size and RepAtt's filter length over three values each with three
repetitions (27 short runs on 2 worker processes), prints the mean targets picked per
point, and plots targets picked over time of one run per swarm size (collected every 40
steps = 1 s). No ``if __name__ == "__main__"`` guard is needed. Run by
tests/test_example_sweep_notebook.py.
"""
import sys

import matplotlib

matplotlib.use("Agg")  # no display needed; in Jupyter leave this out
import matplotlib.pyplot as plt

import swarmforage as sf

base = sf.SimConfig().replace(run={"max_time": 150.0})
axes = {"swarm.n_robots": [4, 8, 12], "comm.queue": [1, 10, 40]}
runs, steps = sf.sweep(base, axes, reps=3, workers=2, collect=40)
print(runs.groupby(list(axes))["picked"].mean().unstack())

picked = steps[(steps.reporter == "picked") & (steps.rep == 0) & (steps["comm.queue"] == 40)]
fig, ax = plt.subplots()
for n, run in picked.groupby("swarm.n_robots"):
    ax.plot(run.time, run.value, label=f"{n} robots")
ax.set(xlabel="simulated time (s)", ylabel="targets picked", title="RepAtt N100-Q40, repetition 0")
ax.legend()
fig.savefig(sys.argv[1] if len(sys.argv) > 1 else "picked_over_time.png")
