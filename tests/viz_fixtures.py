"""Real inputs for the player and ledger-browser tests: a short simulation and a small swept ledger."""

from __future__ import annotations

import pytest

from swarmforage import SimConfig, simulate

#: A small sweep through the public ``experiment`` command: 2 worlds × 2 algorithms × 2 reps, 400 s limit
#: (some runs reach t_90, some are censored; all eight take about 2 s).
SWEEP = """
[experiment]
name = "viewer-check"
reps = 2

[base]
run = { max_time = 400.0 }

[axes]
world = ["One50m", "Uniform50m"]
algorithm = ["rw", "n100q40"]
"""
SWEEP_RUNS = 8


def short_run(max_time: float = 120.0, seed: int = 3, every: float = 0.5):
    """36 robots of RepAtt in One50m for ``max_time`` s, recorded every ``every`` s."""
    return simulate(SimConfig.from_dict({"run": {"max_time": max_time}}), seed, record_every=every)


@pytest.fixture(scope="module")
def short_recording():
    return short_run().recording


@pytest.fixture(scope="module")
def ledger(tmp_path_factory):
    """A real ledger written by ``swarmforage experiment`` (read-only from here on)."""
    from swarmforage.cli import main

    d = tmp_path_factory.mktemp("ledger")
    (d / "sweep.toml").write_text(SWEEP)
    path = d / "results.sqlite"
    assert main(["experiment", str(d / "sweep.toml"), "--store", str(path), "--workers", "1"]) == 0
    return path


@pytest.fixture(scope="module")
def served(ledger):
    """The ledger browser on a free local port, in a background thread."""
    from swarmforage.viz.server import serve_in_thread

    with serve_in_thread(ledger, port=0, record_every=0.5) as running:
        yield running
