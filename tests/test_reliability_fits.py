"""Promise 7 (docs/reliability.md): fits that cannot mean anything say so. ``comm fit`` refuses
intensities that do not fall with distance (negative, rising, constant) instead of printing
zero-width 95 % intervals; ``vision fit`` on too few samples warns on stderr and in its JSON."""

from __future__ import annotations

import json

import numpy as np
import pytest

from swarmforage.config import ConfigError
from swarmforage.models.comm_fit import fit_sound_model
from swarmforage.models.vision_fit import MIN_TRANSITIONS, fit_chain

from .reliability_cli import run_cli

D = np.repeat(np.arange(1.0, 21.0), 5)


@pytest.mark.parametrize("intensity, says", [
    (50.0 + D, "must fall with distance"),  # rising
    (np.full_like(D, 60.0), "constant"),
    (-(299.18 * np.exp(-0.12 * D) + 48.18), "must be >= 0"),
])
def test_comm_fit_refuses_samples_that_do_not_decay(intensity, says):
    with pytest.raises(ConfigError, match=says):
        fit_sound_model(D, intensity)


def test_comm_fit_of_decaying_samples_has_positive_width_intervals():
    rng = np.random.default_rng(3)
    y = (299.18 * np.exp(-0.12 * D) + 48.18) * (1 + 0.06 * rng.standard_normal(D.size))
    fit = fit_sound_model(D, y)
    for name in ("A0", "alpha", "Ae"):
        lo, hi = fit.ci95[name]
        assert hi > lo
    # alpha within 5 standard errors of the truth (the CI half-width is ~1.99 SE)
    half = (fit.ci95["alpha"][1] - fit.ci95["alpha"][0]) / 2
    assert abs(fit.alpha - 0.12) < 5 * half / 1.99


def test_vision_fit_on_too_few_samples_warns():
    few = np.array([[1, 1, 0, 1, np.nan]], dtype=float)  # one object, 3 transitions
    warnings = fit_chain(few).warnings
    assert any("only 1 usable object" in w for w in warnings)
    assert any("transitions out of the seen state" in w for w in warnings)
    rng = np.random.default_rng(0)
    many = (rng.random((20, 400)) < 0.5).astype(float)  # 20 objects, ~4,000 transitions per state
    assert fit_chain(many).warnings == ()
    assert MIN_TRANSITIONS == 25


def test_vision_fit_cli_prints_the_warning_and_keeps_it_in_json(tmp_path):
    (tmp_path / "d.csv").write_text("1,1,0,1\n")
    proc = run_cli(["vision", "fit", "d.csv", "--json"], tmp_path)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr
    assert "swarmforage vision fit: warning: only 1 usable object" in proc.stderr
    assert any("usable object" in w for w in json.loads(proc.stdout)["warnings"])
