"""Tables of stored runs: the :class:`Table` record and the helpers every experiment's table uses.

A table has named parts (lists of row dicts with a column order), notes, and renders as
aligned text or JSON. The shared steps are: pick the stored runs that belong to a grid
(:func:`select_runs`), group them by labels in a fixed order (:func:`group_runs`),
summarise each group's foraging times (:func:`time_rows`, see :mod:`.stats` for the
interval and for how censored runs enter the mean) and normalise by a reference group
(:func:`normalise`).

Normalisation (SPEC §8): ``normalised = mean / reference mean`` and the interval bounds are
divided by the same reference mean, i.e. the reference is treated as a constant and its own
sampling error is not propagated (the reference row itself is exactly 1).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Mapping, Sequence

from ..config import ConfigError
from ..store import Store, StoredRun, open_store
from ..worlds import WORLDS
from .algorithms import algorithm_order, display_name
from .base import Experiment, GridOptions
from .stats import summarise_times

__all__ = ["result_of", "Part", "Table", "TIME_COLUMNS", "NORM_COLUMNS", "CENSORING_NOTE", "BOUND_OF", "normalisation_note",
           "select_runs", "label_sort_key", "group_runs", "time_rows", "normalise", "ratio_bound", "combine_bounds", "row_summary", "check_one_config",
           "stop_time"]

#: Columns whose text gets a ``>=`` / ``<=`` prefix from the bound column named here.
BOUND_OF = {"normalised": "bound", "mean_normalised": "bound", "variability": "bound", "E_n": "E_bound",
            "E_r": "E_r_bound"}

#: Columns :func:`time_rows` adds after the labels.
TIME_COLUMNS = ("runs", "censored", "mean_t90", "ci_low", "ci_high")
#: Columns :func:`normalise` adds.
NORM_COLUMNS = ("normalised", "norm_ci_low", "norm_ci_high", "bound")

CENSORING_NOTE = ("censored runs (time limit reached before t_90) enter means at their time limit; a mean marked "
                  "'>=' includes such runs and is a lower bound; 'bound' says what that makes a normalised value: "
                  "'>=' (the row is censored), '<=' (its reference is), '?' (both: neither bound holds)")


def result_of(run: StoredRun) -> dict[str, Any]:
    """The full result record of ``run``, which tables of experiments with ``needs_results`` read."""
    if run.result is None:
        raise ValueError(f"run {run.run_key} was read without its result: its experiment must set needs_results")
    return run.result


def normalisation_note(reference: str) -> str:
    """The table note that says what a normalised column is divided by."""
    return (f"normalised = mean t_90 / mean t_90 of {reference}; its 95 % CI is the t-based CI of the mean divided "
            "by that reference mean (the reference's own sampling error is not propagated)")


@dataclass(frozen=True)
class Part:
    """A list of rows with a column order; ``text_rows`` limits the text rendering (None = all, 0 = JSON only)."""

    name: str
    columns: tuple[str, ...]
    rows: tuple[dict[str, Any], ...]
    title: str = ""
    text_rows: int | None = None

    def column(self, name: str) -> list[Any]:
        return [r.get(name) for r in self.rows]


@dataclass(frozen=True)
class Table:
    """The table of one experiment."""

    experiment: str
    title: str
    parts: tuple[Part, ...]
    notes: tuple[str, ...] = field(default=())

    def part(self, name: str) -> Part:
        for p in self.parts:
            if p.name == name:
                return p
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        return {"experiment": self.experiment, "title": self.title, "notes": list(self.notes),
                "parts": {p.name: {"title": p.title, "columns": list(p.columns), "rows": [_json_row(r) for r in p.rows]}
                          for p in self.parts}}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1)

    def to_text(self) -> str:
        lines = [self.title, ""]
        for p in self.parts:
            if p.text_rows == 0:
                continue
            rows = p.rows if p.text_rows is None else p.rows[:p.text_rows]
            lines.append(p.title or p.name)
            lines.extend(_aligned(p.columns, rows))
            if len(rows) < len(p.rows):
                more = len(p.rows) - len(rows)
                lines.append(f"  … {more} more row{'s' if more > 1 else ''} (see --json)")
            lines.append("")
        lines.extend(f"note: {n}" for n in self.notes)
        return "\n".join(lines).rstrip() + "\n"


def _json_row(row: Mapping[str, Any]) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()}


def _cell(column: str, value: Any, row: Mapping[str, Any]) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if column == "algorithm":
        return display_name(str(value))
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        text = f"{value:.4g}" if abs(value) < 1e-3 or abs(value) >= 1e5 else f"{value:.4f}".rstrip("0").rstrip(".")
        if column.startswith("mean_t") and row.get("censored"):
            text = ">=" + text
        elif column in BOUND_OF and row.get(BOUND_OF[column]) in (">=", "<="):
            text = row[BOUND_OF[column]] + text
        return text
    return str(value)


def _aligned(columns: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> list[str]:
    cells = [[_cell(c, r.get(c), r) for c in columns] for r in rows]
    widths = [max([len(c)] + [len(row[i]) for row in cells]) for i, c in enumerate(columns)]
    out = ["  " + "  ".join(c.ljust(w) for c, w in zip(columns, widths))]
    out += ["  " + "  ".join(v.rjust(w) if _numeric(v) else v.ljust(w) for v, w in zip(row, widths)) for row in cells]
    return out


def _numeric(text: str) -> bool:
    try:
        float(text.lstrip("<>="))
        return True
    except ValueError:
        return False


# --------------------------------------------------------------------------- selecting and grouping
def select_runs(experiment: Experiment, store: Store, options: GridOptions | None = None) -> list[StoredRun]:
    """The stored runs a table of ``experiment`` uses.

    With ``options`` (any of ``--quick``, ``--max-time``, ``--worlds``, ``--algorithms``,
    ``--reps`` given), only the runs of that grid (and repetitions below ``reps``); without,
    every run of the experiment's namespace.
    """
    runs = store.runs(experiment.namespace, with_results=experiment.needs_results)
    if any(r.t_90 is None and not r.censored for r in runs):
        runs = _with_stop_times(runs, store, experiment)
    if options is None:
        return runs
    resolved = experiment.resolve(options)
    keys = experiment.config_keys(resolved)
    return [r for r in runs if r.config_key in keys and (options.reps is None or r.rep < options.reps)]


def ledger_runs(name: str, path: str, profile: str = "paper") -> tuple[Experiment, list[StoredRun]]:
    """The registered experiment ``name`` and its full-size runs under ``profile`` read from the ledger at ``path``.

    The ledger is opened read-only, so a study that is still writing to it is not disturbed
    (the readers in ``benchmarks/`` that tabulate a full-size ledger use it).
    """
    from .registry import get  # here: the registry imports the experiments, which import this module

    experiment = get(name)
    with open_store(path, readonly=True) as store:
        return experiment, select_runs(experiment, store, GridOptions(profile=profile))


def stop_time(result: Mapping[str, Any]) -> float | None:
    """Time (s) of the ``ceil(stop_fraction · T)``-th pick of a stored simulation result, ``None`` if fewer were picked.

    Tables use it for a finished run stored with ``t_90 = None`` and ``censored = false``
    (runs with ``run.stop_fraction`` other than 0.9 were stored so before the engine fixed
    it), so that no finished run is dropped from a mean.
    """
    picks = result.get("pick_times") if isinstance(result, Mapping) else None
    config = result.get("config", {}) if isinstance(result, Mapping) else {}
    if not isinstance(picks, list) or not picks:
        return None
    fraction = float(config.get("run", {}).get("stop_fraction", 0.9))
    need = math.ceil(fraction * len(picks) - 1e-9)
    done = sorted(t for t in picks if t is not None)
    return float(done[need - 1]) if 0 < need <= len(done) else None


def _with_stop_times(runs: list[StoredRun], store: Store, experiment: Experiment) -> list[StoredRun]:
    """Fill ``t_90`` of finished runs stored without one from their pick times (:func:`stop_time`)."""
    import dataclasses

    full = {r.run_key: r.result for r in store.runs(experiment.namespace, with_results=True)}
    out = []
    for r in runs:
        if r.t_90 is None and not r.censored:
            t = stop_time(full.get(r.run_key) or {})
            r = dataclasses.replace(r, t_90=t) if t is not None else dataclasses.replace(r, censored=True)
        out.append(r)
    return out


def label_sort_key(labels: Mapping[str, Any], keys: Sequence[str]) -> tuple:
    """Fixed order: worlds as in ``WORLDS``, algorithms RW → RepAtt (by noise, queue) → ALNS, numbers numerically."""
    world_order = {w: i for i, w in enumerate(WORLDS)}
    out: list[tuple] = []
    for k in keys:
        v = labels.get(k)
        if k == "world":
            out.append((world_order.get(str(v), len(world_order)), str(v)))
        elif k == "algorithm":
            out.append(algorithm_order(str(v)))
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out.append((0, float(v), ""))
        else:
            out.append((1, 0.0, str(v)))
    return tuple(out)


def group_runs(runs: Iterable[StoredRun], keys: Sequence[str]) -> list[tuple[dict[str, Any], list[StoredRun]]]:
    """Runs grouped by the label values ``keys``, groups in :func:`label_sort_key` order, runs by repetition."""
    groups: dict[tuple, list[StoredRun]] = {}
    for r in runs:
        groups.setdefault(tuple(r.labels.get(k) for k in keys), []).append(r)
    out = [(dict(zip(keys, g)), sorted(rs, key=lambda r: r.rep)) for g, rs in groups.items()]
    out.sort(key=lambda item: label_sort_key(item[0], keys))
    return out


def check_one_config(groups: Sequence[tuple[dict[str, Any], list[StoredRun]]], experiment: str) -> None:
    """Each group must hold runs of one configuration; the store may hold several variants (e.g. ``--quick``)."""
    for labels, runs in groups:
        if len({r.config_key for r in runs}) > 1:
            raise ConfigError(f"store for {experiment}", labels,
                              "holds runs of several configurations for these labels (e.g. a --quick and a full "
                              "sweep); pass the experiment's options (--quick, --max-time, ...) to pick one")


def time_rows(runs: Iterable[StoredRun], keys: Sequence[str], experiment: str = "") -> list[dict[str, Any]]:
    """Per group of ``keys``: runs, censored, mean t_90 (s) and its 95 % CI (:func:`.stats.summarise_times`)."""
    groups = group_runs(runs, keys)
    check_one_config(groups, experiment)
    rows = []
    for labels, rs in groups:
        s = summarise_times([r.time for r in rs], [r.censored for r in rs])
        rows.append({**labels, "runs": s.runs, "censored": s.censored, "mean_t90": s.mean,
                     "ci_low": s.low, "ci_high": s.high})
    return rows


def ratio_bound(censored: bool, reference_censored: bool) -> str | None:
    """What censoring makes ``mean / reference mean``: ``">="``, ``"<="``, ``"?"`` or ``None`` (exact).

    A censored group's mean is a lower bound, so the ratio is a lower bound when only the
    numerator is censored, an upper bound when only the reference is, and no bound at all
    when both are.
    """
    if censored and reference_censored:
        return "?"
    if censored:
        return ">="
    if reference_censored:
        return "<="
    return None


def combine_bounds(bounds: Iterable[str | None]) -> str | None:
    """The bound of a mean of values with these bounds: one direction survives, mixed directions give ``"?"``."""
    kinds = {b for b in bounds if b is not None}
    if not kinds:
        return None
    return kinds.pop() if len(kinds) == 1 else "?"


def row_summary(row: Mapping[str, Any], mean: str = "mean_t90", low: str = "ci_low", high: str = "ci_high"):
    """The :class:`~.stats.TimeSummary` a :func:`time_rows` row was made from (for :func:`.stats.ratio_ci`)."""
    from .stats import TimeSummary

    return TimeSummary(runs=row["runs"], censored=row["censored"], mean=row[mean], low=row[low], high=row[high])


def normalise(rows: Sequence[dict[str, Any]], reference: Callable[[dict[str, Any]], Mapping[str, Any] | None],
              keys: Sequence[str], value: str = "mean_t90", low: str = "ci_low", high: str = "ci_high") -> list[dict[str, Any]]:
    """Add ``normalised = value / value_ref`` (and the CI bounds over the same ``value_ref``) and its ``bound``.

    ``reference(row)`` gives the labels of the reference group of ``row`` (``None`` = none);
    a missing reference leaves NaN. ``bound`` is :func:`ratio_bound` of the row's and the
    reference's censored counts.
    """
    index = {tuple(r.get(k) for k in keys): r for r in rows}
    out = []
    for r in rows:
        ref_labels = reference(r)
        ref = index.get(tuple(ref_labels.get(k) for k in keys)) if ref_labels is not None else None
        den = ref[value] if ref is not None else math.nan
        ok = den is not None and math.isfinite(den) and den > 0
        out.append({**r, "normalised": r[value] / den if ok else math.nan,
                    "norm_ci_low": r[low] / den if ok else math.nan,
                    "norm_ci_high": r[high] / den if ok else math.nan,
                    "bound": ratio_bound(bool(r.get("censored")), bool(ref.get("censored")))
                    if ok and ref is not None else None})
    return out
