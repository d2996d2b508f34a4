"""Every table's normalisation follows SPEC §8, checked on hand-made ledgers with hand-computed values."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from .experiments_fakes import stored
from swarmforage.config import ConfigError
from swarmforage.experiments import registry
from swarmforage.experiments.stats import mean_ci, rank_average, summarise_times
from swarmforage.experiments.tables import select_runs

T_975_2 = 4.302652729749462  # Student t quantile 0.975 with 2 degrees of freedom (scipy.stats.t.ppf)
T_975_1 = 12.706204736174694  # ... with 1 degree of freedom


def rows_by(table, part, *keys):
    return {tuple(r[k] for k in keys): r for r in table.part(part).rows}


def test_t_interval_golden_values():
    # mean 2, s = 1, half width = t_{0.975,2} * 1 / sqrt(3)
    ci = mean_ci([1.0, 2.0, 3.0])
    assert ci.mean == 2.0
    assert ci.low == pytest.approx(2.0 - T_975_2 / math.sqrt(3), rel=1e-12)
    assert ci.high == pytest.approx(2.0 + T_975_2 / math.sqrt(3), rel=1e-12)
    one = mean_ci([5.0])
    assert one.mean == 5.0 and math.isnan(one.low) and math.isnan(one.high)


def test_censored_runs_enter_at_their_limit_and_are_counted():
    s = summarise_times([100.0, 400.0], [False, True])  # the second run hit its 400 s limit
    assert (s.runs, s.censored, s.mean, s.lower_bound) == (2, 1, 250.0, True)


def test_rank_ties_share_the_mean_rank():
    assert list(rank_average([3.0, 1.0, 3.0])) == [2.5, 1.0, 2.5]
    assert list(rank_average([2.0, float("nan"), 1.0])) == [2.0, 3.0, 1.0]


def foraging_ledger():
    runs = []
    for rep, t in enumerate([100.0, 120.0, 110.0]):
        runs.append(stored({"world": "One50m", "algorithm": "rw"}, t, rep))
    for rep, t in enumerate([50.0, 60.0, 70.0]):
        runs.append(stored({"world": "One50m", "algorithm": "n0q1"}, t, rep))
    runs.append(stored({"world": "Two50m", "algorithm": "rw"}, 300.0, 0))
    runs.append(stored({"world": "Two50m", "algorithm": "rw"}, 400.0, 1, censored=True))
    for rep in range(2):
        runs.append(stored({"world": "Two50m", "algorithm": "n100q40"}, 175.0, rep))
    return runs


def test_foraging_is_normalised_by_rw_in_the_same_world():
    tab = registry.get("foraging").table(foraging_ledger())
    rows = rows_by(tab, "per_world", "world", "algorithm")
    assert [k for k in rows] == [("One50m", "rw"), ("One50m", "n0q1"), ("Two50m", "rw"), ("Two50m", "n100q40")]
    r = rows[("One50m", "n0q1")]
    half = T_975_2 * 10.0 / math.sqrt(3)  # s = 10 for 50, 60, 70
    assert (r["runs"], r["censored"], r["mean_t90"]) == (3, 0, 60.0)
    assert r["normalised"] == pytest.approx(60.0 / 110.0)
    assert r["norm_ci_low"] == pytest.approx((60.0 - half) / 110.0)
    assert r["norm_ci_high"] == pytest.approx((60.0 + half) / 110.0)
    assert rows[("One50m", "rw")]["normalised"] == 1.0
    rw2 = rows[("Two50m", "rw")]
    assert (rw2["censored"], rw2["mean_t90"]) == (1, 350.0)  # the censored run counted at its 400 s limit
    assert rows[("Two50m", "n100q40")]["normalised"] == pytest.approx(0.5)
    text = tab.to_text()
    assert ">=350" in text and "N100-Q40" in text


def test_queue_summary_is_the_mean_over_worlds():
    runs = [stored({"world": w, "algorithm": a}, t, rep)
            for w, rw, q in (("One50m", 100.0, 80.0), ("Four50m", 200.0, 100.0))
            for a, t in (("rw", rw), ("n100q40", q)) for rep in range(2)]
    tab = registry.get("queue").table(runs)
    summary = rows_by(tab, "summary", "algorithm")
    assert summary[("n100q40",)]["mean_normalised"] == pytest.approx((0.8 + 0.5) / 2)
    assert summary[("n100q40",)]["min_normalised"] == pytest.approx(0.5)
    assert summary[("rw",)]["mean_normalised"] == 1.0


def test_gains_rank_per_world_sum_ranks_lowest_wins():
    means = {  # world -> gains -> mean t_90
        "One50m": {"A1m1d-R1m1d": 100.0, "A4m100d-R1m10d": 50.0, "A2m1d-R1m1d": 80.0},
        "Two50m": {"A1m1d-R1m1d": 100.0, "A4m100d-R1m10d": 90.0, "A2m1d-R1m1d": 70.0},
    }
    runs = [stored({"world": w, "algorithm": "n0q1", "gains": g}, t, rep)
            for w, gs in means.items() for g, t in gs.items() for rep in range(2)]
    tab = registry.get("gains").table(runs)
    per_world = rows_by(tab, "per_world", "world", "gains")
    assert per_world[("One50m", "A4m100d-R1m10d")]["rank"] == 1.0
    assert per_world[("One50m", "A1m1d-R1m1d")]["rank"] == 3.0
    assert per_world[("Two50m", "A2m1d-R1m1d")]["rank"] == 1.0
    assert per_world[("Two50m", "A4m100d-R1m10d")]["normalised"] == pytest.approx(0.9)
    ranking = tab.part("ranking_n0q1").rows
    # scores: A4 = 1 + 2 = 3, A2 = 2 + 1 = 3, RW = 3 + 3 = 6; the tie goes to the lower mean normalised
    # t_90: A4 (0.5 + 0.9)/2 = 0.70 < A2 (0.8 + 0.7)/2 = 0.75
    assert [(r["rank"], r["gains"], r["score"]) for r in ranking] == [
        (1, "A4m100d-R1m10d", 3.0), (2, "A2m1d-R1m1d", 3.0), (3, "A1m1d-R1m1d", 6.0)]
    assert ranking[0]["mean_normalised"] == pytest.approx(0.7)
    assert ranking[0]["worlds"] == 2


def test_robustness_normalises_by_each_algorithms_best_world():
    means = {"rw": {"One50m": 100.0, "Two50m": 150.0, "Four50m": 300.0}, "n0q1": {"One50m": 80.0, "Two50m": 40.0}}
    runs = [stored({"world": w, "algorithm": a}, t + d, rep)
            for a, ws in means.items() for w, t in ws.items() for rep, d in enumerate((-10.0, 10.0))]
    tab = registry.get("robustness").table(runs)
    rows = rows_by(tab, "per_world", "algorithm", "world")
    assert rows[("rw", "Two50m")]["normalised"] == pytest.approx(1.5)
    assert rows[("rw", "Four50m")]["normalised"] == pytest.approx(3.0)
    assert rows[("n0q1", "Two50m")]["normalised"] == 1.0
    assert rows[("n0q1", "One50m")]["normalised"] == pytest.approx(2.0)
    var = rows_by(tab, "variability", "algorithm")
    assert (var[("rw",)]["best_world"], var[("rw",)]["worst_world"]) == ("One50m", "Four50m")
    assert var[("rw",)]["variability"] == pytest.approx(3.0)
    assert var[("n0q1",)]["variability"] == pytest.approx(2.0)
    per_run = [r for r in tab.part("runs").rows if r["algorithm"] == "rw" and r["world"] == "Four50m"]
    assert [r["normalised_time"] for r in per_run] == pytest.approx([2.9, 3.1])  # (300 -/+ 10) / 100


def _picks(t_tp: float, picked: int = 200) -> dict:
    """A result whose 180th pick is at t_tp (picks evenly before it, the rest after)."""
    times = [t_tp * (k + 1) / 180 for k in range(min(picked, 180))] + [t_tp + k + 1 for k in range(max(0, picked - 180))]
    return {"pick_times": times + [None] * (200 - len(times))}


def test_scalability_efficiency_and_relative_efficiency():
    runs = []
    for rep, t in enumerate([900.0, 1100.0]):
        runs.append(stored({"world": "One50m", "algorithm": "rw", "n_robots": 1}, t, rep, result=_picks(t)))
    for rep in range(2):
        runs.append(stored({"world": "One50m", "algorithm": "rw", "n_robots": 4}, 300.0, rep, result=_picks(300.0)))
    # n = 9: one run reached only 100 picks by its 500 s limit and enters at 500 s
    runs.append(stored({"world": "One50m", "algorithm": "rw", "n_robots": 9}, 100.0, 0, result=_picks(100.0)))
    runs.append(stored({"world": "One50m", "algorithm": "rw", "n_robots": 9}, 500.0, 1, censored=True,
                       result=_picks(600.0, picked=100)))
    tab = registry.get("scalability").table(runs)
    rows = rows_by(tab, "efficiency", "n_robots")
    e1 = 180 / (1 * 1000.0)
    assert rows[(1,)]["E_n"] == pytest.approx(e1)
    assert rows[(1,)]["E_r"] == pytest.approx(1.0)
    assert rows[(4,)]["E_n"] == pytest.approx(180 / (4 * 300.0))
    assert rows[(4,)]["E_r"] == pytest.approx((180 / 1200.0) / e1)  # = 0.8333...
    # delta method on the log scale: n = 4 has identical runs (se 0); E_1's runs 900, 1100 s give
    # se = sd/sqrt(2) = 100 s on a mean of 1000 s, so se(ln E_r) = 0.1 and the bounds are E_r exp(-/+ z 0.1)
    assert rows[(4,)]["E_r_low"] == pytest.approx(rows[(4,)]["E_r"] * math.exp(-1.959964 * 0.1), rel=1e-5)
    assert rows[(4,)]["E_r_bound"] is None and rows[(9,)]["E_r_bound"] == "<="  # censored n = 9: E_r an upper bound
    assert (rows[(9,)]["censored"], rows[(9,)]["mean_t_tp"]) == (1, 300.0)  # (100 + 500) / 2
    assert rows[(9,)]["E_r"] == pytest.approx((180 / (9 * 300.0)) / e1)
    # CI of E_n from the CI of the mean t_tp through t -> tp/(n t): bounds swap
    half = T_975_1 * math.sqrt(2 * 200.0**2) / math.sqrt(2)  # n = 9: values 100, 500 -> s = 282.8
    assert rows[(9,)]["E_n_low"] == pytest.approx(180 / (9 * (300.0 + half)))
    # E_r: se(ln) from both means, n = 9 (se 200 s on 300 s) and n = 1 (100 s on 1000 s)
    rel = math.hypot(200.0 / 300.0, 100.0 / 1000.0)
    assert rows[(9,)]["E_r_low"] == pytest.approx(rows[(9,)]["E_r"] * math.exp(-1.959964 * rel), rel=1e-5)


def test_scalability_read_at_a_fixed_time_limit_censors_the_later_picks():
    """``limit``: a tp-th pick after it is censored at it (the single robot's 1100 s run enters at 1000 s)."""
    runs = [stored({"world": "One50m", "algorithm": "rw", "n_robots": 1}, t, rep, result=_picks(t))
            for rep, t in enumerate([900.0, 1100.0])]
    runs += [stored({"world": "One50m", "algorithm": "rw", "n_robots": 4}, 300.0, rep, result=_picks(300.0))
             for rep in range(2)]
    scal = registry.get("scalability")
    free = rows_by(scal.table(runs), "efficiency", "n_robots")
    cut = rows_by(scal.table(runs, limit=1000.0), "efficiency", "n_robots")
    assert (free[(1,)]["censored"], free[(1,)]["mean_t_tp"]) == (0, 1000.0)
    assert (cut[(1,)]["censored"], cut[(1,)]["mean_t_tp"]) == (1, 950.0)
    assert cut[(4,)]["E_r"] == pytest.approx(950.0 / (4 * 300.0)) and cut[(4,)]["E_r_bound"] == ">="
    assert free[(4,)]["E_r"] == pytest.approx(1000.0 / (4 * 300.0)) and free[(4,)]["E_r_bound"] is None
    assert rows_by(scal.table(runs, limit=5000.0), "efficiency", "n_robots") == free


def test_vision_foraging_is_normalised_by_rw_perfect_vision_at_40_hz():
    def lab(a, rate, s2s, u2s):
        return {"world": "One50m", "algorithm": a, "rate_hz": rate, "p_s2s": s2s, "p_u2s": u2s}

    runs = [stored(lab("rw", 40.0, 1.0, 1.0), 100.0, r) for r in range(2)]
    runs += [stored(lab("rw", 1.0, 1.0, 1.0), 120.0, r) for r in range(2)]
    runs += [stored(lab("n0q1", 4.0, 0.5, 0.5), 150.0, r) for r in range(2)]
    tab = registry.get("vision-foraging").table(runs)
    rows = rows_by(tab, "per_point", "algorithm", "rate_hz", "p_s2s")
    assert rows[("rw", 1.0, 1.0)]["normalised"] == pytest.approx(1.2)  # not 1: the reference is 40 Hz
    r = rows[("n0q1", 4.0, 0.5)]
    assert r["normalised"] == pytest.approx(1.5)
    assert r["p_s"] == pytest.approx(0.5 / (0.5 + 1 - 0.5))


def test_vision_1d_table_averages_forward_share():
    def res(f):
        return {"forward_share": f, "seen_share": 0.5, "p_s": 0.5, "p_s2s": 0.5, "p_u2s": 0.5, "rate_hz": 4.0}

    runs = [stored({"rate_hz": 4.0, "p_s2s": 0.5, "p_u2s": 0.5}, 0.0, rep, result=res(f))
            for rep, f in enumerate([0.4, 0.5, 0.6])]
    tab = registry.get("vision-1d").table(runs)
    (row,) = tab.part("per_point").rows
    assert row["forward_share"] == pytest.approx(0.5)
    assert row["ci_high"] == pytest.approx(0.5 + T_975_2 * 0.1 / math.sqrt(3))
    assert len(tab.part("runs").rows) == 3


def test_a_label_with_two_configurations_is_refused():
    a = stored({"world": "One50m", "algorithm": "rw"}, 100.0, 0)
    b = dataclasses.replace(stored({"world": "One50m", "algorithm": "rw"}, 90.0, 1), config_key="other")
    with pytest.raises(ConfigError, match="several configurations"):
        registry.get("foraging").table([a, b])


def test_table_json_has_every_part():
    tab = registry.get("foraging").table(foraging_ledger())
    d = tab.to_dict()
    assert set(d["parts"]) == {"per_world"}
    assert len(d["parts"]["per_world"]["rows"]) == 4
    assert d["notes"]


def test_a_finished_run_stored_without_t_90_is_timed_from_its_picks(tmp_path):
    """stop_fraction 0.5 of 4 targets: the run ends at the 2nd pick; stored as t_90 = None, censored = False."""
    from swarmforage.store import NewRun, open_store

    e = registry.get("foraging")
    rows = []
    for rep, picks in enumerate(([5.0, None, 2.0, 9.0], [1.0, 3.0, None, None])):
        result = {"censored": False, "config": {"run": {"stop_fraction": 0.5}}, "pick_times": picks, "t_90": None}
        rows.append(NewRun(f"k{rep}", "foraging", json.dumps({"world": "One50m", "algorithm": "rw"}), rep, "ck", "{}",
                           rep, None, 9.0, False, json.dumps(result, sort_keys=True), "test"))
    with open_store(tmp_path / "s.sqlite") as st:
        st.add(rows)
        runs = select_runs(e, st, None)
    assert sorted(r.t_90 for r in runs) == [3.0, 5.0]  # the 2nd pick of each
    row = e.table(runs).part("per_world").rows[0]
    assert (row["runs"], row["censored"], row["mean_t90"]) == (2, 0, 4.0)


def test_ledger_runs_reads_one_profiles_full_size_grid_without_writing(tmp_path):
    """A run of the full-size paper grid is returned, one of the original profile's grid is not, and the ledger
    file is not modified (it is opened read-only, beside a study that may still write)."""
    from swarmforage.experiments.base import GridOptions
    from swarmforage.experiments.tables import ledger_runs
    from swarmforage.store import NewRun, open_store

    e = registry.get("foraging")
    keys = {p: sorted(e.config_keys(e.resolve(GridOptions(profile=p))))[0] for p in ("paper", "original")}
    assert keys["paper"] != keys["original"]
    rows = [NewRun(f"k{i}", "foraging", json.dumps({"world": "One50m", "algorithm": "rw", "profile": p}), 0, key, "{}",
                   i, 10.0 + i, 10.0 + i, False, json.dumps({"t_90": 10.0 + i}), "test")
            for i, (p, key) in enumerate(keys.items())]
    path = tmp_path / "s.sqlite"
    with open_store(path) as st:
        st.add(rows)
    before = path.read_bytes()
    experiment, runs = ledger_runs("foraging", str(path), "paper")
    assert experiment is e and [r.config_key for r in runs] == [keys["paper"]]
    assert path.read_bytes() == before
