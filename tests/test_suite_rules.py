"""The test suite's own rules: data-dependent tests fail under CI when the data is missing, and the
slow marker names modules that exist (so ``make test-fast`` leaves out what it says)."""

from __future__ import annotations

from pathlib import Path

import pytest

from .conftest import SLOW_MODULES
from .shared_data import need_data

HERE = Path(__file__).resolve().parent


def test_missing_data_fails_under_ci_and_skips_elsewhere(tmp_path, monkeypatch):
    missing = tmp_path / "no-such-data"
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="no-such-data.*CI=true"):
        need_data(missing)
    monkeypatch.delenv("CI")
    with pytest.raises(pytest.skip.Exception, match="the study's data not found"):
        need_data(missing)
    need_data(tmp_path)  # present: neither


def test_every_slow_module_exists():
    assert SLOW_MODULES and all((HERE / f"{m}.py").is_file() for m in SLOW_MODULES), \
        sorted(m for m in SLOW_MODULES if not (HERE / f"{m}.py").is_file())


def test_the_slow_marker_is_applied(request):
    marked = [item for item in request.session.items if item.get_closest_marker("slow")]
    names = {item.module.__name__.rpartition(".")[2] for item in marked}
    assert names <= SLOW_MODULES | {"test_engine_statistics"}
    assert not request.node.get_closest_marker("slow")  # this module is a fast one
