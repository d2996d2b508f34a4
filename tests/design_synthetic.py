"""A synthetic objective for the tuner's tests: a known best, noise per (instance, rep), no simulator.

value(c, i, r) = f(c) · (1 + instance_effect_i) · (1 + noise_{c,i,r}), reference 1 per block
(so score = value), with ``f`` a bowl whose minimum is at ``best``; the noise is a
deterministic hash of (candidate, instance, rep) so the same call gives the same values, and
a common part per (instance, rep) shared by all candidates (common random numbers).
Every distinct (candidate, instance, rep) is one run and each (instance, rep) one reference
run, counted in ``requested`` like :class:`swarmforage.design.Objective`.
"""

from __future__ import annotations

import hashlib
import json
import math

import pandas as pd


def _unit(*parts) -> float:
    h = hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).digest()
    return int.from_bytes(h[:8], "big") / 2**64


class Synthetic:
    def __init__(self, best: dict, scale: dict, n_instances: int = 6, noise: float = 0.05, limit: float | None = None):
        self.best, self.scale, self.noise, self.limit = best, scale, noise, limit
        self.instances = [{"i": i} for i in range(n_instances)]
        self.requested: set[str] = set()
        self.evaluations = 0

    def f(self, c: dict) -> float:
        return 1.0 + sum(((c[k] - v) / self.scale[k]) ** 2 for k, v in self.best.items())

    def _keys(self, candidates, instance_ids, reps):
        keys = set()
        for i in instance_ids:
            for r in reps:
                keys.add(f"ref/{i}/{r}")
                for c in candidates:
                    keys.add(json.dumps([sorted(c.items()), i, r], default=str))
        return keys

    def cost(self, candidates, instance_ids, reps) -> int:
        return len(self._keys(candidates, list(instance_ids), list(reps)) - self.requested)

    def evaluate(self, candidates, instance_ids, reps):
        instance_ids, reps = list(instance_ids), list(reps)
        self.requested |= self._keys(candidates, instance_ids, reps)
        self.evaluations += 1
        rows = []
        for pos, c in enumerate(candidates):
            for i in instance_ids:
                for r in reps:
                    common = _unit("common", i, r) - 0.5
                    own = _unit(sorted(c.items()), i, r) - 0.5
                    value = self.f(c) * (1 + 0.5 * i / len(self.instances)) * (1 + self.noise * (common + own))
                    censored = self.limit is not None and value >= self.limit
                    value = min(value, self.limit) if self.limit is not None else value
                    rows.append({"candidate": pos, "instance": i, "rep": r, "seed": 0, "value": value,
                                 "censored": censored, "reference_value": 1.0, "reference_censored": False,
                                 "score": value, "run_key": None, "reference_run_key": None})
        return pd.DataFrame(rows)
