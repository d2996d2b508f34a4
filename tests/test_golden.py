"""A refactor changes no result: every golden run (tests/golden/cases.py, made on commit 3868f13
before the engine redesign) gives its stored ``RunResult`` JSON byte for byte.

The built-in controllers compile without the engine's plug-in output checks
(``Controller.checked=False``); a sample of the cases covering each built-in, both profiles and
imperfect vision runs with the checks compiled back in (``check_plugins=True``): no check fires
(a fault would raise) and every byte is the same, so leaving them out changes nothing.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from swarmforage import SimConfig, Simulation
from swarmforage.controllers import get_controller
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


CHECKED = ("repatt-One50m-paper", "repatt-Four100m-original", "rw-Half100m-original", "n0q1-Uniform50m-paper",
           "vision-repatt-4Hz-paper", "vision-rw-40Hz-original", "alns-One50m-paper", "alns-Uniform100m-original")


def test_the_built_ins_compile_without_the_output_checks():
    assert not any(get_controller(kind).checked for kind in ("rw", "repatt", "alns"))
    assert Simulation(SimConfig(), 0, check_plugins=True).controller.checked  # compiled back in on request


@pytest.mark.parametrize("case", [c for c in CASES if c[0] in CHECKED], ids=list(CHECKED))
def test_golden_run_with_the_output_checks_compiled_in_is_byte_identical(case):
    assert golden_line(*case, check_plugins=True) == STORED[case[0]]
