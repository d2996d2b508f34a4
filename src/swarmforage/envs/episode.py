"""One episode shared by both environments: the simulation, the observation of every robot, actions in, rewards out.

Step boundary. One environment step is one simulation step (``dt`` = 25 ms): the study's
robots decide every step (``P_b`` is a per-step probability, SPEC §5), so a coarser step
would change the behaviour that a policy is meant to match or improve on. The boundary lies
*inside* the engine's step, between hearing and acting (:meth:`Simulation.sense`): an
observation shows exactly what a robot decides on in the coming step — this step's seen
set, filtered intensities and their change — and the action's motion is that decision. The
action's signal is broadcast in the *next* step's hearing phase, so its effect is already
in the next observation.

Observation of robot ``i`` (``float32``, :data:`OBS_FIELDS`, angles relative to its heading,
positive = left, in [−π, π)):

====================  =====================================================================
``d_repulsion``       ΔI_r: change of the filtered repulsion intensity at the last filter block
``d_attraction``      ΔI_a: the same for attraction (SPEC §4; the signs RepAtt's gains follow)
``hears_repulsion``   1 if any robot broadcasts repulsion this step, else 0
``hears_attraction``  1 if any robot broadcasts attraction this step, else 0
``found``             targets it sees now
``target_distance``   m to the nearest seen target (0 when it sees none)
``target_bearing``    rad to it (0 when it sees none)
``carried``           targets it carries (0 … capacity)
``bumped``            1 while it avoids an obstacle it bumped into (turn and escape run, SPEC §5.1)
``nest_distance``     m from its centre to the nest centre
``nest_bearing``      rad to the nest
``deciding``          1 if its action takes effect this step (no pick stop, pause, committed
                      turn or escape run in progress), else 0
====================  =====================================================================

Reward of robot ``i`` in a step: targets it delivered at the nest, plus ``pick_reward`` ×
targets it picked (an optional shaping term, default 0).
"""

from __future__ import annotations

import math

import numpy as np

from ..config import ConfigError, SimConfig
from ..modes import AVOID, SIGNAL_NAMES
from ..simulation import Simulation
from .controller import MOTION_NAMES, SCRIPTED, agent_controller

__all__ = ["OBS_FIELDS", "BROADCAST_MODES", "RENDER_MODES", "SIGNALS", "Episode", "check_env_options", "next_seed",
           "action_count", "decode_actions", "observation_bounds"]

OBS_FIELDS = ("d_repulsion", "d_attraction", "hears_repulsion", "hears_attraction", "found", "target_distance",
              "target_bearing", "carried", "bumped", "nest_distance", "nest_bearing", "deciding")
BROADCAST_MODES = ("action", "scripted")
SIGNALS = ("silent",) + SIGNAL_NAMES  # action signal codes 0, 1, 2 = modes.SILENT, REPULSION, ATTRACTION
RENDER_MODES = ("rgb_array",)


def check_env_options(config, broadcast: str, pick_reward: float, render_mode) -> SimConfig:
    """Validate the options both environments share; returns the config (default :class:`SimConfig`)."""
    config = SimConfig() if config is None else config
    if not isinstance(config, SimConfig):
        raise ConfigError("config", type(config).__name__, "must be a SimConfig")
    if broadcast not in BROADCAST_MODES:
        raise ConfigError("broadcast", broadcast, "must be one of " + ", ".join(BROADCAST_MODES))
    if isinstance(pick_reward, bool) or not isinstance(pick_reward, (int, float)) or not np.isfinite(pick_reward):
        raise ConfigError("pick_reward", pick_reward, "must be a finite number (reward per target picked)")
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ConfigError("render_mode", render_mode, "must be None or 'rgb_array'")
    return config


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


def observation_bounds(config: SimConfig) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` of :data:`OBS_FIELDS` for ``config`` (float32)."""
    from ..worlds import resolve_targets

    n_targets = len(resolve_targets(config.world))
    assert config.world.arena_side is not None  # set by WorldConfig's validation
    diag = config.world.arena_side * math.sqrt(2.0)
    pi = np.float32(math.pi)
    low = np.array([-np.inf, -np.inf, 0, 0, 0, 0, -pi, 0, 0, 0, -pi, 0], dtype=np.float32)
    high = np.array([np.inf, np.inf, 1, 1, n_targets, diag, pi, config.swarm.capacity, 1, diag, pi, 1],
                    dtype=np.float32)
    return low, high


def _wrap(a: np.ndarray) -> np.ndarray:
    """Angles wrapped into [−π, π)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


class Episode:
    """One run of ``config`` from ``seed`` with the robots ``learners`` acting by their actions.

    Parameters
    ----------
    config : the run (its ``controller`` section drives the scripted robots).
    seed : the run's seed: the same episode as ``simulate(config, seed)`` while the learners act alike.
    learners : (n,) bool, the robots that act by their actions.
    broadcast : ``"action"`` (the action chooses the signal) or ``"scripted"`` (the wrapped controller's rule).
    pick_reward : shaping reward per target picked.
    """

    def __init__(self, config: SimConfig, seed: int, learners: np.ndarray, broadcast: str, pick_reward: float):
        from ..controllers import get_controller

        self.sim = Simulation(config, seed, controller=agent_controller(get_controller(config.controller.kind)))
        self.cs = self.sim.controller_state
        self.cs.learner[:] = learners
        self.broadcast = broadcast
        self.pick_reward = float(pick_reward)
        self.n_actions = action_count(broadcast)
        self.capacity = config.swarm.capacity
        # the views are live (they look at the run's arrays), so each is made once
        sim = self.sim
        self._views = (sim.positions, sim.headings, sim.found, sim.seen_table, sim.targets, sim.intensity_changes,
                       sim.heard, sim.carried, sim.modes)
        self.sim.sense()  # the first observation: what the robots decide on in step 0

    @property
    def terminated(self) -> bool:
        """The stopping rule holds: ``stop_count`` targets picked (SPEC §6)."""
        return self.sim.picked_count >= self.sim.stop_count

    @property
    def truncated(self) -> bool:
        """The time limit (``run.max_time``) is reached before the stopping rule."""
        return self.sim.step_count >= self.sim.max_steps and not self.terminated

    def step(self, robots: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Apply ``actions`` (int codes) of the learners ``robots``, make one step; returns ``(delivered, picked)`` (n,)."""
        bad = (actions < 0) | (actions >= self.n_actions)
        if bad.any():
            raise ConfigError("action", int(actions[bad][0]), f"must be an integer in [0, {self.n_actions})")
        motion, signal = decode_actions(actions, self.broadcast)
        self.cs.motion[robots] = motion
        self.cs.signal[robots] = signal
        carried = self._views[7]
        before = carried.copy()
        self.sim.advance(1, sense=True)
        change = carried - before  # a robot either grabs one target or drops its load in a step
        return np.maximum(-change, 0), np.maximum(change, 0)

    def rewards(self, delivered: np.ndarray, picked: np.ndarray) -> np.ndarray:
        """(n,) reward: delivered + ``pick_reward`` · picked."""
        return delivered + self.pick_reward * picked

    def observe(self) -> np.ndarray:
        """(n, len(OBS_FIELDS)) float32, the observation of every robot (module docstring)."""
        pos, heading, found, seen_table, targets, changes, heard, carried, modes = self._views
        n = found.shape[0]
        obs = np.empty((n, len(OBS_FIELDS)), dtype=np.float32)
        obs[:, 0:2] = changes
        obs[:, 2:4] = heard > 0
        obs[:, 4] = found
        # the nearest seen target: over each robot's seen list (its first found[i] entries)
        obs[:, 5:7] = 0.0
        width = int(found.max())
        if width:
            rows = np.flatnonzero(found)
            table = seen_table[rows, :width]
            rel = targets[table] - pos[rows, None, :]  # (r, width, 2) m
            d2 = rel[..., 0] ** 2 + rel[..., 1] ** 2
            d2[np.arange(width)[None, :] >= found[rows, None]] = np.inf
            q = d2.argmin(axis=1)
            r = np.arange(rows.size)
            obs[rows, 5] = np.sqrt(d2[r, q])
            obs[rows, 6] = _wrap(np.arctan2(rel[r, q, 1], rel[r, q, 0]) - heading[rows])
        obs[:, 7] = carried
        obs[:, 8] = modes == AVOID
        obs[:, 9] = np.hypot(pos[:, 0], pos[:, 1])
        obs[:, 10] = _wrap(np.arctan2(-pos[:, 1], -pos[:, 0]) - heading)
        obs[:, 11] = self.sim.deciding
        return obs
