"""Every shell command of docs/extending.md runs as written (issue 22: its documented
``swarmforage experiment user sweep.toml`` form did not exist).

The commands are the lines of the page's ``sh`` (or ``bash``/``shell``/``console``) code blocks
(a line ending in ``\\`` continues on the next; ``#`` comments and ``$`` prompts are dropped).
They run in order, in one temporary folder where ``examples`` is the project's own, with
``swarmforage`` and ``python`` on ``PATH`` meaning this interpreter and this source tree, each
bounded by :data:`LIMIT_S`; each must exit 0. What they write stays in the temporary folder.
"""

from __future__ import annotations

import os
import re
import stat
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "extending.md"
LIMIT_S = 600  # per command: the slowest (a --quick experiment) takes well under a minute on 2 free cores
_BLOCK = re.compile(r"^```(?:sh|bash|shell|console)\s*\n(.*?)^```", re.S | re.M)


def shell_commands(markdown: str) -> list[str]:
    """The commands of ``markdown``'s shell code blocks, in order (module docstring)."""
    commands = []
    for block in _BLOCK.findall(markdown):
        pending = ""
        for line in block.splitlines():
            line = line.strip()
            if line.startswith("$ "):
                line = line[2:]
            if not pending and (not line or line.startswith("#")):
                continue
            if line.endswith("\\"):
                pending += line[:-1].rstrip() + " "
                continue
            commands.append(pending + line)
            pending = ""
    return commands


def test_the_command_extractor_reads_blocks_continuations_and_prompts():
    text = ("text `not this`\n```sh\n# a comment\n$ swarmforage run \\\n  --max-time 5\n\nswarmforage worlds\n```\n"
            "```python\nprint('not a command')\n```\n```bash\necho ok\n```\n")
    assert shell_commands(text) == ["swarmforage run --max-time 5", "swarmforage worlds", "echo ok"]


def _bin(folder: Path) -> Path:
    """A ``bin`` folder with ``swarmforage`` and ``python`` running this interpreter."""
    bin_dir = folder / "bin"
    bin_dir.mkdir()
    for name, run in (("swarmforage", f'"{sys.executable}" -m swarmforage "$@"'),
                      ("python", f'"{sys.executable}" "$@"')):
        script = bin_dir / name
        script.write_text(f"#!/bin/sh\nexec {run}\n")
        script.chmod(script.stat().st_mode | stat.S_IXUSR)
    return bin_dir


@pytest.mark.slow
def test_every_shell_command_in_docs_extending_runs(tmp_path):
    commands = shell_commands(DOC.read_text())
    assert len(commands) >= 8  # the page's blocks were found
    work = tmp_path / "work"
    work.mkdir()
    (work / "examples").symlink_to(ROOT / "examples")
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "PATH": f"{_bin(tmp_path)}{os.pathsep}{os.environ['PATH']}"}
    env.pop("SWARMFORAGE_CONTROLLERS", None)
    for command in commands:
        try:
            out = subprocess.run(["bash", "-c", command], cwd=str(work), env=env, capture_output=True, text=True,
                                 timeout=LIMIT_S)
        except subprocess.TimeoutExpired:
            pytest.fail(f"docs/extending.md command ran past {LIMIT_S} s: {command}")
        assert out.returncode == 0, f"docs/extending.md command failed (exit {out.returncode}): {command}\n" \
                                    f"{out.stderr[-2000:]}"
