"""Helpers for the experiment, store and executor tests (not collected: no ``test_`` prefix).

The run functions are module-level so spawned workers can import them (pytest puts this
folder on ``sys.path``, which ``spawn`` passes to its children).
"""

from __future__ import annotations

import hashlib
import json
import os

from swarmforage.store import NewRun, StoredRun


def fake_run(config_json: str, seed: int) -> str:
    """A deterministic stand-in for a simulation: t_90 from the seed, censored when ``fail`` > t."""
    cfg = json.loads(config_json)
    t = 100.0 + seed % 1000 / 10.0 + float(cfg.get("offset", 0.0))
    limit = float(cfg.get("limit", 1e9))
    censored = t > limit
    return json.dumps({"t_90": None if censored else t, "t_end": limit if censored else t, "censored": censored,
                       "seed": seed, "version": "fake"}, sort_keys=True)


def env_run(config_json: str, seed: int) -> str:
    """Reports the worker's NUMBA_NUM_THREADS and process id."""
    return json.dumps({"numba_threads": os.environ.get("NUMBA_NUM_THREADS"), "pid": os.getpid(), "seed": seed})


def failing_run(config_json: str, seed: int) -> str:
    if json.loads(config_json).get("fail"):
        raise RuntimeError("this run is meant to fail")
    return fake_run(config_json, seed)


def stored(labels: dict, time: float, rep: int = 0, censored: bool = False, result: dict | None = None,
           experiment: str = "hand") -> StoredRun:
    """A hand-made ledger row; ``time`` is t_90, or the time limit when ``censored``."""
    key = hashlib.sha256(json.dumps(labels, sort_keys=True).encode()).hexdigest()
    return StoredRun(run_key=f"{key[:16]}-{rep}", experiment=experiment, labels=dict(labels), rep=rep, seed=rep,
                     config_key=key, t_90=None if censored else float(time), t_end=float(time), censored=censored,
                     result=result)


def new_run(i: int, experiment: str = "e") -> NewRun:
    """A ledger row to insert, number ``i``."""
    return NewRun(run_key=f"key{i:06d}", experiment=experiment, labels_json=json.dumps({"i": i}), rep=0,
                  config_key="ck", config_json="{}", seed=i, t_90=float(i), t_end=float(i), censored=False,
                  result_json=json.dumps({"t_90": float(i)}), code_version="test")
