"""Where route-following (ALNS) robots lose time against their plan, in the 100 m worlds (issue 25, item 5a).

    nice .venv/bin/python benchmarks/bench_alns_gap.py [--seeds 2] [--profiles paper,original] [--worlds ...]

Each run is stepped through :class:`swarmforage.Simulation` and every robot's time up to the
stopping pick is put in one class, from its mode and what it did (see :func:`breakdown`):

============  ================================================================================
picking       mode ``picking`` (the 5 s stop per target)
parked        mode ``parked`` (its plan is done)
avoiding      mode ``avoiding`` (a bump: backing off, the 45° / random turn, driving clear)
driving       its displacement / v (progress; a detour counts as driving)
turning       its in-place heading change / ω
stopped       neither moved nor turned: the pause before a turn (original profile), blocked by
              another robot's body, or delivering; split by where it happens: ``at nest`` =
              within 3 m of the nest centre, ``elsewhere``
============  ================================================================================

Printed per world and profile: t_90 (mean over seeds), the plan's kinematic makespan
(straight lines at v, 5 s picks, no turns or collisions: :func:`swarmforage.planning.makespan_s`),
and the seconds per robot in each class up to t_90 (means over robots and seeds). Under it, the
plan's own split: driving = the straight-line drive to the robot's last pick (at v), picking =
5 s × its picks; what the simulated robots spend beyond that is the time they lose. Asserts nothing; the figures depend on
the machine only through the wall time printed at the end.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from swarmforage import SimConfig, Simulation
from swarmforage.modes import AVOID, PARKED, PICK
from swarmforage.planning import PAD, makespan_s, pickup_times, plan_targets, problem_from_config, routes_for

WORLDS_100 = ("One100m", "Two100m", "Four100m", "Half100m", "Uniform100m")
CLASSES = ("driving", "turning", "stopped at nest", "stopped elsewhere", "avoiding", "picking", "parked")
NEST_ZONE_M = 3.0


def breakdown(cfg: SimConfig, seed: int, routes: np.ndarray, chunk: int = 8) -> tuple[float, int, dict[str, np.ndarray]]:
    """t_90 (s), the robot that made the stopping pick, and each robot's seconds in each class up to it.

    The mode classes come exact from ``RunResult.time_in_state``. The free time (modes
    ``acquiring`` / ``homing``) is split from the run sampled every ``chunk`` steps: a robot in a
    free mode at a sample is credited ``displacement / v`` of driving and, when it moved less
    than a tenth of ``v·chunk·dt``, ``|Δheading| / ω`` of turning; the rest of its free time is
    stopped (at the nest when within 3 m of it).
    """
    sim = Simulation(cfg, seed, routes=routes)
    v, omega, dt = cfg.swarm.speed, cfg.swarm.turn_rate, cfg.run.dt
    pos, head = sim.positions.copy(), sim.headings.copy()
    drive, turn, nest_free = np.zeros(len(pos)), np.zeros(len(pos)), np.zeros(len(pos))
    while not sim.done:
        steps = sim.advance(chunk)
        p, h, m = sim.positions, sim.headings, sim.modes
        free = (m != PICK) & (m != PARKED) & (m != AVOID)
        d = np.hypot(*(p - pos).T)
        dh = np.abs(np.angle(np.exp(1j * (h - head))))
        in_place = free & (d < 0.1 * v * steps * dt)
        drive += np.where(free, np.minimum(d / v, steps * dt), 0.0)
        turn += np.where(in_place, np.minimum(dh / omega, steps * dt), 0.0)
        nest_free += np.where(in_place & (np.hypot(*p.T) < NEST_ZONE_M), steps * dt, 0.0)
        pos, head = p.copy(), h.copy()
    res = sim.result()
    st = res.state_time
    stopped = np.maximum(0.0, st["acquiring"] + st["homing"] + st["searching"] - drive - turn)
    at_nest = np.minimum(stopped, nest_free)
    out = {"driving": drive, "turning": turn, "stopped at nest": at_nest, "stopped elsewhere": stopped - at_nest,
           "avoiding": st["avoiding"], "picking": st["picking"], "parked": st["parked"]}
    t90 = res.t_90 if res.t_90 is not None else float("nan")
    done = np.isfinite(res.pick_times)
    last = int(res.picked_by[done][np.argmax(res.pick_times[done])])
    return t90, last, out


def plan_split(cfg: SimConfig, routes: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """The kinematic plan: makespan (s) and per robot the straight-line drive to its last pick (s) and its picks' stops (s)."""
    problem = problem_from_config(cfg)
    rows = [[int(t) for t in row if t != PAD] for row in routes]
    span = makespan_s(problem, rows, plan_targets(cfg, 200))
    times = pickup_times(problem, rows)
    to_last = []
    for row in rows:  # arrival at a robot's j-th target = its driving so far + service·(j − 1)
        mine = [times[t] for t in row if t >= 0 and np.isfinite(times[t])]
        to_last.append(max(mine) - problem.service * (len(mine) - 1) if mine else 0.0)
    picks = np.array([sum(1 for t in row if t >= 0) for row in rows], dtype=float)
    return span, np.array(to_last), problem.service * picks


def _row(label: str, values: dict[str, float]) -> str:
    return f"{label:<34}" + " ".join(f"{values.get(c, 0.0):>{max(8, len(c))}.1f}" for c in CLASSES)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--profiles", default="paper,original")
    ap.add_argument("--worlds", default=",".join(WORLDS_100))
    args = ap.parse_args()
    started = time.perf_counter()
    print(f"{'world, profile: t_90 / plan makespan':<34}" + " ".join(f"{c:>{max(8, len(c))}}" for c in CLASSES))
    for profile in args.profiles.split(","):
        for name in args.worlds.split(","):
            cfg = SimConfig.from_profile(profile, world={"name": name}, controller={"kind": "alns"})
            routes = routes_for(cfg)
            span, plan_drive, plan_pick = plan_split(cfg, routes)
            got = [breakdown(cfg, s, routes) for s in range(args.seeds)]
            t90 = float(np.nanmean([g[0] for g in got]))
            print(f"{name} {profile}: t_90 {t90:.1f} s (seeds {', '.join(f'{g[0]:.1f}' for g in got)}), "
                  f"plan {span:.1f} s")
            print(_row("  mean robot", {c: float(np.mean([g[2][c].mean() for g in got])) for c in CLASSES}))
            print(_row("  mean robot, plan", {"driving": float(plan_drive.mean()), "picking": float(plan_pick.mean())}))
            print(_row("  stopping-pick robot", {c: float(np.mean([g[2][c][g[1]] for g in got])) for c in CLASSES}))
            print(_row("  stopping-pick robot, plan", {"driving": float(np.mean([plan_drive[g[1]] for g in got])),
                                                       "picking": float(np.mean([plan_pick[g[1]] for g in got]))}),
                  flush=True)
    print(f"wall time {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
