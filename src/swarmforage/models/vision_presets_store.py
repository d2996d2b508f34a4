"""Detector presets: the study's measured chains (:data:`PRESETS`) and the user's, saved as TOML files.

Built-in presets are the study's measured means over tracked litter objects, convention
``nafilter_0`` (a never-seen object counts P_s2s = 0, a never-unseen one
P_u2s = 1/(unseen + 1)), from the authors' ``track-detections`` repository (master
177abd84), files ``TPandFN_probability_means_nafilter_0.csv`` for video at 50 fps and the
same video sampled at 1 fps (``shared/data/original/vision/{50fps,1fps}/``). They are
re-exported by :mod:`swarmforage.models.vision` (``DetectorPreset``, ``PRESETS``,
``get_preset``, ``register_preset``), which this module does not import.

User presets are TOML files (one per preset) in the presets folder. The folder is ``$SWARMFORAGE_HOME/presets`` when ``SWARMFORAGE_HOME`` is set, else
``~/.swarmforage/presets``; it is resolved at each call, never at import.
:func:`swarmforage.models.vision.get_preset` reads it for names that are not built in, so
a preset saved by ``swarmforage vision fit FILE --save-preset NAME`` can be used with
``--vision-preset NAME``. File ``NAME.toml``::

    name = "my-detector@1fps"
    p_s2s = 0.63
    p_u2s = 0.49
    fps = 1.0
    source = "swarmforage vision fit (mean over 120 objects, undefined=zero)"
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import tomli_w

from ..atomic import atomic_write
from ..config import ConfigError, stationary_p_s

__all__ = ["DetectorPreset", "PRESETS", "get_preset", "register_preset", "presets_dir", "save_user_preset",
           "load_user_presets"]


@dataclass(frozen=True)
class DetectorPreset:
    """A detector's chain parameters, measured at ``fps`` frames per second."""

    name: str
    p_s2s: float
    p_u2s: float
    fps: float
    source: str

    @property
    def p_s(self) -> float:
        return stationary_p_s(self.p_s2s, self.p_u2s)


_SRC = "elcymon/track-detections@177abd84 TPandFN_probability_means_nafilter_0.csv"

# name -> (P_s2s, P_u2s) at 50 fps, then at 1 fps (values copied with full precision).
_MEASURED = {
    "mSSD-124": ((0.7896034485756342, 0.12926699432582647), (0.4820078546882671, 0.3827085817144729)),
    "mSSD-220": ((0.8557869930679858, 0.2567338738227998), (0.6352391472052741, 0.4915871847020592)),
    "yolov3-tiny-128": ((0.4358072959289979, 0.022416734766145325), (0.1300441826215022, 0.13099100621191936)),
    "yolov3-tiny-224": ((0.5462339420347359, 0.0563296468091533), (0.20370643102601874, 0.1982525656310634)),
}

PRESETS: dict[str, DetectorPreset] = {}
for _name, ((_s50, _u50), (_s1, _u1)) in _MEASURED.items():
    PRESETS[f"{_name}@50fps"] = DetectorPreset(f"{_name}@50fps", _s50, _u50, 50.0, _SRC + " (50fps)")
    PRESETS[f"{_name}@1fps"] = DetectorPreset(f"{_name}@1fps", _s1, _u1, 1.0, _SRC + " (1fps)")
PRESETS["perfect"] = DetectorPreset("perfect", 1.0, 1.0, 40.0, "P_u2s = P_s2s = 1 (SPEC §3)")


def register_preset(preset: DetectorPreset) -> None:
    """Add a preset (e.g. one fitted by ``swarmforage vision fit``) for this process."""
    PRESETS[preset.name] = preset


def get_preset(name: str) -> DetectorPreset:
    """A preset by name; presets saved by ``swarmforage vision fit --save-preset`` are found too."""
    if name not in PRESETS:
        for p in load_user_presets():
            PRESETS.setdefault(p.name, p)
    if name not in PRESETS:
        raise ConfigError("vision preset", name, "must be one of " + ", ".join(sorted(PRESETS)))
    return PRESETS[name]


#: Built-in names (a user preset may not shadow them: built-ins are looked up first).
_BUILTIN_NAMES = frozenset(PRESETS)
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._@+-]{0,99}$")
_FIELDS = ("name", "p_s2s", "p_u2s", "fps", "source")


def presets_dir(directory: str | Path | None = None) -> Path:
    """The presets folder: ``directory``, else ``$SWARMFORAGE_HOME/presets``, else ``~/.swarmforage/presets``."""
    if directory is not None:
        return Path(directory)
    home = os.environ.get("SWARMFORAGE_HOME")
    return (Path(home) if home else Path.home() / ".swarmforage") / "presets"


def _validated(preset: DetectorPreset, where: str) -> DetectorPreset:
    if not isinstance(preset.name, str) or not _NAME_RE.match(preset.name):
        raise ConfigError(f"{where}name", preset.name,
                          "must be 1-100 characters of letters, digits and . _ @ + - (starting with a letter or digit)")
    for field, lo_open in (("p_s2s", False), ("p_u2s", False), ("fps", True)):
        v = getattr(preset, field)
        ok = not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)
        ok = ok and ((v > 0) if lo_open else (0.0 <= v <= 1.0))
        if not ok:
            raise ConfigError(f"{where}{field}", v, "must be > 0 (frames per second)" if lo_open else "must be a probability in [0, 1]")
    if not isinstance(preset.source, str):
        raise ConfigError(f"{where}source", preset.source, "must be a text")
    return DetectorPreset(preset.name, float(preset.p_s2s), float(preset.p_u2s), float(preset.fps), preset.source)


def save_user_preset(preset: DetectorPreset, directory: str | Path | None = None) -> Path:
    """Write ``preset`` to ``<presets folder>/<name>.toml`` (replacing a user preset of that name).

    Raises
    ------
    ConfigError
        a bad name or value, or a name that is built in.
    """
    preset = _validated(preset, "preset.")
    if preset.name in _BUILTIN_NAMES:
        raise ConfigError("preset.name", preset.name, "is a built-in preset; choose another name")
    folder = presets_dir(directory)
    path = folder / f"{preset.name}.toml"
    text = tomli_w.dumps({f: getattr(preset, f) for f in _FIELDS})
    try:  # atomic: a reader never sees half a file, a failed write leaves the old preset
        atomic_write(path, lambda fh: fh.write(text), binary=False)
    except OSError as exc:
        raise ConfigError("presets folder", str(folder), f"must be a writable folder ({exc})") from None
    return path


def load_user_presets(directory: str | Path | None = None) -> list[DetectorPreset]:
    """All presets in the presets folder, sorted by file name; ``[]`` when the folder is absent.

    Raises
    ------
    ConfigError
        a file that is not valid TOML or lacks a field, a bad value, or a name that is built in or that
        another file also gives, naming the file.
    """
    folder = presets_dir(directory)
    if not folder.is_dir():
        return []
    out = []
    seen: dict[str, Path] = {}
    for path in sorted(folder.glob("*.toml")):
        try:
            data = tomllib.loads(path.read_text())
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise ConfigError("preset file", str(path), f"must be a readable TOML file ({exc})") from None
        missing = [f for f in _FIELDS if f not in data]
        if missing:
            raise ConfigError("preset file", str(path), "must define " + ", ".join(_FIELDS) + " (missing " + ", ".join(missing) + ")")
        preset = _validated(DetectorPreset(**{f: data[f] for f in _FIELDS}), f"{path.name}: ")
        if preset.name in _BUILTIN_NAMES:  # built-ins are looked up first: this file would be ignored silently
            raise ConfigError(f"{path.name}: name", preset.name, "is a built-in preset's name; rename the preset "
                                                                 f"in {path}")
        if preset.name in seen:  # one name, two presets: which one a run used would depend on file order
            raise ConfigError(f"{path.name}: name", preset.name, f"is also the name of the preset in "
                                                                 f"{seen[preset.name].name}; each preset needs its "
                                                                 "own name (rename or remove one file)")
        seen[preset.name] = path
        out.append(preset)
    return out
