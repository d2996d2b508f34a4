"""The engine survives any plug-in output (issue 22 item 3, issue 26 "Plug-in failures").

- ``wrap`` ends for any input, and is bit for bit the old loop in the range runs use;
- a bad decision, mode, heading, committed turn, goal point or signal from a controller is a
  one-line :class:`PluginError` naming the controller, the robot and the step — in Python and
  from the command line (exit 2, no traceback) — and writes nothing into another robot's tallies;
- a controller's Python function that raises is one line too;
- Ctrl-C (SIGINT) stops a long compiled run in a subprocess promptly.

The misbehaving controller is ``tests/faulty_controller.py`` (one compiled engine for all faults).
"""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from swarmforage import ConfigError, SimConfig, Simulation, simulate
from swarmforage.controllers import register_controller
from swarmforage.core.errors import PluginError
from swarmforage.engine.motion import WRAP_EXACT, wrap
from swarmforage.modes import DRIVE
from tests.faulty_controller import BROKEN, FAULTY

ROOT = Path(__file__).resolve().parents[1]
register_controller(FAULTY)
register_controller(BROKEN)


def faulty(fault="none", robot=2, at_step=10, raise_in="", max_time=30.0):
    return SimConfig.from_dict({"controller": {"kind": "faulty", "fault": fault, "robot": robot, "at_step": at_step,
                                               "raise_in": raise_in},
                                "swarm": {"n_robots": 6}, "run": {"max_time": max_time}})


def _loop_wrap(a):
    """The old ``wrap`` (the loop every stored result was made with)."""
    while a >= math.pi:
        a -= 2.0 * math.pi
    while a < -math.pi:
        a += 2.0 * math.pi
    return a


# ---------------------------------------------------------------------------------------------- wrap
def test_wrap_is_the_old_loop_bit_for_bit_below_its_bound():
    rng = np.random.default_rng(0)
    values = np.concatenate([rng.uniform(-20.0, 20.0, 2000), rng.uniform(-WRAP_EXACT, WRAP_EXACT, 200),
                             [math.pi, -math.pi, 0.0, -0.0, 2 * math.pi, -3 * math.pi, math.nextafter(math.pi, 0)]])
    for a in values:
        assert wrap(float(a)) == _loop_wrap(float(a)), a


@pytest.mark.parametrize("a", [WRAP_EXACT, -WRAP_EXACT, 1e16, -1e16, 1e17, 1e300, -1e300, 2.0 ** 60 + 0.5])
def test_wrap_of_a_huge_angle_ends_in_range(a):
    r = wrap(a)
    assert -math.pi <= r < math.pi
    # equal to a mod 2π up to the rounding of a itself (its ulp), for angles where that is < π
    if abs(a) < 1e15:
        assert math.isclose(math.cos(r), math.cos(a), abs_tol=1e-6)


@pytest.mark.parametrize("a", [math.nan, math.inf, -math.inf])
def test_wrap_of_a_non_finite_angle_is_nan(a):
    assert math.isnan(wrap(a))


# ------------------------------------------------------------------------------ plug-in output checks
CASES = {
    "nan_heading": "left the heading nan",
    "inf_heading": "left the heading inf",
    "decision_1e8": "returned the decision 100000000",
    "decision_-4": "returned the decision -4",
    "mode_6": "left the mode 6",
    "mode_-1": "left the mode -1",
    "signal_7": "broadcast returned the signal 7",
    "nan_turn": "committed a turn of nan rad",
    "nan_point": "returned GOAL_POINT with the coordinate nan",
}


@pytest.mark.parametrize("fault", list(CASES))
def test_a_bad_controller_output_is_a_one_line_error_naming_robot_and_step(fault):
    sim = Simulation(faulty(fault), 1)
    with pytest.raises(PluginError) as info:
        sim.advance(1000)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("controller 'faulty': ") and CASES[fault] in msg
    assert "for robot 2 at step 10 (t = 0.25 s)" in msg, msg
    assert info.value.robot == 2 and info.value.step == 10
    assert isinstance(info.value, ConfigError)  # printed by the CLI as bad input: one line, exit 2
    assert sim.step_count == 11  # stopped at the end of the faulty step, not run on
    with pytest.raises(PluginError):  # and it stays refused
        sim.advance(10)


def test_a_mode_written_in_broadcast_is_caught_before_it_is_booked():
    sim = Simulation(faulty("mode_6_in_broadcast"), 1)
    with pytest.raises(PluginError, match=r"a hook \(broadcast.*left the mode 6 for robot 2 at step 10"):
        sim.advance(100)


@pytest.mark.parametrize("fault", ["mode_6", "mode_6_in_broadcast"])
def test_a_bad_mode_is_not_booked_into_another_robots_tallies(fault):
    # tis is (n, 6), row-major: a mode of 6 booked for robot 2 would land in robot 3's "searching"
    # column, giving robot 3 one step more than were made.
    sim = Simulation(faulty(fault), 1)
    with pytest.raises(PluginError):
        sim.advance(100)
    tis = sim._run.st.tallies.tis
    assert (tis.sum(axis=1) <= sim.step_count).all(), tis.sum(axis=1)


def test_a_huge_finite_heading_does_not_hang_and_positions_stay_finite():
    result = simulate(faulty("huge_heading", max_time=20.0), 1)  # 1e17 rad: the old wrap looped for ever
    assert result.steps == 800 and np.isfinite(result.robot_distance).all()
    sim = Simulation(faulty("huge_heading", max_time=20.0), 1)
    sim.advance(800)
    assert np.isfinite(sim.positions).all() and np.isfinite(sim.headings).all()


@pytest.mark.parametrize("heading", [math.nan, math.inf, 1e16, -1e16, True, "1.0"])
def test_override_refuses_a_non_finite_or_huge_heading(heading):
    sim = Simulation(faulty(), 1)
    with pytest.raises(ConfigError, match="heading"):
        sim.override([0], DRIVE, heading=heading)


def test_override_takes_an_ordinary_heading():
    sim = Simulation(faulty(), 1)
    sim.override([0], DRIVE, heading=np.float64(7.0))
    sim.advance(1)
    assert sim.headings[0] == pytest.approx(_loop_wrap(7.0))


@pytest.mark.parametrize("where", ["params", "state", "prepare"])
def test_a_controller_function_that_raises_is_one_line(where):
    with pytest.raises(PluginError) as info:
        Simulation(faulty(raise_in=where), 1)
    msg = str(info.value)
    assert "\n" not in msg and f"controller 'faulty': {where}(" in msg
    assert "raised ZeroDivisionError: division by zero at " in msg and "faulty_controller.py:" in msg


def test_a_controller_that_does_not_compile_is_one_line():
    cfg = SimConfig.from_dict({"controller": {"kind": "broken"}, "swarm": {"n_robots": 4}})
    sim = Simulation(cfg, 1)
    with pytest.raises(PluginError) as info:
        sim.advance(5)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("controller 'broken': its compiled functions do not compile: ")
    assert "nope" in msg and "faulty_controller.py" in msg, msg


@pytest.mark.parametrize("fault, text", [("teleport", r"robot 2 is at \(1000\.0, .*must be finite and inside the arena"),
                                         ("drop_load", r"robot 2 carries 99 .*must be in 0\.\.5")])
def test_check_plugins_catches_writes_to_engine_fields(fault, text):
    sim = Simulation(faulty(fault), 1, check_plugins=True)
    with pytest.raises(PluginError, match=text):
        sim.advance(100)
    unchecked = Simulation(faulty(fault), 1)
    unchecked.advance(100)  # the cheap checks do not look at positions and loads
    with pytest.raises(PluginError):
        unchecked.check_state()


def test_check_plugins_changes_no_result():
    cfg = SimConfig().replace(swarm={"n_robots": 12}, run={"max_time": 200.0})
    assert simulate(cfg, 3, check_plugins=True).to_json() == simulate(cfg, 3).to_json()


# -------------------------------------------------------------------------------------- the command
def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + str(ROOT)
    env.pop("SWARMFORAGE_CONTROLLERS", None)
    return env


def test_cli_nan_heading_is_one_line_exit_2_and_stops_at_once():
    # run.max_time = 1e6 s (4e7 steps, many minutes): it ends only because the fault stops it
    proc = subprocess.run(
        [sys.executable, "-m", "swarmforage", "run", "--controller", "tests/faulty_controller.py:FAULTY",
         "--set", "controller.fault=nan_heading", "--set", "run.max_time=1e6", "--json"],
        cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=600)
    err = [line for line in proc.stderr.splitlines() if "error" in line]
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and len(err) == 1, proc.stderr
    assert re.search(r"controller 'faulty': decide left the heading nan for robot 0 at step \d+ \(t = ", err[0]), err
    assert proc.stdout == ""  # no result stored or printed for a run that went wrong


def test_cli_controller_that_raises_is_one_line():
    proc = subprocess.run(
        [sys.executable, "-m", "swarmforage", "run", "--controller", "tests/faulty_controller.py:FAULTY",
         "--set", "controller.raise_in=params"],
        cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "params(config, prepared) raised ZeroDivisionError" in proc.stderr


_LONG_RUN = textwrap.dedent("""
    import signal, sys
    from swarmforage import SimConfig, simulate

    def on_term(signum, frame):  # as the swarmforage command does: SIGTERM is handled like Ctrl-C
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_term)
    from swarmforage.controllers import register_controller
    from tests.faulty_controller import FAULTY
    register_controller(FAULTY)
    base = {"controller": {"kind": "faulty"}, "swarm": {"n_robots": 36}}
    simulate(SimConfig.from_dict({**base, "run": {"max_time": 5.0}}), 1)  # compile (or load) first
    print("ready", flush=True)
    try:
        simulate(SimConfig.from_dict({**base, "run": {"max_time": 1e6}}), 1)  # 4e7 steps: minutes
    except KeyboardInterrupt:
        print("interrupted", flush=True)
        sys.exit(130)
    print("finished", flush=True)
""")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_long_compiled_run_stops_promptly_on_a_signal(sig):
    proc = subprocess.Popen([sys.executable, "-c", _LONG_RUN], cwd=ROOT, env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "ready"  # blocks through the compilation
        time.sleep(1.5)  # inside the long run now
        assert proc.poll() is None
        proc.send_signal(sig)
        # bounded wait: the run itself takes minutes; a chunk of compiled work takes ~0.1 s
        out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    # a Python handler runs only between compiled calls: it ran, so the call ended promptly
    assert proc.returncode == 130 and "interrupted" in out and "finished" not in out, err
