"""Fitting the vision chain to detection sequences (SPEC §8 vision-fit), and the user preset store."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from swarmforage.config import ConfigError
from swarmforage.models import vision
from swarmforage.models.vision import DetectorPreset, get_preset, stationary_p_s
from swarmforage.models.vision_fit import (DetectionSequences, fit_chain, fit_csv, object_ratios, read_detection_csv,
                                           resample_stride, tally)
from swarmforage.models.vision_presets_store import load_user_presets, presets_dir, save_user_preset
from .shared_data import need_data

# repo root = parents[1]; the authors' data lives beside it in ../shared/data/original
DATA = Path(__file__).resolve().parents[1].parent / "shared/data/original"


# --------------------------------------------------------------------------- synthetic sequences
def _chain(rng, n, p_s2s, p_u2s):
    """n frames of the chain started from its stationary distribution."""
    pi = stationary_p_s(p_s2s, p_u2s)
    out = np.empty(n)
    state = rng.random() < pi
    for t in range(n):
        if t:
            state = rng.random() < (p_s2s if state else p_u2s)
        out[t] = state
    return out


def _objects(rng, n_objects, p_s2s, p_u2s, width=900):
    """Objects of different lengths (offset start, ragged end) with visibility gaps; each visible stretch is a fresh chain."""
    frames = np.full((n_objects, width), np.nan)
    for i in range(n_objects):
        t = int(rng.integers(0, 100))
        end = int(rng.integers(width // 2, width))
        while t < end:
            run = int(rng.integers(20, 150))
            frames[i, t:min(t + run, end)] = _chain(rng, min(run, end - t), p_s2s, p_u2s)
            t += run + int(rng.integers(0, 30))  # a gap of 0..29 invisible frames
    return frames


def _binomial_tolerance(p, n):
    # Given how often the chain leaves a state, each exit is an independent Bernoulli(p)
    # (Markov property), so the ratio of counts has SE sqrt(p(1-p)/n); 4 SE.
    return 4 * math.sqrt(p * (1 - p) / n)


@pytest.mark.parametrize("p_s2s, p_u2s", [(0.8557869930679858, 0.2567338738227998), (0.4, 0.05), (0.95, 0.6)])
def test_recovers_known_chain_from_ragged_gappy_objects(p_s2s, p_u2s):
    rng = np.random.default_rng(11)
    frames = _objects(rng, 80, p_s2s, p_u2s)
    fit = fit_chain(frames, undefined="skip")
    t = fit.tallies.sum(axis=0)
    s, u, s2s, s2u, u2s, u2u = t
    assert fit.objects == 80 and fit.ignored == 0
    assert abs(fit.pooled.p_s2s - p_s2s) <= _binomial_tolerance(p_s2s, s2s + s2u)
    assert abs(fit.pooled.p_u2s - p_u2s) <= _binomial_tolerance(p_u2s, u2s + u2u)
    # P_s: each stretch starts stationary, so E[share] = pi; the visible frames are
    # correlated, Var(mean) ~ pi(1-pi)(1+lambda)/((1-lambda) n) (two-state chain); 4 SE.
    pi, lam, n = stationary_p_s(p_s2s, p_u2s), p_s2s - p_u2s, s + u
    assert abs(fit.pooled.p_s - pi) <= 4 * math.sqrt(pi * (1 - pi) * (1 + lam) / ((1 - lam) * n))
    # mean over objects: 4 standard errors of a mean of 80 objects (per-object ratio bias
    # is O(1/frames) ~ 1e-3, below the tolerance)
    for key, truth in (("p_s2s", p_s2s), ("p_u2s", p_u2s), ("p_s", pi)):
        assert abs(getattr(fit.mean, key) - truth) <= 4 * getattr(fit.std, key) / math.sqrt(fit.objects) + 2e-3


def test_blank_breaks_the_chain():
    frames = np.array([[1, np.nan, 0, 0, np.nan, 1, 1]], dtype=float)
    assert tally(frames).tolist() == [[3, 2, 1, 0, 0, 1]]  # s, u, s2s, s2u, u2s, u2u


# hand-made objects:   s  u  s2s s2u u2s u2u   P_s2s     P_u2s        P_s
#   A [0,0,0]          0  3   0   0   0   2   undefined  0            0
#   B [1,1,1,1]        4  0   3   0   0   0   1          undefined    1
#   C [1,0,1,1,0]      3  2   1   2   1   0   1/3        1            3/5
#   D [1,1,0]          2  1   1   1   0   0   1/2        undefined    2/3
#   E [nan, nan]       never visible: ignored by every convention
_HAND = np.array([
    [0, 0, 0, np.nan, np.nan],
    [1, 1, 1, 1, np.nan],
    [1, 0, 1, 1, 0],
    [1, 1, 0, np.nan, np.nan],
    [np.nan, np.nan, np.nan, np.nan, np.nan],
])


def test_zero_convention_matches_the_authors_nafilter_0():
    fit = fit_chain(_HAND, undefined="zero")
    p = fit.per_object
    # undefined P_s2s -> 0 (never seen), undefined P_u2s -> 1/(u + 1): B (u = 0) -> 1, D (u = 1) -> 1/2
    np.testing.assert_allclose(p[:, 0], [0, 1, 1 / 3, 1 / 2])
    np.testing.assert_allclose(p[:, 1], [0, 1, 1, 1 / 2])
    np.testing.assert_allclose(p[:, 2], [0, 1, 3 / 5, 2 / 3])
    assert fit.mean.p_s2s == pytest.approx((0 + 1 + 1 / 3 + 1 / 2) / 4)
    assert fit.mean.p_u2s == pytest.approx((0 + 1 + 1 + 1 / 2) / 4)
    assert fit.mean.p_s == pytest.approx((0 + 1 + 3 / 5 + 2 / 3) / 4)
    assert fit.std.p_s2s == pytest.approx(np.std([0, 1, 1 / 3, 1 / 2], ddof=1))
    assert (fit.objects, fit.ignored, fit.dropped) == (4, 1, 0)
    # pooled: s = 9, u = 6, s2s = 5, s2u = 3, u2s = 1, u2u = 2
    assert (fit.pooled.p_s2s, fit.pooled.p_u2s, fit.pooled.p_s) == pytest.approx((5 / 8, 1 / 3, 9 / 15))


def test_skip_convention_skips_undefined_values_per_quantity():
    fit = fit_chain(_HAND, undefined="skip")
    assert fit.mean.p_s2s == pytest.approx((1 + 1 / 3 + 1 / 2) / 3)  # A skipped
    assert fit.mean.p_u2s == pytest.approx((0 + 1) / 2)  # B, D skipped
    assert fit.mean.p_s == pytest.approx((0 + 1 + 3 / 5 + 2 / 3) / 4)
    assert fit.objects == 4


def test_drop_convention_drops_objects_with_any_undefined_value():
    fit = fit_chain(_HAND, undefined="drop")
    assert fit.names == ("2",) and fit.dropped == 3 and fit.ignored == 1
    assert (fit.mean.p_s2s, fit.mean.p_u2s, fit.mean.p_s) == pytest.approx((1 / 3, 1, 3 / 5))
    assert math.isnan(fit.std.p_s2s)  # one object: no spread
    assert (fit.pooled.p_s2s, fit.pooled.p_u2s, fit.pooled.p_s) == pytest.approx((1 / 3, 1, 3 / 5))


def test_convention_invariants_and_the_authors_tables():
    # zero and skip use the same objects, so P_s agrees; zero fills undefined P_s2s with
    # its smallest value 0, so its mean P_s2s is never above skip's.
    rng = np.random.default_rng(3)
    frames = _objects(rng, 60, 0.3, 0.02, width=300)
    zero, skip = fit_chain(frames, "zero"), fit_chain(frames, "skip")
    assert zero.mean.p_s == skip.mean.p_s
    assert zero.mean.p_s2s <= skip.mean.p_s2s
    # The authors' published means obey the same relations (their per-object data is not public).
    need_data(DATA, "authors' data")
    import csv

    for fps in ("50fps", "1fps"):
        tables = {}
        for conv in ("0", "None"):
            with open(DATA / f"vision/{fps}/TPandFN_probability_means_nafilter_{conv}.csv") as fh:
                rows = list(csv.reader(fh))
            tables[conv] = {r[0]: [float(v) for v in r[1:]] for r in rows[1:]}
        assert tables["0"]["P_visible"] == tables["None"]["P_visible"]
        assert all(a <= b for a, b in zip(tables["0"]["P_s2s"], tables["None"]["P_s2s"]))


def _two_state_k_step(p_s2s, p_u2s, k):
    pi, lam = stationary_p_s(p_s2s, p_u2s), p_s2s - p_u2s
    return pi + (1 - pi) * lam**k, pi * (1 - lam**k)


def test_resampling_keeps_every_kth_frame_and_recovers_the_k_step_chain():
    rng = np.random.default_rng(5)
    p_s2s, p_u2s, k = 0.9, 0.1, 5
    frames = np.stack([_chain(rng, 5000, p_s2s, p_u2s) for _ in range(20)])
    fit = fit_chain(frames, undefined="skip", fps=50, resample_fps=10)
    assert fit.stride == k and fit.fps == 10.0
    np.testing.assert_array_equal(fit.tallies, tally(frames[:, ::k]))
    s2s_k, u2s_k = _two_state_k_step(p_s2s, p_u2s, k)  # the chain seen every k-th frame
    s, u, s2s, s2u, u2s, u2u = fit.tallies.sum(axis=0)
    assert abs(fit.pooled.p_s2s - s2s_k) <= _binomial_tolerance(s2s_k, s2s + s2u)
    assert abs(fit.pooled.p_u2s - u2s_k) <= _binomial_tolerance(u2s_k, u2s + u2u)
    assert resample_stride(50, 1) == 50 and resample_stride(50, None) == 1


@pytest.mark.parametrize("fps, resample_fps", [(50, 3), (50, 0), (50, 100), (0, 1), (50, -1)])
def test_resampling_to_a_rate_that_does_not_divide_is_an_error(fps, resample_fps):
    with pytest.raises(ConfigError):
        fit_chain(np.ones((1, 10)), fps=fps, resample_fps=resample_fps)


# --------------------------------------------------------------------------- CSV input
def test_csv_with_names_and_header_ragged_rows(tmp_path):
    f = tmp_path / "det.csv"
    f.write_text("object,f0,f1,f2,f3\nL1,1,1,,0\nL2,0,nan,1\nL3,,,\n")
    seq = read_detection_csv(f)
    assert seq.names == ("L1", "L2", "L3")
    np.testing.assert_array_equal(np.isnan(seq.frames), [[0, 0, 1, 0], [0, 1, 0, 1], [1, 1, 1, 1]])
    fit = fit_csv(f, undefined="skip")
    assert fit.objects == 2 and fit.ignored == 1
    assert fit.tallies.tolist() == [[2, 1, 1, 0, 0, 0], [1, 1, 0, 0, 0, 0]]


def test_csv_plain_numeric_and_pandas_index(tmp_path):
    plain = tmp_path / "plain.csv"
    plain.write_text("1,0,1\n0,0,1\n")
    seq = read_detection_csv(plain)
    assert seq.names == ("0", "1") and seq.frames.shape == (2, 3)
    indexed = tmp_path / "indexed.csv"
    indexed.write_text(",0,1,2\n0,1,1,0\n1,0,1,1\n")  # pandas to_csv with a frame-number header
    seq = read_detection_csv(indexed)
    assert seq.names == ("0", "1")
    np.testing.assert_array_equal(seq.frames, [[1, 1, 0], [0, 1, 1]])
    late = tmp_path / "late.csv"
    late.write_text(",1,0,1\n1,1,,\n")  # the first object enters the view at frame 1: no header
    assert read_detection_csv(late).frames.shape == (2, 4)
    numbered = tmp_path / "numbered.csv"
    numbered.write_text("0,1,2,3\n1,1,0,0\n")  # header of frame numbers, no names
    assert read_detection_csv(numbered).frames.tolist() == [[1, 1, 0, 0]]


@pytest.mark.parametrize("text, field", [
    ("1,0,1\n1,0,2\n", "line 2, column 3"),
    ("1,0,2\n", "line 1, column 3"),
    ("object,f0,f1\n", "detection file"),  # a header and no data
    ("L1,1,0\nL2,1,yes\n", "line 2, column 3"),
    ("", "detection file"),
    ("a,b,c\n", "detection file"),
])
def test_bad_csv_is_a_config_error_naming_the_place(tmp_path, text, field):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(ConfigError) as err:
        fit_csv(f)
    assert field in err.value.field_name


def test_missing_file_and_bad_convention(tmp_path):
    with pytest.raises(ConfigError):
        read_detection_csv(tmp_path / "nope.csv")
    with pytest.raises(ConfigError):
        fit_chain(np.ones((1, 3)), undefined="nafilter_0")
    with pytest.raises(ConfigError):
        object_ratios(np.zeros((1, 6)), undefined="none")


# --------------------------------------------------------------------------- presets
def test_saved_preset_round_trips_and_resolves_by_name(tmp_path, monkeypatch):
    monkeypatch.setenv("SWARMFORAGE_HOME", str(tmp_path))
    assert presets_dir() == tmp_path / "presets"
    fit = fit_chain(_HAND, undefined="zero", fps=50, resample_fps=1)
    preset = fit.to_preset("test-fit@1fps")
    assert (preset.p_s2s, preset.p_u2s, preset.fps) == (fit.mean.p_s2s, fit.mean.p_u2s, 1.0)
    path = save_user_preset(preset)
    assert path == tmp_path / "presets" / "test-fit@1fps.toml"
    assert load_user_presets() == [preset]
    try:
        assert get_preset("test-fit@1fps") == preset
    finally:
        vision.PRESETS.pop("test-fit@1fps", None)
    assert load_user_presets(tmp_path / "elsewhere") == []


def test_preset_store_refuses_bad_names_values_and_files(tmp_path):
    with pytest.raises(ConfigError):
        save_user_preset(DetectorPreset("perfect", 0.5, 0.5, 40.0, "x"), tmp_path)  # built in
    with pytest.raises(ConfigError):
        save_user_preset(DetectorPreset("../evil", 0.5, 0.5, 40.0, "x"), tmp_path)
    with pytest.raises(ConfigError):
        save_user_preset(DetectorPreset("ok", 1.5, 0.5, 40.0, "x"), tmp_path)
    (tmp_path / "broken.toml").write_text("name = \n")
    with pytest.raises(ConfigError):
        load_user_presets(tmp_path)
    (tmp_path / "broken.toml").write_text('name = "broken"\np_s2s = 0.5\n')
    with pytest.raises(ConfigError) as err:
        load_user_presets(tmp_path)
    assert "missing" in str(err.value)


def test_a_fit_with_no_usable_object_cannot_become_a_preset():
    fit = fit_chain(np.full((2, 3), np.nan))
    assert fit.objects == 0 and fit.ignored == 2 and math.isnan(fit.mean.p_s)
    with pytest.raises(ConfigError):
        fit.to_preset("empty")
    assert isinstance(DetectionSequences(("a",), np.ones((1, 2))), DetectionSequences)
