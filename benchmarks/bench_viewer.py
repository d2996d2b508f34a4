"""Sizes and timings of the HTML player and of a ledger-browser replay.

1. Player page of a 10-minute, 36-robot run at 2 frames/s (One100m, the standard RepAtt
   A4m100d-R1m10d N100-Q40 swarm, every target asked for so the run lasts the full 600 s;
   1201 snapshots): file size and the time to build and write the page.
2. Replay of the standard run (One50m, defaults of SimConfig, seed 1, to its t_90) as the
   ledger browser does it: ``simulate(config, seed, record_every=0.5)``, against the same
   run without recording; and the same through HTTP against a one-run ledger (first request:
   replay + page; second: from the cache).
3. With Chromium present (see tests/browser.py): time to open the page until the first
   frame is drawn, and the mean time to draw one frame (seek through all 1201 frames) -
   under 16 ms means every frame of a 60 Hz display can be drawn.

Run::

    .venv/bin/python benchmarks/bench_viewer.py [--seed 1] [--repeat 5] [--keep DIR] [--screenshot PNG]

``--screenshot docs/player.png`` also writes the picture of docs/visualisation.md: the
standard run's player at 90 s, a robot broadcasting attraction hovered.

Prints figures; asserts nothing about speed.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

from swarmforage import SimConfig, simulate
from swarmforage.viz.player import write_player


def _one_run_ledger(path: Path) -> None:
    """A one-run ledger (One50m, RepAtt N100-Q40, the experiment's own seed), written by ``swarmforage experiment``."""
    from swarmforage.cli import main

    toml = path.with_suffix(".toml")
    toml.write_text('[experiment]\nname = "bench-viewer"\nreps = 1\n\n[axes]\nworld = ["One50m"]\n'
                    'algorithm = ["n100q40"]\n')
    if main(["experiment", str(toml), "--store", str(path), "--workers", "1"]) != 0:
        raise SystemExit("could not write the benchmark ledger")


def _chromium():
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from tests.browser import CHROMEDRIVER, CHROMIUM, FLAGS, _first, missing_browser

    why = missing_browser()
    if why:
        return None, why
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = _first(CHROMIUM)
    for flag in FLAGS:
        options.add_argument(flag)
    options.add_argument("--hide-scrollbars")
    options.add_argument(f"--user-data-dir={tempfile.mkdtemp(prefix='bench-chromium-')}")
    return webdriver.Chrome(service=Service(_first(CHROMEDRIVER)), options=options), None


def _browser_figures(page: Path) -> str:
    driver, why = _chromium()
    if driver is None:
        return f"browser: skipped ({why})"
    try:
        t0 = time.perf_counter()
        driver.get(page.as_uri())  # returns after the load event: the inline script has drawn frame 0
        open_s = time.perf_counter() - t0
        draw_ms = driver.execute_script(
            "const p = document.querySelector('.sfp').sfpPlayer; const t0 = performance.now();"
            "for (let f = 0; f < p.nFrames; f++) p.seek(f); return (performance.now() - t0) / p.nFrames;")
    finally:
        driver.quit()
    return f"browser: page open to first frame {open_s * 1000:.0f} ms, one frame drawn in {draw_ms:.2f} ms (mean)"


def _screenshot(recording, page: Path, out: Path, frame: int = 180) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    write_player(recording, page)
    driver, why = _chromium()
    if driver is None:
        raise SystemExit(f"--screenshot needs a browser: {why}")
    try:
        driver.set_window_size(820, 950)
        driver.get(page.as_uri())
        driver.execute_script("document.querySelector('.sfp').sfpPlayer.seek(arguments[0])", frame)
        calling = [i for i in range(recording.n_robots) if recording.broadcast[frame, i] == 2] or [0]
        x, y = driver.execute_script("return document.querySelector('.sfp').sfpPlayer.robotClient(arguments[0])",
                                     calling[0])
        canvas = driver.find_element("css selector", "[data-role=arena]")
        w, h = canvas.size["width"], canvas.size["height"]
        ActionChains(driver).move_to_element_with_offset(canvas, int(x - w / 2), int(y - h / 2)).perform()
        driver.save_screenshot(str(out))
    finally:
        driver.quit()
    print(f"screenshot: {out}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repeat", type=int, default=5, help="timings are the median of this many tries")
    parser.add_argument("--keep", default=None, metavar="DIR", help="keep the page and ledger here")
    parser.add_argument("--screenshot", default=None, metavar="PNG", help="also write the docs screenshot here")
    args = parser.parse_args(argv)
    simulate(SimConfig.from_dict({"run": {"max_time": 1}, "swarm": {"n_robots": 2}}), 0, record_every=0.5)  # compile
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs")

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.keep or tmp)
        out.mkdir(parents=True, exist_ok=True)

        cfg = SimConfig.from_dict({"run": {"max_time": 600, "stop_fraction": 1.0}, "world": {"name": "One100m"}})
        rec = simulate(cfg, args.seed, record_every=0.5).recording
        builds = [write_player(rec, out / "ten-minutes.html") for _ in range(args.repeat)]
        info = builds[-1]
        print(f"player page: {rec.n_robots} robots, {rec.duration:.0f} s simulated, {rec.n_frames} frames -> "
              f"{info.bytes / 1e6:.3f} MB (limit 3 MB), built and written in "
              f"{statistics.median(b.build_seconds for b in builds) * 1000:.1f} ms (median of {args.repeat})")

        std = SimConfig()
        plain = []
        recorded = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            base = simulate(std, args.seed)
            plain.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            replay = simulate(std, args.seed, record_every=0.5)
            recorded.append(time.perf_counter() - t0)
        assert replay.t_90 == base.t_90  # a replay is the same run
        print(f"replay of the standard run (t_90 {replay.t_90:.1f} s, {replay.recording.n_frames} frames): "
              f"{statistics.median(recorded):.3f} s with recording, {statistics.median(plain):.3f} s without "
              f"(median of {args.repeat})")

        import httpx

        from swarmforage.store import open_store
        from swarmforage.viz.server import serve_in_thread

        ledger = out / "bench.sqlite"
        if not ledger.exists():
            _one_run_ledger(ledger)
        with open_store(ledger, readonly=True) as st:
            key = st.runs(st.experiments()[0])[0].run_key
        with serve_in_thread(ledger) as server, httpx.Client(base_url=server.url, timeout=120) as http:
            t0 = time.perf_counter()
            first = http.get(f"/run/{key}")
            first_s = time.perf_counter() - t0
            t0 = time.perf_counter()
            second = http.get(f"/run/{key}")
            second_s = time.perf_counter() - t0
        verdict = "equals" if 'data-match="1"' in first.text else "DIFFERS from"
        print(f"ledger browser /run/KEY: first request (replay + page, {len(first.content) / 1e6:.2f} MB) "
              f"{first_s:.3f} s, cached {second_s:.3f} s; replay t_90 {verdict} the stored one "
              f"(HTTP {first.status_code}/{second.status_code})")

        print(_browser_figures(out / "ten-minutes.html"))
        if args.screenshot:
            _screenshot(replay.recording, out / "standard.html", Path(args.screenshot))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
