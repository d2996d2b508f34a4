"""The code version stamped on every result: the installed package's version, plus the git
commit when (and only when) the code runs from swarmforage's own source checkout.

``__version__`` comes from the installed distribution's metadata (``importlib.metadata``),
so a wheel or ``pip install .`` names its own release. The commit is added only when this
file lies at ``<root>/src/swarmforage/version.py`` of a checkout whose ``pyproject.toml``
declares ``name = "swarmforage"`` and whose git top level is that same ``<root>``: a
package installed into a virtual environment inside *another* git repository never takes
that repository's commit.
"""

from __future__ import annotations

import functools
import subprocess
from importlib import metadata
from pathlib import Path

#: The version used when the package runs from source without being installed.
_SOURCE_VERSION = "0.1.0"


def _installed_version() -> str:
    try:
        return metadata.version("swarmforage")
    except metadata.PackageNotFoundError:
        return _SOURCE_VERSION


__version__ = _installed_version()


def _own_checkout() -> Path | None:
    """The root of swarmforage's own source checkout this file belongs to, or ``None``."""
    here = Path(__file__).resolve()
    if here.parent.name != "swarmforage" or here.parent.parent.name != "src":
        return None
    root = here.parents[2]
    try:
        project = (root / "pyproject.toml").read_text(encoding="utf-8")
    except OSError:
        return None
    if 'name = "swarmforage"' not in project:
        return None
    try:
        top = subprocess.run(["git", "-C", str(root), "rev-parse", "--show-toplevel"],
                             capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    if top.returncode != 0 or Path(top.stdout.strip()).resolve() != root:
        return None
    return root


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """``"0.1.0"``, or ``"0.1.0+g<commit>"`` (``-dirty`` with uncommitted changes) from the own checkout."""
    root = _own_checkout()
    return __version__ if root is None else version_of_checkout(root)


def version_of_checkout(root: Path) -> str:
    """The version tag of the git checkout at ``root``, read without writing to it.

    ``git status`` refreshes and rewrites the index (under ``.git/index.lock``) when it can;
    every worker process of a sweep asks once, so that would take the checkout's lock while
    its user commits (refused: "index.lock: File exists"), and a process under a file-size
    limit could leave the lock behind. ``--no-optional-locks`` reads only.
    """
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "--short=10", "HEAD"],
                                capture_output=True, text=True, timeout=5)
        if commit.returncode != 0:
            return __version__
        dirty = subprocess.run(["git", "--no-optional-locks", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return __version__
    tag = f"{__version__}+g{commit.stdout.strip()}"
    return tag + ("-dirty" if dirty.stdout.strip() else "")
