"""Test-wide isolation: plan caches and user presets go to a temporary folder, never the user's home."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True, scope="session")
def _isolated_user_dirs(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    base = tmp_path_factory.mktemp("swarmforage-home")
    mp.setenv("SWARMFORAGE_CACHE", str(base / "plans"))
    mp.setenv("SWARMFORAGE_HOME", str(base / "home"))
    yield
    mp.undo()
