"""Stable-Baselines3 ``VecEnv`` adapters over the batched environments (B worlds in one compiled call).

- :class:`LearnerVecEnv` over :class:`swarmforage.envs.SwarmForagingVectorEnv`: one learning
  robot per world among scripted RepAtt robots; every sample is a decision of a learner (what
  ``train_ppo.py`` trains on: the policy is then run on *every* robot, a shared policy);
- :class:`SharedPolicyVecEnv` over :class:`swarmforage.envs.SwarmForagingBatchedParallelEnv`:
  every robot of every world is one SB3 environment acting by the one policy.

Every robot of every one of the B worlds is one of SB3's ``num_envs = B·n`` environments, so
a single policy (PPO's) acts for all of them — the decentralised, same-rule-on-every-robot
controller the study asks for — and the B worlds are stepped in one compiled call. A world
whose episode ends is reset in the same call; its robots' ``infos`` carry SB3's
``terminal_observation`` and, at the time limit, ``TimeLimit.truncated`` (so PPO bootstraps).

It also keeps what the learning curve needs: the team's picks per minute of simulated time
in each rollout (:attr:`picks_per_minute`, read and cleared by the training callback).
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from swarmforage.envs import SwarmForagingBatchedParallelEnv, SwarmForagingVectorEnv


class _Interface(VecEnv):
    """The parts of SB3's VecEnv interface that a batch of worlds answers alike."""

    def close(self):
        pass

    def get_attr(self, attr_name, indices=None):
        return [getattr(self, attr_name, None)] * len(self._indices(indices))

    def set_attr(self, attr_name, value, indices=None):
        setattr(self, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        raise AttributeError(f"{type(self).__name__} has no per-environment method {method_name!r}")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._indices(indices))

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else indices


class LearnerVecEnv(_Interface):
    def __init__(self, n_worlds: int = 32, seed: int = 0, **options):
        self.vec = SwarmForagingVectorEnv(n_worlds, **options)
        super().__init__(n_worlds, self.vec.single_observation_space, self.vec.single_action_space)
        self._seed = seed
        self._actions = np.zeros(n_worlds, dtype=np.int64)
        self._picks = 0.0  # the learners' picks since the last read
        self._sim_time = 0.0  # simulated s of every world since the last read

    def reset(self):
        obs, _ = self.vec.reset(seed=self._seed)
        self._seed += self.num_envs
        return obs

    def step_async(self, actions):
        self._actions = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)

    def step_wait(self):
        obs, rewards, term, trunc, infos = self.vec.step(self._actions)
        self._picks += float(self.vec.last_picked[:, self.vec.learner].sum())
        self._sim_time += float(infos["elapsed"].sum())
        info_list = [{} for _ in range(self.num_envs)]
        if "final_obs" in infos:
            for b in np.flatnonzero(infos["_final_obs"]):
                info_list[b]["terminal_observation"] = infos["final_obs"][b]
                info_list[b]["TimeLimit.truncated"] = bool(trunc[b] and not term[b])
        return obs, rewards.astype(np.float32), term | trunc, info_list

    def take_picks_per_minute(self) -> float | None:
        """The learner's picks per simulated minute since the last call, × n robots (a swarm of such robots), or None."""
        if self._sim_time <= 0:
            return None
        rate = 60.0 * self._picks / self._sim_time * self.vec.config.swarm.n_robots
        self._picks = self._sim_time = 0.0
        return rate


class SharedPolicyVecEnv(_Interface):
    def __init__(self, n_worlds: int = 2, seed: int = 0, **options):
        self.batch = SwarmForagingBatchedParallelEnv(n_worlds, **options)
        self.n_worlds, self.n_agents = n_worlds, self.batch.n_agents
        super().__init__(n_worlds * self.n_agents, self.batch.single_observation_space, self.batch.single_action_space)
        self._seed = seed
        self._actions = np.zeros(self.num_envs, dtype=np.int64)
        self._picks = 0.0  # team picks since the last read
        self._sim_time = 0.0  # simulated s of every world since the last read

    def reset(self):
        obs, _ = self.batch.reset(seed=self._seed)
        self._seed += self.n_worlds  # a later reset() gives new worlds
        return obs.reshape(self.num_envs, -1)

    def step_async(self, actions):
        self._actions = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)

    def step_wait(self):
        obs, rewards, term, trunc, infos = self.batch.step(self._actions.reshape(self.n_worlds, self.n_agents))
        self._picks += float(self.batch.last_picked.sum())
        self._sim_time += float(infos["elapsed"].sum())
        done = np.repeat(term | trunc, self.n_agents)
        truncated = np.repeat(trunc & ~term, self.n_agents)
        info_list = [{} for _ in range(self.num_envs)]
        if "final_obs" in infos:
            for j, b in enumerate(infos["final_worlds"]):
                for i in range(self.n_agents):
                    k = b * self.n_agents + i
                    info_list[k]["terminal_observation"] = infos["final_obs"][j, i]
                    info_list[k]["TimeLimit.truncated"] = bool(truncated[k])
        return obs.reshape(self.num_envs, -1), rewards.reshape(-1).astype(np.float32), done, info_list

    def take_picks_per_minute(self) -> float | None:
        """Team picks per simulated minute (per world) since the last call, or None."""
        if self._sim_time <= 0:
            return None
        rate = 60.0 * self._picks / self._sim_time
        self._picks = self._sim_time = 0.0
        return rate

    def close(self):
        self.batch.close()
