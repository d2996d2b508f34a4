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
from .episode import RENDER_MODES, Episode, action_count, check_env_options, next_seed, observation_bounds
from .render import FrameRenderer

__all__ = ["SwarmForagingEnv"]


class SwarmForagingEnv(gym.Env):
    """Robot ``learner`` acts by its actions; every other robot runs ``config.controller`` (RepAtt / RW).

    Observation, action, reward and the step are those of one agent of
    :class:`~swarmforage.envs.parallel.SwarmForagingParallelEnv`; ``terminated`` at the
    stopping rule, ``truncated`` at ``run.max_time``. ``info``: ``step``, ``picked`` and
    ``delivered`` (the swarm's), ``deciding`` (whether the learner's next action takes effect).

    Parameters
    ----------
    config : the run (default :class:`SimConfig`).
    learner : index of the learning robot (default 0).
    broadcast : ``"action"`` (the learner chooses its signal) or ``"scripted"``.
    pick_reward : shaping reward per target the learner picks (default 0).
    render_mode : ``None`` or ``"rgb_array"``.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 40}

    def __init__(self, config: SimConfig | None = None, *, learner: int = 0, broadcast: str = "action",
                 pick_reward: float = 0.0, render_mode: str | None = None, render_size: int = 480):
        self.config = check_env_options(config, broadcast, pick_reward, render_mode)
        n = self.config.swarm.n_robots
        if isinstance(learner, bool) or not isinstance(learner, (int, np.integer)) or not 0 <= learner < n:
            raise ConfigError("learner", learner, f"must be a robot index 0..{n - 1}")
        self.learner = int(learner)
        self.broadcast = broadcast
        self.pick_reward = float(pick_reward)
        self.render_mode = render_mode
        low, high = observation_bounds(self.config)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Discrete(action_count(broadcast))
        self._learners = np.zeros(n, dtype=bool)
        self._learners[self.learner] = True
        self._robot = np.array([self.learner])
        self._renderer = FrameRenderer(render_size)
        self.episode: Episode | None = None
        self.episode_seed: int | None = None  # the seed of the current episode (simulate's seed)
        self._delivered = 0  # targets the swarm delivered in this episode

    def _info(self) -> dict:
        if self.episode is None:
            raise RuntimeError("call reset() first")
        sim = self.episode.sim
        return {"step": sim.step_count, "picked": sim.picked_count, "delivered": self._delivered,
                "deciding": bool(sim.deciding[self.learner])}

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self.episode_seed, _ = next_seed(None, seed)  # checks it
        super().reset(seed=seed)  # seeds self.np_random when given
        if seed is None:
            self.episode_seed = int(self.np_random.integers(2**63))
        self.episode = Episode(self.config, self.episode_seed, self._learners, self.broadcast, self.pick_reward)
        self._delivered = 0
        return self.episode.observe()[self.learner], self._info()

    def step(self, action):
        if self.episode is None:
            raise ConfigError("step", "before reset", "call reset() first")
        delivered, picked = self.episode.step(self._robot, np.array([int(action)], dtype=np.int64))
        self._delivered += int(delivered.sum())
        reward = float(self.episode.rewards(delivered, picked)[self.learner])
        obs = self.episode.observe()[self.learner]
        return obs, reward, self.episode.terminated, self.episode.truncated, self._info()

    def render(self):
        if self.render_mode is None or self.episode is None:
            return None
        return self._renderer.rgb(self.episode.sim)

    def close(self):
        self._renderer.close()
