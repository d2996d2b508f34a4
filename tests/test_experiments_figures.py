"""Every experiment's figure, drawn from a small real ledger and from hand-made ones: valid image files
whose plotted numbers (bar heights, line data, medians, scatter offsets) are the table's numbers."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from matplotlib.collections import PathCollection
from matplotlib.container import BarContainer, ErrorbarContainer
from PIL import Image

from .experiments_fakes import stored
from swarmforage.experiments import registry, vision_foraging
from swarmforage.experiments.algorithms import display_name
from swarmforage.experiments.base import GridOptions
from swarmforage.experiments.figures import save_figure
from swarmforage.experiments.sweep import run_sweep
from swarmforage.experiments.tables import select_runs
from swarmforage.executors import InlineExecutor
from swarmforage.store import open_store

#: Small real sweeps: 30 s of simulated time, few worlds, algorithms and repetitions.
REAL = {
    "foraging": GridOptions(reps=2, worlds=("One50m", "Two50m"), algorithms=("rw", "n0q1"), max_time=30.0),
    "robustness": GridOptions(reps=2, worlds=("One50m", "Two50m"), algorithms=("rw", "n0q1"), max_time=30.0),
    "queue": GridOptions(reps=2, worlds=("One50m",), algorithms=("rw", "n100q1", "n100q40"), max_time=30.0),
    "gains": GridOptions(quick=True, reps=2, worlds=("One50m",), algorithms=("n0q1",), max_time=30.0),
    "scalability": GridOptions(quick=True, reps=2, algorithms=("rw",), max_time=30.0),
    "vision-foraging": GridOptions(quick=True, reps=2, algorithms=("rw",), max_time=30.0),
    "vision-1d": GridOptions(quick=True, reps=2, max_time=200.0),
}


@pytest.fixture(scope="module")
def real_tables(tmp_path_factory):
    """Each experiment's table from real runs (in-process) in one store."""
    mp = pytest.MonkeyPatch()
    mp.setattr(vision_foraging, "QUICK_PROBABILITIES", (0.5, 1.0))  # a 2 x 2 chain grid keeps it small
    path = tmp_path_factory.mktemp("ledger") / "real.sqlite"
    tables = {}
    try:
        with open_store(path) as st:
            for name, options in REAL.items():
                e = registry.get(name)
                assert run_sweep(e, st, InlineExecutor(), options).complete
                tables[name] = e.table(select_runs(e, st, options))
    finally:
        mp.undo()
    return tables


def hand_tables():
    """Tables of hand-made ledgers with varied numbers."""
    rng = np.random.default_rng(1)
    out = {}

    def times(mean, k=3):
        return mean + rng.normal(0.0, mean * 0.1, k)

    runs = [stored({"world": w, "algorithm": a}, t, rep) for w in ("One50m", "Two50m", "One100m")
            for a, m in (("rw", 500.0), ("n0q1", 300.0), ("n100q40", 320.0), ("alns", 200.0))
            for rep, t in enumerate(times(m * (1.5 if w == "One100m" else 1.0)))]
    out["foraging"] = registry.get("foraging").table(runs)
    out["robustness"] = registry.get("robustness").table(runs)
    out["queue"] = registry.get("queue").table(
        [stored({"world": w, "algorithm": a}, t, rep) for w in ("One50m", "Two50m")
         for a, m in (("rw", 500.0), ("n0q1", 300.0), ("n100q1", 450.0), ("n100q40", 320.0))
         for rep, t in enumerate(times(m))])
    combos = ["A1m1d-R1m1d", "A4m100d-R1m10d", "A2m10d-R1m1d", "A8m1d-R4m50d"]
    out["gains"] = registry.get("gains").table(
        [stored({"world": w, "algorithm": c, "gains": g}, t, rep) for w in ("One50m", "Two50m") for c in ("n0q1", "n100q40")
         for i, g in enumerate(combos) for rep, t in enumerate(times(500.0 - 60.0 * i))])
    sc = []
    for n in (1, 4, 9):
        for rep, t in enumerate(times(3000.0 / n ** 0.8)):
            sc.append(stored({"world": "One50m", "algorithm": "rw", "n_robots": n}, t, rep,
                             result={"pick_times": [t * (k + 1) / 180 for k in range(180)] + [None] * 20}))
    out["scalability"] = registry.get("scalability").table(sc)
    vf = []
    for a in ("rw", "n100q40"):
        for rate in (40.0, 1.0):
            for s2s, u2s in ((1.0, 1.0), (0.5, 0.5), (0.9, 0.1)):
                for rep, t in enumerate(times(400.0 / (0.2 + s2s * u2s))):
                    vf.append(stored({"world": "One50m", "algorithm": a, "rate_hz": rate, "p_s2s": s2s, "p_u2s": u2s},
                                     t, rep))
    out["vision-foraging"] = registry.get("vision-foraging").table(vf)
    v1 = [stored({"rate_hz": rate, "p_s2s": s2s, "p_u2s": u2s}, 0.0, rep,
                 result={"rate_hz": rate, "p_s2s": s2s, "p_u2s": u2s, "p_s": u2s / (u2s + 1 - s2s),
                         "forward_share": float(f), "seen_share": 0.5, "tumbles": 3})
          for rate in (40.0, 1.0) for s2s, u2s in ((0.5, 0.5), (0.9, 0.2)) for rep, f in enumerate(rng.uniform(0.3, 0.9, 2))]
    out["vision-1d"] = registry.get("vision-1d").table(v1)
    return out


def _close(a, b):
    return np.allclose(np.asarray(a, dtype=float), np.nan_to_num(np.asarray(b, dtype=float), nan=0.0), equal_nan=True)


# --------------------------------------------------------------------------- what each figure shows
def check_foraging(fig, tab):
    ax = fig.axes[0]
    rows = tab.part("per_world").rows
    worlds = list(dict.fromkeys(r["world"] for r in rows))
    bars = [c for c in ax.containers if isinstance(c, BarContainer)]
    assert [b.get_label() for b in bars] == [display_name(a) for a in dict.fromkeys(r["algorithm"] for r in rows)]
    for b in bars:
        want = [next((r["normalised"] for r in rows if r["world"] == w and display_name(r["algorithm"]) == b.get_label()),
                     math.nan) for w in worlds]
        assert _close([p.get_height() for p in b.patches], want)


def check_queue(fig, tab):
    (bars,) = [c for c in fig.axes[0].containers if isinstance(c, BarContainer)]
    assert _close([p.get_height() for p in bars.patches], tab.part("summary").column("mean_normalised"))


def check_gains(fig, tab):
    rankings = [p for p in tab.parts if p.name.startswith("ranking_")]
    axes = [a for a in fig.axes if a.get_visible()]
    assert len(axes) == len(rankings)
    for ax, part in zip(axes, rankings):
        (bars,) = [c for c in ax.containers if isinstance(c, BarContainer)]
        assert _close([p.get_height() for p in bars.patches], part.column("mean_normalised")[:10])
        assert [t.get_text().split("\n")[0] for t in ax.get_xticklabels()] == part.column("gains")[:10]


def check_robustness(fig, tab):
    runs = tab.part("runs").rows
    medians = {line.get_gid(): line for ax in fig.axes for line in ax.lines if (line.get_gid() or "").startswith("median:")}
    groups = {(r["algorithm"], r["world"]) for r in runs}
    assert len(medians) == len(groups)
    for a, w in groups:
        values = [r["normalised_time"] for r in runs if r["algorithm"] == a and r["world"] == w]
        assert np.allclose(medians[f"median:{a}:{w}"].get_ydata(), np.median(values))


def check_scalability(fig, tab):
    rows = tab.part("efficiency").rows
    seen = 0
    for ax in fig.axes:
        world = ax.get_title().split(": ", 1)[-1]
        for c in ax.containers:
            if isinstance(c, ErrorbarContainer):
                sel = [r for r in rows if r["world"] == world and display_name(r["algorithm"]) == c.get_label()]
                line = c.lines[0]
                assert _close(line.get_xdata(), [r["n_robots"] for r in sel])
                assert _close(line.get_ydata(), [r["E_r"] for r in sel])
                seen += 1
    assert seen == len({(r["world"], r["algorithm"]) for r in rows})


def check_vision_foraging(fig, tab):
    rows = tab.part("per_point").rows
    seen = 0
    for ax in fig.axes:
        title = ax.get_title()
        if not title:
            continue
        world, rate = title.split(", vision ")
        rate = float(rate.removesuffix(" Hz"))
        for line in ax.lines:
            if line.get_label().startswith("_"):
                continue
            sel = sorted((r for r in rows if r["world"] == world and r["rate_hz"] == rate
                          and display_name(r["algorithm"]) == line.get_label()),
                         key=lambda r: (r["p_s"], r["p_s2s"], r["p_u2s"]))
            assert _close(line.get_xdata(), [r["p_s"] for r in sel])
            assert _close(line.get_ydata(), [r["normalised"] for r in sel])
            seen += 1
    assert seen == len({(r["world"], r["rate_hz"], r["algorithm"]) for r in rows})


def check_vision_1d(fig, tab):
    runs = tab.part("runs").rows
    ax = fig.axes[0]
    offsets = np.concatenate([c.get_offsets() for c in ax.collections if isinstance(c, PathCollection)])
    want = np.array([(r["p_s"], r["forward_share"]) for r in runs])
    assert sorted(map(tuple, np.round(offsets, 12))) == sorted(map(tuple, np.round(want, 12)))


CHECKS = {"foraging": check_foraging, "queue": check_queue, "gains": check_gains, "robustness": check_robustness,
          "scalability": check_scalability, "vision-foraging": check_vision_foraging, "vision-1d": check_vision_1d}


def test_every_experiment_has_a_figure_check():
    assert set(CHECKS) == set(registry.names()) == set(REAL)


def _valid_image(path):
    data = path.read_bytes()
    if path.suffix == ".png":
        with Image.open(path) as im:
            im.verify()
            assert im.format == "PNG" and im.size[0] > 100 and im.size[1] > 100
    elif path.suffix == ".pdf":
        assert data.startswith(b"%PDF-") and b"%%EOF" in data[-64:]
    else:
        assert ET.fromstring(data).tag.endswith("svg")


@pytest.mark.parametrize("name", sorted(CHECKS))
def test_figure_from_a_real_ledger(real_tables, name, tmp_path):
    tab = real_tables[name]
    e = registry.get(name)
    fig = e.plot(tab)
    CHECKS[name](fig, tab)
    suffix = {"foraging": ".pdf", "gains": ".svg"}.get(name, ".png")
    _valid_image(save_figure(fig, tmp_path / f"fig{suffix}"))


@pytest.mark.parametrize("name", sorted(CHECKS))
def test_figure_from_a_hand_made_ledger(name, tmp_path):
    tab = hand_tables()[name]
    fig = registry.get(name).plot(tab)
    CHECKS[name](fig, tab)
    _valid_image(save_figure(fig, tmp_path / "fig.png"))


def test_plot_draws_into_a_given_axes():
    from matplotlib.figure import Figure

    tab = hand_tables()["foraging"]
    fig = Figure()
    ax = fig.subplots()
    assert registry.get("foraging").plot(tab, ax=ax) is fig
    check_foraging(fig, tab)


def test_values_that_censoring_makes_bounds_are_hatched_with_a_legend_note():
    from swarmforage.experiments.figures import CENSORED_NOTE

    runs = [stored({"world": w, "algorithm": a}, t, rep, censored=(a == "rw" and w == "One100m" and rep == 0))
            for w in ("One50m", "One100m") for a, t in (("rw", 900.0), ("n0q1", 300.0)) for rep in range(3)]
    fig = registry.get("foraging").plot(registry.get("foraging").table(runs))
    axis = fig.axes[0]
    hatched = [(c.get_label(), i) for c in axis.containers if isinstance(c, BarContainer)
               for i, bar in enumerate(c.patches) if bar.get_hatch()]
    # One100m's reference (RW) is censored: both of its bars are bounds (RW >= itself: '?'; N0-Q1 '<=')
    assert sorted(hatched) == [("N0-Q1", 1), ("RW", 1)]
    assert CENSORED_NOTE in [t.get_text() for t in axis.get_legend().get_texts()]


def test_a_plain_figure_has_no_censored_note():
    from swarmforage.experiments.figures import CENSORED_NOTE

    fig = registry.get("foraging").plot(hand_tables()["foraging"])
    assert CENSORED_NOTE not in [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
