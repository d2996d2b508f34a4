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


# --------------------------------------------------------------------------- crafted ledgers
#: Stored strings an attacker would plant: each closes an attribute, a tag or a script if written unescaped.
PAYLOADS = ('"><img src=x onerror="document.title=\'pwned\'">', "</script><script>document.title='pwned'</script>",
            "<svg onload=\"document.title='pwned'\">", "' onmouseover='document.title=\"pwned\"' x='")


def crafted_run(config: dict | None = None, *, seed: int = 1, rep: int = 0, experiment: str = "crafted",
                labels: dict | None = None, run_key: str | None = None, t_90: float | None = None,
                t_end: float = 10.0, censored: bool = True, result: dict | None = None):
    """A ``NewRun`` of a configuration (a ``SimConfig`` dict) whose fields are given, not simulated."""
    import json

    from swarmforage.config import SimConfig
    from swarmforage.experiments.base import canonical_json, config_key
    from swarmforage.experiments.base import run_key as standard_key
    from swarmforage.store import NewRun

    cfg = SimConfig.from_dict(config or {}).to_dict()
    cj = canonical_json(cfg)
    body = result if result is not None else {"config": cfg, "t_90": t_90, "t_end": t_end, "censored": censored}
    return NewRun(run_key or standard_key(cj, seed), experiment, json.dumps(labels or {"algorithm": "rw"}), rep,
                  config_key(cj), cj, seed, t_90, t_end, censored, json.dumps(body), "test")


def write_ledger(path: Path, runs) -> Path:
    """A ledger at ``path`` holding ``runs`` (``NewRun``), closed and checkpointed (no WAL file left to copy)."""
    import sqlite3

    from swarmforage.store import open_store

    with open_store(path) as st:
        st.add(list(runs))
    con = sqlite3.connect(path)
    con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    con.close()
    return path


def alter_ledger(path: Path, sql: str) -> Path:
    """Run ``sql`` on a ledger with plain SQLite (as damage or a crafted file would), checkpointed."""
    import sqlite3

    con = sqlite3.connect(path)
    con.executescript(sql)
    con.commit()
    con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    con.close()
    return path


def copy_ledger_rows(source: Path, target: Path, change=None) -> Path:
    """``target``: every run of ledger ``source`` (real simulated runs), each passed through ``change(row)``
    (a dict of ``RUN_COLUMNS``; return it changed, or ``None`` to drop it)."""
    from swarmforage.store import NewRun, open_store

    with open_store(source, readonly=True) as src:
        rows = list(src.rows())
    out = []
    for row in rows:
        row = change(dict(row)) if change else row
        if row is not None:
            out.append(NewRun(**{k: row[k] for k in NewRun.__dataclass_fields__ if k in row}))
    return write_ledger(target, out)
