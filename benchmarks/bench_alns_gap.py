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


def breakdown(cfg: SimConfig, seed: int, routes: np.ndarray, chunk: int = 8) -> tuple[float, dict[str, float]]:
    """t_90 (s) and the seconds per robot (mean over robots) of each class up to the stopping pick.

    The mode classes come exact from ``RunResult.time_in_state``. The free time (modes
    ``acquiring`` / ``homing``) is split from the run sampled every ``chunk`` steps: a robot in a
    free mode at a sample is credited ``displacement / v`` of driving and, when it moved less
    than a tenth of ``v·chunk·dt``, ``|Δheading| / ω`` of turning; the rest of its free time is
    stopped (at the nest when within 3 m of it).
    """
    sim = Simulation(cfg, seed, routes=routes)
    v, omega, dt = cfg.swarm.speed, cfg.swarm.turn_rate, cfg.run.dt
    drive = turn = free_t = nest_free = 0.0
    pos, head = sim.positions.copy(), sim.headings.copy()
    while not sim.done:
        steps = sim.advance(chunk)
        p, h, m = sim.positions, sim.headings, sim.modes
        free = (m != PICK) & (m != PARKED) & (m != AVOID)
        d = np.hypot(*(p - pos).T)
        dh = np.abs(np.angle(np.exp(1j * (h - head))))
        in_place = free & (d < 0.1 * v * steps * dt)
        drive += float(np.sum(np.minimum(d[free] / v, steps * dt)))
        turn += float(np.sum(np.minimum(dh[in_place] / omega, steps * dt)))
        free_t += float(np.sum(free)) * steps * dt
        nest_free += float(np.sum(free & (np.hypot(*p.T) < NEST_ZONE_M) & (d < 0.1 * v * steps * dt))) * steps * dt
        pos, head = p.copy(), h.copy()
    res = sim.result()
    n = len(pos)
    st = res.state_time
    exact_free = float(np.sum(st["acquiring"] + st["homing"] + st["searching"]))
    stopped = max(0.0, exact_free - drive - turn)
    nest_share = min(1.0, nest_free / stopped) if stopped > 0 else 0.0
    out = {"driving": drive / n, "turning": turn / n, "stopped at nest": stopped * nest_share / n,
           "stopped elsewhere": stopped * (1 - nest_share) / n, "avoiding": float(np.mean(st["avoiding"])),
           "picking": float(np.mean(st["picking"])), "parked": float(np.mean(st["parked"]))}
    return (res.t_90 if res.t_90 is not None else float("nan")), out


def plan_split(cfg: SimConfig, routes: np.ndarray) -> tuple[float, float, float]:
    """The kinematic plan: makespan (s), mean drive time per robot (route length / v, s) and picking time per robot (s)."""
    problem = problem_from_config(cfg)
    rows = [[int(t) for t in row if t != PAD] for row in routes]
    span = makespan_s(problem, rows, plan_targets(cfg, 200))
    times = pickup_times(problem, rows)
    to_last = []
    for row in rows:  # arrival at a robot's j-th target = its driving so far + service·(j − 1)
        mine = [times[t] for t in row if t >= 0 and np.isfinite(times[t])]
        to_last.append(max(mine) - problem.service * (len(mine) - 1) if mine else 0.0)
    picks = float(np.mean([sum(1 for t in row if t >= 0) for row in rows]))
    return span, float(np.mean(to_last)), problem.service * picks


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--profiles", default="paper,original")
    ap.add_argument("--worlds", default=",".join(WORLDS_100))
    args = ap.parse_args()
    started = time.perf_counter()
    head = f"{'world':<12} {'profile':<9} {'t_90':>7} {'plan':>6} " + " ".join(f"{c:>{max(8, len(c))}}" for c in CLASSES)
    print(head)
    for profile in args.profiles.split(","):
        for name in args.worlds.split(","):
            cfg = SimConfig.from_profile(profile, world={"name": name}, controller={"kind": "alns"})
            routes = routes_for(cfg)
            span, plan_drive, plan_pick = plan_split(cfg, routes)
            got = [breakdown(cfg, s, routes) for s in range(args.seeds)]
            t90 = float(np.nanmean([g[0] for g in got]))
            mean = {c: float(np.mean([g[1][c] for g in got])) for c in CLASSES}
            print(f"{name:<12} {profile:<9} {t90:7.1f} {span:6.1f} " +
                  " ".join(f"{mean[c]:>{max(8, len(c))}.1f}" for c in CLASSES), flush=True)
            print(f"{'':<12} {'plan':<9} {'':>7} {'':>6} {plan_drive:8.1f} {0.0:8.1f} {0.0:15.1f} {0.0:17.1f} "
                  f"{0.0:8.1f} {plan_pick:8.1f}")
    print(f"wall time {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
