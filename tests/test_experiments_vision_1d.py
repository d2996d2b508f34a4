"""The 1-D signal-consistency experiment (SPEC §8 vision-1d): kernel vs reference, and its physics."""

from __future__ import annotations

import pytest

from swarmforage.config import ConfigError
from swarmforage.experiments.vision_1d import (GRID, RATES_HZ, RULES, cell_seed, plot, reference_1d, run_grid,
                                               simulate_1d, table)


@pytest.mark.parametrize("rule", RULES)
@pytest.mark.parametrize("p_s2s, p_u2s, rate, base", [
    (1.0, 1.0, 40, 0.0025),
    (0.5, 0.5, 40, 0.2),  # a high P_b makes tumbles frequent, so every gain branch is taken
    (0.9, 0.1, 4, 0.2),
    (0.2, 0.7, 1, 0.3),
    (0.001, 0.001, 40, 0.05),
    (0.0, 1.0, 40, 0.5),  # switches every step
])
def test_compiled_kernel_equals_plain_reference(rule, p_s2s, p_u2s, rate, base):
    kwargs = dict(seconds=30.0, seed=17, base_tumble=base, rule=rule)  # 1,200 steps
    fast = simulate_1d(p_s2s, p_u2s, rate, **kwargs)
    slow = reference_1d(p_s2s, p_u2s, rate, **kwargs)
    assert fast == slow
    assert fast["steps"] == 1200


def test_the_two_rules_differ_only_through_the_silent_type():
    # With perfect vision the source never falls silent, so the rules cannot differ.
    assert simulate_1d(1, 1, 40, 200, 3, rule="paper")["forward_share"] == simulate_1d(1, 1, 40, 200, 3, rule="original")["forward_share"]
    a = simulate_1d(0.5, 0.5, 40, 200, 3, rule="paper", base_tumble=0.2)
    b = simulate_1d(0.5, 0.5, 40, 200, 3, rule="original", base_tumble=0.2)
    assert a["switches"] == b["switches"] and a["tumbles"] != b["tumbles"]


def test_perfect_vision_keeps_the_listener_moving_forward():
    # Always attraction: forward, the level rises (G_a = 1/a_d, P_t = 2.5e-5, runs of
    # 40,000 steps on average); backward it falls (G_a = a_m, P_t = 0.01, runs of 100
    # steps): expected share 40,000/40,100 = 0.9975. A share below 0.9 needs 20,000
    # backward steps in 200,000, i.e. 200 mean backward runs where about 5 occur.
    for rate in RATES_HZ:
        r = simulate_1d(1.0, 1.0, rate, seed=1)
        assert r["seen_share"] == 1.0 and r["switches"] == 0
        assert r["forward_share"] >= 0.9


def test_pure_repulsion_gives_the_renewal_share():
    # Never seen (P_u2s = 0): forward the repulsion level rises (G_r = r_m = 1,
    # P_t = 0.0025, mean run 400 steps), backward it falls (G_r = 1/r_d, 0.00025, 4,000):
    # share 400/4,400 = 1/11. Over 50,000 s the share's std over seeds is 0.005 (measured,
    # 10 seeds); 4 of those = 0.02.
    r = simulate_1d(0.5, 0.0, 40, seconds=50_000, seed=2)
    assert r["seen_share"] == 0.0
    assert abs(r["forward_share"] - 1 / 11) <= 0.02


def test_forward_share_rises_with_p_s_at_1_hz():
    # Cells with stationary P_s = 0.001, 0.17, 0.5, 0.8, 1. Their shares over 5,000 s are
    # 0.10, 0.42, 0.78, 0.92, 0.997 with std over seeds 0.016, 0.029, 0.017, 0.013, 0.002
    # (20 seeds each, measured); neighbouring means differ by >= 6 combined stds.
    cells = [(0.001, 0.001), (0.5, 0.1), (0.5, 0.5), (0.9, 0.4), (1.0, 1.0)]
    rows = [simulate_1d(s2s, u2s, 1, seed=cell_seed(7, s2s, u2s, 1)) for s2s, u2s in cells]
    ps = [r["p_s"] for r in rows]
    shares = [r["forward_share"] for r in rows]
    assert ps == sorted(ps) and ps[0] < 0.01 and ps[-1] == 1.0
    assert all(a < b for a, b in zip(shares, shares[1:])), shares
    # the source broadcast attraction about P_s of the time
    for r in rows[1:4]:
        assert abs(r["seen_share"] - r["p_s"]) < 0.05


def test_same_seed_same_result_and_cells_get_their_own_seeds():
    assert simulate_1d(0.7, 0.3, 4, 100, 9) == simulate_1d(0.7, 0.3, 4, 100, 9)
    assert simulate_1d(0.7, 0.3, 4, 100, 9) != simulate_1d(0.7, 0.3, 4, 100, 10)
    rows = run_grid(grid=(0.1, 0.9), rates=(40, 1), seconds=10.0, seed=4)
    assert len(rows) == 8
    assert len({r["seed"] for r in rows}) == 8
    assert rows[0]["seed"] == cell_seed(4, 0.1, 0.1, 40)
    assert rows == run_grid(grid=(0.1, 0.9), rates=(40, 1), seconds=10.0, seed=4)
    assert len(GRID) == 14 and RATES_HZ == (40, 4, 1)


def test_table_and_plot(tmp_path):
    rows = run_grid(grid=(0.1, 0.5, 1.0), seconds=50.0, seed=0)
    text = table(rows)
    assert text.splitlines()[0].split() == ["rate_Hz", "P_s2s", "P_u2s", "P_s", "seen", "forward", "tumbles"]
    assert len(text.splitlines()) == 2 + len(rows)
    out = plot(rows, tmp_path / "fig9.png")
    assert out.stat().st_size > 10_000
    from matplotlib.figure import Figure

    ax = Figure().subplots()
    assert plot(rows, ax) is ax
    assert len(ax.collections) == 3  # one scatter per rate
    assert {t.get_text() for t in ax.get_legend().get_texts()} == {"1 Hz", "4 Hz", "40 Hz"}
    axes = Figure().subplots(1, 3)
    plot(rows, list(axes))
    assert sum(len(c.get_offsets()) for c in axes[0].collections) == len(rows)
    assert [len(a.collections[0].get_offsets()) for a in axes[1:]] == [9, 9]  # the 40 Hz points


@pytest.mark.parametrize("kwargs", [
    {"rate_hz": 3}, {"rate_hz": 0}, {"p_s2s": 1.5}, {"seconds": 0}, {"seed": -1}, {"rule": "gazebo"},
    {"gains": "A4m100d"},
])
def test_bad_inputs_are_config_errors(kwargs):
    args = {"p_s2s": 0.5, "p_u2s": 0.5, "rate_hz": 40, "seconds": 1.0, "seed": 0}
    args.update(kwargs)
    with pytest.raises(ConfigError):
        simulate_1d(**args)
