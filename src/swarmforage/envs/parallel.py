"""The multi-agent environment: a PettingZoo ``ParallelEnv`` with one agent per robot (docs/envs.md)."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from ..config import ConfigError, SimConfig
from .episode import (RENDER_MODES, OneWorldEpisode, Worlds, action_count, check_action, global_state, next_seed,
                      observation_bounds, state_bounds)
from .render import FrameRenderer
from .tasks import env_options

__all__ = ["SwarmForagingParallelEnv"]


class SwarmForagingParallelEnv(OneWorldEpisode, ParallelEnv):
    """Every robot of a swarm foraging run is an agent (``"robot_0"`` … ``"robot_{n-1}"``).

    One step is one simulation step (25 ms), or with ``stepping="decision"`` the steps until
    any robot next decides. Observation: ``Box`` of :data:`OBS_FIELDS`; action:
    ``Discrete(12)`` = ``3·motion + signal`` (motion ``KEEP, TUMBLE, TARGET, GO_HOME`` = 0…3;
    signal silent, repulsion, attraction = 0…2), or ``Discrete(4)`` motions with
    ``broadcast="scripted"``; reward: the weighted terms of ``reward``. All agents terminate
    together at the stopping rule and are truncated together at ``run.max_time``; a step
    after that says which. ``infos[agent]``: ``action_mask``, ``skipped``, ``elapsed``.
    :meth:`state` is the whole world for a centralised critic. ``reset(seed=s)`` runs the
    episode of ``simulate(config, s)``'s world, starts and random streams.

    Parameters are those of :class:`~swarmforage.envs.single.SwarmForagingEnv` but ``learner``.
    """

    metadata = {"render_modes": list(RENDER_MODES), "name": "swarmforage_foraging_v0", "is_parallelizable": True,
                "render_fps": 40}

    def __init__(self, config: SimConfig | None = None, *, task: str | None = None, broadcast: str | None = None,
                 stepping: str | None = None, observation: str | None = None, reward=None, pick_reward: float = 0.0,
                 render_mode: str | None = None, render_size: int = 480):
        self.options = env_options(config, task, broadcast, stepping, observation, reward, pick_reward, render_mode)
        self.config = self.options.config
        self.broadcast = self.options.broadcast
        self.render_mode = render_mode
        self.render_size = render_size
        n = self.config.swarm.n_robots
        self.possible_agents = [f"robot_{i}" for i in range(n)]
        self.agents: list[str] = []
        low, high = observation_bounds(self.config, self.options.observation)
        self._obs_space = spaces.Box(low, high, dtype=np.float32)
        self._act_space = spaces.Discrete(action_count(self.broadcast))
        low, high = state_bounds(self.config)
        self.state_space = spaces.Box(low, high, dtype=np.float32)
        self._renderer = FrameRenderer(render_size)
        self._rng: np.random.Generator | None = None
        self._worlds: Worlds | None = None
        self._codes = np.zeros((1, n), dtype=np.int64)
        self.episode_seed: int | None = None  # the seed of the current episode (simulate's seed)

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_worlds"] = None
        state["_renderer"] = None
        state["agents"] = []
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._renderer = FrameRenderer(self.render_size)

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    @property
    def step_count(self) -> int:
        """Simulation steps done in this episode (the ``k`` of the step the next actions are for)."""
        return self.sim.step_count

    def state(self) -> np.ndarray:
        return global_state(self.sim)

    def _infos(self) -> dict:
        w = self.episode
        skipped = max(int(w.steps[0]) - 1, 0)
        elapsed = float(w.steps[0]) * w.dt
        mask = w.mask[0]
        return {a: {"action_mask": mask[i].copy(), "skipped": skipped, "elapsed": elapsed}
                for i, a in enumerate(self.agents)}

    def reset(self, seed=None, options=None):
        self.episode_seed, self._rng = next_seed(self._rng, seed)
        if self._worlds is None:
            o = self.options
            self._worlds = Worlds(self.config, 1, np.ones(len(self.possible_agents), dtype=bool), o.broadcast,
                                  o.stepping, o.observation, o.weights)
        self._worlds.reset({0: self.episode_seed})
        self.agents = list(self.possible_agents)
        if self.render_mode == "human":
            self.render()
        return dict(zip(self.agents, self._worlds.obs[0].copy())), self._infos()

    def step(self, actions):
        if self._worlds is None or not self._worlds.ready:
            raise ConfigError("step", "before reset", "call reset() first")
        w = self._worlds
        if not self.agents:
            raise ConfigError("step", f"after the episode ended ({w.ended(0)})", "call reset() to start another")
        if not isinstance(actions, dict):
            raise ConfigError("actions", type(actions).__name__, "must be a dict of agent name -> action code")
        n_actions = self._act_space.n
        for i, a in enumerate(self.agents):
            if a not in actions:
                raise ConfigError("actions", f"no action for {a}", "must give every live agent an action")
            self._codes[0, i] = check_action(actions[a], n_actions, f"actions[{a!r}]")
        w.step(self._codes)
        rewards = w.rewards()[0]
        agents = self.agents
        term = bool(w.status[0] == 1)
        trunc = bool(w.status[0] == 2)
        out = (dict(zip(agents, w.obs[0].copy())), dict(zip(agents, rewards.tolist())), dict.fromkeys(agents, term),
               dict.fromkeys(agents, trunc), self._infos())
        if term or trunc:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return out

    def render(self):
        if self.render_mode is None or self._worlds is None or not self._worlds.ready:
            return None
        if self.render_mode == "human":
            self._renderer.show(self.sim, None, self.metadata["render_fps"])
            return None
        return self._renderer.rgb(self.sim, None)

    def close(self):
        self._renderer.close()
