"""The multi-agent environment: a PettingZoo ``ParallelEnv`` with one agent per robot (docs/envs.md)."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from ..config import ConfigError, SimConfig
from .episode import RENDER_MODES, Episode, action_count, check_env_options, next_seed, observation_bounds
from .render import FrameRenderer

__all__ = ["SwarmForagingParallelEnv"]

class SwarmForagingParallelEnv(ParallelEnv):
    """Every robot of a swarm foraging run is an agent (``"robot_0"`` … ``"robot_{n-1}"``).

    One step is one simulation step (25 ms). Observation: ``Box`` of :data:`OBS_FIELDS`;
    action: ``Discrete(12)`` = ``3·motion + signal`` (motion ``KEEP, TUMBLE, TARGET, GO_HOME``
    = 0…3; signal silent, repulsion, attraction = 0…2), or ``Discrete(4)`` motions with
    ``broadcast="scripted"``; reward: targets delivered (+ ``pick_reward`` per pick). All agents
    terminate together at the stopping rule and are truncated together at ``run.max_time``.
    ``reset(seed=s)`` runs the episode of ``simulate(config, s)``'s world, starts and random
    streams.

    Parameters
    ----------
    config : the run (default :class:`SimConfig`); ``controller`` gives the tumble angle and
        the broadcast rule of ``broadcast="scripted"``.
    broadcast : ``"action"`` (each agent chooses its signal) or ``"scripted"``.
    pick_reward : shaping reward per target picked (default 0).
    render_mode : ``None`` or ``"rgb_array"`` (``render_size`` px square).
    """

    metadata = {"render_modes": list(RENDER_MODES), "name": "swarmforage_foraging_v0", "is_parallelizable": True}

    def __init__(self, config: SimConfig | None = None, *, broadcast: str = "action", pick_reward: float = 0.0,
                 render_mode: str | None = None, render_size: int = 480):
        self.config = check_env_options(config, broadcast, pick_reward, render_mode)
        self.broadcast = broadcast
        self.pick_reward = float(pick_reward)
        self.render_mode = render_mode
        n = self.config.swarm.n_robots
        self.possible_agents = [f"robot_{i}" for i in range(n)]
        self.agents: list[str] = []
        low, high = observation_bounds(self.config)
        self._obs_space = spaces.Box(low, high, dtype=np.float32)
        self._act_space = spaces.Discrete(action_count(broadcast))
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._all = np.arange(n)
        self._renderer = FrameRenderer(render_size)
        self._rng: np.random.Generator | None = None
        self.episode: Episode | None = None
        self.episode_seed: int | None = None  # the seed of the current episode (simulate's seed)

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    @property
    def step_count(self) -> int:
        """Simulation steps done in this episode (the ``k`` of the step the next actions are for)."""
        if self.episode is None:
            raise RuntimeError("call reset() first")
        return self.episode.sim.step_count

    def reset(self, seed=None, options=None):
        self.episode_seed, self._rng = next_seed(self._rng, seed)
        self.episode = Episode(self.config, self.episode_seed, np.ones(len(self.possible_agents), dtype=bool),
                               self.broadcast, self.pick_reward)
        self.agents = list(self.possible_agents)
        obs = self.episode.observe()
        return dict(zip(self.agents, obs)), {a: {} for a in self.agents}

    def step(self, actions):
        if self.episode is None or not self.agents:
            raise ConfigError("step", "before reset", "call reset() first (and again after the episode ends)")
        try:
            codes = np.fromiter((actions[a] for a in self.agents), dtype=np.int64, count=len(self.agents))
        except KeyError as missing:
            raise ConfigError("actions", f"no action for {missing.args[0]}", "must give every live agent an action")
        delivered, picked = self.episode.step(self._all, codes)
        rewards = self.episode.rewards(delivered, picked)
        obs = self.episode.observe()
        agents = self.agents
        term = self.episode.terminated
        trunc = self.episode.truncated
        out = (dict(zip(agents, obs)), dict(zip(agents, rewards.tolist())), dict.fromkeys(agents, term),
               dict.fromkeys(agents, trunc), {a: {} for a in agents})
        if term or trunc:
            self.agents = []
        return out

    def render(self):
        if self.render_mode is None or self.episode is None:
            return None
        return self._renderer.rgb(self.episode.sim)

    def close(self):
        self._renderer.close()
