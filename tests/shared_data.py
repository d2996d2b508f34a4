"""The authors' data beside the repository (``../shared/data``), for the tests that compare with it.

A test that needs it calls :func:`need_data`: where the data is missing it is skipped on a
developer's machine, but fails under CI (``CI=true``), where a skip would hide that the
comparison with the study never ran.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

#: ``../shared/data`` beside the repository root.
SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def under_ci() -> bool:
    """Whether the tests run under CI (the environment variable ``CI`` is ``true``, ``1`` or ``yes``)."""
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def need_data(path: Path, what: str = "the study's data") -> None:
    """Skip the calling test when ``path`` is missing — or fail it, under CI."""
    if Path(path).exists():
        return
    message = f"{what} not found at {path}"
    if under_ci():
        pytest.fail(message + " (CI=true: a data-dependent test must not be skipped)", pytrace=False)
    pytest.skip(message)
