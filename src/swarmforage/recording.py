"""Snapshots of a run taken every ``record_every`` simulated seconds, and their ``.npz`` file format.

:func:`swarmforage.simulate` fills a :class:`Recording` when asked to
(``simulate(config, seed, record_every=0.5)``); :func:`save` writes it to one compressed
``.npz`` file and :func:`load` reads it back, checking every array. :func:`record` runs a
simulation and saves its recording in one call.

Shapes: ``F`` frames, ``n`` robots, ``T`` targets.

File format (version :data:`FORMAT_VERSION`), one ``numpy.savez_compressed`` archive:

=================  ===========  ==============================================
array              shape        meaning
=================  ===========  ==============================================
``format``         ()  str      :data:`FORMAT_NAME`
``format_version`` ()  int      :data:`FORMAT_VERSION`
``config_json``    ()  str      ``SimConfig.to_json()`` of the run
``seed``           ()  int      the run's seed
``code_version``   ()  str      ``swarmforage.version.code_version()`` at save time
``arena_side``     ()  float    L, m
``nest_radius``    ()  float    m
``robot_radius``   ()  float    m
``times``          (F,)         s, non-decreasing
``pos``            (F, n, 2)    m
``heading``        (F, n)       rad
``state``          (F, n)       int8 codes of ``result.STATE_NAMES``
``carried``        (F, n)       int16, targets carried
``broadcast``      (F, n)       int8: 0 silent, 1 repulsion, 2 attraction
``picked``         (F, T)       bool, target already picked
``targets``        (T, 2)       m
``controller/X``   (F, ...)     field ``X`` of the controller's own state (below)
=================  ===========  ==============================================

The controller's own state (:attr:`Recording.controller`): for each numeric field ``X`` of
``Simulation.controller_views`` (bool, integer or float; nested records dotted, ``base.p_t``),
an array ``controller/X`` of its value at each frame, shape ``(F, *field_shape)`` — RepAtt's
``controller/p_t`` is ``(F, n)``, a number field ``(F,)``. Fields of other dtypes (complex,
text, records) are not recorded. Float values are kept as they are, NaN and ±inf included
(controllers use them as markers, e.g. the site-fidelity example's NaN for "no site"). A
file without ``controller/`` arrays (written before they were added) loads with an empty
:attr:`Recording.controller`; a reader that predates them ignores them, so the format version
stays 1.
"""

from __future__ import annotations

import json
import math
import os
import re
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .atomic import atomic_write
from .config import ConfigError, SimConfig
from .modes import SIGNAL_NAMES, STATE_NAMES

if TYPE_CHECKING:  # pragma: no cover
    from .result import RunResult

__all__ = ["Recording", "save", "load", "check_arrays", "check_scalars", "check_controller", "check_writable",
           "controller_frame", "FORMAT_NAME", "FORMAT_VERSION", "MAX_RECORDING_BYTES", "CONTROLLER_PREFIX"]

#: Value of the ``format`` entry of a recording file.
FORMAT_NAME = "swarmforage-recording"
#: Version of the file layout; :func:`load` refuses other versions.
FORMAT_VERSION = 1

#: Most bytes a recording file may unpack to (its arrays uncompressed); :func:`load` refuses larger files.
MAX_RECORDING_BYTES = 4 * 2**30

#: Per-frame arrays and the dtype :func:`load` gives them.
_FRAME_DTYPES = {
    "times": np.float64,
    "pos": np.float64,
    "heading": np.float64,
    "state": np.int8,
    "carried": np.int16,
    "broadcast": np.int8,
    "picked": np.bool_,
}
_SCALARS = ("arena_side", "nest_radius", "robot_radius")
#: Prefix of the file's arrays holding the controller's own state (``controller/p_t``); no other name has a ``/``.
CONTROLLER_PREFIX = "controller/"
#: A controller field's name: Python identifiers joined by dots (a nested record's fields, ``base.p_t``).
_FIELD_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")
_META = ("format", "format_version", "config_json", "seed")


@dataclass(frozen=True, eq=False)
class Recording:
    """Snapshots of one run; the shapes are checked on construction.

    Attributes
    ----------
    times : (F,) s, simulated time of each snapshot, non-decreasing.
    pos : (F, n, 2) m, robot centres.
    heading : (F, n) rad, robot yaw.
    state : (F, n) int8, codes of :data:`swarmforage.result.STATE_NAMES`.
    carried : (F, n) int16, targets carried.
    broadcast : (F, n) int8, 0 silent, 1 repulsion, 2 attraction.
    picked : (F, T) bool, target ``k`` has been picked by frame ``f``.
    targets : (T, 2) m, target coordinates.
    arena_side : m, L (walls at ±L/2).
    nest_radius : m.
    robot_radius : m.
    config : the run's configuration.
    seed : the run's seed.
    controller : ``{field: (F, *field_shape) array}``, the controller's own state at each frame
        (the numeric fields of ``Simulation.controller_views``; module docstring), read-only:
        ``rec.controller["p_t"][f]`` is RepAtt's (n,) tumble probabilities at frame ``f``. Empty
        for a recording made without it (an older file, or a hand-built recording).
    """

    times: np.ndarray  # (F,) s
    pos: np.ndarray  # (F, n, 2) m
    heading: np.ndarray  # (F, n) rad
    state: np.ndarray  # (F, n) int8, codes of result.STATE_NAMES
    carried: np.ndarray  # (F, n) int16, targets carried
    broadcast: np.ndarray  # (F, n) int8: 0 silent, 1 repulsion, 2 attraction
    picked: np.ndarray  # (F, T) bool
    targets: np.ndarray  # (T, 2) m
    arena_side: float  # m
    nest_radius: float  # m
    robot_radius: float  # m
    config: SimConfig
    seed: int
    controller: dict[str, np.ndarray] = field(default_factory=dict)  # field -> (F, *field_shape)

    def __post_init__(self):
        check_arrays({name: getattr(self, name) for name in (*_FRAME_DTYPES, "targets")}, "recording")
        check_scalars({name: getattr(self, name) for name in _SCALARS}, "recording")
        check_controller(self.controller, int(np.shape(self.times)[0]), "recording")
        object.__setattr__(self, "controller", {k: readonly(np.asarray(v)) for k, v in self.controller.items()})

    @property
    def n_frames(self) -> int:
        """F, the number of snapshots."""
        return int(self.times.shape[0])

    @property
    def n_robots(self) -> int:
        """n."""
        return int(self.pos.shape[1])

    @property
    def n_targets(self) -> int:
        """T."""
        return int(self.targets.shape[0])

    @property
    def duration(self) -> float:
        """Simulated time spanned by the snapshots, ``times[-1] − times[0]`` (s)."""
        return float(self.times[-1] - self.times[0])

    def _repr_html_(self) -> str:
        """The interactive player, inline in a notebook (:func:`swarmforage.viz.player.recording_html`)."""
        from .viz.player import recording_html

        return recording_html(self)


def check_arrays(arrays: dict[str, Any], source: str) -> None:
    """Check that the frame arrays of a recording agree in shape and range.

    Parameters
    ----------
    arrays : the arrays ``times, pos, heading, state, carried, broadcast, picked, targets``.
    source : what to name in an error (a file path, or ``"recording"``).

    Raises
    ------
    ConfigError
        Naming ``source: array``, its shape and the shape expected from ``times`` (F),
        ``pos`` (n) and ``targets`` (T).
    """
    shapes = {name: np.shape(a) for name, a in arrays.items()}

    def bad(name, value, allowed):
        raise ConfigError(f"{source}: {name}", value, allowed)

    t = shapes["times"]
    if len(t) != 1 or t[0] < 1:
        bad("times", f"shape {t}", "must be a 1-D array of at least one snapshot time (s)")
    f = t[0]
    p = shapes["pos"]
    if len(p) != 3 or p[2] != 2 or p[1] < 1:
        bad("pos", f"shape {p}", "must have shape (frames, robots, 2) with at least one robot")
    n = p[1]
    tg = shapes["targets"]
    if len(tg) != 2 or tg[1] != 2:
        bad("targets", f"shape {tg}", "must have shape (targets, 2)")
    n_t = tg[0]
    expected = {"pos": (f, n, 2), "heading": (f, n), "state": (f, n), "carried": (f, n),
                "broadcast": (f, n), "picked": (f, n_t)}
    for name, shape in expected.items():
        if shapes[name] != shape:
            bad(name, f"shape {shapes[name]}",
                f"must have shape {shape} to match {f} frames in times, {n} robots in pos and {n_t} targets "
                "(a truncated or inconsistent recording)")
    for name in _FRAME_DTYPES:
        kind = np.asarray(arrays[name]).dtype.kind
        if kind not in "biuf":  # text, objects, complex: not numbers
            bad(name, f"dtype {np.asarray(arrays[name]).dtype}", "must hold numbers")
    if np.asarray(arrays["targets"]).dtype.kind not in "biuf":
        bad("targets", f"dtype {np.asarray(arrays['targets']).dtype}", "must hold numbers")
    times = np.asarray(arrays["times"], dtype=float)
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) < 0):
        bad("times", "not finite and non-decreasing", "snapshot times must be finite and non-decreasing (s)")
    for name, unit in (("pos", "m"), ("heading", "rad"), ("targets", "m")):
        a = np.asarray(arrays[name], dtype=float)
        if a.size and not np.all(np.isfinite(a)):
            at = np.argwhere(~np.isfinite(a))[0]
            bad(name, f"{a[tuple(at)]} at index {tuple(int(i) for i in at)}", f"must be finite numbers ({unit})")
    for name in ("state", "broadcast", "carried", "picked"):
        a = np.asarray(arrays[name])
        if a.dtype.kind == "f" and a.size and not np.all(a == np.round(a)):  # a cast would silently truncate
            bad(name, "fractional codes", "must hold whole numbers (codes and counts)")
    picked = np.asarray(arrays["picked"])
    if picked.dtype.kind != "b" and picked.size and not np.all((picked == 0) | (picked == 1)):
        bad("picked", f"values {picked.min()}..{picked.max()}", "must be true/false (0 or 1)")
    carried = np.asarray(arrays["carried"])
    if carried.size and (carried.min() < 0 or carried.max() > np.iinfo(np.int16).max):
        bad("carried", f"values {carried.min()}..{carried.max()}", "must be counts in 0..32767")
    for name, top, names in (("state", len(STATE_NAMES) - 1, STATE_NAMES),
                             ("broadcast", len(SIGNAL_NAMES), ("silent",) + SIGNAL_NAMES)):
        a = np.asarray(arrays[name])
        if a.size and (a.min() < 0 or a.max() > top):
            bad(name, f"codes {int(a.min())}..{int(a.max())}",
                f"codes must be 0..{top} ({', '.join(f'{k} {s}' for k, s in enumerate(names))})")


def check_scalars(values: dict[str, Any], source: str) -> None:
    """Check a recording's sizes: ``arena_side`` finite and > 0, ``nest_radius`` finite in ``[0, L/2)``,
    ``robot_radius`` finite, > 0 and < L/2 (m). Raises :class:`ConfigError` naming ``source: name``."""
    got: dict[str, float] = {}
    for name in _SCALARS:
        v = values[name]
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ConfigError(f"{source}: {name}", v, "must be a number (m)") from None
        if isinstance(v, (str, bytes)) or not math.isfinite(f):
            raise ConfigError(f"{source}: {name}", v, "must be a finite number (m)")
        got[name] = f
    L = got["arena_side"]
    if L <= 0:
        raise ConfigError(f"{source}: arena_side", L, "must be > 0 m")
    if not 0 <= got["nest_radius"] < L / 2:
        raise ConfigError(f"{source}: nest_radius", got["nest_radius"], f"must be in [0, {L / 2:g}) m (half the arena)")
    if not 0 < got["robot_radius"] < L / 2:
        raise ConfigError(f"{source}: robot_radius", got["robot_radius"], f"must be in (0, {L / 2:g}) m")


def check_controller(arrays: Any, frames: int, source: str, prefix: str = "controller ") -> None:
    """Check a recording's controller arrays: ``{field: array}``, each of bool, integer or float dtype
    with first dimension ``frames`` (F), under a dotted identifier name (``p_t``, ``base.p_t``).

    Float values are not range-checked (NaN and ±inf are a controller's own markers).

    Raises
    ------
    ConfigError
        Naming ``source: <prefix><field>``, the value and what is allowed.
    """
    if not isinstance(arrays, dict):
        raise ConfigError(f"{source}: controller", type(arrays).__name__,
                          "must be a dict {field: (frames, ...) array} of the controller's own state")
    for name, a in arrays.items():
        where = f"{source}: {prefix}{name}"
        if not isinstance(name, str) or not _FIELD_NAME.fullmatch(name):
            raise ConfigError(f"{source}: {prefix}field name", repr(name)[:60],
                              "must be a field name: identifiers joined by dots (p_t, base.p_t)")
        arr = np.asarray(a)
        if arr.dtype.kind not in "biuf":
            raise ConfigError(where, f"dtype {arr.dtype}", "must hold numbers (bool, integer or float)")
        if arr.ndim < 1 or arr.shape[0] != frames:
            raise ConfigError(where, f"shape {arr.shape}",
                              f"must have shape ({frames}, ...) to match {frames} frames in times "
                              "(a truncated or inconsistent recording)")


def controller_frame(views: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Copies of the numeric fields (bool, integer, float) of ``Simulation.controller_views``: one frame
    of :attr:`Recording.controller` (the views are live arrays; other dtypes are left out)."""
    return {name: np.array(v) for name, v in views.items() if np.asarray(v).dtype.kind in "biuf"}


def readonly(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a`` (its data shared, writes refused)."""
    v = a.view()
    v.flags.writeable = False
    return v


def _whole_number(data: Any, src: str, name: str, lo: int, hi: int) -> int:
    """A stored scalar that must be a whole number in ``[lo, hi)`` (``seed``, ``format_version``)."""
    a = np.asarray(data)
    if a.shape != () or a.dtype.kind not in "iub":
        raise ConfigError(f"{src}: {name}", str(a)[:40], "must be a single whole number")
    v = int(a)
    if not lo <= v < hi:
        raise ConfigError(f"{src}: {name}", v, f"must be in [{lo}, {hi})")
    return v


# --------------------------------------------------------------------------- files
def save(recording: Recording, path: str | os.PathLike) -> Path:
    """Write ``recording`` to ``path`` as a compressed ``.npz`` (layout in the module docstring).

    The file is written to a temporary name beside ``path`` and renamed at the end, so an
    interrupted save never leaves a truncated file under ``path``. The path is used as given
    (no ``.npz`` is appended).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ConfigError
        If ``recording`` is not a :class:`Recording` or ``path`` cannot be written.
    """
    if not isinstance(recording, Recording):
        raise ConfigError("recording", type(recording).__name__, "must be a swarmforage.recording.Recording")
    from .version import code_version

    out = Path(path)
    check_writable(out, "recording file")
    payload: dict[str, Any] = {
        "format": np.array(FORMAT_NAME),
        "format_version": np.array(FORMAT_VERSION, dtype=np.int64),
        "config_json": np.array(recording.config.to_json()),
        "seed": np.array(int(recording.seed), dtype=np.int64),
        "code_version": np.array(code_version()),
        **{name: np.array(float(getattr(recording, name))) for name in _SCALARS},
        **{name: np.asarray(getattr(recording, name)) for name in _FRAME_DTYPES},
        "targets": np.asarray(recording.targets, dtype=np.float64),
        **{CONTROLLER_PREFIX + name: np.asarray(a) for name, a in recording.controller.items()},
    }
    try:
        atomic_write(out, lambda fh: np.savez_compressed(fh, **payload))
    except OSError as exc:
        raise ConfigError("recording file", str(path), f"must be a writable path ({exc.strerror or exc})") from None
    return out


def load(path: str | os.PathLike) -> Recording:
    """Read a recording written by :func:`save`, checking every array.

    The ``controller/<field>`` arrays become :attr:`Recording.controller` (read-only arrays;
    an empty dict for a file without them).

    Raises
    ------
    ConfigError
        If the file is missing or unreadable, is not an ``.npz`` archive (or is cut short),
        lacks an array, has another format version, holds an invalid configuration, or its
        arrays disagree in shape (see :func:`check_arrays`, :func:`check_controller`). The
        message names the file and the array.
    """
    p = Path(path)
    src = str(path)
    if not p.is_file():
        raise ConfigError("recording file", src, "must be an existing .npz file written by swarmforage (swarmforage run --record)")
    not_npz = "must be an .npz recording written by swarmforage; the file is not a readable npz archive"
    try:
        npz = np.load(p, allow_pickle=False)
        if not isinstance(npz, np.lib.npyio.NpzFile):  # a .npy file holds one bare array
            raise ConfigError("recording file", src, not_npz + " (it holds a single .npy array)")
        with npz:
            infos = npz.zip.infolist() if npz.zip is not None else []
            unpacked = sum(int(info.file_size) for info in infos)
            if unpacked > MAX_RECORDING_BYTES:  # checked before any array is inflated (a zip bomb stays packed)
                raise ConfigError("recording file", src, f"unpacks to {unpacked:,} bytes, over the limit of "
                                                         f"{MAX_RECORDING_BYTES:,} (record less often: --record-every)")
            missing = [k for k in (*_META, *_SCALARS, *_FRAME_DTYPES, "targets") if k not in npz.files]
            if missing:
                raise ConfigError(f"{src}: {missing[0]}", "missing",
                                  "a recording needs the arrays " + ", ".join((*_META, *_SCALARS, *_FRAME_DTYPES, "targets"))
                                  + f" (missing: {', '.join(missing)})")
            data = {k: npz[k] for k in (*_META, *_SCALARS, *_FRAME_DTYPES, "targets")}
            controller = {}
            for key in npz.files:
                if key.startswith(CONTROLLER_PREFIX):
                    try:
                        controller[key[len(CONTROLLER_PREFIX):]] = npz[key]
                    except ValueError as exc:  # an object array (pickles are refused) or a damaged header
                        raise ConfigError(f"{src}: {key}", "unreadable",
                                          f"must be a plain numeric .npy array ({' '.join(str(exc).split())})") from None
    except ConfigError:
        raise
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error, KeyError) as exc:
        raise ConfigError("recording file", src, f"{not_npz} ({type(exc).__name__}: {exc})") from None

    if str(data["format"]) != FORMAT_NAME:
        raise ConfigError(f"{src}: format", str(data["format"])[:60], f"must be {FORMAT_NAME!r}")
    version = _whole_number(data["format_version"], src, "format_version", 0, 2**31)
    if version != FORMAT_VERSION:
        raise ConfigError(f"{src}: format_version", version, f"this swarmforage reads version {FORMAT_VERSION}")
    try:
        config = SimConfig.from_dict(json.loads(str(data["config_json"])))
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{src}: config_json", "not JSON", f"must hold SimConfig.to_json() text ({exc})") from None
    except ConfigError as exc:
        raise ConfigError(f"{src}: config_json {exc.field_name}", exc.value, exc.allowed) from None
    for name in _SCALARS:
        if np.shape(data[name]) != () or np.asarray(data[name]).dtype.kind not in "biuf":
            raise ConfigError(f"{src}: {name}", str(data[name])[:40], "must be a single number")
    seed = _whole_number(data["seed"], src, "seed", 0, 2**64)
    check_scalars({k: data[k].item() for k in _SCALARS}, src)
    check_arrays({k: data[k] for k in (*_FRAME_DTYPES, "targets")}, src)
    check_controller(controller, int(np.shape(data["times"])[0]), src, prefix=CONTROLLER_PREFIX)
    arrays: dict[str, np.ndarray] = {k: np.asarray(data[k], dtype=dt) for k, dt in _FRAME_DTYPES.items()}
    return Recording(
        **arrays,
        targets=np.asarray(data["targets"], dtype=np.float64),
        arena_side=float(data["arena_side"]),
        nest_radius=float(data["nest_radius"]),
        robot_radius=float(data["robot_radius"]),
        config=config,
        seed=seed,
        controller=controller,
    )


def check_writable(path: Path, what: str) -> None:
    """Raise :class:`ConfigError` unless a file can be created at ``path`` (its folder exists and is writable)."""
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise ConfigError(what, str(path), "must be a file path, not a folder")
    if not parent.is_dir():
        raise ConfigError(what, str(path), f"must be in an existing folder ({parent} does not exist)")
    if not os.access(parent, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise ConfigError(what, str(path), "must be a writable path (permission denied)")
