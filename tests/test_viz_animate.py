"""Videos: frame-count rule, decoded GIF and MP4 output, blitting against a full redraw, errors."""

from __future__ import annotations

import io
import math

import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image

from swarmforage.config import ConfigError, SimConfig
from swarmforage.recording import Recording, save
from swarmforage.viz import animate
from swarmforage.viz.animate import VideoFrames, auto_robot_scale, frame_count, frame_schedule
from swarmforage.viz.scene import Scene, make_axes

SIZE = 256  # px: small frames keep the tests fast


def moving_recording(duration: float = 10.0, every: float = 0.5, arena: float = 20.0) -> Recording:
    """Robot 0 drives along y = 4 m from x = −8 to +8 m; robots 1–3 stand still; one target picked at 5 s."""
    times = np.arange(round(duration / every) + 1) * every
    F, n = len(times), 4
    pos = np.empty((F, n, 2))
    pos[:, 0, 0] = -8.0 + 16.0 * times / duration
    pos[:, 0, 1] = 4.0
    pos[:, 1:] = [(-5.0, -5.0), (0.0, -5.0), (5.0, -5.0)]
    heading = np.zeros((F, n))
    heading[:, 1:] = np.pi / 2
    state = np.zeros((F, n), np.int8)
    state[:, 1:] = [1, 2, 4]
    broadcast = np.zeros((F, n), np.int8)
    broadcast[:, 0] = 1
    broadcast[:, 2] = 2
    targets = np.array([[-6.0, 7.0], [6.0, 7.0], [0.0, 0.0 + 7.0]])
    picked = np.zeros((F, 3), bool)
    picked[times >= 5.0, 1] = True
    cfg = SimConfig.from_dict({"world": {"name": "custom", "arena_side": arena, "targets": targets.tolist()},
                               "swarm": {"n_robots": n}})
    return Recording(times, pos, heading, state, np.zeros((F, n), np.int16), broadcast, picked, targets,
                     arena, 0.45, 0.25, cfg, 0)


# --------------------------------------------------------------------------- the frame rule
@pytest.mark.parametrize("duration, fps, speed, expected", [
    (600.0, 20, 30.0, 400),  # the defaults on a 10-minute run: 400 frames = 20 s of video
    (10.0, 20, 30.0, 7),  # ceil(6.67)
    (10.0, 10, 5.0, 20),
    (0.3 * 3, 10, 0.3, 30),  # 0.9 s · 10 / 0.3 = 30.000000000000004 in floating point: still 30
    (0.0, 20, 30.0, 1),  # a single snapshot is one frame
])
def test_frame_count(duration, fps, speed, expected):
    assert frame_count(duration, fps, speed) == expected


def test_schedule_picks_the_nearest_earlier_snapshot():
    times = np.array([0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0])
    # speed / fps = 0.25 s per frame: every snapshot twice
    np.testing.assert_array_equal(frame_schedule(times, fps=4, speed=1.0), [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 6])
    # 0.75 s per frame: t = 0, .75, 1.5, 2.25 -> snapshots at 0, .5, 1.5 and, last, the final one (3.0 s)
    np.testing.assert_array_equal(frame_schedule(times, fps=4, speed=3.0), [0, 1, 3, 6])
    # snapshot times with rounding noise still count as on time
    noisy = times - np.array([0, 1e-12, 0, 1e-12, 0, 0, 0])
    np.testing.assert_array_equal(frame_schedule(noisy, fps=2, speed=1.0), [0, 1, 2, 3, 4, 6])


def test_schedule_with_an_early_final_snapshot():
    """A run that stops between snapshots ends with a short interval; its last frame still comes from the recording."""
    times = np.array([0.0, 0.5, 1.0, 1.2])
    idx = frame_schedule(times, fps=10, speed=1.0)
    assert len(idx) == 12 and list(idx[:6]) == [0, 0, 0, 0, 0, 1]
    assert idx[-2] == 2  # t = 1.0 s: the snapshot at 1.0 s
    assert idx[-1] == 3  # t = 1.1 s, but the last frame shows the final snapshot (1.2 s)


def test_robot_scale_enlarges_only_small_robots():
    assert auto_robot_scale(50.0, 0.25, 688.0) == 1.0
    assert auto_robot_scale(100.0, 0.25, 688.0) == pytest.approx(6.0 / (0.5 * 688.0 / 104.0))


# --------------------------------------------------------------------------- decoded output
def _gif_frames(path):
    im = Image.open(path)
    frames, durations = [], []
    for k in range(im.n_frames):
        im.seek(k)
        frames.append(np.asarray(im.convert("RGB"), dtype=np.int16))
        durations.append(im.info["duration"])
    return frames, durations


def _mp4_frames(path):
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    return meta, [np.frombuffer(b, np.uint8).reshape(h, w, 3).astype(np.int16) for b in gen]


def _pixels(rec, size=SIZE):
    """Map (k, 2) m -> (k, 2) pixel (row, col), from the same layout the video uses."""
    ax = VideoFrames(rec, 10, 5.0, size).ax
    return lambda xy: np.column_stack([size - ax.transData.transform(xy)[:, 1], ax.transData.transform(xy)[:, 0]])


def _arena_rows(size=SIZE):
    """Rows of the image inside the axes (below the clock and legend strip)."""
    box = make_axes(size, dpi=size / 8).get_position()
    return slice(int(size * (1 - box.y1)) + 2, int(size * (1 - box.y0)) - 2)


def _changed_where_robots_move(frames, rec, indices, threshold):
    """Consecutive frames differ near robot 0 (moving), and not near robots 1-3 (standing)."""
    to_px = _pixels(rec)
    target = to_px(rec.targets[1:2])[0]  # picked at 5 s: turns from filled to hollow
    rows = _arena_rows()
    for k in range(len(frames) - 1):
        diff = np.abs(frames[k + 1] - frames[k]).max(axis=2)
        diff[: rows.start] = 0  # the clock and counter change every frame: leave them out
        diff[rows.stop:] = 0
        before, after = to_px(rec.pos[indices[k]]), to_px(rec.pos[indices[k + 1]])
        changed = np.argwhere(diff > threshold)
        assert len(changed) > 0, f"frames {k} and {k + 1} are the same"
        for r in (1, 2, 3):  # standing robots: nothing changes around them
            near = np.hypot(*(changed - before[r]).T) < 4
            assert not near.any(), f"robot {r} does not move, yet frame {k + 1} changed near it"
        # every changed pixel lies by robot 0 (old or new place, ring included) or by the picked target
        dist = np.min([np.hypot(*(changed - p).T) for p in (before[0], after[0], target)], axis=0)
        assert dist.max() < 12, f"frame {k + 1} changed {dist.max():.0f} px away from any moving thing"


def test_gif_has_one_frame_per_rule_and_frames_follow_the_robot(tmp_path):
    rec = moving_recording()
    out = animate(rec, tmp_path / "run.gif", fps=10, speed=5.0, size=SIZE, progress=False)
    n = math.ceil(10.0 * 10 / 5.0)  # duration 10 s · fps 10 / speed 5 = 20 frames
    assert out.n_frames == n and out.video_seconds == 2.0
    frames, durations = _gif_frames(out.path)
    assert len(frames) == n
    assert durations == [100] * n  # 1000 / fps ms each
    assert frames[0].shape == (SIZE, SIZE, 3)
    _changed_where_robots_move(frames, rec, frame_schedule(rec.times, 10, 5.0), threshold=30)


def test_gif_merges_repeated_snapshots_but_keeps_the_duration(tmp_path):
    """At 0.25 s per frame a 0.5 s recording shows each snapshot twice; Pillow stores such pairs once, twice as long."""
    rec = moving_recording(duration=4.0)  # snapshots 0..8
    out = animate(rec, tmp_path / "slow.gif", fps=10, speed=2.5, size=SIZE, progress=False)
    assert out.n_frames == 16  # 4 s · 10 / 2.5
    # shown: 0,0,1,1,...,6,6,7 and, last, the final snapshot 8 -> 7 pairs + 2 singles
    frames, durations = _gif_frames(out.path)
    assert durations == [200] * 7 + [100, 100]
    assert sum(durations) == 16 * 100  # N / fps seconds of video


def test_mp4_has_one_frame_per_rule_and_frames_follow_the_robot(tmp_path):
    rec = moving_recording()
    out = animate(rec, tmp_path / "run.mp4", fps=10, speed=5.0, size=SIZE, progress=False)
    meta, frames = _mp4_frames(out.path)
    assert meta["size"] == (SIZE, SIZE) and meta["fps"] == 10
    assert len(frames) == out.n_frames == 20
    # H.264 is lossy: changes below 60/255 are compression noise
    _changed_where_robots_move(frames, rec, frame_schedule(rec.times, 10, 5.0), threshold=60)
    # and the video shows the same picture as a still render of the same snapshot
    still = np.asarray(next(iter(VideoFrames(rec, 10, 5.0, SIZE)))[1][..., :3], dtype=np.int16)
    assert np.abs(frames[0] - still).mean() < 3.0


def test_blitted_frames_equal_a_full_redraw():
    """The fast path (background once, moving artists per frame) paints what a fresh full draw paints."""
    rec = moving_recording()
    frames = VideoFrames(rec, fps=2, speed=5.0, size=SIZE)  # 2.5 s per frame: snapshots 0, 5, 10, 15, 20
    for idx, rgba, repeated in frames:
        ax = make_axes(SIZE, dpi=SIZE / 8)
        Scene(rec, ax, robot_scale=frames.robot_scale, frame=idx)
        ax.figure.canvas.draw()
        full = np.asarray(ax.figure.canvas.buffer_rgba())
        assert not repeated
        assert np.abs(rgba.astype(int) - full.astype(int)).max() <= 1, f"snapshot {idx}"


def test_animate_from_a_file_and_progress_bar(tmp_path):
    rec = moving_recording(duration=3.0)
    path = save(rec, tmp_path / "run.npz")
    stream = io.StringIO()
    out = animate(path, tmp_path / "run.gif", fps=4, speed=1.0, size=SIZE, progress=True, progress_stream=stream)
    text = stream.getvalue()
    assert out.n_frames == 12
    assert "12/12 frames" in text and "frames/s" in text and "ETA" in text and text.endswith("\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.gif", "run.npz"]  # no partial file left


def test_large_arena_draws_robots_enlarged_and_says_so(tmp_path):
    rec = moving_recording(arena=100.0)
    frames = VideoFrames(rec, 10, 5.0, 800)
    assert frames.robot_scale > 1.5
    texts = [t.get_text() for t in frames.ax.texts]
    assert any("robots drawn ×" in t for t in texts)


# --------------------------------------------------------------------------- errors
@pytest.mark.parametrize("name", ["run.avi", "run", "run.gif.txt"])
def test_unknown_format(tmp_path, name):
    with pytest.raises(ConfigError, match="must end in .gif or .mp4"):
        animate(moving_recording(), tmp_path / name, progress=False)


def test_unwritable_output(tmp_path):
    with pytest.raises(ConfigError, match="out.*existing folder"):
        animate(moving_recording(), tmp_path / "no" / "run.mp4", progress=False)


def test_missing_input(tmp_path):
    with pytest.raises(ConfigError, match="missing.npz"):
        animate(tmp_path / "missing.npz", tmp_path / "run.mp4", progress=False)


@pytest.mark.parametrize("kw, field", [({"fps": 0}, "fps"), ({"speed": -1.0}, "speed"), ({"size": 801}, "size"),
                                       ({"size": 16}, "size")])
def test_bad_settings(tmp_path, kw, field):
    with pytest.raises(ConfigError, match=field):
        animate(moving_recording(), tmp_path / "run.gif", progress=False, **kw)


def test_gif_too_long_for_memory_is_refused_before_rendering(tmp_path):
    rec = moving_recording(duration=2000.0, every=0.5)  # 2000 s at 0.1 s per frame: 20,000 frames
    with pytest.raises(ConfigError, match="GB of memory.*mp4"):
        animate(rec, tmp_path / "long.gif", fps=10, speed=1.0, progress=False)
    assert list(tmp_path.iterdir()) == []


def test_headless_without_touching_the_backend(tmp_path):
    """The viz draws on its own Agg canvas: no display, no pyplot, the backend setting left alone."""
    import os
    import subprocess
    import sys

    code = (
        "import sys, matplotlib\n"
        "before = matplotlib.rcParams['backend']\n"
        "import swarmforage.viz as v\n"
        "from swarmforage.viz.scene import make_axes\n"
        "make_axes(64).figure.savefig(sys.argv[1])\n"
        "assert matplotlib.rcParams['backend'] == before, 'backend changed'\n"
        "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"} | {"MPLBACKEND": "TkAgg"}
    out = tmp_path / "x.png"
    run = subprocess.run([sys.executable, "-c", code, str(out)], env=env, capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert out.stat().st_size > 0
