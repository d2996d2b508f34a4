"""The golden runs: (name, profile, overrides, seed) covering every controller, both profiles,
all ten worlds, imperfect vision and 1/4/40 Hz vision rates.

Made on commit 3868f13 (the last main before the engine redesign) with
``python -m tests.golden.make`` — which writes ``tests/golden/runs.jsonl``: one line per case,
the case name, then the full ``RunResult.to_json()`` with its ``version`` field set to
``"golden"`` (the only field that names the code rather than the result). A refactor must keep
every line byte-identical (``tests/test_golden.py``).
"""

from __future__ import annotations

WORLDS = ("One50m", "Two50m", "Four50m", "Half50m", "Uniform50m",
          "One100m", "Two100m", "Four100m", "Half100m", "Uniform100m")

CASES: list[tuple[str, str, dict, int]] = []


def _add(name, profile, seed, **sections):
    CASES.append((name, profile, sections, seed))


# Every world under both profiles, the standard RepAtt (A4m100d-R1m10d N100-Q40), 24 robots.
for w in WORLDS:
    for prof in ("paper", "original"):
        _add(f"repatt-{w}-{prof}", prof, 3, world={"name": w}, swarm={"n_robots": 24},
             run={"max_time": 400.0})
# Random Walk and noise-free RepAtt in a few worlds, both profiles.
for w in ("One50m", "Uniform50m", "Half100m"):
    for prof in ("paper", "original"):
        _add(f"rw-{w}-{prof}", prof, 11, world={"name": w}, controller={"kind": "rw"}, run={"max_time": 600.0})
        _add(f"n0q1-{w}-{prof}", prof, 12, world={"name": w}, comm={"noise": 0.0, "queue": 1},
             run={"max_time": 600.0})
# Imperfect vision at 1, 4 and 40 Hz, RepAtt and RW.
for rate in (1.0, 4.0, 40.0):
    for kind in ("repatt", "rw"):
        for prof in ("paper", "original"):
            _add(f"vision-{kind}-{rate:g}Hz-{prof}", prof, 21, world={"name": "Four50m"},
                 controller={"kind": kind}, vision={"p_s2s": 0.8, "p_u2s": 0.3, "rate_hz": rate},
                 swarm={"n_robots": 16}, run={"max_time": 300.0})
# Other gains, queues and a custom noise level.
_add("repatt-gains-A10m10d-R5m5d", "paper", 4, controller={"a_m": 10.0, "a_d": 10.0, "r_m": 5.0, "r_d": 5.0},
     run={"max_time": 400.0})
_add("repatt-N50-Q8-original", "original", 5, comm={"noise": 0.5, "queue": 8}, run={"max_time": 400.0})
# Route following (ALNS), a short plan so the planner is quick; both profiles.
for prof in ("paper", "original"):
    _add(f"alns-One50m-{prof}", prof, 31, controller={"kind": "alns", "plan_iterations": 300},
         swarm={"n_robots": 12}, run={"max_time": 2000.0})
    _add(f"alns-Uniform100m-{prof}", prof, 32, world={"name": "Uniform100m"},
         controller={"kind": "alns", "plan_iterations": 300}, swarm={"n_robots": 12}, run={"max_time": 2000.0})
# Stopping early and a run that hits its time limit (censored).
_add("censored-rw-One100m", "paper", 41, world={"name": "One100m"}, controller={"kind": "rw"},
     run={"max_time": 60.0})
# The one golden changed on purpose (issue 11, stop_fraction fix): the run's time metric follows
# stop_fraction, so t_90 went from null (the 0.9 pick never happens in a run that stops at 0.5)
# to 200.075, the time of the 100th of 200 picks (= t_end). Every other byte is as recorded.
_add("stop-half-Two50m", "paper", 42, world={"name": "Two50m"}, run={"stop_fraction": 0.5, "max_time": 400.0})
