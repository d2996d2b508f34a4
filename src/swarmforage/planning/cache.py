"""Plans cached in memory and on disk, so a sweep plans each instance once.

Key: SHA-256 of the instance (:meth:`~.problem.Problem.key`: targets, start positions,
``n``, capacity, speed, service, ``k``), the iteration count, the seed and
:data:`PLANNER_VERSION`. Disk folder: ``$SWARMFORAGE_CACHE`` or, when unset,
``~/.cache/swarmforage/plans``; one JSON file per plan, written atomically (temporary file +
``os.replace``), so parallel workers never read half a file. A file that cannot be read or
does not match its key is treated as missing and written again.

Parallel workers of one machine plan an instance once: on a miss a worker takes an
exclusive lock on a file named after the folder and the key in the system's temporary
folder (``fcntl.flock``, released when the process ends even if it dies; kept out of the
cache folder so that it holds plans only), looks again, and only then plans; the others
wait on the lock and then read the plan it wrote.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from pathlib import Path
from typing import Callable, Literal

from .alns_planner import Plan, Progress, plan
from .problem import Problem, check_plan
from .routes_io import atomic_write_text

__all__ = ["PLANNER_VERSION", "cache_dir", "plan_key", "PlanCache", "default_cache"]

#: Bump when the planner's search changes, so cached plans of the old search are not reused.
PLANNER_VERSION = "1"


def cache_dir() -> Path:
    """``$SWARMFORAGE_CACHE``, or ``~/.cache/swarmforage/plans`` when it is unset or empty."""
    env = os.environ.get("SWARMFORAGE_CACHE")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "swarmforage" / "plans"


def plan_key(problem: Problem, iterations: int, seed: int) -> str:
    """The cache key of one planner call (hex SHA-256)."""
    text = json.dumps([PLANNER_VERSION, problem.key(), int(iterations), int(seed)])
    return hashlib.sha256(text.encode()).hexdigest()


class PlanCache:
    """Plans by key: memory first, then the disk folder, else :func:`~.alns_planner.plan`.

    Parameters
    ----------
    folder : disk folder; ``None`` means :func:`cache_dir` at each call (so the environment
        variable is read when the plan is needed, not at import); ``False`` keeps plans in
        memory only.
    planner : the planning function (``plan`` by default; tests may count calls).
    """

    def __init__(self, folder: str | Path | Literal[False] | None = None, planner: Callable[..., Plan] = plan):
        self._folder = folder
        self._planner = planner
        self._memory: dict[str, Plan] = {}

    def folder(self) -> Path | None:
        if self._folder is False:
            return None
        return cache_dir() if self._folder is None else Path(self._folder)

    def has(self, problem: Problem, iterations: int, seed: int) -> bool:
        """Whether :meth:`get` would return without planning (the plan is in memory or a valid file)."""
        key = plan_key(problem, iterations, seed)
        if key in self._memory:
            return True
        folder = self.folder()
        return folder is not None and self._load(folder / f"{key}.json", key, problem) is not None

    def get(self, problem: Problem, iterations: int, seed: int, progress: Progress | None = None) -> Plan:
        """The plan for ``(problem, iterations, seed)``, planned only on a miss."""
        key = plan_key(problem, iterations, seed)
        if key in self._memory:
            return self._memory[key]
        folder = self.folder()
        result = self._load(folder / f"{key}.json", key, problem) if folder is not None else None
        if result is None:
            with _file_lock(_lock_path(folder, key) if folder is not None else None):
                result = self._load(folder / f"{key}.json", key, problem) if folder is not None else None
                if result is None:  # still missing once we hold the lock: this process plans it
                    result = self._planner(problem, iterations=iterations, seed=seed, progress=progress)
                    if folder is not None:
                        atomic_write_text(folder / f"{key}.json", json.dumps({"key": key, **result.to_dict()}))
        self._memory[key] = result
        return result

    @staticmethod
    def _load(path: Path, key: str, problem: Problem) -> Plan | None:
        try:
            data = json.loads(path.read_text())
            if data.get("key") != key:
                return None
            check_plan(problem, data["routes"])
            return Plan(routes=tuple(tuple(int(x) for x in r) for r in data["routes"]),
                        makespan_s=float(data["makespan_s"]), total_distance_m=float(data["total_distance_m"]),
                        lower_bound_s=float(data["lower_bound_s"]), iterations=int(data["iterations"]),
                        seed=int(data["seed"]), runtime_s=float(data["runtime_s"]))
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            return None


def _lock_path(folder: Path, key: str) -> Path:
    import tempfile

    where = hashlib.sha256(str(folder.resolve()).encode()).hexdigest()[:16]
    return Path(tempfile.gettempdir()) / "swarmforage-plan-locks" / f"{where}-{key}.lock"


@contextlib.contextmanager
def _file_lock(path: Path | None):
    """An exclusive advisory lock on ``path`` for the ``with`` block (nothing when ``path`` is None)."""
    if path is None:
        yield
        return
    import fcntl

    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as handle:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)


_DEFAULT: PlanCache | None = None


def default_cache() -> PlanCache:
    """The process-wide cache :func:`~.for_config.routes_for` uses (created on first use)."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = PlanCache()
    return _DEFAULT
