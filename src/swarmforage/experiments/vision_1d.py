"""Signal consistency in 1-D: a listener following one source whose signal flips with its vision (SPEC §8 ``vision-1d``).

One source and one listener on a line. The source *should* call the listener (attraction)
but its vision chain (SPEC §3: ``P_s2s``, ``P_u2s``) decides what it broadcasts: while
"seen" it broadcasts attraction, while "unseen" repulsion. The chain is redrawn every
``40 / rate_hz`` steps of ``dt = 0.025 s`` (40, 4 or 1 Hz); the first draw, at step 0, is
"seen" with probability ``P_u2s``.

The listener moves toward the source (direction ``+1``, "forward") or away (``−1``). It
senses a level that rises by 1 per step while it moves toward the source and falls by 1
while it moves away, reset to 0 when the broadcast type changes; the type not broadcast
reads 0. With the filter N0-Q1 (no noise, queue 1), ``ΔI_k(t) = I_k(t) − I_k(t−1)`` and the
RepAtt rule (SPEC §5, Algorithm 1) gives the tumble probability per step

    G_r = r_m if ΔI_r > 0,  1/r_d if ΔI_r < 0,  else 1
    G_a = 1/a_d if ΔI_a > 0,  a_m if ΔI_a < 0,  else 1
    P_t = min(1, P_b · G_r · G_a),   P_b = 0.0025,  gains A4m100d-R1m10d,

and a tumble reverses the direction. Output: the share of steps moving forward over
5,000 s (200,000 steps), per ``(P_s2s, P_u2s, rate)``.

``rule`` settles the one point where the spec and the authors' code differ:

``"paper"`` (default)
    SPEC §5: "a signal type that no robot broadcasts leaves its gain 1" — only the type
    being broadcast sets a gain.
``"original"``
    the authors' 1-D plugin (``swarm_sim`` branch ``chemtxs_mechs``): both types go through
    the filter, so at a switch the type that fell silent drops from its level to 0 and sets
    its gain for that one step.

The kernel :func:`_run_1d` is compiled with numba; :func:`reference_1d` is the same model
written plainly, step by step, for the tests. Every draw is counter-based
(:mod:`swarmforage.engine.rng`): the draws of step ``t`` depend only on ``(seed, t)``.
"""

from __future__ import annotations

import hashlib
import math
import numbers
from pathlib import Path
from typing import Any, NamedTuple, Sequence

import numpy as np
from numba import njit

from ..config import ConfigError, parse_gains
from ..engine import rng
from ..models.vision import stationary_p_s
from ..models.vision_table import GRID

__all__ = ["GRID", "RATES_HZ", "STEP_S", "GAINS", "BASE_TUMBLE", "RULES", "simulate_1d", "reference_1d",
           "cell_seed", "run_grid", "table", "plot"]

#: Vision update rates of the study, Hz.
RATES_HZ = (40, 4, 1)
#: Time step, s (40 steps per second).
STEP_S = 0.025
#: The listener's gains (the study's best, SPEC §5).
GAINS = "A4m100d-R1m10d"
#: Base tumble probability per step.
BASE_TUMBLE = 0.0025
#: How the silent signal type is treated (module docstring).
RULES = ("paper", "original")


class _Params(NamedTuple):
    """Flat, validated inputs of the kernel."""

    p_s2s: float
    p_u2s: float
    stride: int  # steps between vision updates
    steps: int
    p_b: float
    a_m: float
    a_d: float
    r_m: float
    r_d: float
    silent_gain_one: bool
    seed: int


def _params(p_s2s: float, p_u2s: float, rate_hz: float, seconds: float, seed: int, gains, base_tumble: float,
            rule) -> _Params:
    for name, v in (("p_s2s", p_s2s), ("p_u2s", p_u2s), ("base_tumble", base_tumble)):
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not (0.0 <= v <= 1.0):
            raise ConfigError(name, v, "must be a probability in [0, 1]")
    if isinstance(rate_hz, bool) or not isinstance(rate_hz, numbers.Real) or not rate_hz > 0:
        raise ConfigError("rate_hz", rate_hz, "must be a rate > 0 Hz that divides 40 Hz")
    ratio = (1.0 / STEP_S) / rate_hz
    stride = round(ratio)
    if stride < 1 or abs(ratio - stride) > 1e-9:
        raise ConfigError("rate_hz", rate_hz, "must divide the 40 Hz step rate (e.g. 40, 4 or 1)")
    if isinstance(seconds, bool) or not isinstance(seconds, numbers.Real) or not (math.isfinite(seconds) and seconds > 0):
        raise ConfigError("seconds", seconds, "must be > 0 (simulated seconds)")
    steps = round(seconds / STEP_S)
    if steps < 1:
        raise ConfigError("seconds", seconds, f"must cover at least one step of {STEP_S} s")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or not 0 <= seed < 2**63:
        raise ConfigError("seed", seed, "must be an integer in [0, 2**63)")
    if rule not in RULES:
        raise ConfigError("rule", rule, "must be one of " + ", ".join(RULES))
    a_m, a_d, r_m, r_d = parse_gains(gains)
    return _Params(float(p_s2s), float(p_u2s), int(stride), int(steps), float(base_tumble),
                   a_m, a_d, r_m, r_d, rule == "paper", int(seed))


@njit(cache=True)
def _run_1d(p):
    """Compiled kernel; returns ``(forward_steps, seen_steps, tumbles, switches)``."""
    direction = 1
    seen = False
    level = 0
    prev_a = 0
    prev_r = 0
    forward = 0
    seen_steps = 0
    tumbles = 0
    switches = 0
    for t in range(p.steps):
        key = rng.robot_key(rng.step_key(p.seed, t), 0)
        if t % p.stride == 0:
            prob = p.p_s2s if seen else p.p_u2s
            now = rng.uniform(key, rng.VISION, 0) < prob
            if now != seen:
                level = 0
                if t > 0:
                    switches += 1
            seen = now
        level += direction
        cur_a = level if seen else 0
        cur_r = 0 if seen else level
        d_a = cur_a - prev_a
        d_r = cur_r - prev_r
        prev_a = cur_a
        prev_r = cur_r
        g_a = 1.0
        if d_a > 0:
            g_a = 1.0 / p.a_d
        elif d_a < 0:
            g_a = p.a_m
        g_r = 1.0
        if d_r > 0:
            g_r = p.r_m
        elif d_r < 0:
            g_r = 1.0 / p.r_d
        if p.silent_gain_one:
            if seen:
                g_r = 1.0
            else:
                g_a = 1.0
        p_t = min(1.0, p.p_b * g_r * g_a)
        if direction > 0:
            forward += 1
        if seen:
            seen_steps += 1
        if rng.uniform(key, rng.TUMBLE, 0) < p_t:
            direction = -direction
            tumbles += 1
    return forward, seen_steps, tumbles, switches


def _reference_counts(p: _Params) -> tuple[int, int, int, int]:
    """The model of the module docstring, step by step in plain Python (slow)."""
    direction = +1  # +1 toward the source
    broadcast: str | None = None  # "attract" / "repel"; nothing before the first vision update
    level = 0
    sensed_prev = {"attract": 0, "repel": 0}
    counts = {"forward": 0, "seen": 0, "tumbles": 0, "switches": 0}
    for t in range(p.steps):
        # njit functions called from Python return Python ints; keys are uint64 again on the way in
        key = np.uint64(rng.robot_key(np.uint64(rng.step_key(p.seed, t)), 0))
        if t % p.stride == 0:  # vision update of the source
            was_seen = broadcast == "attract"
            is_seen = rng.uniform(key, rng.VISION, 0) < (p.p_s2s if was_seen else p.p_u2s)
            new = "attract" if is_seen else "repel"
            if broadcast is not None and new != broadcast:
                counts["switches"] += 1
            if new != broadcast:
                level = 0
            broadcast = new
        level += direction
        sensed = {"attract": 0, "repel": 0}
        assert broadcast is not None  # step 0 is a vision update
        sensed[broadcast] = level
        delta = {k: sensed[k] - sensed_prev[k] for k in sensed}
        sensed_prev = sensed
        gain_a = (1 / p.a_d) if delta["attract"] > 0 else p.a_m if delta["attract"] < 0 else 1.0
        gain_r = p.r_m if delta["repel"] > 0 else (1 / p.r_d) if delta["repel"] < 0 else 1.0
        if p.silent_gain_one:
            gain_a = gain_a if broadcast == "attract" else 1.0
            gain_r = gain_r if broadcast == "repel" else 1.0
        tumble_p = min(1.0, p.p_b * gain_r * gain_a)
        counts["forward"] += direction == +1
        counts["seen"] += broadcast == "attract"
        if rng.uniform(key, rng.TUMBLE, 0) < tumble_p:
            direction = -direction
            counts["tumbles"] += 1
    return counts["forward"], counts["seen"], counts["tumbles"], counts["switches"]


def _row(p: _Params, rate_hz, seconds, rule, counts) -> dict[str, Any]:
    forward, seen_steps, tumbles, switches = (int(c) for c in counts)
    return {
        "p_s2s": p.p_s2s,
        "p_u2s": p.p_u2s,
        "rate_hz": float(rate_hz),
        "seconds": float(seconds),
        "seed": p.seed,
        "rule": rule,
        "steps": p.steps,
        "p_s": stationary_p_s(p.p_s2s, p.p_u2s),
        "seen_share": seen_steps / p.steps,
        "forward_share": forward / p.steps,
        "tumbles": tumbles,
        "switches": switches,
    }


def simulate_1d(p_s2s: float, p_u2s: float, rate_hz: float, seconds: float = 5000.0, seed: int = 0, *,
                gains: str = GAINS, base_tumble: float = BASE_TUMBLE, rule: str = "paper") -> dict[str, Any]:
    """One run of the 1-D experiment (compiled).

    Parameters
    ----------
    p_s2s, p_u2s : the source's vision chain, per vision update.
    rate_hz : vision updates per second; must divide 40 (40, 4, 1 in the study).
    seconds : simulated time, s (``round(seconds / 0.025)`` steps).
    seed : integer in [0, 2**63); same inputs and seed ⇒ same result.
    gains, base_tumble, rule : the listener's gains ``A{a_m}m{a_d}d-R{r_m}m{r_d}d``, ``P_b``
        per step, and the silent-type rule (``paper`` or ``original``).

    Returns
    -------
    dict with ``forward_share`` (share of steps moving toward the source), ``p_s``
    (stationary ``P_u2s/(P_u2s + 1 − P_s2s)``), ``seen_share`` (share of steps the source
    broadcast attraction), ``tumbles``, ``switches`` (changes of broadcast type), ``steps``
    and the inputs.
    """
    p = _params(p_s2s, p_u2s, rate_hz, seconds, seed, gains, base_tumble, rule)
    return _row(p, rate_hz, seconds, rule, _run_1d(p))


def reference_1d(p_s2s: float, p_u2s: float, rate_hz: float, seconds: float = 5.0, seed: int = 0, *,
                 gains: str = GAINS, base_tumble: float = BASE_TUMBLE, rule: str = "paper") -> dict[str, Any]:
    """:func:`simulate_1d` by the slow plain-Python reference (same draws, same result)."""
    p = _params(p_s2s, p_u2s, rate_hz, seconds, seed, gains, base_tumble, rule)
    return _row(p, rate_hz, seconds, rule, _reference_counts(p))


def cell_seed(seed: int, p_s2s: float, p_u2s: float, rate_hz: float) -> int:
    """Seed of one grid cell: first 8 bytes of ``sha256("vision-1d/{seed}/{p_s2s!r}/{p_u2s!r}/{rate!r}")``, < 2**63."""
    text = f"vision-1d/{int(seed)}/{float(p_s2s)!r}/{float(p_u2s)!r}/{float(rate_hz)!r}"
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "big") & (2**63 - 1)


def run_grid(grid: Sequence[float] = GRID, rates: Sequence[float] = RATES_HZ, seconds: float = 5000.0,
             seed: int = 0, **options) -> list[dict[str, Any]]:
    """:func:`simulate_1d` over ``rates × grid × grid`` (P_s2s, P_u2s); each cell has its own :func:`cell_seed`.

    ``options`` go to :func:`simulate_1d` (``gains``, ``base_tumble``, ``rule``).
    """
    return [simulate_1d(s2s, u2s, rate, seconds, cell_seed(seed, s2s, u2s, rate), **options)
            for rate in rates for s2s in grid for u2s in grid]


def table(rows: Sequence[dict[str, Any]]) -> str:
    """Readable text table, one line per run, by rate (descending) then P_s."""
    head = f"{'rate_Hz':>7} {'P_s2s':>6} {'P_u2s':>6} {'P_s':>7} {'seen':>7} {'forward':>8} {'tumbles':>8}"
    lines = [head, "-" * len(head)]
    for r in sorted(rows, key=lambda r: (-r["rate_hz"], r["p_s"], r["p_s2s"], r["p_u2s"])):
        lines.append(f"{r['rate_hz']:>7g} {r['p_s2s']:>6g} {r['p_u2s']:>6g} {r['p_s']:>7.4f} "
                     f"{r['seen_share']:>7.4f} {r['forward_share']:>8.4f} {r['tumbles']:>8d}")
    return "\n".join(lines)


def _panel_rates(ax, rows):
    markers = {40.0: "o", 4.0: "s", 1.0: "^"}
    for rate in sorted({r["rate_hz"] for r in rows}):
        sub = [r for r in rows if r["rate_hz"] == rate]
        ax.scatter([r["p_s"] for r in sub], [r["forward_share"] for r in sub], s=14, alpha=0.7,
                   marker=markers.get(rate, "x"), label=f"{rate:g} Hz")
    ax.set_xlabel("$P_s$ (stationary)")
    ax.set_ylabel("share of forward moves")
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(0.0, 1.02)
    ax.legend(title="vision rate", fontsize=8)
    ax.set_title("forward moves vs $P_s$, by vision rate")


def _panel_coloured(ax, rows, key, label):
    sub = [r for r in rows if r["rate_hz"] == max(r["rate_hz"] for r in rows)]
    pts = ax.scatter([r["p_s"] for r in sub], [r["forward_share"] for r in sub], c=[r[key] for r in sub],
                     cmap="viridis", vmin=0.0, vmax=1.0, s=16)
    ax.figure.colorbar(pts, ax=ax, label=label)
    ax.set_xlabel("$P_s$ (stationary)")
    ax.set_ylabel("share of forward moves")
    ax.set_title(f"{sub[0]['rate_hz']:g} Hz, coloured by {label}" if sub else label)
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(0.0, 1.02)


def plot(rows: Sequence[dict[str, Any]], out_or_ax):
    """Figure like the study's Fig. 9.

    ``out_or_ax`` is a file path (three panels — share of forward moves vs ``P_s`` at each
    rate; the 40 Hz points coloured by ``P_s2s``; coloured by ``P_u2s`` — saved there; the
    path is returned), one Axes (the first panel is drawn; the Axes is returned) or three
    Axes (all panels; returned as a tuple).
    """
    if not rows:
        raise ConfigError("rows", "[]", "needs at least one run to plot")
    if isinstance(out_or_ax, (str, Path)):
        from matplotlib.figure import Figure  # no pyplot: no global backend state is touched

        fig = Figure(figsize=(16.0, 4.6))
        axes = fig.subplots(1, 3)
        fig.subplots_adjust(left=0.045, right=0.99, bottom=0.12, top=0.92, wspace=0.28)  # fixed: layout engines cost seconds
        plot(rows, tuple(axes))
        fig.savefig(out_or_ax, dpi=110)
        return Path(out_or_ax)
    if isinstance(out_or_ax, (tuple, list)):
        if len(out_or_ax) != 3:
            raise ConfigError("out_or_ax", f"{len(out_or_ax)} axes", "must be a path, one Axes or three Axes")
        a, b, c = out_or_ax
        _panel_rates(a, rows)
        _panel_coloured(b, rows, "p_s2s", "$P_{s2s}$")
        _panel_coloured(c, rows, "p_u2s", "$P_{u2s}$")
        return tuple(out_or_ax)
    _panel_rates(out_or_ax, rows)
    return out_or_ax
