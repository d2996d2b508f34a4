"""A real headless Chromium for the player and ledger-browser tests (Selenium + the system chromedriver).

Debian's ``chromium`` and ``chromium-driver`` packages (``.ci/run`` installs them). When they
are missing the tests are skipped with that reason, unless ``SWARMFORAGE_REQUIRE_BROWSER=1``
(set by ``.ci/run``), when they fail instead. Selenium is given the chromedriver path, so
Selenium Manager never downloads anything.
"""

from __future__ import annotations

import os
import shutil
import tempfile

import pytest

CHROMIUM = ("/usr/bin/chromium", "/usr/bin/chromium-browser")
CHROMEDRIVER = ("/usr/bin/chromedriver", "/usr/lib/chromium/chromedriver")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-dev-shm-usage", "--window-size=1000,1000", "--force-device-scale-factor=1")


def _first(paths) -> str | None:
    return next((p for p in paths if os.path.exists(p)), None)


def missing_browser() -> str | None:
    """Why no browser test can run here, or ``None``."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install -e '.[test]')"
    if _first(CHROMIUM) is None:
        return "no Chromium at /usr/bin/chromium (apt-get install chromium chromium-driver)"
    if _first(CHROMEDRIVER) is None:
        return "no chromedriver at /usr/bin/chromedriver (apt-get install chromium-driver)"
    return None


def require_browser() -> None:
    """Skip (or, under ``SWARMFORAGE_REQUIRE_BROWSER=1``, fail) when no browser can run."""
    why = missing_browser()
    if why is None:
        return
    if os.environ.get("SWARMFORAGE_REQUIRE_BROWSER") == "1":
        pytest.fail(f"SWARMFORAGE_REQUIRE_BROWSER=1 but {why}")
    pytest.skip(why)


@pytest.fixture(scope="module")
def browser():
    """One headless Chromium per test module, with a fresh profile and the console log captured."""
    require_browser()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="swarmforage-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = _first(CHROMIUM)
    for flag in FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={profile}")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(_first(CHROMEDRIVER)), options=options)
    try:
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def console_errors(driver) -> list[str]:
    """Console messages of level SEVERE since the last call (uncaught exceptions are SEVERE)."""
    return [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]
