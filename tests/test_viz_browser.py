"""The HTML player and the ledger browser in a real headless Chromium (see tests/browser.py).

The player plays a real 120 s recording of 36 robots (241 frames). Screenshots go to
``$SWARMFORAGE_TEST_OUTPUT`` when set, else to pytest's temporary folder; their paths are
recorded as test properties (``screenshot``), so they appear in a JUnit report.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest

from swarmforage.result import STATE_NAMES
from swarmforage.viz.player import write_player
from swarmforage.viz.scene import NEST_COLOUR, STATE_COLOURS

from .browser import browser, console_errors  # noqa: F401  (fixture)
from .viz_fixtures import ledger, served, short_recording  # noqa: F401  (fixtures)

ROOT = ".sfp"


def _output_dir(tmp_path_factory) -> Path:
    out = os.environ.get("SWARMFORAGE_TEST_OUTPUT")
    if out:
        Path(out).mkdir(parents=True, exist_ok=True)
        return Path(out)
    return tmp_path_factory.getbasetemp()


@pytest.fixture(scope="module")
def page(browser, short_recording, tmp_path_factory):
    """The player page of the short recording, opened (one load for the whole module)."""
    path = tmp_path_factory.mktemp("player") / "run.html"
    write_player(short_recording, path)
    browser.get(path.as_uri())
    console_errors(browser)  # start from an empty log: the load itself is checked in its own test
    return browser


def _js(driver, code, *args):
    return driver.execute_script(f"const p = document.querySelector('{ROOT}').sfpPlayer; {code}", *args)


def _frame(driver) -> int:
    return int(driver.find_element("css selector", ROOT).get_attribute("data-frame"))


def _click(driver, role):
    driver.find_element("css selector", f"[data-role={role}]").click()


def _pixels(driver, x0, y0, x1, y1) -> np.ndarray:
    """(h, w, 4) RGBA of the arena canvas, device pixels [x0, x1) × [y0, y1)."""
    flat = driver.execute_script(
        "const c = document.querySelector('.sfp [data-role=arena]');"
        "return Array.from(c.getContext('2d').getImageData(arguments[0], arguments[1], arguments[2], arguments[3]).data);",
        x0, y0, x1 - x0, y1 - y0)
    return np.array(flat, np.uint8).reshape(y1 - y0, x1 - x0, 4)


def _near(px: np.ndarray, hex_colour: str, tol: int = 10) -> np.ndarray:
    rgb = np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)])
    return np.all(np.abs(px[..., :3].astype(int) - rgb) <= tol, axis=-1)


# --------------------------------------------------------------------------- loading, playing, stepping
def test_the_player_loads_without_console_errors(browser, short_recording, tmp_path):
    path = tmp_path / "fresh.html"
    write_player(short_recording, path)
    console_errors(browser)
    browser.get(path.as_uri())
    assert browser.find_element("css selector", "[data-role=arena]").is_displayed()
    assert _frame(browser) == 0
    assert browser.find_element("css selector", "[data-role=counter]").text.startswith(f"frame 0 / {short_recording.n_frames - 1}")
    assert "One50m" in browser.find_element("css selector", "[data-role=caption]").text
    assert console_errors(browser) == []


def test_playing_advances_the_frame_counter_and_pausing_stops_it(page):
    _js(page, "p.seek(0);")
    _click(page, "play")
    deadline = time.monotonic() + 10.0
    while _frame(page) < 5 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _frame(page) >= 5  # 20 simulated s per s at 0.5 s per frame: ~40 frames per s
    _click(page, "play")  # pause
    stopped = _frame(page)
    counter = page.find_element("css selector", "[data-role=counter]").text
    assert counter.startswith(f"frame {stopped} / ")
    time.sleep(0.6)
    assert _frame(page) == stopped
    assert page.find_element("css selector", ROOT).get_attribute("data-playing") == "0"


def test_stepping_moves_exactly_one_frame(page):
    _js(page, "p.seek(100);")
    _click(page, "fwd")
    assert _frame(page) == 101
    _click(page, "fwd")
    assert _frame(page) == 102
    _click(page, "back")
    assert _frame(page) == 101
    _js(page, "p.seek(0);")
    _click(page, "back")
    assert _frame(page) == 0  # no frame before the first


def test_keyboard_space_plays_and_pauses_and_arrows_step(page):
    from selenium.webdriver.common.keys import Keys

    _js(page, "p.seek(10);")
    root = page.find_element("css selector", ROOT)
    page.execute_script("arguments[0].focus();", root)
    root.send_keys(Keys.ARROW_RIGHT)
    assert _frame(page) == 11
    root.send_keys(Keys.ARROW_LEFT)
    root.send_keys(Keys.ARROW_LEFT)
    assert _frame(page) == 9
    root.send_keys(Keys.SPACE)
    assert _js(page, "return p.playing;") is True
    root.send_keys(Keys.SPACE)
    assert _js(page, "return p.playing;") is False
    _click(page, "play")  # the play button has the focus now: space clicks it once, not twice
    page.switch_to.active_element.send_keys(Keys.SPACE)
    assert _js(page, "return p.playing;") is False


def test_the_timeline_scrubs_to_the_chosen_frame(page):
    page.execute_script("const t = document.querySelector('.sfp [data-role=timeline]'); t.value = '57';"
                        "t.dispatchEvent(new Event('input'));")
    assert _frame(page) == 57


def test_the_speed_selector_sets_the_playback_rate(page, short_recording):
    from selenium.webdriver.support.ui import Select

    Select(page.find_element("css selector", "[data-role=speed]")).select_by_value("120")
    _js(page, "p.seek(0);")
    _click(page, "play")
    sim0, page0 = _js(page, "return p.clock;")  # playback's clock: (simulated s, page ms) at the start
    deadline = time.monotonic() + 10.0
    while _js(page, "return p.clock;")[1] == page0 and time.monotonic() < deadline:
        time.sleep(0.05)  # until at least one animation frame has advanced it
    time.sleep(0.3)
    _click(page, "play")
    sim1, page1 = _js(page, "return p.clock;")
    # Measured against the page's own clock, not the test's: a loaded machine may draw few animation
    # frames, but each one advances the simulated time by the page time elapsed × the speed.
    assert page1 > page0
    assert sim1 - sim0 == pytest.approx(120.0 * (page1 - page0) / 1000.0, rel=1e-9, abs=1e-9)
    assert _frame(page) >= 1  # and the frames followed it
    Select(page.find_element("css selector", "[data-role=speed]")).select_by_value("20")


# --------------------------------------------------------------------------- layers
def test_toggling_the_nest_layer_changes_the_pixels_at_the_nest(page, short_recording):
    rec = short_recording
    frames = [f for f in range(rec.n_frames) if np.min(np.hypot(*rec.pos[f].T)) > 1.0]  # no robot over the nest
    f = frames[len(frames) // 2]
    _js(page, "p.seek(arguments[0]);", f)
    x, y = _js(page, "return p.worldToDevice(0, 0);")
    box = (x - 2, y - 2, x + 3, y + 3)
    on = _pixels(page, *box)
    _js(page, "p.setLayer('nest', false);")
    off = _pixels(page, *box)
    _js(page, "p.setLayer('nest', true);")
    assert _near(on, NEST_COLOUR).all()  # the nest disc
    assert (off[..., :3] == 255).all()  # white without it


def test_toggling_the_robots_layer_removes_the_robot_discs(page, short_recording):
    rec = short_recording
    f = 60
    _js(page, "p.seek(arguments[0]); p.setLayer('trails', false); p.setLayer('signals', false);", f)
    pos = rec.pos[f]
    gaps = np.hypot(*(pos[:, None] - pos[None]).transpose(2, 0, 1)) + np.eye(len(pos)) * 1e9
    i = int(np.argmax(gaps.min(axis=1)))  # the most isolated robot
    colour = STATE_COLOURS[STATE_NAMES[rec.state[f, i]]]
    x, y = _js(page, "return p.worldToDevice(arguments[0], arguments[1]);", float(pos[i, 0]), float(pos[i, 1]))
    box = (x - 6, y - 6, x + 7, y + 7)
    on = _pixels(page, *box)
    _js(page, "p.setLayer('robots', false);")
    off = _pixels(page, *box)
    _js(page, "p.setLayer('robots', true); p.setLayer('trails', true); p.setLayer('signals', true);")
    assert _near(on, colour).sum() >= 10  # a disc of ~3 px radius in the robot's state colour
    assert _near(off, colour).sum() == 0


def test_the_layer_checkboxes_drive_the_same_layers(page, short_recording):
    rec = short_recording
    f = next(f for f in range(rec.n_frames) if np.min(np.hypot(*rec.pos[f].T)) > 1.0)
    _js(page, "p.seek(arguments[0]);", f)
    x, y = _js(page, "return p.worldToDevice(0, 0);")
    box = page.find_element("css selector", "input[data-layer=nest]")
    assert box.is_selected()
    box.click()
    off = _pixels(page, x - 1, y - 1, x + 2, y + 2)
    box.click()
    on = _pixels(page, x - 1, y - 1, x + 2, y + 2)
    assert (off[..., :3] == 255).all() and _near(on, NEST_COLOUR).all()


# --------------------------------------------------------------------------- inspecting a robot
def test_hovering_a_robot_shows_its_state_signal_and_load(page, short_recording):
    from selenium.webdriver.common.action_chains import ActionChains

    rec = short_recording
    f = 80
    _js(page, "p.seek(arguments[0]);", f)
    pos = rec.pos[f]
    gaps = np.hypot(*(pos[:, None] - pos[None]).transpose(2, 0, 1)) + np.eye(len(pos)) * 1e9
    i = int(np.argmax(gaps.min(axis=1)))
    x, y = _js(page, "return p.robotClient(arguments[0]);", i)
    canvas = page.find_element("css selector", "[data-role=arena]")
    w, h = canvas.size["width"], canvas.size["height"]
    ActionChains(page).move_to_element_with_offset(canvas, int(round(x - w / 2)), int(round(y - h / 2))).perform()
    info = page.find_element("css selector", "[data-role=info]")
    signal = ("silent", "repulsion", "attraction")[rec.broadcast[f, i]]
    assert info.get_attribute("data-robot") == str(i)
    assert f"robot {i}: state {STATE_NAMES[rec.state[f, i]]}" in info.text
    assert f"signal mode {signal}" in info.text and f"carried {rec.carried[f, i]}" in info.text
    ActionChains(page).move_to_element_with_offset(canvas, -w // 2 + 2, -h // 2 + 2).perform()  # a corner: nobody
    assert info.get_attribute("data-robot") == "-1"


def test_screenshot_of_the_player(page, tmp_path_factory, record_property):
    _js(page, "p.seek(Math.floor(p.nFrames * 0.6));")
    out = _output_dir(tmp_path_factory) / "player.png"
    assert page.save_screenshot(str(out))
    record_property("screenshot", str(out))
    assert out.stat().st_size > 10_000
    assert console_errors(page) == []  # nothing went wrong in any of the interactions above


# --------------------------------------------------------------------------- the ledger browser
def test_the_ledger_browser_replays_a_run_into_a_working_player(browser, served, tmp_path_factory, record_property):
    console_errors(browser)
    browser.get(served.url + "/runs?experiment=viewer-check&sort=t_90")
    rows = browser.find_elements("css selector", "tr.run")
    assert len(rows) == 8
    rows[0].find_element("link text", "replay").click()  # the fastest run
    check = browser.find_element("css selector", "#replay-check")
    assert check.get_attribute("data-match") == "1" and "equals the stored t_90" in check.text
    assert _frame(browser) == 0
    _click(browser, "fwd")
    assert _frame(browser) == 1
    out = _output_dir(tmp_path_factory) / "ledger-replay.png"
    browser.save_screenshot(str(out))
    record_property("screenshot", str(out))
    assert console_errors(browser) == []


def test_a_one_frame_recording_without_targets_plays_too(browser, tmp_path):
    from swarmforage.config import SimConfig
    from swarmforage.recording import Recording

    cfg = SimConfig.from_dict({"world": {"name": "custom", "arena_side": 10.0, "targets": [[1.0, 1.0]]},
                               "swarm": {"n_robots": 2}})
    rec = Recording(np.zeros(1), np.array([[[1.0, 0.0], [-1.0, 0.0]]]), np.zeros((1, 2)), np.zeros((1, 2), np.int8),
                    np.zeros((1, 2), np.int16), np.zeros((1, 2), np.int8), np.zeros((1, 0), bool), np.zeros((0, 2)),
                    10.0, 0.45, 0.25, cfg, 0)
    write_player(rec, tmp_path / "one.html")
    console_errors(browser)
    browser.get((tmp_path / "one.html").as_uri())
    _click(browser, "play")
    _click(browser, "fwd")
    assert _frame(browser) == 0
    assert console_errors(browser) == []


def test_without_a_browser_the_tests_skip_unless_required(monkeypatch):
    from . import browser as b

    monkeypatch.setattr(b, "CHROMIUM", ("/nonexistent/chromium",))
    monkeypatch.delenv("SWARMFORAGE_REQUIRE_BROWSER", raising=False)
    with pytest.raises(pytest.skip.Exception, match="no Chromium"):
        b.require_browser()
    monkeypatch.setenv("SWARMFORAGE_REQUIRE_BROWSER", "1")
    with pytest.raises(pytest.fail.Exception, match="SWARMFORAGE_REQUIRE_BROWSER=1 but no Chromium"):
        b.require_browser()
