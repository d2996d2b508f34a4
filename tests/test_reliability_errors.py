"""Promise 8 (docs/reliability.md): every bad input gets one line, exit 2, no traceback, and
leaves every file as it was; a closed output pipe is not an error.

Each case: files to create (name -> bytes), the arguments, and a phrase the message must hold.
"""

from __future__ import annotations

import os
import subprocess

import pytest

from .reliability_cli import COMMAND, assert_failed_cleanly, assert_unchanged, run_cli, snapshot

BINARY = bytes(range(256)) * 4
NOT_UTF8 = "x,y\n1,2\n".encode() + b"\xff\xfe\xfa\n"
SOUND = "distance,intensity\n" + "".join(f"{d},{300 * 2.718 ** (-0.12 * d) + 48}\n" for d in range(1, 30))

CASES = [
    # (id, files, argv, phrase)
    ("targets-scalar", {}, ["run", "--set", "world.targets=[1,2]"], "world.targets[0]"),
    ("targets-text", {}, ["run", "--set", 'world.targets=[[1,"a"]]'], "world.targets[0]"),
    ("starts-short", {}, ["run", "--set", "world.starts=[[1,2]]"], "world.starts[0]"),
    ("starts-toml", {"c.toml": b'[world]\nstarts = "abc"\n'}, ["run", "--config", "c.toml"], "world.starts"),
    ("section-scalar", {"c.toml": b"world = 5\n"}, ["run", "--config", "c.toml"], "world = 5"),
    ("section-list", {"c.toml": b"swarm = [1, 2]\n"}, ["run", "--config", "c.toml"], "swarm"),
    ("profile-table", {"c.toml": b"[profile]\nx = 1\n"}, ["run", "--config", "c.toml"], "profile"),
    ("toml-binary", {"c.toml": BINARY}, ["run", "--config", "c.toml"], "c.toml"),
    ("toml-not-utf8", {"c.toml": b'[world]\nname = "\xff"\n'}, ["run", "--config", "c.toml"], "UTF-8"),
    ("layout-binary", {"l.csv": BINARY}, ["run", "--layout", "l.csv"], "layout"),
    ("layout-not-utf8", {"l.csv": NOT_UTF8}, ["run", "--layout", "l.csv"], "UTF-8"),
    ("layout-nul", {"l.csv": b"x,y\n1,\x002\n"}, ["run", "--layout", "l.csv"], "layout"),
    ("starts-binary", {"s.csv": BINARY}, ["run", "--starts", "s.csv"], "starts"),
    ("xy-truncated", {"p.xy": b"# m_4wrobot1\n0.8 0 # (Start)\n-17.3 -18.0 # m_lit"}, ["plan", "--evaluate", "p.xy"],
     "p.xy line 3"),
    ("xy-binary", {"p.xy": BINARY}, ["plan", "--evaluate", "p.xy"], "routes file"),
    ("set-profile-field", {}, ["run", "--set", "profile.x=1"], "profile is not a section"),
    ("capacity-beyond-int64", {}, ["plan", "--capacity", "99999999999999999999999"], "64 bits"),
    ("run-capacity-beyond-int64", {}, ["run", "--capacity", "99999999999999999999999"], "64 bits"),
    ("seed-beyond-uint64", {}, ["run", "--seed", "99999999999999999999999", "--max-time", "1"], "seed"),
    ("huge-noise", {}, ["run", "--set", "comm.noise_rel_std=1e300"], "comm.noise_rel_std"),
    ("scheduler-malformed", {}, ["experiment", "foraging", "--executor", "dask", "--scheduler", "tcp://a:b:c"],
     "--scheduler"),
    ("scheduler-port", {}, ["experiment", "foraging", "--executor", "dask", "--scheduler", "tcp://localhost:99999"],
     "--scheduler"),
    ("ledger-not-sqlite", {"r.sqlite": BINARY * 8}, ["export", "--store", "r.sqlite", "--out", "o.csv",
                                                      "--format", "csv"], "r.sqlite"),
    ("demo-out-file", {"d": b"keep"}, ["demo", "--out", "d"], "must be a folder"),
    ("user-title-number", {"u.toml": b'[experiment]\nname = "u"\ntitle = 5\n[axes]\nalgorithm = ["rw"]\n'},
     ["experiment", "u.toml", "--store", "u.sqlite"], "experiment.title"),
    ("user-quick-reps-text", {"u.toml": b'[experiment]\nname = "u"\nquick = { reps = "two" }\n[axes]\nalgorithm = ["rw"]\n'},
     ["experiment", "u.toml", "--store", "u.sqlite"], "experiment.quick.reps"),
    ("user-quick-scalar", {"u.toml": b'[experiment]\nname = "u"\nquick = 3\n[axes]\nalgorithm = ["rw"]\n'},
     ["experiment", "u.toml", "--store", "u.sqlite"], "experiment.quick"),
    ("user-base-scalar", {"u.toml": b'[experiment]\nname = "u"\nbase = 1\n'}, ["experiment", "u.toml"], "experiment.base"),
    ("user-toml-binary", {"u.toml": b'[experiment]\nname = "\xff"\n'}, ["experiment", "u.toml"], "UTF-8"),
    ("vision-negative", {}, ["run", "--vision", "-0.1,0.5"], "vision.p_s2s"),
    ("comm-fit-binary", {"s.csv": BINARY}, ["comm", "fit", "s.csv"], "sound file"),
    ("vision-fit-binary", {"d.csv": BINARY}, ["vision", "fit", "d.csv"], "detection file"),
    ("comm-fit-rising", {"s.csv": ("distance,intensity\n" + "".join(f"{d},{50 + d}\n" for d in range(1, 30))).encode()},
     ["comm", "fit", "s.csv"], "must fall with distance"),
    ("comm-fit-constant", {"s.csv": ("distance,intensity\n" + "".join(f"{d},60\n" for d in range(1, 30))).encode()},
     ["comm", "fit", "s.csv"], "constant"),
    ("comm-fit-negative", {"s.csv": SOUND.replace("\n1,", "\n1,-").encode()}, ["comm", "fit", "s.csv"], "must be >= 0"),
]


@pytest.mark.parametrize("files, argv, phrase", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_exit_2(tmp_path, files, argv, phrase):
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    before = snapshot(tmp_path)
    proc = run_cli(argv, tmp_path, timeout=60)
    assert_failed_cleanly(proc, 2, must_say=phrase, max_lines=1)
    assert_unchanged(before, tmp_path)


def test_unwritable_plan_cache_is_one_line(tmp_path):
    (tmp_path / "cache").write_text("a file where the cache folder should be")
    before = snapshot(tmp_path)
    proc = run_cli(["plan", "--robots", "2", "--targets", "3", "--iterations", "5", "--quiet"], tmp_path,
                   env={"SWARMFORAGE_CACHE": str(tmp_path / "cache")})
    assert_failed_cleanly(proc, 2, must_say="plan cache ($SWARMFORAGE_CACHE)", max_lines=1)
    assert_unchanged(before, tmp_path)


def test_a_closed_output_pipe_is_not_an_error(tmp_path):
    """``swarmforage show-config | head -1``: the reader goes away; exit 0, nothing on stderr."""
    env = {**os.environ, "SWARMFORAGE_HOME": str(tmp_path)}
    proc = subprocess.Popen([*COMMAND, "worlds"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    proc.stdout.close()  # closed before the command writes
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 0 and err == "", err
