"""The single-agent environment: one learning robot among scripted ones, a Gymnasium ``Env`` (docs/envs.md).

Why one learning robot rather than a centralised controller of all robots: the study's
question is what a *robot* should do with what it senses — decentralised, the same rule on
every robot. A learner here sees and acts exactly as one agent of
:class:`~swarmforage.envs.parallel.SwarmForagingParallelEnv` (same observation, action and
reward), so a policy trained here runs unchanged on every robot there; and the others are
the study's own robots (RepAtt or Random Walk, as ``config.controller`` says), so its
reward measures it against — and among — them. A centralised controller would need a joint
action of 12³⁶ choices (or a 36-part one) and would learn a plan, not a robot rule.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..config import ConfigError, SimConfig
from .episode import RENDER_MODES, OneWorldEpisode, Worlds, action_count, check_action, next_seed, observation_bounds
from .render import FrameRenderer
from .tasks import env_options

__all__ = ["SwarmForagingEnv"]


class SwarmForagingEnv(OneWorldEpisode, gym.Env):
    """Robot ``learner`` acts by its actions; every other robot runs ``config.controller`` (RepAtt / RW).

    Observation, action and reward are those of one agent of
    :class:`~swarmforage.envs.parallel.SwarmForagingParallelEnv`; ``terminated`` at the
    stopping rule, ``truncated`` at ``run.max_time``; a step after either is refused.
    ``info``: ``step`` (simulation steps done), ``picked`` and ``delivered`` (the swarm's),
    ``deciding`` (whether the learner's next motion takes effect), ``action_mask`` (int8, 1 =
    the action can make a difference), ``skipped`` and ``elapsed`` (simulation steps beyond the
    first, and simulated seconds, that the step covered).

    Parameters
    ----------
    config : the run (default: the task's, else :class:`SimConfig`).
    task : a preset of :data:`swarmforage.envs.tasks.TASKS` (``"picks"``), or ``None``.
    learner : index of the learning robot (default 0).
    broadcast : ``"action"`` (the learner chooses its signal) or ``"scripted"``.
    stepping : ``"sim"`` (25 ms) or ``"decision"`` (until the learner next decides).
    observation : ``"scaled"`` (finite bounds) or ``"raw"``.
    reward : a term of :data:`~swarmforage.envs.episode.REWARD_TERMS` or a mapping term → weight.
    pick_reward : shaping reward per target the learner picks, added to the ``picks`` weight.
    render_mode : ``None``, ``"rgb_array"`` or ``"human"``.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 40}

    def __init__(self, config: SimConfig | None = None, *, task: str | None = None, learner: int = 0,
                 broadcast: str | None = None, stepping: str | None = None, observation: str | None = None,
                 reward=None, pick_reward: float = 0.0, render_mode: str | None = None, render_size: int = 480):
        self.options = env_options(config, task, broadcast, stepping, observation, reward, pick_reward, render_mode)
        self.config = self.options.config
        n = self.config.swarm.n_robots
        if isinstance(learner, bool) or not isinstance(learner, (int, np.integer)) or not 0 <= learner < n:
            raise ConfigError("learner", learner, f"must be a robot index 0..{n - 1}")
        self.learner = int(learner)
        self.broadcast = self.options.broadcast
        self.render_mode = render_mode
        self.render_size = render_size
        low, high = observation_bounds(self.config, self.options.observation)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Discrete(action_count(self.broadcast))
        self._learners = np.zeros(n, dtype=bool)
        self._learners[self.learner] = True
        self._renderer = FrameRenderer(render_size)
        self._worlds: Worlds | None = None
        self._codes = np.zeros((1, n), dtype=np.int64)
        self.episode_seed: int | None = None  # the seed of the current episode (simulate's seed)

    # pickling: the options travel, the running episode (compiled records) does not — reset again after loading
    def __getstate__(self):
        state = self.__dict__.copy()
        state["_worlds"] = None
        state["_renderer"] = None
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._renderer = FrameRenderer(self.render_size)

    def _info(self) -> dict:
        w = self.episode
        sim = w.sims[0]
        i = self.learner
        return {"step": sim.step_count, "picked": sim.picked_count, "delivered": sim.delivered_count,
                "deciding": bool(w.obs[0, i, 11] > 0), "action_mask": w.mask[0, i].copy(),
                "skipped": max(int(w.steps[0]) - 1, 0), "elapsed": float(w.steps[0]) * w.dt}

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self.episode_seed, _ = next_seed(None, seed)  # checks it
        super().reset(seed=seed)  # seeds self.np_random when given
        if seed is None:
            self.episode_seed = int(self.np_random.integers(2**63))
        if self._worlds is None:
            o = self.options
            self._worlds = Worlds(self.config, 1, self._learners, o.broadcast, o.stepping, o.observation, o.weights,
                                  observe_all=False)
        assert self.episode_seed is not None
        self._worlds.reset({0: self.episode_seed})
        if self.render_mode == "human":
            self.render()
        return self._worlds.obs[0, self.learner].copy(), self._info()

    def step(self, action):
        w = self.episode
        if w.status[0]:
            raise ConfigError("step", f"after the episode ended ({w.ended(0)})", "call reset() to start another")
        self._codes[0, self.learner] = check_action(action, self.action_space.n)
        w.step(self._codes)
        reward = float(w.rewards()[0, self.learner])
        obs = w.obs[0, self.learner].copy()
        if self.render_mode == "human":
            self.render()
        return obs, reward, bool(w.status[0] == 1), bool(w.status[0] == 2), self._info()

    def render(self):
        if self.render_mode is None or self._worlds is None or not self._worlds.ready:
            return None
        sim = self._worlds.sims[0]
        if self.render_mode == "human":
            self._renderer.show(sim, self._learners, self.metadata["render_fps"])
            return None
        return self._renderer.rgb(sim, self._learners)

    def close(self):
        self._renderer.close()
