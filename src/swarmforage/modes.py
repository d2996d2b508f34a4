"""The codes every module shares: robot modes, broadcast signals and controller decisions.

One place, imported by the engine, the controllers, results, recordings, the viewer and the
reference test. ``STATE_NAMES[code]`` names a mode (the columns of
``RunResult.time_in_state``); ``SIGNAL_NAMES[code - 1]`` names a signal (the columns of
``RunResult.broadcast_time``). No numba here.
"""

from __future__ import annotations

__all__ = ["SEARCH", "ACQUIRE", "HOME", "AVOID", "PICK", "PARKED", "STATE_NAMES", "SILENT", "REPULSION",
           "ATTRACTION", "SIGNAL_NAMES", "GOAL_NEST", "GOAL_POINT", "DRIVE", "HOLD", "NO_OVERRIDE",
           "DECISION_NAMES"]

# Robot modes (= indices of STATE_NAMES).
SEARCH, ACQUIRE, HOME, AVOID, PICK, PARKED = 0, 1, 2, 3, 4, 5
STATE_NAMES = ("searching", "acquiring", "homing", "avoiding", "picking", "parked")

# Broadcast signals: 0 silent, then the columns of SIGNAL_NAMES.
SILENT, REPULSION, ATTRACTION = 0, 1, 2
SIGNAL_NAMES = ("repulsion", "attraction")

# What a controller's ``decide`` returns (a target index t >= 0 means: head for target t).
GOAL_NEST = -1  # head for the nest
GOAL_POINT = -2  # head for the point st.swarm.goal_xy[:, i] (set it with controllers.base.go_to)
DRIVE = -3  # drive one step straight ahead on the current heading
HOLD = -5  # nothing more this step (the controller started a turn, parked, delivered, ...)
NO_OVERRIDE = -9  # no decision override for this robot (step API)
#: The named decisions (a target index t >= 0 is the other kind).
DECISION_NAMES = {GOAL_NEST: "GOAL_NEST", GOAL_POINT: "GOAL_POINT", DRIVE: "DRIVE", HOLD: "HOLD"}
