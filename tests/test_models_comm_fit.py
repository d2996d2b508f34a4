"""Fitting the sound model A = A0·exp(−α·d) + Ae (SPEC §4, §8 comm-fit)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from swarmforage.config import ConfigError
from swarmforage.models.comm_fit import fit_sound_model, load_sound_samples, plot_fit, sound_model
from .shared_data import need_data

# repo root = parents[1]; the authors' data lives beside it in ../shared/data/original
SOUND = Path(__file__).resolve().parents[1].parent / "shared/data/original/sound/distance-soundIntensity-data.csv"


def _synthetic(seed=0, n=4000, a0=300.0, alpha=0.12, ae=50.0, sigma=0.06):
    rng = np.random.default_rng(seed)
    d = rng.uniform(0.0, 15.0, n)
    y = sound_model(d, a0, alpha, ae) * (1.0 - rng.normal(0.0, sigma, n))  # B = A(1 − ε), SPEC §4
    return d, y


def _se(fit, name):
    # the 95 % CI is estimate ± t(0.975, n − p)·SE, t ≈ 1.960 for n ≈ 4000
    lo, hi = fit.ci95[name]
    return (hi - lo) / (2 * 1.9606)


def test_recovers_known_parameters_from_noisy_samples():
    d, y = _synthetic()
    fit = fit_sound_model(d, y)
    # each estimate within 4 of its standard errors (the covariance of an unweighted fit
    # of multiplicative noise is approximate, hence 4 rather than 1.96)
    for name, truth in (("A0", 300.0), ("alpha", 0.12), ("Ae", 50.0)):
        value = {"A0": fit.a0, "alpha": fit.alpha, "Ae": fit.ae}[name]
        assert abs(value - truth) <= 4 * _se(fit, name), (name, value, fit.ci95[name])
        lo, hi = fit.ci95[name]
        assert lo < value < hi
    # sigma: the sample std of n = 4000 relative residuals has SE sigma/sqrt(2n) = 6.7e-4;
    # pooling within 15 bins costs 15 degrees of freedom, negligible; 4 SE = 0.0027
    assert fit.noise_rel == pytest.approx(0.06, abs=0.0027)
    assert fit.n == 4000 and fit.distinct_distances == 4000
    assert fit.rmse == pytest.approx(float(np.sqrt(np.mean((y - fit.predict(d)) ** 2))))
    assert sum(b[2] for b in fit.bins) == 4000 and len(fit.bins) == 15


def test_fixed_ambient_level_fits_a0_and_alpha_only():
    d, y = _synthetic(seed=1)
    fit = fit_sound_model(d, y, ae=50.0)
    assert fit.ae_fixed and fit.ae == 50.0 and fit.ci95["Ae"] == (50.0, 50.0)
    assert abs(fit.a0 - 300.0) <= 4 * _se(fit, "A0")
    assert abs(fit.alpha - 0.12) <= 4 * _se(fit, "alpha")


def test_noise_free_samples_are_fitted_exactly():
    d = np.linspace(0.0, 14.0, 30)
    fit = fit_sound_model(d, sound_model(d, 299.18, 0.12, 48.18))
    assert (fit.a0, fit.alpha, fit.ae) == pytest.approx((299.18, 0.12, 48.18), rel=1e-6)
    assert fit.noise_rel == pytest.approx(0.0, abs=1e-6)


def _write(tmp_path, text):
    f = tmp_path / "sound.csv"
    f.write_text(text)
    return f


@pytest.mark.parametrize("text, field", [
    ("dist,intensity\n1,2\n2,3\n3,4\n", "sound file columns"),
    ("distance\n1\n2\n3\n", "sound file columns"),
    ("distance,intensity\n1,2\n2,abc\n3,4\n", "sound.csv line 3"),
    ("distance,intensity\n1,2\n-2,3\n3,4\n", "sound.csv line 3 distance"),
    ("distance,intensity\n1,2\n2,nan\n3,4\n", "sound.csv line 3"),
    ("", "sound file"),
])
def test_bad_files_are_config_errors(tmp_path, text, field):
    with pytest.raises(ConfigError) as err:
        load_sound_samples(_write(tmp_path, text))
    assert err.value.field_name == field
    assert field in str(err.value)


def test_fewer_than_three_distinct_distances(tmp_path):
    d, y = load_sound_samples(_write(tmp_path, "distance,soundIntensity\n0,400\n0,410\n5,200\n5,190\n"))
    with pytest.raises(ConfigError) as err:
        fit_sound_model(d, y)
    assert err.value.field_name == "distance" and "3 distinct" in err.value.allowed
    with pytest.raises(ConfigError):
        fit_sound_model([1.0, -2.0, 3.0], [1.0, 2.0, 3.0])
    with pytest.raises(ConfigError):
        fit_sound_model([1.0, 2.0, 3.0], [1.0, 2.0])


def test_authors_samples():
    need_data(SOUND, "authors' sound data")
    d, y = load_sound_samples(SOUND)
    assert d.size == 31030
    free = fit_sound_model(d, y)
    # Golden values of the unweighted three-parameter fit (measured with this code):
    # A0 = 253.53, alpha = 0.2124, Ae = 123.81, sigma = 0.0631 (docs/modelling.md).
    assert (free.a0, free.alpha, free.ae) == pytest.approx((253.53, 0.2124, 123.81), abs=0.01)
    assert free.noise_rel == pytest.approx(0.0631, abs=5e-4)
    # Holding Ae at the authors' ambient level 48.1824 (their MATLAB fit) reproduces the
    # authors' code values A0 = 299.1795, alpha = 0.1039 inside our 95 % CIs, while the
    # paper's alpha = 0.12 lies far outside.
    held = fit_sound_model(d, y, ae=48.1824)
    lo, hi = held.ci95["A0"]
    assert lo <= 299.1795 <= hi
    lo, hi = held.ci95["alpha"]
    assert lo <= 0.1039 <= hi and not lo <= 0.12 <= hi
    assert held.rmse < float(np.sqrt(np.mean((y - sound_model(d, 299.18, 0.12, 48.18)) ** 2)))
    assert math.isfinite(held.noise_rel) and 0.05 < held.noise_rel < 0.08


def test_plot_fit_draws_samples_fit_and_study_curves(tmp_path):
    d, y = _synthetic(n=500)
    fit = fit_sound_model(d, y)
    ax = plot_fit(fit, d, y, max_points=200)
    assert len(ax.collections[0].get_offsets()) == 200
    assert len(ax.lines) == 4  # bin means, fit, study paper and code curves
    np.testing.assert_allclose(ax.lines[1].get_ydata(), fit.predict(ax.lines[1].get_xdata()))
    out = tmp_path / "fit.png"
    ax.figure.savefig(out, dpi=60)
    assert out.stat().st_size > 5_000
