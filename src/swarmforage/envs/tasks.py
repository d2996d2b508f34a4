"""Task presets and the environments' options: which run, how a step is cut, what is observed and rewarded (docs/envs.md).

A task is a named set of defaults for every option of the environments: ``task="picks"``
(or the registered id ``swarmforage/ForagingPicks-v0``) is the set-up that PPO learns from
out of the box (docs/envs.md, "The picks task"). An option given explicitly overrides the
task's value; with no task the options keep their study defaults (the paper's run, one
simulation step per env step, the learner's own deliveries as reward).

Reward terms (per robot, summed over the simulation steps one env step covers):

================  ==========================================================================
``picks``         targets the robot picked
``deliveries``    targets the robot delivered at the nest
``team_picks``    targets the whole swarm picked (the same for every robot: a shared reward)
``team_deliveries`` targets the whole swarm delivered (shared)
``time``          −dt per simulation step (−elapsed s): an episode's sum is −t_end, which is
                  −t_90 when it ends by the stopping rule (SPEC §6), so maximising it is
                  minimising the study's measure
================  ==========================================================================

``reward`` is a term's name (weight 1) or a mapping of terms to finite weights; the legacy
``pick_reward`` adds its value to the ``picks`` weight (the pick shaping).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

from ..config import ConfigError, SimConfig
from .episode import BROADCAST_MODES, RENDER_MODES, REWARD_TERMS

__all__ = ["Task", "TASKS", "EnvOptions", "env_options", "reward_weights", "STEPPINGS", "OBSERVATIONS"]

STEPPINGS = ("sim", "decision")
OBSERVATIONS = ("scaled", "raw")


@dataclass(frozen=True)
class Task:
    """A named preset: the run's sections and the defaults of the other options."""

    name: str
    sections: Mapping[str, Any]  # SimConfig.from_dict sections
    stepping: str
    observation: str
    reward: Any
    broadcast: str
    measure: str  # what its evaluation reports
    description: str = ""


TASKS: dict[str, Task] = {
    "picks": Task(
        name="picks",
        # 36 robots, 200 targets spread over the 50 m arena, 120 s episodes; the stopping rule is
        # all targets (not reached in 120 s), so every episode has the same length
        sections={"world": {"name": "Uniform50m"}, "run": {"max_time": 120.0, "stop_fraction": 1.0}},
        stepping="decision", observation="scaled", reward="picks", broadcast="action",
        measure="team picks per minute",
        description="Uniform50m, 120 s episodes, decision-level steps, scaled observations, reward = own picks",
    ),
}


@dataclass(frozen=True)
class EnvOptions:
    """The resolved options every environment shares."""

    config: SimConfig
    task: str | None
    broadcast: str
    stepping: str
    observation: str
    weights: dict[str, float] = field(default_factory=dict)
    render_mode: str | None = None


def reward_weights(reward, pick_reward: float = 0.0) -> dict[str, float]:
    """``reward`` (a term name or a mapping term → weight) as a weight per term, with ``pick_reward`` added to ``picks``."""
    allowed = "must be one of " + ", ".join(REWARD_TERMS) + " or a mapping of them to finite weights"
    if isinstance(reward, str):
        if reward not in REWARD_TERMS:
            raise ConfigError("reward", reward, allowed)
        weights = {reward: 1.0}
    elif isinstance(reward, Mapping):
        weights = {}
        for term, w in reward.items():
            if term not in REWARD_TERMS:
                raise ConfigError("reward", term, allowed)
            if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w):
                raise ConfigError(f"reward[{term!r}]", w, "must be a finite number (the term's weight)")
            weights[term] = float(w)
    else:
        raise ConfigError("reward", reward, allowed)
    if isinstance(pick_reward, bool) or not isinstance(pick_reward, (int, float)) or not math.isfinite(pick_reward):
        raise ConfigError("pick_reward", pick_reward, "must be a finite number (reward per target picked)")
    if pick_reward:
        weights["picks"] = weights.get("picks", 0.0) + float(pick_reward)
    return weights


def env_options(config=None, task: str | None = None, broadcast: str | None = None, stepping: str | None = None,
                observation: str | None = None, reward=None, pick_reward: float = 0.0,
                render_mode: str | None = None) -> EnvOptions:
    """Validate and resolve the options: explicit values, else the task's, else the study defaults."""
    if task is not None and task not in TASKS:
        raise ConfigError("task", task, "must be None or one of " + ", ".join(TASKS))
    t = TASKS[task] if task is not None else None
    if config is None:
        config = SimConfig.from_dict(dict(t.sections)) if t is not None else SimConfig()
    if not isinstance(config, SimConfig):
        raise ConfigError("config", type(config).__name__, "must be a SimConfig")
    broadcast = broadcast if broadcast is not None else (t.broadcast if t else "action")
    stepping = stepping if stepping is not None else (t.stepping if t else "sim")
    observation = observation if observation is not None else (t.observation if t else "scaled")
    reward = reward if reward is not None else (t.reward if t else "deliveries")
    for name, value, allowed in (("broadcast", broadcast, BROADCAST_MODES), ("stepping", stepping, STEPPINGS),
                                 ("observation", observation, OBSERVATIONS)):
        if value not in allowed:
            raise ConfigError(name, value, "must be one of " + ", ".join(allowed))
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ConfigError("render_mode", render_mode, "must be None, " + " or ".join(repr(m) for m in RENDER_MODES))
    return EnvOptions(config, task, broadcast, stepping, observation, reward_weights(reward, pick_reward),
                      render_mode)
