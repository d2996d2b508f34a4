"""The run / worlds / show-config / bench commands, and their one-line errors (exit code 2)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from swarmforage.cli import main


def cli(*args):
    return subprocess.run([sys.executable, "-m", "swarmforage.cli", *args], capture_output=True, text=True)


def test_run_json_has_the_documented_keys(capsys):
    assert main(["run", "--world", "One50m", "--robots", "9", "--max-time", "30", "--seed", "7", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("t_90", "picked", "censored", "pick_times", "seed", "config"):
        assert key in out
    assert out["seed"] == 7 and out["censored"] is True and out["t_90"] is None
    assert out["config"]["swarm"]["n_robots"] == 9


def test_run_human_output_and_progress():
    r = cli("run", "--robots", "4", "--max-time", "100", "--controller", "rw")
    assert r.returncode == 0
    assert "t_90" in r.stdout and "picked" in r.stderr and "robot-steps/s" in r.stderr


def test_layout_and_starts_replace_the_world(tmp_path, capsys):
    layout = tmp_path / "t.csv"
    layout.write_text("x,y\n" + "\n".join(f"{2 + 0.1 * k},2" for k in range(10)))
    starts = tmp_path / "s.csv"
    starts.write_text("x,y,yaw\n1.5,1.5,0.785\n-1.5,1.5,2.35\n")
    assert main(["run", "--world", "Uniform100m", "--layout", str(layout), "--starts", str(starts), "--robots", "2",
                 "--json", "--max-time", "300"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["pick_times"]) == 10 and out["config"]["world"]["arena_side"] == 100.0
    assert out["picked"] >= 9 and not out["censored"]


def test_config_file_and_show_config(tmp_path, capsys):
    assert main(["show-config", "--profile", "original", "--comm", "N0-Q1"]) == 0
    text = capsys.readouterr().out
    assert 'noise_form = "original"' in text and "queue = 1" in text
    path = tmp_path / "c.toml"
    path.write_text(text)
    assert main(["show-config", "--config", str(path), "--set", "comm.alpha=0.2"]) == 0
    assert "alpha = 0.2" in capsys.readouterr().out


def test_worlds_lists_ten(capsys):
    assert main(["worlds"]) == 0
    assert len(capsys.readouterr().out.strip().splitlines()) == 11


@pytest.mark.parametrize("args, words", [
    (["--world", "Moon50m"], "--world = 'Moon50m'"),
    (["--gains", "A4m100"], "gains = 'A4m100'"),
    (["--comm", "N100Q40"], "comm = 'N100Q40'"),
    (["--vision", "1.2,1"], "vision.p_s2s = 1.2"),
    (["--vision", "0.5"], "--vision = '0.5'"),
    (["--robots", "0"], "swarm.n_robots = 0"),
    (["--capacity", "-1"], "swarm.capacity = -1"),
    (["--vision-preset", "nope"], "vision preset = 'nope'"),
    (["--set", "comm.alpha"], "--set = 'comm.alpha'"),
])
def test_bad_input_one_line_exit_2(args, words):
    r = cli("run", *args)
    assert r.returncode == 2, r.stderr
    assert words in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_bad_csv_rows_exit_2(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n1,2\nnot,numbers\n")
    r = cli("run", "--layout", str(bad))
    assert r.returncode == 2 and "layout line 3" in r.stderr and "Traceback" not in r.stderr


def test_bench_json(capsys):
    assert main(["bench", "--seconds", "0.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["cores"] == 1 and out["sims"] >= 1 and out["robot_steps_per_s"] > 0


def test_bench_two_cores_json(capsys):
    assert main(["bench", "--cores", "2", "--seconds", "0.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["cores"] == 2 and out["sims"] >= 2 and out["robot_steps"] > 0


def test_bench_rejects_bad_cores():
    r = cli("bench", "--cores", "0")
    assert r.returncode == 2 and "--cores = 0" in r.stderr


def test_run_with_a_controller_from_a_file(tmp_path):
    """``--controller FILE.py:NAME`` loads, registers and runs a user controller; its fields are --set-able."""
    from pathlib import Path

    levy = Path(__file__).resolve().parents[1] / "examples" / "controllers" / "levy.py"
    r = cli("run", "--controller", f"{levy}:LEVY", "--set", "controller.mu=1.5", "--robots", "6", "--max-time", "20",
            "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["config"]["controller"] == {"kind": "levy", "mu": 1.5, "min_step": 0.5, "max_step": 50.0,
                                           "home_when_none_left": False}
    bad = cli("run", "--controller", f"{levy}:LEVY", "--set", "controller.mu=7", "--max-time", "1")
    assert bad.returncode == 2 and "controller.mu = 7" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    missing = cli("run", "--controller", f"{tmp_path}/none.py:X")
    assert missing.returncode == 2 and "no such file" in missing.stderr
