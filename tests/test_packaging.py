"""The package installs and identifies itself: ``--version``, ``python -m swarmforage``, and a
``pip install .`` into a virtual environment inside *another* git repository stamps results with
swarmforage's own version, never that repository's commit."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

from swarmforage.version import __version__, code_version, version_of_checkout

ROOT = Path(__file__).resolve().parents[1]


def _git(cwd: Path, *args: str) -> str:
    env = {**os.environ, "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
           "GIT_COMMITTER_EMAIL": "t@t"}
    return subprocess.run(["git", "-C", str(cwd), *args], check=True, capture_output=True, text=True,
                          env=env).stdout.strip()


def test_version_flag_and_module_entry_point():
    out = subprocess.run([sys.executable, "-m", "swarmforage", "--version"], capture_output=True, text=True)
    assert out.returncode == 0
    assert out.stdout.strip() == f"swarmforage {code_version()}"
    assert code_version().startswith(__version__)


def test_own_checkout_adds_its_commit():
    commit = _git(ROOT, "rev-parse", "--short=10", "HEAD")
    assert code_version().startswith(f"{__version__}+g{commit}")


def test_reading_the_version_never_writes_the_checkout(tmp_path):
    """Every worker asks for the version: that must not take (or leave) ``.git/index.lock`` while its user commits."""
    (tmp_path / "a.txt").write_text("one\n")
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", "a.txt")
    _git(tmp_path, "commit", "-q", "-m", "one")
    index = tmp_path / ".git" / "index"
    os.utime(tmp_path / "a.txt", ns=(10**18, 10**18))  # same content, new stat: a plain `git status` rewrites the index
    before = (index.read_bytes(), index.stat().st_mtime_ns)
    commit = _git(tmp_path, "rev-parse", "--short=10", "HEAD")
    assert version_of_checkout(tmp_path) == f"{__version__}+g{commit}"
    assert (index.read_bytes(), index.stat().st_mtime_ns) == before
    (tmp_path / "a.txt").write_text("two\n")
    assert version_of_checkout(tmp_path) == f"{__version__}+g{commit}-dirty"
    assert not (tmp_path / ".git" / "index.lock").exists()


def test_install_inside_another_git_repository_names_its_own_version(tmp_path):
    other = tmp_path / "other-project"
    other.mkdir()
    (other / "README").write_text("someone else's project\n")
    _git(other, "init", "-q")
    _git(other, "add", "README")
    _git(other, "commit", "-q", "-m", "theirs")
    theirs = _git(other, "rev-parse", "--short=10", "HEAD")
    # A clean copy of the source (no build products), installed non-editable into other/.venv.
    src = tmp_path / "swarmforage-src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "src" / "swarmforage", src / "src" / "swarmforage",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    env_dir = other / ".venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    py = env_dir / "bin" / "python"
    # Dependencies come from the test's own environment (no download); swarmforage itself is built here.
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    Path(site, "_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", str(src)],
                   check=True, capture_output=True, cwd=other)
    installed = Path(subprocess.run([str(py), "-c", "import swarmforage; print(swarmforage.__file__)"],
                                    check=True, capture_output=True, text=True, cwd=other).stdout.strip())
    assert env_dir in installed.parents  # the copy in other/.venv, not this checkout
    assert (installed.parent / "py.typed").exists()
    version = subprocess.run([str(env_dir / "bin" / "swarmforage"), "--version"], check=True, capture_output=True,
                             text=True, cwd=other).stdout.strip()
    assert version == f"swarmforage {__version__}"
    assert theirs not in version
    run = subprocess.run([str(env_dir / "bin" / "swarmforage"), "run", "--robots", "2", "--max-time", "1", "--json"],
                         check=True, capture_output=True, text=True, cwd=other)
    assert json.loads(run.stdout)["version"] == __version__
