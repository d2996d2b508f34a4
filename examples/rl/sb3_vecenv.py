"""A Stable-Baselines3 ``VecEnv`` over :class:`swarmforage.envs.SwarmForagingBatchedParallelEnv`: one policy shared by every robot.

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

from swarmforage.envs import SwarmForagingBatchedParallelEnv


class SharedPolicyVecEnv(VecEnv):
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

    # the rest of SB3's VecEnv interface
    def close(self):
        self.batch.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self, attr_name, None)] * len(self._indices(indices))

    def set_attr(self, attr_name, value, indices=None):
        setattr(self, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        raise AttributeError(f"SharedPolicyVecEnv has no per-agent env method {method_name!r}")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._indices(indices))

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else indices
