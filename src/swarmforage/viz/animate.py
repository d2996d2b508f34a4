"""Turning a recording into a GIF or MP4 video.

Frame rule
----------
A video of ``fps`` frames per second at ``speed`` simulated seconds per video second shows
``speed / fps`` simulated seconds per frame. For a recording spanning
``D = times[-1] − times[0]`` seconds it has

    ``N = max(1, ceil(D · fps / speed))``  frames   (:func:`frame_count`)

so the video lasts ``N / fps ≥ D / speed`` seconds. Frame ``k`` (``k = 0 … N−1``) shows
the simulated moment ``t_k = times[0] + k · speed / fps`` with the *nearest earlier*
snapshot, the last ``i`` with ``times[i] ≤ t_k`` (:func:`frame_schedule`), except that the
last frame, whose interval ``[t_{N−1}, t_{N−1} + speed/fps)`` holds the end of the run,
shows the final snapshot, so a video always ends on the run's final state. (Both rules use
a tolerance of 1e-9, so that ``D · fps / speed`` = 400.0000000001 is 400 frames and a
snapshot recorded at 0.49999999999 s counts as 0.5 s.) When ``speed / fps`` is shorter
than the recording interval, consecutive frames repeat a snapshot; Pillow stores such
repeats in a GIF as one frame shown for their summed duration (a GIF decoder then counts
fewer, longer frames; the video's length is still ``N / fps``), an MP4 keeps all ``N``.

The picture's layout is the same at every ``size``: the figure is 8 × 8 in at
``size / 8`` dpi, so fonts and lines scale with the frame.

Rendering draws the walls, nest and legend once, saves that background, and per frame
restores it and redraws only the robots, targets and clock (blitting on the Agg canvas);
frames are read straight from ``FigureCanvasAgg.buffer_rgba()``. GIFs are encoded by
Pillow with one fixed palette (no colour flicker between frames); MP4s (H.264, yuv420p) by
the ffmpeg binary bundled in the ``imageio-ffmpeg`` wheel, fed raw RGBA frames through a
pipe. Nothing is downloaded and no display is needed.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg

from ..atomic import atomic_path
from ..config import ConfigError
from ..progress import bar as progress_bar
from ..recording import Recording, check_writable, load
from .scene import Scene, make_axes

__all__ = ["animate", "VideoFrames", "frame_count", "frame_schedule", "auto_robot_scale", "AnimationInfo", "FORMATS"]

#: Output formats by file suffix.
FORMATS = (".gif", ".mp4")
_TOL = 1e-9
_MIN_ROBOT_PX = 6.0  # robots narrower than this are drawn enlarged
_GIF_MAX_BYTES = 2e9  # one byte per pixel and frame until Pillow writes the file


@dataclass(frozen=True)
class AnimationInfo:
    """What :func:`animate` wrote."""

    path: Path
    n_frames: int  # video frames
    fps: float  # video frames per second
    speed: float  # simulated s per video s
    width: int  # px
    height: int  # px
    video_seconds: float  # n_frames / fps
    render_seconds: float  # wall-clock time to draw and encode


def frame_count(duration: float, fps: float, speed: float) -> int:
    """``N = max(1, ceil(duration · fps / speed))`` video frames for ``duration`` simulated s."""
    return max(1, math.ceil(duration * fps / speed - _TOL))


def frame_schedule(times: np.ndarray, fps: float, speed: float) -> np.ndarray:
    """Snapshot index shown by each video frame: ``(N,)`` int, the last ``i`` with ``times[i] ≤ t_k``.

    ``t_k = times[0] + k · speed / fps`` for ``k = 0 … N−1``; the last frame shows the final
    snapshot (see the module docstring).
    """
    times = np.asarray(times, dtype=float)
    n = frame_count(float(times[-1] - times[0]), fps, speed)
    t = times[0] + np.arange(n) * (speed / fps)
    idx = np.clip(np.searchsorted(times, t + _TOL, side="right") - 1, 0, len(times) - 1)
    idx[-1] = len(times) - 1  # the last frame's interval holds the end of the run: show the final state
    return idx


def auto_robot_scale(arena_side: float, robot_radius: float, axes_px: float, min_px: float = _MIN_ROBOT_PX) -> float:
    """Drawn/true robot radius so a robot is at least ``min_px`` pixels wide (1 if it already is).

    ``axes_px`` is the axes width in pixels; the axes span the arena plus 2 % on each side.
    """
    px_per_m = axes_px / (arena_side * 1.04)
    return max(1.0, min_px / (2.0 * robot_radius * px_per_m))


# --------------------------------------------------------------------------- checks
def _check_args(out, fps, speed, size) -> tuple[Path, str]:
    path = Path(out)
    fmt = path.suffix.lower()
    if fmt not in FORMATS:
        raise ConfigError("out", str(out), "must end in .gif or .mp4 (the video format)")
    check_writable(path, "out")
    for name, v, lo, hi in (("fps", fps, 0.0, 240.0), ("speed", speed, 0.0, 1e6)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo < v <= hi:
            raise ConfigError(name, v, f"must be a number in ({lo:g}, {hi:g}]")
    if isinstance(size, bool) or not isinstance(size, int) or not 64 <= size <= 4096 or size % 2:
        raise ConfigError("size", size, "must be an even integer number of pixels in [64, 4096]")
    return path, fmt


# --------------------------------------------------------------------------- rendering
class VideoFrames:
    """The video frames of ``recording``, rendered by blitting on one Agg canvas.

    Iterating yields ``(snapshot_index, rgba, repeated)`` per video frame: ``rgba`` is an
    ``(H, W, 4)`` uint8 *view* of the canvas, valid until the next frame is drawn (copy it
    to keep it); ``repeated`` is true when the frame shows the same snapshot as the one
    before (nothing was redrawn). Attributes: ``indices`` (:func:`frame_schedule`),
    ``width``, ``height`` (px), ``robot_scale``, ``scene`` (the :class:`Scene`).

    Parameters
    ----------
    recording : a :class:`~swarmforage.recording.Recording`.
    fps, speed : as for :func:`animate`.
    size : width = height, px.
    robot_scale : drawn/true robot radius; ``None`` for :func:`auto_robot_scale`.
    """

    def __init__(self, recording: Recording, fps: float = 20, speed: float = 30.0, size: int = 800,
                 robot_scale: float | None = None):
        self.indices = frame_schedule(recording.times, fps, speed)
        self.ax = ax = make_axes(size, dpi=size / 8.0)  # 8 in square at any size: the layout scales
        if robot_scale is None:
            box = ax.get_position()  # the arena is square: the shorter side of the axes sets the scale
            robot_scale = auto_robot_scale(recording.arena_side, recording.robot_radius,
                                           min(box.width, box.height) * size)
        self.robot_scale = float(robot_scale)
        self.scene = Scene(recording, ax, robot_scale=robot_scale, animated=True, frame=int(self.indices[0]))
        canvas = ax.figure.canvas
        if not isinstance(canvas, FigureCanvasAgg):  # blitting needs Agg's pixel buffer
            raise TypeError(f"VideoFrames draws on an Agg canvas, got {type(canvas).__name__}")
        self.canvas = canvas
        self.canvas.draw()  # everything but the animated artists: the background
        self._background = self.canvas.copy_from_bbox(ax.figure.bbox)
        self.height, self.width = np.asarray(self.canvas.buffer_rgba()).shape[:2]

    def __len__(self) -> int:
        return len(self.indices)

    def __iter__(self):
        previous = -1
        for idx in self.indices:
            idx = int(idx)
            if idx == previous:
                yield idx, np.asarray(self.canvas.buffer_rgba()), True
                continue
            self.canvas.restore_region(self._background)
            for artist in self.scene.update(idx):
                self.ax.draw_artist(artist)
            previous = idx
            yield idx, np.asarray(self.canvas.buffer_rgba()), False


# --------------------------------------------------------------------------- writers
def _gif_palette():
    """A fixed Pillow palette image: white, a grey ramp, and every scene colour blended with white.

    Anti-aliased edges are blends of a colour with the white background, so these 8 blend
    steps per colour cover nearly every pixel; one palette for all frames means no flicker.
    """
    from PIL import Image
    from matplotlib.colors import to_rgb

    from .scene import NEST_COLOUR, PICKED_COLOUR, SIGNAL_COLOURS, STATE_COLOURS, TARGET_COLOUR, WALL_COLOUR

    base = [*STATE_COLOURS.values(), *SIGNAL_COLOURS.values(), TARGET_COLOUR, PICKED_COLOUR, NEST_COLOUR]
    cols = [np.full(3, g) for g in np.linspace(0.0, 1.0, 24)] + [np.array(to_rgb(WALL_COLOUR))]
    for c in base:
        rgb = np.array(to_rgb(c))
        cols += [w * rgb + (1.0 - w) for w in np.linspace(1.0, 0.125, 8)]
    flat = np.clip(np.round(np.array(cols) * 255), 0, 255).astype(np.uint8).ravel().tolist()
    pal = Image.new("P", (1, 1))
    pal.putpalette(flat + flat[:3] * (256 - len(flat) // 3))
    return pal


class _GifWriter:
    """Pillow GIF: every frame quantised (without dithering) to the fixed :func:`_gif_palette`."""

    def __init__(self, path: Path, fps: float):
        self.path, self.fps, self.palette = path, fps, _gif_palette()
        self.frames: list[Any] = []  # PIL images, palette mode

    def write(self, rgba: np.ndarray) -> None:
        from PIL import Image

        img = Image.fromarray(rgba[..., :3])
        self.frames.append(img.quantize(palette=self.palette, dither=Image.Dither.NONE))

    def repeat(self) -> None:
        self.frames.append(self.frames[-1])

    def close(self) -> None:
        # GIF delays are whole centiseconds: exact for 10, 20, 25, 50 fps; 30 fps gives 3 cs (33.3 ms asked)
        self.frames[0].save(self.path, save_all=True, append_images=self.frames[1:], duration=1000.0 / self.fps,
                            loop=0, optimize=False, disposal=1)
        self.frames = []

    def abort(self) -> None:
        self.frames = []


class _Mp4Writer:
    """H.264 MP4 by the ``imageio-ffmpeg`` ffmpeg binary, raw RGBA frames piped to its stdin.

    ffmpeg runs as our own subprocess so that its exit status is checked: a write that
    fails inside ffmpeg (file-size limit, full disk) raises :class:`OSError` at
    :meth:`write` (broken pipe) or :meth:`close` (non-zero exit), never passes silently.
    """

    def __init__(self, path: Path, fps: float, width: int, height: int):
        import subprocess

        try:
            import imageio_ffmpeg
        except ImportError:
            raise ConfigError("out", str(path), "an MP4 needs ffmpeg from the [video] extra: "
                                                "pip install 'swarmforage[video]' (or write a .gif)") from None

        cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-v", "error", "-f", "rawvideo", "-vcodec", "rawvideo",
               "-s", f"{width}x{height}", "-pix_fmt", "rgba", "-r", f"{fps:g}", "-i", "-", "-an",
               "-vcodec", "libx264", "-pix_fmt", "yuv420p", "-crf", "15", "-preset", "veryfast",
               "-movflags", "+faststart", "-f", "mp4", str(path)]
        self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        stdin, stderr = self._proc.stdin, self._proc.stderr
        if stdin is None or stderr is None:  # never with PIPE; keeps the pipes' types exact
            self._proc.kill()
            raise OSError("ffmpeg's pipes were not opened")
        self._stdin, self._stderr = stdin, stderr
        self._last: np.ndarray | None = None

    def write(self, rgba: np.ndarray) -> None:
        self._last = rgba
        self._send(rgba)

    def repeat(self) -> None:
        self._send(self._last)

    def _send(self, rgba) -> None:
        try:
            self._stdin.write(np.ascontiguousarray(rgba).data.cast("B"))
        except OSError:
            self._proc.kill()
            raise OSError(f"ffmpeg stopped: {self._reason()}") from None

    def _reason(self) -> str:
        import signal

        self._proc.wait()
        err = (self._stderr.read() or b"").decode(errors="replace").strip().splitlines()
        rc = self._proc.returncode
        if rc < 0:
            name = signal.Signals(-rc).name
            why = " (file size limit exceeded)" if name == "SIGXFSZ" else ""
            return f"killed by {name}{why}"
        return err[-1] if err else f"exit status {rc}"

    def close(self) -> None:
        try:
            self._stdin.close()
        except OSError:
            pass
        if self._proc.wait() != 0:
            raise OSError(f"ffmpeg failed: {self._reason()}")

    def abort(self) -> None:
        if self._proc.poll() is None:
            self._proc.kill()
        self._proc.wait()


# --------------------------------------------------------------------------- the public function
def animate(recording_or_path: Recording | str | os.PathLike, out: str | os.PathLike, fps: float = 20,
            speed: float = 30.0, size: int = 800, progress: bool = True, *, robot_scale: float | None = None,
            progress_stream: IO[str] | None = None) -> AnimationInfo:
    """Render a recording as a GIF or MP4 video (format from the suffix of ``out``).

    Parameters
    ----------
    recording_or_path : a :class:`~swarmforage.recording.Recording` or the ``.npz`` file of one.
    out : ``.gif`` or ``.mp4`` path to write.
    fps : video frames per second.
    speed : simulated seconds per video second (30 = a 10-minute run in 20 s).
    size : width = height of the video in pixels (even).
    progress : show a progress bar (frames done/total, rate, ETA) on stderr.
    robot_scale : drawn/true robot radius; default (``None``) enlarges robots only when they
        would be narrower than 6 px (in a 100 m arena at 800 px, ×1.8; noted on screen).
    progress_stream : where the bar goes (default ``sys.stderr``).

    Returns
    -------
    AnimationInfo
        ``N = max(1, ceil(D · fps / speed))`` frames (module docstring), size, timing.

    Raises
    ------
    ConfigError
        Unknown format, unwritable ``out``, bad ``fps``/``speed``/``size``, a missing or
        invalid recording file, or a GIF too long to hold in memory (over 2 GB of frames,
        about 3,000 frames at 800 px: use MP4).
    """
    path, fmt = _check_args(out, fps, speed, size)
    if isinstance(recording_or_path, Recording):
        rec = recording_or_path
    else:
        if Path(recording_or_path).resolve() == path.resolve():
            raise ConfigError("out", str(out), "must differ from the input recording")
        rec = load(recording_or_path)
    t0 = time.perf_counter()
    frames = VideoFrames(rec, fps, speed, size, robot_scale)
    indices = frames.indices
    height, width = frames.height, frames.width
    if fmt == ".gif" and len(indices) * width * height > _GIF_MAX_BYTES:  # Pillow holds every GIF frame in memory
        raise ConfigError("out", str(out), f"a GIF of {len(indices)} frames at {width}x{height} px would need "
                          f"{len(indices) * width * height / 1e9:.1f} GB of memory (limit {_GIF_MAX_BYTES / 1e9:g} GB): "
                          "write .mp4, or raise --speed or lower --size")
    # write beside the target and rename at the end: a failed or interrupted render leaves `out` as it was
    bar = progress_bar(len(indices), f"animate {path.name}", unit="frames", disable=not progress, stream=progress_stream)
    writer = None
    try:
        with atomic_path(path) as partial:
            writer = _GifWriter(partial, fps) if fmt == ".gif" else _Mp4Writer(partial, fps, width, height)
            for k, (_, rgba, repeated) in enumerate(frames):
                if repeated:
                    writer.repeat()
                else:
                    writer.write(rgba)
                bar.update(1)
            writer.close()
            writer = None
        bar.close()
    except BaseException as exc:
        bar.close()
        if writer is not None:
            writer.abort()
        if isinstance(exc, OSError):
            reason = (exc.strerror or str(exc)).strip().splitlines()
            raise ConfigError("out", str(out), f"could not be written ({reason[0] if reason else type(exc).__name__}); "
                              "the file there, if any, is unchanged") from None
        raise
    return AnimationInfo(path, len(indices), float(fps), float(speed), int(width), int(height),
                         len(indices) / float(fps), time.perf_counter() - t0)
