"""A controller that misbehaves on request: the engine's plug-in checks are tested against it.

``controller.fault`` picks what robot ``controller.robot`` does at step ``controller.at_step``
(at its first decision from that step on; every other robot, and step, drives straight ahead, so nothing is ever picked and
a run lasts ``run.max_time``)::

    swarmforage run --controller tests/faulty_controller.py:FAULTY --set controller.fault=nan_heading

One compiled engine covers every fault (they are parameters, not code), so the tests compile
it once. ``raise_in`` makes the Python function of that name raise ``ZeroDivisionError``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from swarmforage import ConfigError
import numpy as np

from swarmforage.controllers.base import Controller, commit_turn, go_to
from swarmforage.core.jit import kernel_jit
from swarmforage.modes import DRIVE, HOLD, SEARCH, SILENT

#: fault name -> code read by the compiled functions
FAULTS = {"none": 0, "nan_heading": 1, "inf_heading": 2, "huge_heading": 3, "decision_1e8": 4, "decision_-4": 5,
          "mode_6": 6, "mode_-1": 7, "signal_7": 8, "nan_turn": 9, "nan_point": 10, "mode_6_in_broadcast": 11,
          "teleport": 12, "drop_load": 13}
RAISE_IN = ("", "params", "state", "prepare")


@dataclass(frozen=True)
class FaultyConfig:
    kind: str = "faulty"
    fault: str = "none"
    robot: int = 0
    at_step: int = 10
    raise_in: str = ""

    def __post_init__(self):
        if self.fault not in FAULTS:
            raise ConfigError("controller.fault", self.fault, "must be one of " + ", ".join(FAULTS))
        if self.raise_in not in RAISE_IN:
            raise ConfigError("controller.raise_in", self.raise_in, "must be one of params, state, prepare")


class FaultyParams(NamedTuple):
    fault: int
    robot: int
    at_step: int


def params(config, prepared=None) -> FaultyParams:
    c = config.controller
    if c.raise_in == "params":
        return 1 / 0  # type: ignore[return-value]
    return FaultyParams(FAULTS[c.fault], c.robot, c.at_step)


class FaultyState(NamedTuple):
    done: np.ndarray  # (1,) 1 once the fault was made


def state(config, cp, n, T):
    if config.controller.raise_in == "state":
        1 / 0
    return FaultyState(np.zeros(1, dtype=np.int64))


def prepare(config, **options):
    if config.controller.raise_in == "prepare":
        1 / 0
    return None


@kernel_jit(inline="always")
def decide(i, key, st, pr, cs, cp):
    st.swarm.mode[i] = SEARCH
    st.swarm.aiming[i] = False
    if i != cp.robot or st.tallies.counters[0] < cp.at_step or cs.done[0] != 0:
        return DRIVE
    cs.done[0] = 1
    f = cp.fault
    if f == 1:
        st.swarm.heading[i] = math.nan
    elif f == 2:
        st.swarm.heading[i] = math.inf
    elif f == 3:
        st.swarm.heading[i] = 1e17
        return DRIVE
    elif f == 4:
        return 100000000
    elif f == 5:
        return -4
    elif f == 6:
        st.swarm.mode[i] = 6
    elif f == 7:
        st.swarm.mode[i] = -1
    elif f == 9:
        commit_turn(i, math.nan, st, pr)
        return HOLD
    elif f == 10:
        return go_to(i, math.nan, 0.0, st)
    elif f == 12:  # writes a field only the engine may write: caught by the costly checks (check_plugins)
        st.swarm.xy[0, i] = 1000.0
    elif f == 13:
        st.swarm.carried[i] = 99
    return DRIVE


@kernel_jit(inline="always")
def broadcast(i, st, pr, cs, cp):
    if i == cp.robot and st.tallies.counters[0] == cp.at_step:
        if cp.fault == 8:
            return 7
        if cp.fault == 11:
            st.swarm.mode[i] = 6
    return SILENT


FAULTY = Controller(name="faulty", config=FaultyConfig, params=params, state=state, prepare=prepare, decide=decide,
                    broadcast=broadcast, uses_sound=True, uses_vision=False)


@dataclass(frozen=True)
class BrokenConfig:
    kind: str = "broken"


@kernel_jit(inline="always")
def broken_decide(i, key, st, pr, cs, cp):
    return cp.nope  # FaultyParams has no field 'nope': numba cannot type this


#: A controller whose decide does not compile.
BROKEN = Controller(name="broken", config=BrokenConfig, params=lambda config, prepared=None: FaultyParams(0, 0, 0),
                    decide=broken_decide, uses_vision=False)
