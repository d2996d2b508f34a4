"""The ``mlp`` controller: every robot runs the same small neural network, inside the compiled kernel.

The network, its inputs and outputs are defined in :mod:`swarmforage.controllers.mlp_config` (numba-free:
the config section :class:`~swarmforage.controllers.mlp_config.MLPConfig`); this module evaluates it:

    x = inputs(i)                     (N_INPUTS numbers, mlp_config's table)
    h = tanh(W_h · [x; 1])            (``hidden`` units)
    o = W_o · [h; 1]                  (N_OUTPUTS)

and maps the outputs to a decision. Motion ``m = argmax(o[0:4])`` (the first on ties):

``acquire`` (0)  head for the nearest seen target and pick it in reach (``ACQUIRE``); a robot
                 that sees none or is full drives instead (``drive``);
``nest`` (1)     head for the nest (``HOME``); within the home radius: deliver what it
                 carries, turn 180° and search again (as Algorithm 1's homing ends);
``drive`` (2)    one step straight ahead on its heading (``SEARCH``);
``turn`` (3)     turn by θ = π·tanh(o[4]) rad (``SEARCH``): a turn above the turn threshold
                 is committed in place, a smaller one changes the heading at once and the
                 robot drives on (as a tumble does).

Signal ``argmax(o[5:8])`` (0 silent, 1 repulsion, 2 attraction) is kept per robot and
broadcast from the *next* step's hearing phase on, until the robot decides again (the
environments' timing, docs/envs.md); a parked robot is silent.

No allocation in :func:`decide`: the inputs, hidden activations and outputs of each robot
live in its preallocated rows of the state ``cs`` (:class:`MLPState`), where tests read them.

Speed (docs/design_evolve.md, "Speed"): :func:`params` compiles the weights into their
nonzero entries, row by row in the dense order (``h_idx``/``h_cnt``, ``o_idx``/``o_cnt``),
and :func:`forward` sums only those, each sum started from the bias and added in ascending
index as the dense product does: a term ``0·x`` (``x`` finite) adds an exact zero, so the
outputs are the dense ones to the bit (up to the sign of a zero, which no comparison sees).
An input that no hidden unit weighs (all of its column of ``W_h`` zero) is not computed
and stays 0 in ``cs.x`` (the ``need_*`` flags); a hidden unit that no output weighs stays 0
in ``cs.h``. The hand-set network weighs four inputs of fifteen, so it skips the ΔI tanh's,
the bearings' square roots and cos/sin; a dense (evolved, random) network computes all.
Two more exact savings on the tanh's, the controller's largest cost: ΔI changes only when a
filter block closes (every ``comm.queue`` steps), so tanh(ΔI/di_scale) is recomputed only
when ΔI differs from the value it was computed from (``cs.di_last``); and a hidden unit's
tanh(a) is ±1 without a call where |a| ≥ :data:`TANH_ONE` (the double nearest tanh(a)
is ±1 there, tests/test_controllers_mlp.py checks the compiled tanh on a grid).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..core import rng
from ..core.jit import kernel_jit
from ..engine.motion import wrap
from .mlp_config import ANGLE_OUT, N_INPUTS, N_OUTPUTS, RARE_SCALE, SIGNAL_OUT, MLPConfig
from ..modes import ACQUIRE, AVOID, DRIVE, GOAL_NEST, HOLD, HOME, PARKED, SEARCH, SILENT
from .base import Controller, at_home, commit_turn, deliver, nearest_seen

__all__ = ["CONTROLLER", "MLPParams", "MLPState", "params", "state", "decide", "broadcast", "inputs", "forward",
           "TANH_ONE"]

ACQUIRE_OUT, NEST_OUT, DRIVE_OUT, TURN_OUT = 0, 1, 2, 3
#: |a| from which tanh(a) rounds to ±1 in double: 1 − tanh(a) ≈ 2e^(−2a) is below 2^−54 (half an
#: ulp under 1) for a > 55·ln 2 / 2 ≈ 19.06; libm's tanh returns exactly 1.0 from 19.1 on (tested)
TANH_ONE = 19.1


class MLPParams(NamedTuple):
    w_h: np.ndarray  # (hidden, N_INPUTS + 1) hidden weights, bias last
    w_o: np.ndarray  # (N_OUTPUTS, hidden + 1) output weights, bias last
    inv_di: float  # 1 / di_scale
    inv_range: float  # 1/m, 1 / vision range
    inv_half: float  # 1/m, 2 / arena side
    h_idx: np.ndarray  # (hidden, N_INPUTS) int64: the inputs of each hidden row with a nonzero weight, ascending
    h_cnt: np.ndarray  # (hidden,) int64: how many (0 for a hidden unit no output weighs: not evaluated)
    o_idx: np.ndarray  # (N_OUTPUTS, hidden) int64: the hidden units of each output row with a nonzero weight
    o_cnt: np.ndarray  # (N_OUTPUTS,) int64: how many
    h_used: np.ndarray  # (hidden,) bool: some output weighs the unit
    need_di: bool  # inputs 0-1 weighed
    need_target: bool  # inputs 5-7 weighed
    need_nest: bool  # inputs 10-12 weighed
    need_trig: bool  # the heading's cos/sin needed (bearings 6, 7, 11, 12)
    need_rare: bool  # input 13 weighed
    need_noise: bool  # input 14 weighed
    every: int  # controller.decide_every: the network is evaluated at every ``every``-th decision
    sparse: bool  # some weight of a weighed unit is zero: forward sums the index lists, else the dense rows


class MLPState(NamedTuple):
    x: np.ndarray  # (n, N_INPUTS) the inputs of each robot's last decision
    h: np.ndarray  # (n, hidden) its hidden activations
    o: np.ndarray  # (n, N_OUTPUTS) its outputs
    choice: np.ndarray  # (n,) int64 motion chosen at its last decision (-1: none yet)
    signal: np.ndarray  # (n,) int64 signal it broadcasts (modes.SILENT, REPULSION, ATTRACTION)
    avoided: np.ndarray  # (n,) int64 its steps in AVOID (Tallies.tis) at its last decision
    di_last: np.ndarray  # (2, n) the ΔI that x[:, 0:2] were computed from (NaN: not yet)
    wait: np.ndarray  # (n,) int64 decisions left holding its choice before the next evaluation
    evals: np.ndarray  # (n,) int64 network evaluations so far


def params(config, prepared=None) -> MLPParams:
    c = config.controller
    rows = np.array([r for r in c.weights[:c.hidden]], dtype=np.float64).reshape(c.hidden, N_INPUTS + 1)
    out = np.array([r for r in c.weights[c.hidden:]], dtype=np.float64).reshape(N_OUTPUTS, c.hidden + 1)
    h_used = (out[:, :c.hidden] != 0.0).any(axis=0)
    h_idx, h_cnt = _nonzero_rows(rows[:, :N_INPUTS])
    h_cnt[~h_used] = 0
    o_idx, o_cnt = _nonzero_rows(out[:, :c.hidden] * h_used)
    weighed = (rows[h_used, :N_INPUTS] != 0.0).any(axis=0)
    return MLPParams(w_h=rows, w_o=out, inv_di=1.0 / c.di_scale, inv_range=1.0 / config.vision.range_m,
                     inv_half=2.0 / config.world.arena_side, h_idx=h_idx, h_cnt=h_cnt, o_idx=o_idx, o_cnt=o_cnt,
                     h_used=h_used, need_di=bool(weighed[0:2].any()), need_target=bool(weighed[5:8].any()),
                     need_nest=bool(weighed[10:13].any()), need_trig=bool(weighed[[6, 7, 11, 12]].any()),
                     need_rare=bool(weighed[13]), need_noise=bool(weighed[14]), every=c.decide_every,
                     sparse=bool((h_cnt < N_INPUTS).any() or (o_cnt < c.hidden).any()))


def _nonzero_rows(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per row of ``w``: the column indices of its nonzero entries, ascending (padded with 0), and their count."""
    idx = np.zeros(w.shape, dtype=np.int64)
    cnt = np.zeros(w.shape[0], dtype=np.int64)
    for r in range(w.shape[0]):
        nz = np.flatnonzero(w[r] != 0.0)
        idx[r, :nz.size] = nz
        cnt[r] = nz.size
    return idx, cnt


def state(config, cp, n: int, T: int) -> MLPState:
    hidden = cp.w_h.shape[0]
    return MLPState(x=np.zeros((n, N_INPUTS)), h=np.zeros((n, hidden)), o=np.zeros((n, N_OUTPUTS)),
                    choice=np.full(n, -1, dtype=np.int64), signal=np.zeros(n, dtype=np.int64),
                    avoided=np.zeros(n, dtype=np.int64), di_last=np.full((2, n), np.nan),
                    wait=np.zeros(n, dtype=np.int64), evals=np.zeros(n, dtype=np.int64))


@kernel_jit(inline="always")
def inputs(i, k_step, st, pr, cs, cp):
    """Write robot ``i``'s network inputs into ``cs.x[i]`` (the table of :mod:`swarmforage.controllers.mlp_config`).

    Inputs no hidden unit weighs (``cp.need_*`` false) are skipped and stay 0. Returns the
    nearest seen target (−1: none), which the decision needs whatever the network weighs.
    """
    x = cs.x
    sw = st.swarm
    se = st.senses
    px = sw.xy[0, i]
    py = sw.xy[1, i]
    c = 0.0
    s = 0.0
    if cp.need_trig:
        wk = st.work
        h = sw.heading[i]
        if wk.trig_h[i] == h:  # the engine's cache of the heading's cos/sin (kept while a robot drives straight)
            c = wk.cos_h[i]
            s = wk.sin_h[i]
        else:
            c = math.cos(h)
            s = math.sin(h)
    if cp.need_di:  # ΔI moves once per filter block: its tanh is kept in between
        di_last = cs.di_last
        for k in range(2):
            v = se.dI[k, i]
            if v != di_last[k, i]:
                x[i, k] = math.tanh(v * cp.inv_di)
                di_last[k, i] = v
    x[i, 2] = 1.0 if se.cnt[0, i] > 0 else 0.0
    x[i, 3] = 1.0 if se.cnt[1, i] > 0 else 0.0
    f = se.seen_cnt[i]
    x[i, 4] = f / (1.0 + f)
    t = nearest_seen(i, st, pr)
    if cp.need_target:
        x[i, 5] = 0.0
        x[i, 6] = 0.0
        x[i, 7] = 0.0
        if t >= 0:
            # bearing b of (dx, dy) relative to the heading: cos b = (d·u)/|d|, sin b = (u × d)/|d|, u = (cos h, sin h)
            dx = pr.world.targets[t, 0] - px
            dy = pr.world.targets[t, 1] - py
            d = math.sqrt(dx * dx + dy * dy)
            x[i, 5] = d * cp.inv_range
            if d > 0.0:
                x[i, 6] = (c * dy - s * dx) / d
                x[i, 7] = (c * dx + s * dy) / d
    x[i, 8] = sw.carried[i] / pr.world.capacity
    avoided = st.tallies.tis[i, AVOID]
    x[i, 9] = 1.0 if avoided != cs.avoided[i] else 0.0
    cs.avoided[i] = avoided
    if cp.need_nest:
        d = math.sqrt(px * px + py * py)
        x[i, 10] = d * cp.inv_half
        if d > 0.0:  # the nest is at (-px, -py) from the robot
            x[i, 11] = (s * px - c * py) / d
            x[i, 12] = -(c * px + s * py) / d
        else:
            x[i, 11] = 0.0
            x[i, 12] = 0.0
    if cp.need_rare or cp.need_noise:
        kr = rng.robot_key(k_step, i)
        if cp.need_rare:
            x[i, 13] = -math.log(1.0 - rng.uniform(kr, rng.TUMBLE, 0)) / RARE_SCALE
        if cp.need_noise:
            x[i, 14] = 2.0 * rng.uniform(kr, rng.TUMBLE, 1) - 1.0
    return t


@kernel_jit(inline="always")
def forward(i, cs, cp):
    """``cs.o[i] = W_o·[tanh(W_h·[cs.x[i]; 1]); 1]``, the hidden activations kept in ``cs.h[i]``.

    Each sum starts from its bias and adds the row's nonzero terms in ascending index
    (``cp.h_idx``, ``cp.o_idx``): the dense product's value, its zero terms left out.
    """
    x = cs.x
    hid = cs.h
    o = cs.o
    w_h = cp.w_h
    w_o = cp.w_o
    h_idx = cp.h_idx
    h_cnt = cp.h_cnt
    o_idx = cp.o_idx
    o_cnt = cp.o_cnt
    n_hidden = w_h.shape[0]
    sparse = cp.sparse
    for j in range(n_hidden):
        if cp.h_used[j]:
            a = w_h[j, N_INPUTS]
            if sparse:
                for q in range(h_cnt[j]):
                    k = h_idx[j, q]
                    a += w_h[j, k] * x[i, k]
            else:  # every weight nonzero: the same sum without the index list
                for k in range(N_INPUTS):
                    a += w_h[j, k] * x[i, k]
            if a >= TANH_ONE:
                hid[i, j] = 1.0
            elif a <= -TANH_ONE:
                hid[i, j] = -1.0
            else:
                hid[i, j] = math.tanh(a)
    for m in range(N_OUTPUTS):
        a = w_o[m, n_hidden]
        if sparse:
            for q in range(o_cnt[m]):
                j = o_idx[m, q]
                a += w_o[m, j] * hid[i, j]
        else:
            for j in range(n_hidden):
                a += w_o[m, j] * hid[i, j]
        o[i, m] = a


@kernel_jit(inline="always")
def decide(i, k_step, st, pr, cs, cp):
    """Evaluate the network for robot ``i`` and act on its motion choice; keep its signal (module docstring).

    With ``decide_every`` k > 1 the network is evaluated at every k-th decision of the robot;
    in between it acts on its held choice (a held turn drives on) and keeps its signal.
    """
    o = cs.o
    if cp.every > 1 and cs.wait[i] > 0:
        cs.wait[i] -= 1
        m = cs.choice[i]
        if m == TURN_OUT:
            m = DRIVE_OUT
        t = nearest_seen(i, st, pr)
    else:
        t = inputs(i, k_step, st, pr, cs, cp)
        forward(i, cs, cp)
        m = 0
        for q in range(1, 4):
            if o[i, q] > o[i, m]:
                m = q
        s = 0
        for q in range(1, 3):
            if o[i, SIGNAL_OUT + q] > o[i, SIGNAL_OUT + s]:
                s = q
        cs.choice[i] = m
        cs.signal[i] = s
        cs.evals[i] += 1
        cs.wait[i] = cp.every - 1
    sw = st.swarm
    if m == ACQUIRE_OUT and t >= 0 and sw.carried[i] < pr.world.capacity:
        sw.mode[i] = ACQUIRE
        return t
    if m == NEST_OUT:
        if at_home(i, st, pr):
            deliver(i, st)
            sw.mode[i] = SEARCH
            sw.aiming[i] = False
            commit_turn(i, math.pi, st, pr)
            return HOLD
        sw.mode[i] = HOME
        return GOAL_NEST
    sw.mode[i] = SEARCH
    sw.aiming[i] = False
    if m == TURN_OUT:
        delta = math.pi * math.tanh(o[i, ANGLE_OUT])
        if abs(delta) > pr.world.turn_threshold:
            commit_turn(i, delta, st, pr)
            return HOLD
        sw.heading[i] = wrap(sw.heading[i] + delta)
    return DRIVE


@kernel_jit(inline="always")
def broadcast(i, st, pr, cs, cp):
    """The signal robot ``i`` chose at its last decision (silent when parked)."""
    if st.swarm.mode[i] == PARKED:
        return SILENT
    return cs.signal[i]


def label(config) -> str:
    return f"mlp h{config.controller.hidden}"


CONTROLLER = Controller(name="mlp", config=MLPConfig, params=params, state=state, decide=decide,
                        broadcast=broadcast, uses_sound=True, label=label)
