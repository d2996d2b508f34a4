"""A refactor changes no result: every golden run (tests/golden/cases.py, made on commit 3868f13
before the engine redesign) gives its stored ``RunResult`` JSON byte for byte."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.golden.cases import CASES
from tests.golden.make import golden_line

STORED = {json.loads(line)["case"]: line
          for line in Path(__file__).with_name("golden").joinpath("runs.jsonl").read_text().splitlines()}


def test_every_case_is_stored():
    assert sorted(STORED) == sorted(c[0] for c in CASES)
    assert len(CASES) >= 30


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_golden_run_is_byte_identical(case):
    assert golden_line(*case) == STORED[case[0]]
