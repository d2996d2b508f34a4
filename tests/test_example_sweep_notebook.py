"""examples/sweep_notebook.py runs as a plain script (no __main__ guard), prints its table and writes its figure."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "sweep_notebook.py"


def _user_code_lines(source: str) -> int:
    """Lines of code: not blank, not comments, not the module docstring."""
    doc = ast.get_docstring(ast.parse(source), clean=False) or ""
    body = source.replace(f'"""{doc}"""', "", 1)
    return sum(1 for line in body.splitlines() if line.strip() and not line.strip().startswith("#"))


def test_example_sweeps_and_plots(tmp_path):
    out = tmp_path / "picked.png"
    proc = subprocess.run([sys.executable, str(EXAMPLE), str(out)], cwd=tmp_path, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    # the table: 3 swarm sizes (rows) x 3 queue lengths (columns) of mean picks
    lines = [line for line in proc.stdout.splitlines() if line.strip()]
    assert lines[0].split()[0] == "comm.queue" and lines[0].split()[1:] == ["1", "10", "40"]
    assert [line.split()[0] for line in lines[-3:]] == ["4", "8", "12"]
    assert out.stat().st_size > 10_000 and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_example_is_under_25_lines_of_user_code():
    assert _user_code_lines(EXAMPLE.read_text()) < 25
