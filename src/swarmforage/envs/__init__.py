"""Reinforcement-learning environments on the step API (docs/envs.md); needs the ``rl`` extra.

- :class:`SwarmForagingParallelEnv` — PettingZoo ``ParallelEnv``, one agent per robot;
- :class:`SwarmForagingEnv` — Gymnasium ``Env``, one learning robot among scripted RepAtt/RW robots.

Both run :mod:`swarmforage.envs.controller` (the wrapped scripted controller with the
learners' actions) and share :mod:`swarmforage.envs.episode` (observation, action codes,
reward, the step boundary). ``pip install "swarmforage[rl]"`` installs Gymnasium and PettingZoo.
"""

from __future__ import annotations

try:
    import gymnasium  # noqa: F401
    import pettingzoo  # noqa: F401
except ImportError as missing:  # pragma: no cover - the message is the point
    raise ImportError(f"swarmforage.envs needs {missing.name}: pip install 'swarmforage[rl]'") from missing

from .controller import GO_HOME, KEEP, MOTION_NAMES, SCRIPTED, TARGET, TUMBLE
from .episode import OBS_FIELDS, SIGNALS, action_count, decode_actions
from .parallel import SwarmForagingParallelEnv
from .single import SwarmForagingEnv

__all__ = ["SwarmForagingParallelEnv", "SwarmForagingEnv", "OBS_FIELDS", "SIGNALS", "MOTION_NAMES", "KEEP",
           "TUMBLE", "TARGET", "GO_HOME", "SCRIPTED", "action_count", "decode_actions", "encode_action"]


def encode_action(motion: int, signal: int = 0) -> int:
    """The action code of ``motion`` (KEEP/TUMBLE/TARGET/GO_HOME) and ``signal`` (0 silent, 1 repulsion, 2 attraction)."""
    return 3 * int(motion) + int(signal)
