"""Fit the vision chain (SPEC §3) to per-object, per-frame detection sequences (SPEC §8 ``vision-fit``).

Input: one row per tracked object, one column per frame; a cell is ``1`` (detected),
``0`` (missed) or blank/``NaN`` (the object is not visible in that frame). Per object the
tallies are ``s``, ``u`` (seen and unseen visible frames) and ``s2s``, ``s2u``, ``u2s``,
``u2u`` (transitions), and

    P_s2s = s2s / (s2s + s2u),   P_u2s = u2s / (u2s + u2u),   P_s = s / (s + u).

Choices (documented in ``docs/modelling.md``):

* a transition is counted only between two *consecutive* frames that are both visible; a
  blank frame breaks the chain (the frame after a gap starts afresh, it is not compared
  with the frame before the gap);
* an object with no visible frame carries no information and is left out under every
  convention (counted in ``VisionFit.ignored``);
* undefined ratios (a zero denominator) follow one of three conventions, those of the
  authors' ``track-detections`` tables:

  ``zero`` (``nafilter_0``)
      undefined ``P_s2s`` counts as 0 (an object never seen, or seen only in its last
      visible frame), undefined ``P_u2s`` as ``1/(u + 1)`` (an object never unseen → 1);
  ``skip`` (``None``)
      an undefined value is skipped in that quantity's mean and std;
  ``drop``
      an object with any undefined ``P_s2s`` or ``P_u2s`` is dropped from all three;

* the spread is the sample standard deviation over objects (ddof = 1, as pandas);
* the pooled ratios sum the tallies over the objects used first, then divide;
* resampling to a lower frame rate keeps frames ``0, k, 2k, …`` with ``k = fps/resample_fps``
  (an integer), as the authors' 1 fps tables were made from the 50 fps video.
"""

from __future__ import annotations

import csv
import math
import numbers
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..config import ConfigError
from .vision import DetectorPreset

__all__ = [
    "UNDEFINED_CONVENTIONS",
    "TALLY_NAMES",
    "ChainEstimate",
    "DetectionSequences",
    "VisionFit",
    "read_detection_csv",
    "resample",
    "resample_stride",
    "tally",
    "object_ratios",
    "fit_chain",
    "fit_csv",
]

#: Conventions for undefined ratios, with the authors' file suffix each matches.
UNDEFINED_CONVENTIONS = {"zero": "nafilter_0", "skip": "nafilter_None", "drop": "nafilter_drop"}
#: Columns of the tallies array.
TALLY_NAMES = ("s", "u", "s2s", "s2u", "u2s", "u2u")

_BLANKS = frozenset({"", "nan", "na", "n/a", "none", "null"})


@dataclass(frozen=True)
class ChainEstimate:
    """``P_s2s``, ``P_u2s`` and ``P_s`` (NaN where undefined)."""

    p_s2s: float
    p_u2s: float
    p_s: float

    def to_dict(self) -> dict[str, float | None]:
        return {"P_s2s": _json_float(self.p_s2s), "P_u2s": _json_float(self.p_u2s), "P_s": _json_float(self.p_s)}


def _json_float(x: float) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


@dataclass(frozen=True, eq=False)
class DetectionSequences:
    """Detection sequences: ``frames`` (objects, frames) holds 1.0, 0.0 or NaN (not visible)."""

    names: tuple[str, ...]
    frames: np.ndarray  # (n_objects, n_frames) float


#: Fewest transitions out of a state for which :attr:`VisionFit.warnings` stays silent.
MIN_TRANSITIONS = 25


@dataclass(frozen=True, eq=False)
class VisionFit:
    """Result of :func:`fit_chain`.

    Attributes
    ----------
    names : objects used, in input order (after ``drop``, when that convention is used).
    tallies : (n, 6) int, columns :data:`TALLY_NAMES`, for the objects used.
    per_object : (n, 3) float, ``P_s2s, P_u2s, P_s`` per object after the convention
        (NaN = skipped).
    mean, std : over objects (std with ddof = 1; NaN with fewer than two values).
    pooled : ratios of the summed tallies of the objects used.
    undefined : the convention (``zero``, ``skip`` or ``drop``).
    fps : frame rate of the analysed frames (after resampling), frames per second.
    stride : k, every k-th input frame was kept.
    ignored : objects left out because no frame was visible.
    dropped : objects dropped by the ``drop`` convention.
    """

    names: tuple[str, ...]
    tallies: np.ndarray
    per_object: np.ndarray
    mean: ChainEstimate
    std: ChainEstimate
    pooled: ChainEstimate
    undefined: str
    fps: float
    stride: int
    ignored: int
    dropped: int

    @property
    def objects(self) -> int:
        return len(self.names)

    @property
    def warnings(self) -> tuple[str, ...]:
        """Why the estimates may not mean much (empty when the data suffice).

        With ``m`` transitions out of a state, the binomial standard error of its ratio is at
        most ``0.5/√m``; below :data:`MIN_TRANSITIONS` = 25 that bound exceeds 0.1. Fewer than
        two objects leave the spread over objects (``std``) undefined.
        """
        total = self.tallies.sum(axis=0) if len(self.tallies) else np.zeros(6, dtype=np.int64)
        out = []
        if self.objects < 2:
            out.append(f"only {self.objects} usable object(s): the spread over objects (std) is undefined")
        for state, m, what in (("seen", int(total[2] + total[3]), "P_s2s"), ("unseen", int(total[4] + total[5]), "P_u2s")):
            if m == 0:
                out.append(f"no transition out of the {state} state: {what} cannot be estimated")
            elif m < MIN_TRANSITIONS:
                out.append(f"only {m} transitions out of the {state} state: {what} has a standard error up to "
                           f"{0.5 / math.sqrt(m):.2f}")
        return tuple(out)

    def to_preset(self, name: str, source: str = "swarmforage vision fit") -> DetectorPreset:
        """A detector preset from the mean over objects (the study's presets are such means)."""
        if not (math.isfinite(self.mean.p_s2s) and math.isfinite(self.mean.p_u2s)):
            raise ConfigError("preset", name, "needs finite mean P_s2s and P_u2s (no object was usable)")
        return DetectorPreset(name=name, p_s2s=float(self.mean.p_s2s), p_u2s=float(self.mean.p_u2s),
                              fps=float(self.fps), source=f"{source} (mean over {self.objects} objects, undefined={self.undefined})")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``mean``, ``std``, ``pooled`` (each ``P_s2s``, ``P_u2s``, ``P_s``), ``objects`` and details."""
        return {
            "mean": self.mean.to_dict(),
            "std": self.std.to_dict(),
            "pooled": self.pooled.to_dict(),
            "objects": self.objects,
            "ignored": self.ignored,
            "dropped": self.dropped,
            "undefined": self.undefined,
            "fps": self.fps,
            "stride": self.stride,
            "tallies": dict(zip(TALLY_NAMES, (int(v) for v in self.tallies.sum(axis=0)))),
            "warnings": list(self.warnings),
        }


# --------------------------------------------------------------------------- input
def _cell_value(text: str) -> float | None:
    """1.0, 0.0, NaN for a blank, or None when the cell is not a detection value."""
    t = text.strip()
    if t.lower() in _BLANKS:
        return math.nan
    try:
        v = float(t)
    except ValueError:
        return None
    if math.isnan(v):
        return math.nan
    return v if v in (0.0, 1.0) else None


def _looks_like_header(cells: Sequence[str]) -> bool:
    """All cells are text that is no detection value (``f0, f1``), or ≥ 3 consecutive integers (frame numbers)."""
    cells = [c.strip() for c in cells]
    if not cells:
        return False
    if all(_cell_value(c) is None for c in cells):
        return True
    try:
        numbers = [int(c) for c in cells]
    except ValueError:
        return False
    return len(numbers) >= 3 and all(b - a == 1 for a, b in zip(numbers, numbers[1:]))


def read_detection_csv(path: str | Path) -> DetectionSequences:
    """Read a detection CSV: rows = objects, columns = frames, cells 1 / 0 / blank.

    Header and name column are detected: the first row is a header when its cells — all of
    them, or all after the first — are text that is no detection value
    (``frame_1, frame_2``) or three or more consecutive integers (frame numbers
    ``0, 1, 2, …``). The first column holds object names when one of its data cells is not a
    detection value (``L1``, ``17``), or when the header's first cell is blank (a pandas
    index). Rows may have different lengths; missing trailing cells are "not visible".

    Raises
    ------
    ConfigError
        unreadable file, no data rows, or a cell that is neither 1, 0 nor blank.
    """
    p = Path(path)
    try:
        with p.open(newline="") as fh:
            rows = [row for row in csv.reader(fh) if any(c.strip() for c in row)]
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError("detection file", str(path), f"must be a readable CSV file ({exc})") from None
    if not rows:
        raise ConfigError("detection file", str(path), "must hold at least one row of 1/0/blank cells")

    first = rows[0]
    # a leading blank alone proves nothing: a data row may start with "not visible"
    has_header = _looks_like_header(first) or _looks_like_header(first[1:])
    data = rows[1:] if has_header else rows
    if not data:
        raise ConfigError("detection file", str(path), "must hold at least one data row after the header")
    index_header = has_header and first[0].strip() == ""  # pandas to_csv: blank corner over the index
    has_names = index_header or any(_cell_value(r[0]) is None for r in data if r)
    start = 1 if has_names else 0
    width = max(len(r) for r in data) - start
    if width < 1:
        raise ConfigError("detection file", str(path), "must hold at least one frame column")
    frames = np.full((len(data), width), np.nan)
    names = []
    for i, row in enumerate(data):
        names.append(row[0].strip() if has_names else str(i))
        for j, cell in enumerate(row[start:]):
            v = _cell_value(cell)
            if v is None:
                line = i + 1 + (1 if has_header else 0)
                raise ConfigError(f"{p.name} line {line}, column {j + start + 1}", cell.strip(),
                                  "must be 1 (detected), 0 (missed) or blank/NaN (not visible)")
            frames[i, j] = v
    return DetectionSequences(tuple(names), frames)


def _check_rate(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or value <= 0:
        raise ConfigError(name, value, "must be a frame rate > 0 (frames per second)")


def resample_stride(fps: float, resample_fps: float | None) -> int:
    """``k = fps / resample_fps`` (1 when not resampling); must be a whole number ≥ 1."""
    _check_rate("--fps", fps)
    if resample_fps is None:
        return 1
    _check_rate("--resample-fps", resample_fps)
    ratio = fps / resample_fps
    k = round(ratio)
    if k < 1 or abs(ratio - k) > 1e-9 * max(1.0, ratio):
        raise ConfigError("--resample-fps", resample_fps,
                          f"must divide --fps = {fps:g} a whole number of times (fps/resample_fps = {ratio:g} is not an integer >= 1)")
    return int(k)


def resample(frames: np.ndarray, stride: int) -> np.ndarray:
    """Keep frames ``0, k, 2k, …`` (k = ``stride``)."""
    return np.asarray(frames)[:, ::stride]


# --------------------------------------------------------------------------- estimation
def tally(frames: np.ndarray) -> np.ndarray:
    """Per-object tallies ``(n, 6)``: s, u, s2s, s2u, u2s, u2u.

    Transitions are counted between consecutive frames that are both visible; a NaN frame
    compares false with both states, so a gap breaks the chain.
    """
    f = np.asarray(frames, dtype=float)
    if f.ndim != 2:
        raise ConfigError("frames", f.shape, "must be a 2-D array (objects, frames)")
    seen, unseen = f == 1.0, f == 0.0
    a_s, a_u, b_s, b_u = seen[:, :-1], unseen[:, :-1], seen[:, 1:], unseen[:, 1:]
    cols = (seen, unseen, a_s & b_s, a_s & b_u, a_u & b_s, a_u & b_u)
    return np.stack([c.sum(axis=1) for c in cols], axis=1).astype(np.int64)


def _ratio(num, den):
    num = np.asarray(num, dtype=float)
    den = np.asarray(den, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)


def object_ratios(tallies: np.ndarray, undefined: str = "zero") -> np.ndarray:
    """``(n, 3)`` per-object ``P_s2s, P_u2s, P_s``; the ``zero`` convention fills undefined values.

    Under ``zero`` an undefined ``P_s2s`` becomes 0 and an undefined ``P_u2s`` becomes
    ``1/(u + 1)``; under ``skip`` and ``drop`` undefined values stay NaN.
    """
    if undefined not in UNDEFINED_CONVENTIONS:
        raise ConfigError("--undefined", undefined, "must be one of " + ", ".join(UNDEFINED_CONVENTIONS))
    t = np.asarray(tallies)
    s, u, s2s, s2u, u2s, u2u = (t[:, k] for k in range(6))
    p_s2s = _ratio(s2s, s2s + s2u)
    p_u2s = _ratio(u2s, u2s + u2u)
    p_s = _ratio(s, s + u)
    if undefined == "zero":
        p_s2s = np.where(np.isnan(p_s2s), 0.0, p_s2s)
        p_u2s = np.where(np.isnan(p_u2s), 1.0 / (u + 1.0), p_u2s)
    return np.stack([p_s2s, p_u2s, p_s], axis=1)


def _estimate(values: np.ndarray, fn) -> ChainEstimate:
    out = []
    for k in range(3):
        col = values[:, k]
        col = col[np.isfinite(col)]
        out.append(float(fn(col)) if col.size else math.nan)
    return ChainEstimate(*out)


def _std(col: np.ndarray) -> float:
    return float(np.std(col, ddof=1)) if col.size > 1 else math.nan


def fit_chain(sequences: DetectionSequences | np.ndarray, undefined: str = "zero", fps: float = 50.0,
              resample_fps: float | None = None) -> VisionFit:
    """Estimate the chain from detection sequences (SPEC §8 ``vision-fit``).

    Parameters
    ----------
    sequences : :class:`DetectionSequences`, or an ``(objects, frames)`` array of 1/0/NaN.
    undefined : ``zero``, ``skip`` or ``drop`` (module docstring).
    fps : frame rate of the input, frames per second.
    resample_fps : analyse every k-th frame, ``k = fps / resample_fps`` (an integer).
    """
    if undefined not in UNDEFINED_CONVENTIONS:
        raise ConfigError("--undefined", undefined, "must be one of " + ", ".join(UNDEFINED_CONVENTIONS))
    if isinstance(sequences, DetectionSequences):
        names, frames = sequences.names, sequences.frames
    else:
        frames = np.asarray(sequences, dtype=float)
        if frames.ndim != 2:
            raise ConfigError("frames", frames.shape, "must be a 2-D array (objects, frames)")
        names = tuple(str(i) for i in range(frames.shape[0]))
    bad = np.isfinite(frames) & (frames != 0.0) & (frames != 1.0)
    if bad.any():
        i, j = map(int, np.argwhere(bad)[0])
        raise ConfigError(f"frames[{i}, {j}]", float(frames[i, j]), "must be 1, 0 or NaN")
    stride = resample_stride(fps, resample_fps)
    frames = resample(frames, stride)
    tallies = tally(frames)
    visible = tallies[:, 0] + tallies[:, 1] > 0
    ignored = int((~visible).sum())
    tallies = tallies[visible]
    names = tuple(n for n, v in zip(names, visible) if v)
    ratios = object_ratios(tallies, undefined)
    dropped = 0
    if undefined == "drop":
        keep = np.isfinite(ratios[:, 0]) & np.isfinite(ratios[:, 1])
        dropped = int((~keep).sum())
        tallies, ratios = tallies[keep], ratios[keep]
        names = tuple(n for n, k in zip(names, keep) if k)
    total = tallies.sum(axis=0)
    pooled = object_ratios(total[None, :], "skip")[0]
    return VisionFit(
        names=names,
        tallies=tallies,
        per_object=ratios,
        mean=_estimate(ratios, np.mean),
        std=_estimate(ratios, _std),
        pooled=ChainEstimate(*(float(v) for v in pooled)),
        undefined=undefined,
        fps=float(fps) / stride,
        stride=stride,
        ignored=ignored,
        dropped=dropped,
    )


def fit_csv(path: str | Path, undefined: str = "zero", fps: float = 50.0, resample_fps: float | None = None) -> VisionFit:
    """:func:`read_detection_csv` then :func:`fit_chain`."""
    return fit_chain(read_detection_csv(path), undefined=undefined, fps=fps, resample_fps=resample_fps)
