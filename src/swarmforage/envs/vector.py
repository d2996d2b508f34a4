"""Batched environments: B worlds stepped in one compiled call (docs/envs.md, "Batched environments").

- :class:`SwarmForagingVectorEnv` — a Gymnasium ``VectorEnv`` of B single-learner worlds
  (what ``gym.make_vec("swarmforage/Foraging-v0", num_envs=B)`` builds);
- :class:`SwarmForagingBatchedParallelEnv` — B parallel-env worlds as arrays: every robot of
  every world is an agent (``(B, n)`` actions, observations ``(B, n, 12)``), for a shared policy.

Both are one :class:`~swarmforage.envs.episode.Worlds`: one call steps all B worlds (not B
Python objects). Both reset a world whose episode ended in the same call
(Gymnasium's ``AutoresetMode.SAME_STEP``): the returned observation is the new episode's
first, and ``infos["final_obs"]`` / ``infos["final_info"]`` hold the last one. A world's
next seed is drawn from a generator restarted by ``reset(seed=s)`` (world ``b`` first gets
``s + b``), so a seeded run of a batch is reproducible.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from ..config import ConfigError, SimConfig
from .episode import Worlds, action_count, check_actions, next_seed, observation_bounds
from .tasks import env_options

__all__ = ["SwarmForagingVectorEnv", "SwarmForagingBatchedParallelEnv"]


def _check_count(value, name: str = "num_envs") -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 1 <= value <= 4096:
        raise ConfigError(name, value, "must be an integer number of worlds in [1, 4096]")
    return int(value)


class _Batch:
    """What both batched envs share: the options, the worlds, seeding and the same-step reset."""

    def _setup(self, num_envs, learners_of, config, task, broadcast, stepping, observation, reward, pick_reward,
               observe_all: bool = True):
        self.options = env_options(config, task, broadcast, stepping, observation, reward, pick_reward, None)
        self.config = self.options.config
        self.num_envs = _check_count(num_envs)
        n = self.config.swarm.n_robots
        self._learners = learners_of(n)
        self._n_actions = action_count(self.options.broadcast)
        self._rng: np.random.Generator | None = None
        self._worlds: Worlds | None = None
        self._codes = np.zeros((self.num_envs, n), dtype=np.int64)
        self._observe_all = observe_all
        self.last_steps = np.zeros(self.num_envs, dtype=np.int64)  # simulation steps of the last step, per world
        self.last_picked = np.zeros((self.num_envs, n), dtype=np.int64)  # targets each robot picked in it

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_worlds"] = None
        return state

    @property
    def worlds(self) -> Worlds:
        if self._worlds is None or not self._worlds.ready:
            raise ConfigError("worlds", "before reset", "call reset() first")
        return self._worlds

    def _reset_all(self, seed) -> None:
        if seed is not None:
            first, self._rng = next_seed(None, seed)
            seeds = {b: first + b for b in range(self.num_envs)}
        else:
            seeds = {}
            for b in range(self.num_envs):
                seeds[b], self._rng = next_seed(self._rng, None)
        if self._worlds is None:
            o = self.options
            self._worlds = Worlds(self.config, self.num_envs, self._learners, o.broadcast, o.stepping, o.observation,
                                  o.weights, self._observe_all)
        self._worlds.reset(seeds)
        self.last_steps[:] = 0
        self.last_picked[:] = 0

    def _step_worlds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """Step every world with ``self._codes``; returns rewards (B, n), terminated, truncated, the ended
        worlds and their final observations (B, n, F) before they are reset."""
        w = self.worlds
        w.step(self._codes)
        rewards = w.rewards()
        self.last_steps = w.steps.copy()  # before the same-step resets overwrite them
        self.last_picked = w.picked.copy()
        terminated = w.status == 1
        truncated = w.status == 2
        done = np.flatnonzero(terminated | truncated)
        final: dict = {}
        if done.size:
            final = {"obs": w.obs[done].copy(), "mask": w.mask[done].copy(),
                     "picked": [w.sims[b].picked_count for b in done], "seed": [w.seeds[b] for b in done]}
            seeds = {}
            for b in done:
                seeds[int(b)], self._rng = next_seed(self._rng, None)
            w.reset(seeds)
        return rewards, terminated, truncated, done, final


class SwarmForagingVectorEnv(_Batch, VectorEnv):
    """B single-learner worlds (robot ``learner`` learns, the others run ``config.controller``) as a ``VectorEnv``.

    Options as :class:`~swarmforage.envs.single.SwarmForagingEnv`. ``infos``: ``action_mask``
    (B, A) int8, ``skipped`` and ``elapsed`` (B,), and for the worlds that ended in this step
    ``final_obs`` / ``final_info`` (object arrays, ``None`` elsewhere) and ``_final_obs``.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, config: SimConfig | None = None, *, task: str | None = None,
                 learner: int = 0, broadcast: str | None = None, stepping: str | None = None,
                 observation: str | None = None, reward=None, pick_reward: float = 0.0, render_mode: str | None = None,
                 **ignored):
        if render_mode is not None:
            raise ConfigError("render_mode", render_mode, "must be None for the vector env (render one SwarmForagingEnv)")

        def learners_of(n: int) -> np.ndarray:
            if isinstance(learner, bool) or not isinstance(learner, (int, np.integer)) or not 0 <= learner < n:
                raise ConfigError("learner", learner, f"must be a robot index 0..{n - 1}")
            m = np.zeros(n, dtype=bool)
            m[int(learner)] = True
            return m

        self._setup(num_envs, learners_of, config, task, broadcast, stepping, observation, reward, pick_reward,
                    observe_all=False)
        self.learner = int(learner)
        self.render_mode = None
        low, high = observation_bounds(self.config, self.options.observation)
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.single_action_space = spaces.Discrete(self._n_actions)
        self.observation_space = spaces.Box(np.tile(low, (self.num_envs, 1)), np.tile(high, (self.num_envs, 1)),
                                            dtype=np.float32)
        self.action_space = spaces.MultiDiscrete(np.full(self.num_envs, self._n_actions))

    def _infos(self) -> dict:
        w = self.worlds
        i = self.learner
        return {"action_mask": w.mask[:, i].copy(), "skipped": np.maximum(self.last_steps - 1, 0),
                "elapsed": self.last_steps * w.dt, "_action_mask": np.ones(self.num_envs, dtype=bool)}

    def reset(self, *, seed=None, options=None):
        if seed is not None and not isinstance(seed, (int, np.integer)) or isinstance(seed, bool):
            raise ConfigError("seed", seed, "must be an integer in [0, 2^63) (world b gets seed + b)")
        self._reset_all(seed)
        return self.worlds.obs[:, self.learner].copy(), self._infos()

    def step(self, actions):
        self._codes[:, self.learner] = check_actions(actions, (self.num_envs,), self._n_actions)
        rewards, terminated, truncated, done, final = self._step_worlds()
        w = self.worlds
        infos = self._infos()
        if done.size:
            final_obs = np.full(self.num_envs, None, dtype=object)
            final_info = np.full(self.num_envs, None, dtype=object)
            for j, b in enumerate(done):
                final_obs[b] = final["obs"][j, self.learner]
                final_info[b] = {"action_mask": final["mask"][j, self.learner], "picked": final["picked"][j],
                                 "seed": final["seed"][j]}
            flag = np.zeros(self.num_envs, dtype=bool)
            flag[done] = True
            infos.update(final_obs=final_obs, _final_obs=flag, final_info=final_info, _final_info=flag)
        return (w.obs[:, self.learner].copy(), rewards[:, self.learner].copy(), terminated, truncated, infos)

    def close_extras(self, **kwargs):
        self._worlds = None


class SwarmForagingBatchedParallelEnv(_Batch):
    """B worlds of :class:`~swarmforage.envs.parallel.SwarmForagingParallelEnv` as arrays (every robot an agent).

    ``reset(seed)`` → ``(obs (B, n, 12), infos)``; ``step(actions (B, n))`` → ``(obs, rewards (B, n),
    terminated (B,), truncated (B,), infos)``, the ended worlds reset in the same call
    (``infos["final_obs"]`` (k, n, 12) and ``infos["final_worlds"]`` their indices). ``infos``:
    ``action_mask`` (B, n, A), ``skipped``/``elapsed`` (B,). Options as the parallel env.
    """

    def __init__(self, num_envs: int = 1, config: SimConfig | None = None, *, task: str | None = None,
                 broadcast: str | None = None, stepping: str | None = None, observation: str | None = None,
                 reward=None, pick_reward: float = 0.0):
        self._setup(num_envs, lambda n: np.ones(n, dtype=bool), config, task, broadcast, stepping, observation,
                    reward, pick_reward)
        self.n_agents = self.config.swarm.n_robots
        low, high = observation_bounds(self.config, self.options.observation)
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.single_action_space = spaces.Discrete(self._n_actions)

    def _infos(self) -> dict:
        w = self.worlds
        return {"action_mask": w.mask.copy(), "skipped": np.maximum(self.last_steps - 1, 0),
                "elapsed": self.last_steps * w.dt}

    def reset(self, seed=None):
        self._reset_all(seed)
        return self.worlds.obs.copy(), self._infos()

    def step(self, actions):
        self._codes[:] = check_actions(actions, (self.num_envs, self.n_agents), self._n_actions)
        rewards, terminated, truncated, done, final = self._step_worlds()
        infos = self._infos()
        if done.size:
            infos.update(final_obs=final["obs"], final_worlds=done, final_picked=np.array(final["picked"]))
        return self.worlds.obs.copy(), rewards, terminated, truncated, infos

    def close(self):
        self._worlds = None
