"""User detector presets saved as TOML files (one per preset) in the presets folder.

The folder is ``$SWARMFORAGE_HOME/presets`` when ``SWARMFORAGE_HOME`` is set, else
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
from pathlib import Path

import tomli_w

from ..atomic import atomic_write
from ..config import ConfigError
from .vision import PRESETS, DetectorPreset

__all__ = ["presets_dir", "save_user_preset", "load_user_presets"]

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
