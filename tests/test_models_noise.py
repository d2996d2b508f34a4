"""Noise forms are plug-ins: one registered from outside the engine runs, and equals the built-in it mimics;
a non-Gaussian one is drawn per sample (checked against a plain reference step by step)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from swarmforage import ConfigError, SimConfig, Simulation, simulate
from swarmforage.core import rng
from swarmforage.core.imports import load_module
from swarmforage.models.noise import NOISE_FORMS, NoiseForm, paper_variance, register_noise_form


def test_a_registered_noise_form_is_used_at_its_one_place():
    """``double``: the paper form with twice the relative std, given as a new form.

    ``(2c)·x = 2·(c·x)`` exactly in floating point (a factor 2 is exact), so the variance
    coefficient, and hence the whole run, equals the paper form with ``noise_rel_std = 2c``.
    """
    register_noise_form(NoiseForm("double", lambda c: ((2.0 * c.noise_rel_std * c.noise) ** 2,), paper_variance))
    assert "double" in NOISE_FORMS
    base = SimConfig().replace(swarm={"n_robots": 12}, run={"max_time": 200.0})
    mine = simulate(base.replace(comm={"noise_form": "double"}), 3)
    same = simulate(base.replace(comm={"noise_rel_std": 0.12}), 3)
    other = simulate(base, 3)
    assert mine.pick_times.tobytes() == same.pick_times.tobytes()
    assert mine.robot_distance.tobytes() == same.robot_distance.tobytes()
    assert mine.robot_distance.tobytes() != other.robot_distance.tobytes()


def test_a_built_in_form_cannot_be_replaced():
    with pytest.raises(ConfigError, match="comm.noise_form = 'paper': is a built-in noise form"):
        register_noise_form(NoiseForm("paper", lambda c: (0.0,), paper_variance))
    comm = SimConfig().comm
    assert NOISE_FORMS["paper"].params(comm) == ((comm.noise_rel_std * comm.noise) ** 2,)  # still the study's
    with pytest.raises(ConfigError, match="NoiseForm"):
        register_noise_form("laplace")


def test_unknown_noise_form_is_a_config_error():
    with pytest.raises(ConfigError, match="comm.noise_form"):
        SimConfig().replace(comm={"noise_form": "pink"})


# --------------------------------------------------------------------------- non-Gaussian forms
# the plug-in file of examples/plugins: Laplace noise of the paper form's variance, per sample
_EXAMPLE = load_module(str(Path(__file__).resolve().parents[1] / "examples" / "plugins" / "laplace.py"),
                       "--plugin", "swarmforage_plugins")[0]
LAPLACE, laplace_reading, _unit_laplace = _EXAMPLE.LAPLACE, _EXAMPLE.laplace_reading, _EXAMPLE.unit_laplace


def _laplace_config(**comm):
    register_noise_form(LAPLACE)
    return SimConfig.from_dict({"swarm": {"n_robots": 8}, "run": {"max_time": 120.0},
                                "comm": {"noise_form": "laplace", "queue": 5, **comm}})


def test_a_non_gaussian_form_runs_is_deterministic_and_differs_from_the_gaussian():
    assert not LAPLACE.gaussian and NOISE_FORMS["paper"].gaussian
    cfg = _laplace_config()
    a, b = simulate(cfg, 4), simulate(cfg, 4)
    assert a.to_json() == b.to_json()
    paper = simulate(cfg.replace(comm={"noise_form": "paper"}), 4)
    assert a.robot_distance.tobytes() != paper.robot_distance.tobytes()


def test_a_non_gaussian_form_is_drawn_per_sample_against_a_slow_reference():
    """Step by step, the filtered intensities equal a plain reference that draws one reading per step.

    The reference sums ``A_ij = A0·exp(−α·d_ij) + Ae`` term by term over the positions before
    the step and the broadcasts of the step, adds the form's Laplace draw with the engine's keys,
    and averages ``queue`` readings per block, clipped at 0 (SPEC §4). A block draw on top (the
    Gaussian path) would add noise of std ``c·x·sqrt(ΣV)/y`` and miss the tolerance by orders
    of magnitude; ``rtol = 1e-9`` covers the engine's fast exponential (relative error < 1e-13).
    """
    cfg = _laplace_config()
    sim = Simulation(cfg, 11)
    c = cfg.comm
    coef = (c.noise_rel_std * c.noise) ** 2
    n, y = cfg.swarm.n_robots, c.queue
    blk = np.zeros((2, n))
    curr = np.zeros((2, n))
    checked_blocks = 0
    for k in range(400):
        xy = sim.positions.copy()
        sim.advance(1)
        if sim.done:
            break
        bcast = sim.broadcasts
        ks = np.uint64(rng.step_key(np.uint64(11), k))
        d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
        A = c.A0 * np.exp(-c.alpha * d) + c.Ae
        for i in range(n):
            kr = np.uint64(rng.robot_key(ks, i))
            for sig in range(2):
                src = [j for j in range(n) if j != i and bcast[j] == sig + 1]
                S = sum(A[i, j] for j in src)
                V = sum(A[i, j] ** 2 for j in src)
                blk[sig, i] += S + math.sqrt(coef * V) * _unit_laplace(rng.uniform(kr, rng.NOISE_SAMPLE, sig))
        if (k + 1) % y == 0:
            curr = np.maximum(blk / y, 0.0)
            blk[:] = 0.0
            checked_blocks += 1
        np.testing.assert_allclose(sim.intensities, curr.T, rtol=1e-9, atol=1e-9)
    assert checked_blocks >= 40 and np.all(curr[0] > 0.0)  # blocks were closed and repulsion heard


def test_a_noise_form_gives_variance_or_reading_not_both():
    with pytest.raises(ConfigError, match="variance/reading"):
        NoiseForm("both", lambda c: (), variance=paper_variance, reading=laplace_reading)
    with pytest.raises(ConfigError, match="variance/reading"):
        NoiseForm("neither", lambda c: ())
