"""The HTML player file: its data encoding round-trips within the stated quantisation, it is
self-contained, a 10-minute 36-robot recording at 2 frames/s fits in 3 MB, and its writes are atomic."""

from __future__ import annotations

import base64
import json
import re
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from swarmforage import SimConfig, simulate
from swarmforage.cli import main
from swarmforage.config import ConfigError
from swarmforage.recording import save
from swarmforage.result import STATE_NAMES
from swarmforage.viz.player import player_data, player_document, recording_html, write_player

from .viz_fixtures import short_recording  # noqa: F401  (fixture)


def _decode(data: dict, name: str, dtype: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(data[name]), dtype=dtype)


def _embedded(page: str) -> dict:
    """The data object a page passes to SwarmforagePlayer."""
    text = page.split("SwarmforagePlayer(document.getElementById(", 1)[1].split(", ", 1)[1].rsplit(");</script>", 1)[0]
    return json.loads(text)


def test_encoding_round_trips_within_the_quantisation(short_recording):
    rec = short_recording
    d = player_data(rec)
    F, n, T, L = rec.n_frames, rec.n_robots, rec.n_targets, rec.arena_side
    assert (d["F"], d["n"], d["T"], d["L"]) == (F, n, T, L)
    assert np.array_equal(_decode(d, "times", "<f8"), rec.times)
    pos = _decode(d, "pos", "<u2").reshape(F, n, 2) * L / 65535 - L / 2
    assert np.max(np.abs(pos - rec.pos)) <= L / 65535 / 2 + 1e-12  # half a 16-bit step
    heading = _decode(d, "heading", "u1").reshape(F, n).astype(float) * (2 * np.pi / 256)
    wrapped = np.angle(np.exp(1j * (heading - rec.heading)))
    assert np.max(np.abs(wrapped)) <= np.pi / 256 + 1e-9  # half an 8-bit step
    mode = _decode(d, "mode", "u1").reshape(F, n)
    assert np.array_equal(mode & 15, rec.state) and np.array_equal(mode >> 4, rec.broadcast)
    assert rec.broadcast.any() and (rec.state > 0).any()  # both parts of the byte are exercised
    assert np.array_equal(_decode(d, "carried", "u1").reshape(F, n), rec.carried)
    assert np.allclose(_decode(d, "targets", "<f4").reshape(T, 2), rec.targets, atol=1e-5)
    first = _decode(d, "pick_frame", "<u4")
    rebuilt = np.arange(F)[:, None] >= first[None, :]  # picks never revert: the first frame is the whole mask
    assert np.array_equal(rebuilt, rec.picked)
    assert rec.picked[-1].any() and not rec.picked[-1].all()  # the recording has both kinds of target
    assert d["states"] == list(STATE_NAMES) and d["signals"] == ["silent", "repulsion", "attraction"]


def test_the_page_is_self_contained(short_recording, tmp_path):
    info = write_player(short_recording, tmp_path / "run.html")
    page = info.path.read_text()
    assert info.bytes == len(page.encode())
    assert page.startswith("<!DOCTYPE html>")
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", page)  # nothing loaded from anywhere
    assert "fetch(" not in page and "XMLHttpRequest" not in page and "import(" not in page
    assert _embedded(page)["pos"] == player_data(short_recording)["pos"]
    assert page.count("<script>") == 1 and page.count("</script>") == 1


def test_script_text_cannot_close_the_script_element():
    from swarmforage.viz.player import _script_json

    text = _script_json({"caption": "</script><script>alert(1)</script><!--"})
    assert "</script" not in text and "<!--" not in text
    assert json.loads(text)["caption"] == "</script><script>alert(1)</script><!--"  # still the same JSON value


def test_ten_minutes_of_36_robots_at_2_frames_per_s_fit_in_3_mb(tmp_path):
    # Random Walk in One100m: 36 robots pick about 60 of the 200 targets in 600 s, so the run lasts the whole 10 minutes
    cfg = SimConfig.from_dict({"world": {"name": "One100m"}, "controller": {"kind": "rw"}, "run": {"max_time": 600.0}})
    result = simulate(cfg, 5, record_every=0.5)
    rec = result.recording
    assert result.censored and rec.n_robots == 36 and rec.n_frames == 1201
    info = write_player(rec, tmp_path / "ten.html")
    assert info.bytes <= 3_000_000
    # the docstring's size rule: (8 + 7 n) F bytes of arrays and 4 n F per per-robot controller field (Random
    # Walk's p_t), 4/3 for base64, plus the player (18 kB) and targets
    assert [k for k, a in rec.controller.items() if a.shape == (1201, 36)] == ["p_t"]
    arrays = ((8 + 7 * 36) * 1201 + 4 * 36 * 1201) * 4 / 3
    assert arrays < info.bytes < arrays + 30_000


def test_each_fragment_has_its_own_element(short_recording):
    a, b = recording_html(short_recording), recording_html(short_recording)
    ids = [re.search(r'<div class="sfp swarmforage-player" id="([^"]+)"', h).group(1) for h in (a, b)]
    assert ids[0] != ids[1]
    assert f'document.getElementById("{ids[0]}")' in a
    assert short_recording._repr_html_().count('class="sfp swarmforage-player"') == 1


def test_a_result_shows_the_player_only_with_a_recording():
    cfg = SimConfig.from_dict({"swarm": {"n_robots": 4}, "run": {"max_time": 5.0}})
    assert simulate(cfg, 1)._repr_html_() is None
    assert "SwarmforagePlayer(" in simulate(cfg, 1, record_every=1.0)._repr_html_()


def test_player_document_title_is_the_caption(short_recording):
    page = player_document(short_recording)
    title = re.search(r"<title>(.*)</title>", page).group(1)
    assert title.startswith("swarmforage: One50m · repatt · gains A4m100d-R1m10d")


# --------------------------------------------------------------------------- errors and atomic writes
@pytest.mark.parametrize("name", ["run.gif", "run", "run.npz"])
def test_output_must_be_html(short_recording, tmp_path, name):
    with pytest.raises(ConfigError, match="must end in .html"):
        write_player(short_recording, tmp_path / name)


def test_missing_recording_and_missing_folder(tmp_path):
    with pytest.raises(ConfigError, match="recording file"):
        write_player(tmp_path / "missing.npz", tmp_path / "run.html")
    with pytest.raises(ConfigError, match="existing folder"):
        write_player(tmp_path / "missing.npz", tmp_path / "nowhere" / "run.html")


def _limited(limit_bytes: int):
    def preexec():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))
    return preexec


def test_a_failed_write_leaves_the_old_page_and_no_temporary_file(short_recording, tmp_path):
    rec_path = tmp_path / "run.npz"
    save(short_recording, rec_path)
    out = tmp_path / "run.html"
    out.write_text("the old page")
    proc = subprocess.run([sys.executable, "-m", "swarmforage.cli", "view", str(rec_path), "--out", str(out)],
                          capture_output=True, text=True, preexec_fn=_limited(50 * 1024), timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "could not be written" in lines[0] and "File too large" in lines[0]
    assert out.read_text() == "the old page"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.html", "run.npz"]


# --------------------------------------------------------------------------- the commands
def test_view_command_writes_the_page(short_recording, tmp_path, capsys):
    rec_path = tmp_path / "run.npz"
    save(short_recording, rec_path)
    assert main(["view", str(rec_path), "--out", str(tmp_path / "run.html")]) == 0
    out = capsys.readouterr().out
    assert f"{short_recording.n_frames} frames" in out and "MB" in out
    assert _embedded((tmp_path / "run.html").read_text())["F"] == short_recording.n_frames


def test_run_view_writes_the_player_of_that_run(tmp_path, capsys):
    out = tmp_path / "run.html"
    args = ["run", "--robots", "6", "--max-time", "20", "--seed", "4", "--view", str(out), "--record-every", "1"]
    assert main(args) == 0
    data = _embedded(out.read_text())
    expected = simulate(SimConfig.from_dict({"swarm": {"n_robots": 6}, "run": {"max_time": 20.0}}), 4,
                        record_every=1.0).recording
    assert data["F"] == expected.n_frames and data["pos"] == player_data(expected)["pos"]
    assert "player" in capsys.readouterr().out


def test_run_view_refuses_a_bad_path_before_running(tmp_path, capsys):
    assert main(["run", "--max-time", "20", "--view", str(tmp_path / "run.txt")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--view" in err[0] and ".html" in err[0]
