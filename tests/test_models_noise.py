"""Noise forms are plug-ins: one registered from outside the engine runs, and equals the built-in it mimics."""

from __future__ import annotations

import pytest

from swarmforage import ConfigError, SimConfig, simulate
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


def test_unknown_noise_form_is_a_config_error():
    with pytest.raises(ConfigError, match="comm.noise_form"):
        SimConfig().replace(comm={"noise_form": "pink"})
