"""Helpers of the reliability tests (docs/reliability.md): run the real command in a subprocess
and check how it failed — exit code, no traceback, a short message — and that every file that
existed before is byte-identical afterwards."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

#: The command exactly as a user runs it (the console script's module).
COMMAND = [sys.executable, "-m", "swarmforage.cli"]


def run_cli(args: list[str], cwd: Path, timeout: float = 120.0, env: dict | None = None,
            preexec=None) -> subprocess.CompletedProcess:
    """``swarmforage ARGS`` in ``cwd``; plan cache and presets kept inside ``cwd``."""
    full_env = {**os.environ, "SWARMFORAGE_CACHE": str(cwd / ".cache"), "SWARMFORAGE_HOME": str(cwd / ".home"),
                **(env or {})}
    return subprocess.run([*COMMAND, *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          env=full_env, preexec_fn=preexec)


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (recursively), by relative path, with its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and ".cache" not in p.parts and ".home" not in p.parts}


def assert_failed_cleanly(proc: subprocess.CompletedProcess, code: int | tuple[int, ...] = 2,
                          must_say: str | None = None, max_lines: int = 3) -> str:
    """Exit ``code``, no traceback, at most ``max_lines`` lines on stderr (returned)."""
    codes = (code,) if isinstance(code, int) else code
    err = proc.stderr.strip()
    assert proc.returncode in codes, f"exit {proc.returncode}, stderr:\n{proc.stderr}"
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = [line for line in err.splitlines() if line.strip()]
    assert 1 <= len(lines) <= max_lines, proc.stderr
    assert "error" in lines[-1] or "terminated" in lines[-1] or "interrupted" in lines[-1], proc.stderr
    if must_say is not None:
        assert must_say in err, err
    return err


def assert_unchanged(before: dict[str, bytes], folder: Path) -> None:
    """Every file of ``before`` is still there, byte for byte, and no temporary file is left."""
    after = snapshot(folder)
    for name, data in before.items():
        assert name in after, f"{name} was removed"
        assert after[name] == data, f"{name} was changed"
    leftovers = [n for n in after if ".tmp" in n]
    assert not leftovers, f"temporary files left: {leftovers}"


#: A user sweep long enough that it is still busy when a signal or a fault comes (each run ~0.05 s).
LONG_EXPERIMENT = """
[experiment]
name = "long"
reps = 20000
[base]
swarm = { n_robots = 8 }
run = { max_time = 300.0 }
[axes]
algorithm = ["rw"]
"""
