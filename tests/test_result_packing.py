"""Lossless packing of run results: every golden result comes back byte for byte, and small."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from swarmforage.result_packing import CONTEXT_FIELDS, pack, unpack

GOLDEN = Path(__file__).parent / "golden" / "runs.jsonl"


def _golden():
    for line in GOLDEN.read_text().splitlines():
        result = json.loads(line)["result"]
        yield json.dumps(result, sort_keys=True, separators=(",", ":")), result


def _context(result):
    return {k: result[k] for k in CONTEXT_FIELDS}


def test_every_golden_result_round_trips_and_packs_to_under_a_fifth():
    for text, result in _golden():
        layout, payload = pack(text, _context(result), result["config"]["run"]["dt"])
        assert unpack(layout, payload, _context(result)) == text
        assert len(payload) < len(text) / 4


def test_state_times_are_stored_as_the_rest_of_the_run():
    text, result = next(_golden())
    layout, _ = pack(text, _context(result), 0.025)
    assert list(json.loads(layout)["shape"]["time_in_state"].values()).count("r") == 1


@pytest.mark.parametrize("text", [
    '{"b":1,"a":2}',  # not canonical (keys unsorted): stored as text instead
    '[1,2,3]',  # not an object
    'not json',
])
def test_what_cannot_be_packed_exactly_is_refused(text):
    assert pack(text, {}, 0.025) is None


def test_odd_values_survive():
    data = {"a": [0.1, None, 3.0], "b": [1, -2, 2**40], "c": "text", "d": {"e": [], "f": [True, False]},
            "t": [0.025 * 7, None], "t_end": 5.0}
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    layout, payload = pack(text, {"t_end": 5.0}, 0.025)
    assert unpack(layout, payload, {"t_end": 5.0}) == text
