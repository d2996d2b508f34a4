"""A recording as one self-contained interactive HTML page (no server, no network, no CDN).

::

    from swarmforage.viz.player import write_player
    write_player("run.npz", "run.html")      # or a Recording; open run.html in any browser

The page holds the player (``player.js`` and ``player.css`` beside this module, inlined) and
the recording, encoded compactly (:func:`player_data`). In a notebook a
:class:`~swarmforage.recording.Recording` shows the same player inline
(``Recording._repr_html_`` calls :func:`recording_html`).

Encoding
--------
Shapes: ``F`` frames, ``n`` robots, ``T`` targets. Every array is a base64 string of
little-endian bytes (the byte order of every browser's typed arrays in practice):

==============  ==========  =======================================================
field           bytes       meaning, quantisation
==============  ==========  =======================================================
``times``       8 F         float64, s
``pos``         4 F n       uint16 pairs, ``q = round((x + L/2) / L · 65535)``:
                            steps of L / 65535 (0.76 mm in a 50 m arena)
``heading``     F n         uint8, ``q = round(θ / 2π · 256) mod 256``: 1.4° steps
``mode``        F n         uint8, ``state + 16 · broadcast``: the state code of
                            :data:`~swarmforage.result.STATE_NAMES` (< 16) and the
                            broadcast signal (0 silent, 1 repulsion, 2 attraction)
``carried``     F n         uint8, targets carried (clipped at 255)
``targets``     8 T         float32 pairs, m
``pick_frame``  4 T         uint32, first frame in which target k is picked (F = never);
                            picks never revert, so this is the whole (F, T) mask
``controller``  4 F n each  the per-robot fields of the controller's own state
                            (:attr:`~swarmforage.recording.Recording.controller`
                            arrays of shape ``(F, n)``, at most
                            :data:`MAX_PLAYER_FIELDS`), float32: a list of
                            ``{"name", "whole", "values"}`` (``whole``: an integer or
                            bool field); shown for the hovered or clicked robot
==============  ==========  =======================================================

About ``(8 + 7 n) F`` bytes before base64 (× 4/3), plus 18 kB of player: a 10-minute,
36-robot recording at 2 frames/s (F = 1201) gives a 0.42 MB page without controller fields; an
hour, 2.5 MB. Each per-robot controller field adds ``4 n F`` (the ``p_t`` of Random Walk and RepAtt:
0.23 MB more for those 10 minutes, a 0.67 MB page).
Other controller fields (a number, or more than one value per robot) are not shown.
"""

from __future__ import annotations

import base64
import hashlib
import html
import itertools
import json
import os
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..atomic import atomic_write
from ..config import ConfigError
from ..recording import Recording, check_writable, load
from ..result import SIGNAL_NAMES, STATE_NAMES
from .scene import (NEST_COLOUR, PICKED_COLOUR, RING_FACTOR, SIGNAL_COLOURS, STATE_COLOURS, TARGET_COLOUR,
                    WALL_COLOUR, caption_text)

__all__ = ["player_data", "recording_html", "player_document", "write_player", "check_html_out", "PlayerInfo",
           "DEFAULT_SPEED", "MAX_PLAYER_FIELDS"]

#: Simulated seconds per real second when the page opens (a 10-minute run plays in 30 s).
DEFAULT_SPEED = 20
#: Most per-robot controller fields the page holds (the first ones of ``Recording.controller``; 4 F n bytes each).
MAX_PLAYER_FIELDS = 8
_FALLBACK = "#8c564b"  # a state added later without a colour
_ids = itertools.count(1)


@dataclass(frozen=True)
class PlayerInfo:
    """What :func:`write_player` wrote."""

    path: Path
    bytes: int  # file size
    n_frames: int
    build_seconds: float  # wall-clock time to encode and write


def _b64(a: np.ndarray, dtype: str) -> str:
    return base64.b64encode(np.ascontiguousarray(a, dtype=dtype).tobytes()).decode("ascii")


def _controller_fields(rec: Recording) -> list[dict]:
    """The per-robot controller fields, ``(F, n)``, as float32 (up to :data:`MAX_PLAYER_FIELDS`; module docstring)."""
    shape = (rec.n_frames, rec.n_robots)
    fields = [(name, a) for name, a in rec.controller.items() if a.shape == shape][:MAX_PLAYER_FIELDS]
    with np.errstate(over="ignore"):  # a float beyond float32's range shows as ±inf
        return [{"name": name, "whole": a.dtype.kind in "biu", "values": _b64(a, "<f4")} for name, a in fields]


def player_data(rec: Recording, speed: float = DEFAULT_SPEED, autoplay: bool = False) -> dict:
    """The recording as the JSON-ready dict ``player.js`` reads (encoding in the module docstring).

    Parameters
    ----------
    rec : the recording.
    speed : initial playback speed, simulated s per real s.
    autoplay : start playing when the page opens.
    """
    if not isinstance(rec, Recording):
        raise ConfigError("recording", type(rec).__name__, "must be a swarmforage.recording.Recording")
    if len(STATE_NAMES) > 16:  # pragma: no cover - the mode byte holds 16 state codes
        raise ConfigError("STATE_NAMES", len(STATE_NAMES), "the player's mode byte holds at most 16 states")
    L = float(rec.arena_side)
    F, n = rec.n_frames, rec.n_robots
    q = np.rint((np.asarray(rec.pos, float) + L / 2.0) / L * 65535.0)
    heading = np.rint(np.mod(np.asarray(rec.heading, float), 2 * np.pi) / (2 * np.pi) * 256.0).astype(np.int64) % 256
    picked = np.asarray(rec.picked, bool)
    pick_frame = np.where(picked.any(axis=0), picked.argmax(axis=0), F) if picked.size else np.zeros(0, np.int64)
    every = float(np.median(np.diff(rec.times))) if F > 1 else 1.0
    return {
        "version": 1,
        "n": n, "F": F, "T": rec.n_targets, "L": L,
        "nest": float(rec.nest_radius), "r": float(rec.robot_radius), "ring": RING_FACTOR, "every": every,
        "times": _b64(rec.times, "<f8"),
        "pos": _b64(np.clip(q, 0, 65535), "<u2"),
        "heading": _b64(heading, "u1"),
        "mode": _b64(np.asarray(rec.state, np.int64) + 16 * np.asarray(rec.broadcast, np.int64), "u1"),
        "carried": _b64(np.clip(rec.carried, 0, 255), "u1"),
        "targets": _b64(rec.targets, "<f4"),
        "pick_frame": _b64(pick_frame, "<u4"),
        "controller": _controller_fields(rec),
        "states": list(STATE_NAMES),
        "signals": ["silent", *SIGNAL_NAMES],
        "colours": {"state": [STATE_COLOURS.get(s, _FALLBACK) for s in STATE_NAMES],
                    "signal": ["none", *(SIGNAL_COLOURS[s] for s in SIGNAL_NAMES)],
                    "target": TARGET_COLOUR, "picked": PICKED_COLOUR, "nest": NEST_COLOUR, "wall": WALL_COLOUR},
        "caption": caption_text(rec.config, rec.seed),
        "speed": speed,
        "autoplay": bool(autoplay),
    }


def _asset(name: str) -> str:
    return resources.files(__package__).joinpath(name).read_text(encoding="utf-8")


#: Characters written as ``\\uXXXX`` in JSON inside ``<script>`` (:func:`_script_json`).
_SCRIPT_UNSAFE = {"<": "\\u003c", ">": "\\u003e", "&": "\\u0026", "\u2028": "\\u2028", "\u2029": "\\u2029"}


def _script_json(obj) -> str:
    """JSON safe inside ``<script>``: ``<``, ``>``, ``&``, U+2028 and U+2029 written as ``\\uXXXX`` (the same
    JSON value), so no string in it can close the script (``</script>``), open a comment (``<!--``) or end a
    line of the script."""
    text = json.dumps(obj, separators=(",", ":"))
    for ch, code in _SCRIPT_UNSAFE.items():
        text = text.replace(ch, code)
    return text


def recording_html(rec: Recording, speed: float = DEFAULT_SPEED, element_id: str | None = None) -> str:
    """An HTML fragment (``<div>``, ``<style>``, ``<script>``) that shows the player for ``rec``.

    For a notebook cell or any page; the element id is ``element_id`` or made unique per
    call, so several players can share a page.
    """
    data = _script_json(player_data(rec, speed))
    if element_id is None:
        element_id = f"sfp-{hashlib.sha1(data.encode()).hexdigest()[:10]}-{next(_ids)}"
    eid = html.escape(element_id, quote=True)
    return (f'<div class="sfp swarmforage-player" id="{eid}">swarmforage player: needs JavaScript</div>\n'
            f"<style>{_asset('player.css')}</style>\n"
            f"<script>{_asset('player.js')}\n"
            f"SwarmforagePlayer(document.getElementById({_script_json(element_id)}), {data});</script>\n")


def player_document(rec: Recording, title: str | None = None, speed: float = DEFAULT_SPEED) -> str:
    """A whole HTML page holding the player for ``rec`` (title: the caption)."""
    title = title or f"swarmforage: {caption_text(rec.config, rec.seed)}"
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<link rel=\"icon\" href=\"data:,\">\n"
            f"<title>{html.escape(title)}</title>\n</head>\n<body>\n"
            f"{recording_html(rec, speed, element_id='swarmforage-player')}</body>\n</html>\n")


def check_html_out(out: str | os.PathLike, field: str = "out") -> Path:
    """The path ``out`` if an HTML page can be written there (``.html``/``.htm``, writable folder)."""
    path = Path(out)
    if path.suffix.lower() not in (".html", ".htm"):
        raise ConfigError(field, str(out), "must end in .html (the player page)")
    check_writable(path, field)
    return path


def write_player(recording_or_path: Recording | str | os.PathLike, out: str | os.PathLike,
                 speed: float = DEFAULT_SPEED) -> PlayerInfo:
    """Write the player page for a recording (or its ``.npz`` file) to ``out``.

    The page is written to a temporary file beside ``out`` and renamed into place when
    complete, so a failed write leaves any earlier file at ``out`` untouched.

    Raises
    ------
    ConfigError
        ``out`` is not a writable ``.html`` path, or the recording file is missing or invalid.
    """
    path = check_html_out(out)
    t0 = time.perf_counter()
    if isinstance(recording_or_path, Recording):
        rec = recording_or_path
    else:
        if Path(recording_or_path).resolve() == path.resolve():
            raise ConfigError("out", str(out), "must differ from the input recording")
        rec = load(recording_or_path)
    page = player_document(rec, speed=speed).encode("utf-8")
    try:
        atomic_write(path, lambda fh: fh.write(page))
    except OSError as exc:
        raise ConfigError("out", str(out), f"could not be written ({exc.strerror or exc})") from None
    return PlayerInfo(path, len(page), rec.n_frames, time.perf_counter() - t0)
