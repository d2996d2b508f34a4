"""benchmarks/tuner_vs_full_grid.py places a combination by the tuner's score S and by the study's rank sum."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location("tuner_vs_full_grid", ROOT / "benchmarks" / "tuner_vs_full_grid.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_places_follow_the_rank_sum_order_and_the_score_separately():
    """Rows come in the gains table's order (by rank sum); a combination can lead by one criterion and trail by the
    other (as the study's winner does at full size: 3rd by rank sum, 35th by S)."""
    rows = [{"gains": "A", "mean_normalised": 0.60}, {"gains": "B", "mean_normalised": 0.55},
            {"gains": "C", "mean_normalised": 0.58}]
    by_sum, by_s = _script().places(rows)
    assert by_sum == {"A": 1, "B": 2, "C": 3}
    assert by_s == {"B": 1, "C": 2, "A": 3}
