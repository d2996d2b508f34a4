"""Test access to the engine's records: a prepared run, one step, and flat views of the nested records."""

from __future__ import annotations

from swarmforage.simulation import NumbaBackend, Simulation


class Flat:
    """Attribute access to every field of a set of (nested) NamedTuples: ``Flat(run.st, run.cs).xy``."""

    def __init__(self, *records):
        object.__setattr__(self, "_fields", {})
        for rec in records:
            self._add(rec)

    def _add(self, rec):
        for name, value in rec._asdict().items():
            if hasattr(value, "_asdict"):
                self._add(value)
            else:
                self._fields.setdefault(name, value)

    def __getattr__(self, name):
        try:
            return self._fields[name]
        except KeyError:
            raise AttributeError(name) from None

    def _asdict(self):
        return dict(self._fields)


def prepared(cfg, seed, routes=None):
    """A fresh run of ``cfg`` (numba backend) and its flat state and parameter views."""
    run = Simulation(cfg, seed, routes=routes)._run
    return run, Flat(run.st, run.cs), Flat(run.pr, run.cp)


def step(run):
    run.engine.step(run.st, run.pr, run.cs, run.cp)


def run_until(run, limit):
    return NumbaBackend().advance(run, limit)
