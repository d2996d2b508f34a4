"""``swarmforage animate`` and ``swarmforage show-world`` through ``swarmforage.cli.main``."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from swarmforage.cli import main
from swarmforage.config import SimConfig
from swarmforage.recording import Recording, save
from swarmforage.worlds import WORLDS


def _recording(duration: float = 6.0, n: int = 3) -> Recording:
    """Robots drive outward along their start headings at 0.6 m/s, snapshots every 0.5 s."""
    times = np.arange(round(duration / 0.5) + 1) * 0.5
    a = np.arange(n) * 2 * np.pi / n
    r = 0.8 + 0.6 * times[:, None]
    pos = np.stack([r * np.cos(a), r * np.sin(a)], axis=-1)
    F = len(times)
    cfg = SimConfig.from_dict({"swarm": {"n_robots": n}})
    targets = np.array([[-20.0, -20.0], [-15.0, -12.0]])
    return Recording(times, pos, np.broadcast_to(a, (F, n)).copy(), np.zeros((F, n), np.int8),
                     np.zeros((F, n), np.int16), np.ones((F, n), np.int8), np.zeros((F, 2), bool), targets,
                     50.0, 0.45, 0.25, cfg, 0)


def _one_line_error(capsys, command):
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"swarmforage {command}: error: ") and len(err.splitlines()) == 1, err
    return err


def test_animate_writes_a_gif_with_the_rule_frame_count(tmp_path, capsys):
    rec = save(_recording(), tmp_path / "run.npz")
    code = main(["animate", str(rec), "--out", str(tmp_path / "run.gif"), "--fps", "10", "--speed", "5",
                 "--size", "200", "--quiet"])
    assert code == 0
    out, err = capsys.readouterr()
    assert "12 frames" in out and err == ""  # 6 s · 10 fps / 5 = 12, one snapshot each
    with Image.open(tmp_path / "run.gif") as im:
        assert im.n_frames == 12 and im.size == (200, 200)


def test_animate_mp4_shows_progress_on_stderr(tmp_path, capsys):
    rec = save(_recording(duration=3.0), tmp_path / "run.npz")
    assert main(["animate", str(rec), "--out", str(tmp_path / "run.mp4"), "--size", "160", "--speed", "1"]) == 0
    out, err = capsys.readouterr()
    assert "60 frames" in out and "60/60 frames" in err
    assert (tmp_path / "run.mp4").stat().st_size > 0


@pytest.mark.parametrize("args, match", [
    (["MISSING", "--out", "OUT/run.gif"], "must be an existing"),
    (["REC", "--out", "OUT/run.avi"], "must end in .gif or .mp4"),
    (["REC", "--out", "OUT/nowhere/run.mp4"], "existing folder"),
    (["REC", "--out", "OUT/run.gif", "--size", "333"], "size"),
    (["REC", "--out", "OUT/run.gif", "--fps", "0"], "fps"),
    (["BROKEN", "--out", "OUT/run.gif"], "not a readable npz"),
])
def test_animate_errors_are_one_line_exit_2(tmp_path, capsys, args, match):
    save(_recording(), tmp_path / "run.npz")
    (tmp_path / "broken.npz").write_bytes((tmp_path / "run.npz").read_bytes()[:500])
    subst = {"MISSING": str(tmp_path / "missing.npz"), "REC": str(tmp_path / "run.npz"),
             "BROKEN": str(tmp_path / "broken.npz")}
    argv = ["animate"] + [subst.get(a, a.replace("OUT", str(tmp_path))) for a in args] + ["--quiet"]
    assert main(argv) == 2
    assert match in _one_line_error(capsys, "animate")


def test_show_world_one(tmp_path, capsys):
    out = tmp_path / "world.png"
    assert main(["show-world", "One50m", "--out", str(out), "--robots", "9", "--size", "300"]) == 0
    assert str(out) in capsys.readouterr().out
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size == (420, 300)


def test_show_world_all_writes_ten_valid_pngs(tmp_path, capsys):
    folder = tmp_path / "worlds"  # created by the command
    assert main(["show-world", "all", "--out", str(folder), "--size", "200"]) == 0
    assert sorted(p.name for p in folder.iterdir()) == sorted(f"{name}.png" for name in WORLDS)
    for name in WORLDS:
        with Image.open(folder / f"{name}.png") as im:
            im.verify()
    assert capsys.readouterr().out.count("wrote ") == 10


def test_show_world_with_layout_and_starts(tmp_path):
    layout = tmp_path / "layout.csv"
    layout.write_text("x,y\n1,1\n-2,3\n4,-4\n")
    starts = tmp_path / "starts.csv"
    starts.write_text("x,y,yaw\n1,0,0\n0,1,1.57\n")
    out = tmp_path / "w.png"
    assert main(["show-world", "Uniform50m", "--out", str(out), "--layout", str(layout), "--starts", str(starts),
                 "--size", "200"]) == 0
    assert out.exists()


@pytest.mark.parametrize("args, match", [
    (["Nowhere", "--out", "OUT/w.png"], "WORLD"),
    (["One50m", "--out", "OUT/w.jpg"], "must end in .png"),
    (["One50m", "--out", "OUT/none/w.png"], "existing folder"),
    (["One50m", "--out", "OUT/w.png", "--robots", "0"], "--robots"),
    (["One50m", "--out", "OUT/w.png", "--robots", "5", "--starts", "STARTS"], "--starts holds 2 poses"),
    (["One50m", "--out", "OUT/w.png", "--layout", "OUT/missing.csv"], "layout"),
    (["all", "--out", "OUT/w.png"], "give a folder"),
])
def test_show_world_errors_are_one_line_exit_2(tmp_path, capsys, args, match):
    starts = tmp_path / "starts.csv"
    starts.write_text("1,0,0\n0,1,1.57\n")
    argv = ["show-world"] + [a.replace("OUT", str(tmp_path)).replace("STARTS", str(starts)) for a in args]
    assert main(argv) == 2
    assert match in _one_line_error(capsys, "show-world")


def test_animate_a_real_recording(tmp_path, capsys):
    """End to end on a short simulated run: record it, then animate the file."""
    try:
        from swarmforage import simulate  # noqa: F401
    except ImportError:  # pragma: no cover - before the kernel landed
        pytest.skip("swarmforage.simulate not available")
    from swarmforage.viz import record

    record(SimConfig.from_dict({"run": {"max_time": 20}, "swarm": {"n_robots": 9}}), 2, tmp_path / "run.npz")
    assert main(["animate", str(tmp_path / "run.npz"), "--out", str(tmp_path / "run.gif"), "--speed", "10",
                 "--size", "200", "--quiet"]) == 0
    with Image.open(tmp_path / "run.gif") as im:
        frames = []
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB"), dtype=np.int16))
    assert len(frames) == 40  # 20 s · 20 fps / 10
    # the robots leave the nest: later frames differ from the first inside the arena
    assert np.abs(frames[-1][40:] - frames[0][40:]).max() > 50
