"""Episodes of B worlds stepped together: the simulations, every robot's observation, actions in, rewards out.

Every environment here (single-learner, parallel, and their batched forms) is a view of one
:class:`Worlds`: B runs of the same configuration whose records sit in one
``numba.typed.List`` and are stepped, observed and masked by one compiled call
(:mod:`swarmforage.envs.kernels`). The single env and the parallel env are ``B = 1``.

Step boundary. The boundary lies *inside* the engine's step, between hearing and acting
(:meth:`Simulation.sense`): an observation shows exactly what a robot decides on in the
coming step — this step's seen set, filtered intensities and their change — and the
action's motion is that decision. The action's signal is broadcast in the *next* step's
hearing phase, so its effect is already in the next observation, and it stays the robot's
signal until its next action. ``stepping="sim"``: one env step is one simulation step
(``dt`` = 25 ms), the study's own decision rate. ``stepping="decision"``: one env step
advances until a learner (in the parallel env: any robot) next decides — the steps in
between are ones in which every learner's motion is ignored anyway (pick stop, pause,
committed turn, escape run) — and ``info["skipped"]`` / ``info["elapsed"]`` report the
steps and simulated seconds it covered.

Observation of robot ``i`` (``float32``, :data:`OBS_FIELDS`; angles relative to its heading,
positive = left). ``observation="scaled"`` (the default) squashes and scales every field into
finite bounds; ``"raw"`` gives the physical values (ΔI then has no finite bound):

====================  ==========================================  ==============================
field                 raw                                          scaled
====================  ==========================================  ==============================
``d_repulsion``       ΔI_r at the last closed filter block         ``tanh(ΔI_r / σ_r)``, σ_r = 260
``d_attraction``      ΔI_a (SPEC §4; the signs RepAtt follows)      ``tanh(ΔI_a / σ_a)``, σ_a = 50
``hears_repulsion``   1 if any robot broadcasts repulsion now      same
``hears_attraction``  1 if any robot broadcasts attraction now     same
``found``             targets it sees now                          ``tanh(found / 4)``
``target_distance``   m to the nearest seen target (0: none)       / arena side
``target_bearing``    rad to it, [−π, π) (0: none)                 / π
``carried``           targets carried, 0 … capacity                / capacity
``bumped``            1 while it avoids an obstacle it bumped      same
``nest_distance``     m from its centre to the nest centre         / arena side
``nest_bearing``      rad to the nest                              / π
``deciding``          1 if its action's motion takes effect now    same
====================  ==========================================  ==============================

σ_r, σ_a are the standard deviations of ΔI_r (263) and ΔI_a (51) measured over every robot and
step of four 120 s runs of the ``picks`` task's world with scripted RepAtt (seeds 0–3, docs/envs.md),
rounded; tanh keeps the sign (what RepAtt's gains follow) and the order of magnitudes up to ~3σ.

Reward of robot ``i`` in a step: a weighted sum of :data:`REWARD_TERMS` over the simulation
steps it covered (:func:`swarmforage.envs.tasks.reward_weights`).
"""

from __future__ import annotations

import math

import numpy as np

from ..config import ConfigError, SimConfig
from ..modes import SIGNAL_NAMES
from ..simulation import Simulation
from .controller import MOTION_NAMES, SCRIPTED, agent_controller
from .kernels import OBS_SIZE, make_stepper

__all__ = ["OBS_FIELDS", "BROADCAST_MODES", "RENDER_MODES", "SIGNALS", "REWARD_TERMS", "SIGMA_R", "SIGMA_A",
           "FOUND_SCALE", "Worlds", "next_seed", "action_count", "decode_actions", "observation_bounds",
           "check_action", "check_actions", "OneWorldEpisode"]

OBS_FIELDS = ("d_repulsion", "d_attraction", "hears_repulsion", "hears_attraction", "found", "target_distance",
              "target_bearing", "carried", "bumped", "nest_distance", "nest_bearing", "deciding")
assert len(OBS_FIELDS) == OBS_SIZE
BROADCAST_MODES = ("action", "scripted")
SIGNALS = ("silent",) + SIGNAL_NAMES  # action signal codes 0, 1, 2 = modes.SILENT, REPULSION, ATTRACTION
RENDER_MODES = ("human", "rgb_array")
REWARD_TERMS = ("picks", "deliveries", "team_picks", "team_deliveries", "time")
SIGMA_R = 260.0  # ΔI_r squashing scale (module docstring)
SIGMA_A = 50.0  # ΔI_a squashing scale
FOUND_SCALE = 4.0  # targets: tanh(found / 4) is 0.24, 0.76, 0.96 at 1, 4, 8 seen


def next_seed(rng: np.random.Generator | None, seed) -> tuple[int, np.random.Generator]:
    """The episode seed and the generator of later ones: ``seed`` if given, else the next draw of ``rng``.

    A given ``seed`` also restarts the sequence (``default_rng(seed)``), so ``reset(seed=s)``
    followed by plain ``reset()`` calls gives the same episodes every time; with no seed ever
    given the sequence starts from fresh OS entropy (as Gymnasium's ``np_random``).
    """
    if seed is not None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2**63:
            raise ConfigError("seed", seed, "must be an integer in [0, 2^63)")
        return int(seed), np.random.default_rng(int(seed))
    rng = np.random.default_rng() if rng is None else rng
    return int(rng.integers(2**63)), rng


def action_count(broadcast: str) -> int:
    """Size of a robot's discrete action set: 4 motions × 3 signals, or 4 motions when signals are scripted."""
    return len(MOTION_NAMES) * (len(SIGNALS) if broadcast == "action" else 1)


def decode_actions(actions: np.ndarray, broadcast: str) -> tuple[np.ndarray, np.ndarray]:
    """``(motion, signal)`` of action codes: ``a = 3·motion + signal`` (or ``a = motion``, signal scripted)."""
    if broadcast == "action":
        return actions // len(SIGNALS), actions % len(SIGNALS)
    return actions, np.full_like(actions, SCRIPTED)


def check_action(action, n_actions: int, who: str = "action") -> int:
    """``action`` as an int code, or a :class:`ConfigError` naming ``who``, the value and the allowed range.

    An integer (Python or NumPy, or a 0-d/one-element integer array, as samplers return) in
    ``[0, n_actions)``; ``None``, a bool, a float, a string, a longer array or a huge integer is refused.
    """
    allowed = f"must be an integer action code in [0, {n_actions})"
    value = action
    if isinstance(value, np.ndarray) and value.size == 1 and value.dtype.kind in "iu":
        value = value.reshape(()).item()
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ConfigError(who, _short(action), allowed)
    if not 0 <= int(value) < n_actions:
        raise ConfigError(who, int(value), allowed)
    return int(value)


def check_actions(actions, shape: tuple[int, ...], n_actions: int, who: str = "actions") -> np.ndarray:
    """A batch of action codes as an int64 array of ``shape``, or a :class:`ConfigError` naming the first bad one."""
    try:
        arr = np.asarray(actions)
    except (ValueError, TypeError):  # ragged nesting
        raise ConfigError(who, _short(actions), f"must be an integer array of shape {shape}") from None
    if arr.shape != shape or arr.dtype.kind not in "iu":
        raise ConfigError(who, _short(actions), f"must be an integer array of shape {shape} "
                          f"(codes in [0, {n_actions}))")
    bad = (arr < 0) | (arr >= n_actions)
    if bad.any():
        where = tuple(int(j) for j in np.argwhere(bad)[0])
        raise ConfigError(f"{who}{list(where)}", int(arr[where]), f"must be an integer action code in [0, {n_actions})")
    return arr.astype(np.int64, copy=False)


def _short(value):
    """``value`` itself, or the start of its repr when that is long (an error message stays one line)."""
    text = repr(value)
    return value if len(text) <= 60 and "\n" not in text else text.replace("\n", " ")[:57] + "..."


def observation_bounds(config: SimConfig, observation: str = "scaled") -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` of :data:`OBS_FIELDS` for ``config`` and the observation mode (float32)."""
    pi = np.float32(math.pi)
    if observation == "scaled":
        r2 = np.float32(math.sqrt(2.0))  # distances / side: at most the diagonal
        low = np.array([-1, -1, 0, 0, 0, 0, -1, 0, 0, 0, -1, 0], dtype=np.float32)
        high = np.array([1, 1, 1, 1, 1, r2, 1, 1, 1, r2, 1, 1], dtype=np.float32)
        return low, high
    from ..worlds import resolve_targets

    n_targets = len(resolve_targets(config.world))
    assert config.world.arena_side is not None  # set by WorldConfig's validation
    diag = config.world.arena_side * math.sqrt(2.0)
    low = np.array([-np.inf, -np.inf, 0, 0, 0, 0, -pi, 0, 0, 0, -pi, 0], dtype=np.float32)
    high = np.array([np.inf, np.inf, 1, 1, n_targets, diag, pi, config.swarm.capacity, 1, diag, pi, 1],
                    dtype=np.float32)
    return low, high


_STEPPERS: dict[int, object] = {}


def _stepper(engine):
    key = id(engine.act_sense)
    if key not in _STEPPERS:
        _STEPPERS[key] = make_stepper(engine)
    return _STEPPERS[key]


class Worlds:
    """B runs of ``config`` whose robots ``learners`` act by their actions, stepped in one compiled call.

    Parameters
    ----------
    config : the run (its ``controller`` section drives the scripted robots and the tumble angle).
    n_worlds : B.
    learners : (n,) bool, the robots that act by their actions (the same in every world).
    broadcast : ``"action"`` (the action chooses the signal) or ``"scripted"`` (the wrapped controller's rule).
    stepping : ``"sim"`` (one simulation step) or ``"decision"`` (until a learner decides).
    observation : ``"scaled"`` or ``"raw"`` (module docstring).
    weights : reward weight per :data:`REWARD_TERMS` name.
    observe_all : write every robot's observation and mask (else the learners' only).

    World ``b`` exists once :meth:`reset` gave it a seed; ``sims[b]`` is its
    :class:`~swarmforage.simulation.Simulation` (the views, ``result()``, rendering). The arrays
    ``obs`` (B, n, 12), ``mask`` (B, n, A), ``status`` (B,) (0 running, 1 stopping rule, 2 time
    limit), ``picked``/``delivered`` (B, n) and ``steps`` (B,) are rewritten by every call.
    """

    def __init__(self, config: SimConfig, n_worlds: int, learners: np.ndarray, broadcast: str, stepping: str,
                 observation: str, weights: dict[str, float], observe_all: bool = True):
        from numba import typed

        from ..controllers import get_controller
        from ..simulation import engine_for

        self.config = config
        self.B = int(n_worlds)
        self.n = config.swarm.n_robots
        self.learners = np.asarray(learners, dtype=bool).copy()
        self.broadcast = broadcast
        self.stepping = stepping
        self.observation = observation
        self.weights = dict(weights)
        self.observe_all = bool(observe_all)  # False: only the learners' rows of obs and mask are written
        self.n_actions = action_count(broadcast)
        self.dt = config.run.dt
        self.controller = agent_controller(get_controller(config.controller.kind))
        self._stepper = _stepper(engine_for(config, self.controller))
        self._list = typed.List()
        self.sims: list[Simulation] = []  # filled in order by the first reset
        self.seeds: list[int] = []
        B, n = self.B, self.n
        self._motion = np.zeros((B, n), dtype=np.int64)
        self._signal = np.full((B, n), SCRIPTED, dtype=np.int64)
        self._before = np.zeros((B, n), dtype=np.int64)
        self.picked = np.zeros((B, n), dtype=np.int64)
        self.delivered = np.zeros((B, n), dtype=np.int64)
        self.steps = np.zeros(B, dtype=np.int64)
        self.obs = np.zeros((B, n, OBS_SIZE), dtype=np.float32)
        self.mask = np.ones((B, n, self.n_actions), dtype=np.int8)
        self.status = np.zeros(B, dtype=np.int64)

    @property
    def ready(self) -> bool:
        """Every world has been reset at least once."""
        return len(self._list) == self.B

    def reset(self, seeds: dict[int, int]) -> None:
        """Start world ``b`` anew from ``seeds[b]`` (the run ``simulate(config, seed)``'s world, starts and streams).

        The first call must reset every world (the compiled list is filled in order).
        """
        for b in sorted(seeds):
            sim = Simulation(self.config, seeds[b], controller=self.controller)
            sim.controller_state.learner[:] = self.learners
            sim.sense()  # the first observation: what the robots decide on in step 0
            run = sim.backend_run  # the backend's records (NumbaRun), which the compiled step drives from here on
            rec = (run.st, run.pr, run.cs, run.cp)
            if b < len(self._list):
                self._list[b] = rec
                self.sims[b] = sim
                self.seeds[b] = int(seeds[b])
            elif b == len(self._list):
                self._list.append(rec)
                self.sims.append(sim)
                self.seeds.append(int(seeds[b]))
            else:
                raise ConfigError("reset", f"world {b} before world {len(self._list)}", "reset every world first")
        self._call(np.zeros(self.B, dtype=np.bool_))  # observe without stepping

    def step(self, codes: np.ndarray, active: np.ndarray | None = None) -> None:
        """Apply ``codes`` (B, n) int64 (checked codes; non-learners' entries are ignored) to the ``active`` worlds."""
        motion, signal = decode_actions(codes, self.broadcast)
        self._motion[:] = motion
        self._signal[:] = signal
        self._call(np.ones(self.B, dtype=np.bool_) if active is None else active)

    def _call(self, active: np.ndarray) -> None:
        self._stepper(self._list, active, self._motion, self._signal, self.stepping == "decision",
                      not self.observe_all, self.observation == "scaled", SIGMA_R, SIGMA_A, FOUND_SCALE,
                      len(SIGNALS) if self.broadcast == "action" else 1, self._before, self.picked, self.delivered,
                      self.steps, self.obs, self.mask, self.status)

    def rewards(self) -> np.ndarray:
        """(B, n) float64: Σ_terms weight · term over the last step (the time term is −dt per simulation step)."""
        w = self.weights
        r = np.zeros((self.B, self.n))
        if w.get("picks"):
            r += w["picks"] * self.picked
        if w.get("deliveries"):
            r += w["deliveries"] * self.delivered
        if w.get("team_picks"):
            r += w["team_picks"] * self.picked.sum(axis=1, keepdims=True)
        if w.get("team_deliveries"):
            r += w["team_deliveries"] * self.delivered.sum(axis=1, keepdims=True)
        if w.get("time"):
            r -= w["time"] * self.dt * self.steps[:, None]
        return r

    def ended(self, b: int) -> str:
        """How world ``b``'s episode ended, in words ("" while it runs)."""
        if b >= len(self.sims) or self.status[b] == 0:
            return ""
        sim = self.sims[b]
        if self.status[b] == 1:
            return (f"terminated at t = {sim.time:g} s: the stopping rule held ({sim.picked_count} of "
                    f"{sim.stop_count} targets picked)")
        return f"truncated at t = {sim.time:g} s: the time limit run.max_time = {sim.max_steps * self.dt:g} s"


STATE_ROBOT_FIELDS = ("x", "y", "cos_heading", "sin_heading", "carried", "repulsion", "attraction")


def state_bounds(config: SimConfig) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` of :func:`global_state`: per robot x, y / side ∈ [−½, ½], cos, sin, carried / capacity,
    the two broadcast flags; per target whether it is picked; the time / ``run.max_time``."""
    from ..worlds import resolve_targets

    n, T = config.swarm.n_robots, len(resolve_targets(config.world))
    low = np.concatenate([np.tile(np.array([-0.5, -0.5, -1, -1, 0, 0, 0], dtype=np.float32), n),
                          np.zeros(T + 1, dtype=np.float32)])
    high = np.concatenate([np.tile(np.array([0.5, 0.5, 1, 1, 1, 1, 1], dtype=np.float32), n),
                           np.ones(T + 1, dtype=np.float32)])
    return low, high


def global_state(sim: Simulation) -> np.ndarray:
    """The whole world now, for a centralised critic (float32, bounds :func:`state_bounds`)."""
    c = sim.config
    assert c.world.arena_side is not None
    pos = np.asarray(sim.positions) / c.world.arena_side
    h = np.asarray(sim.headings)
    b = np.asarray(sim.broadcasts)
    robots = np.column_stack([np.clip(pos, -0.5, 0.5), np.cos(h), np.sin(h), np.asarray(sim.carried) / c.swarm.capacity,
                              b == 1, b == 2])
    t = min(sim.step_count / max(sim.max_steps, 1), 1.0)
    return np.concatenate([robots.ravel(), np.asarray(sim.picked, dtype=np.float64), [t]]).astype(np.float32)


class OneWorldEpisode:
    """The running episode of an environment over one world (the single-learner and the
    PettingZoo env): ``self._worlds`` is its :class:`Worlds` of one, ``None`` before ``reset``."""

    _worlds: "Worlds | None"

    @property
    def episode(self) -> Worlds:
        """The running episode (its ``sims[0]`` is the :class:`~swarmforage.simulation.Simulation`)."""
        if self._worlds is None or not self._worlds.ready:
            raise ConfigError("episode", "before reset", "call reset() first")
        return self._worlds

    @property
    def sim(self):
        """The :class:`~swarmforage.simulation.Simulation` of the running episode."""
        return self.episode.sims[0]

