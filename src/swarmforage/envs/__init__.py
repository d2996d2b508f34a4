"""Reinforcement-learning environments on the step API (docs/envs.md); needs the ``rl`` extra.

- :class:`SwarmForagingParallelEnv` — PettingZoo ``ParallelEnv``, one agent per robot;
- :class:`SwarmForagingEnv` — Gymnasium ``Env``, one learning robot among scripted RepAtt/RW robots;
- :class:`SwarmForagingVectorEnv`, :class:`SwarmForagingBatchedParallelEnv` — B worlds in one compiled call.

All run :mod:`swarmforage.envs.controller` (the wrapped scripted controller with the
learners' actions) and share :mod:`swarmforage.envs.episode` (the worlds, observation,
action codes, reward, the step boundary) and :mod:`swarmforage.envs.tasks` (the presets and
options). ``pip install "swarmforage[rl]"`` installs Gymnasium and PettingZoo.

Importing this package registers the Gymnasium ids (``gym.make`` / ``gym.make_vec``):

- ``swarmforage/Foraging-v0`` — :class:`SwarmForagingEnv` with the study's defaults;
- ``swarmforage/ForagingPicks-v0`` — the same with ``task="picks"`` (the preset that learns).
"""

from __future__ import annotations

try:
    import gymnasium
    import pettingzoo  # noqa: F401
except ImportError as missing:  # pragma: no cover - the message is the point
    raise ImportError(f"swarmforage.envs needs {missing.name}: pip install 'swarmforage[rl]'") from missing

from .controller import GO_HOME, KEEP, MOTION_NAMES, SCRIPTED, TARGET, TUMBLE
from .episode import OBS_FIELDS, REWARD_TERMS, SIGNALS, action_count, decode_actions
from .parallel import SwarmForagingParallelEnv
from .single import SwarmForagingEnv
from .tasks import TASKS
from .vector import SwarmForagingBatchedParallelEnv, SwarmForagingVectorEnv

__all__ = ["SwarmForagingParallelEnv", "SwarmForagingEnv", "SwarmForagingVectorEnv", "SwarmForagingBatchedParallelEnv",
           "OBS_FIELDS", "SIGNALS", "MOTION_NAMES", "REWARD_TERMS", "TASKS", "KEEP", "TUMBLE", "TARGET", "GO_HOME",
           "SCRIPTED", "action_count", "decode_actions", "encode_action", "ENV_IDS"]

ENV_IDS = {"swarmforage/Foraging-v0": {}, "swarmforage/ForagingPicks-v0": {"task": "picks"}}

for _id, _kwargs in ENV_IDS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(_id, entry_point="swarmforage.envs.single:SwarmForagingEnv",
                           vector_entry_point="swarmforage.envs.vector:SwarmForagingVectorEnv", kwargs=_kwargs,
                           disable_env_checker=False)


def encode_action(motion: int, signal: int = 0) -> int:
    """The action code of ``motion`` (KEEP/TUMBLE/TARGET/GO_HOME) and ``signal`` (0 silent, 1 repulsion, 2 attraction)."""
    return 3 * int(motion) + int(signal)
