"""Captions and scale bars on pictures of a run, and atomic video/picture writes under a file-size limit."""

from __future__ import annotations

import resource
import subprocess
import sys

import numpy as np
import pytest

from swarmforage.config import SimConfig
from swarmforage.recording import save
from swarmforage.viz.animate import VideoFrames
from swarmforage.viz.scene import caption_parts, caption_text, scale_bar_length

from .test_viz_animate import moving_recording


# --------------------------------------------------------------------------- caption
def test_caption_of_a_repatt_run_names_everything():
    cfg = SimConfig.from_dict({"world": {"name": "Uniform100m"}, "controller": {"kind": "repatt", "a_m": 4, "a_d": 100,
                               "r_m": 1, "r_d": 10}, "comm": {"noise": 1.0, "queue": 40},
                               "vision": {"p_s2s": 0.9, "p_u2s": 0.1, "rate_hz": 4.0, "fov_deg": 120.0}})
    assert caption_text(cfg, 17) == ("Uniform100m · repatt · gains A4m100d-R1m10d · comm N100-Q40 · "
                                     "vision P_s2s 0.9, P_u2s 0.1 @ 4 Hz, FoV 120° · seed 17")


def test_caption_of_random_walk_marks_gains_and_comm_unused():
    parts = caption_parts(SimConfig.from_dict({"controller": {"kind": "rw"}}), 3)
    assert parts == {"world": "One50m", "controller": "rw", "gains": "–", "comm": "–",
                     "vision": "perfect @ 40 Hz", "seed": "3"}


def test_caption_names_a_vision_preset():
    from swarmforage.models.vision import get_preset

    preset = get_preset("mSSD-220@50fps")
    cfg = SimConfig.from_dict({"vision": {"p_s2s": preset.p_s2s, "p_u2s": preset.p_u2s, "preset": preset.name}})
    assert caption_parts(cfg, 0)["vision"] == f"{preset.name} @ 40 Hz"


def test_every_video_frame_carries_the_caption():
    rec = moving_recording()
    frames = VideoFrames(rec, 10, 5.0, 256)
    texts = [t.get_text() for t in frames.ax.texts]
    assert caption_text(rec.config, rec.seed) in texts


# --------------------------------------------------------------------------- scale bar
@pytest.mark.parametrize("side, length", [(50.0, 10.0), (100.0, 20.0), (20.0, 2.0), (7.0, 1.0), (300.0, 50.0)])
def test_scale_bar_length_is_a_round_fifth_of_the_arena(side, length):
    assert scale_bar_length(side) == length


def test_scale_bar_is_drawn_true_to_scale():
    """The bar's black pixel run below the arena is ``length × px/m`` long (the walls give px/m)."""
    rec = moving_recording(arena=20.0)  # 2 m bar
    frames = VideoFrames(rec, 10, 5.0, 800)
    _, rgba, _ = next(iter(frames))
    dark = np.all(rgba[..., :3] < 60, axis=-1)
    ax = frames.ax
    (x0, y0), (x1, y1) = ax.transData.transform([(-10.0, -10.0), (10.0, 10.0)])
    px_per_m = (x1 - x0) / 20.0
    h = rgba.shape[0]
    bar_row = int(round(h - ax.transAxes.transform((0, -0.018))[1]))
    run = dark[bar_row - 1:bar_row + 2, :].any(axis=0)
    start = int(np.argmax(run))
    length = int(np.argmin(run[start:]))  # the contiguous dark run: the bar, not its label after a gap
    assert start == pytest.approx(x0, abs=2)
    assert length == pytest.approx(2.0 * px_per_m, abs=2)
    wall_row = int(round(h - y0))
    assert bar_row > wall_row + 3  # below the walls, so it never hides a target


# --------------------------------------------------------------------------- atomic writes under ulimit -f
def _run_limited(args, limit_bytes):
    def preexec():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    return subprocess.run([sys.executable, "-m", "swarmforage.cli", *args], capture_output=True, text=True,
                          preexec_fn=preexec, timeout=180)


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_a_video_cut_by_the_file_size_limit_leaves_the_old_one(tmp_path, suffix):
    rec = save(moving_recording(duration=10.0), tmp_path / "run.npz")
    out = tmp_path / f"run{suffix}"
    out.write_bytes(b"the old video")
    proc = _run_limited(["animate", str(rec), "--out", str(out), "--size", "256", "--speed", "1", "--quiet"],
                        8 * 1024)  # `ulimit -f 8`: far below the ~40 kB this video needs
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "could not be written" in lines[0] and "unchanged" in lines[0], proc.stderr
    assert out.read_bytes() == b"the old video"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["run.npz", f"run{suffix}"])  # no temporary left


def test_a_world_picture_cut_by_the_file_size_limit_leaves_the_old_one(tmp_path):
    out = tmp_path / "world.png"
    out.write_bytes(b"the old picture")
    proc = _run_limited(["show-world", "One50m", "--out", str(out)], 20 * 1024)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert out.read_bytes() == b"the old picture"
    assert [p.name for p in tmp_path.iterdir()] == ["world.png"]


def test_a_complete_video_replaces_the_old_one(tmp_path):
    rec = save(moving_recording(duration=2.0), tmp_path / "run.npz")
    out = tmp_path / "run.mp4"
    out.write_bytes(b"the old video")
    proc = _run_limited(["animate", str(rec), "--out", str(out), "--size", "128", "--quiet"], 1 << 30)
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[4:8] == b"ftyp"  # an MP4 now
    assert out.stat().st_mode & 0o777 == 0o644
