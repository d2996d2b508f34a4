"""Run functions: what a worker executes for one run, ``run(config_json, seed) -> result_json``.

They are module-level, so they pickle by reference: a worker imports this module and calls
them; the kernel is the public :func:`swarmforage.simulate`.
"""

from __future__ import annotations

import json

__all__ = ["run_simulation", "warm_simulation", "SimulationWithExtras"]


def run_simulation(config_json: str, seed: int) -> str:
    """``simulate(SimConfig.from_dict(config), seed).to_json()`` (SPEC §6 record)."""
    from ..simulation import simulate
    from ..config import SimConfig

    config = SimConfig.from_dict(json.loads(config_json))
    return simulate(config, int(seed)).to_json()


def warm_simulation() -> None:
    """Import the kernel and run a tiny simulation once, so the numba cache is loaded before the first real run."""
    from ..simulation import simulate
    from ..config import SimConfig

    simulate(SimConfig().replace(swarm={"n_robots": 2}, run={"max_time": 1.0}), 0)


class SimulationWithExtras:
    """A run function that also collects per-step data and computes custom metrics in the worker,
    with the caller's plug-ins.

    ``run(config_json, seed) -> (result_json, extras)``: ``result_json`` is exactly
    :func:`run_simulation`'s (collection never changes a result); ``extras`` holds
    ``"collected"`` (:func:`swarmforage.collect.encode_collected` bytes) and/or ``"metrics"``
    (``{name: float | None}``). The collection spec, the metric functions and the plug-ins the
    runs name (:class:`swarmforage.plugins.Plugins`, registered in the worker before its first
    run) travel by value (cloudpickle), so functions defined in a notebook reach spawned and
    Dask workers. ``backend`` (a :class:`swarmforage.backend.Backend`, default the numba one)
    travels the same way: an instance of a class in an importable module pickles by reference.
    """

    def __init__(self, collect=None, metrics=(), plugins=None, backend=None):
        import cloudpickle

        from ..core.errors import ConfigError
        from ..plugins import Plugins

        plugins = plugins or Plugins()
        try:
            self.payload = cloudpickle.dumps((collect, list(metrics), plugins, backend))
        except Exception as exc:
            sent = ["the collection"] * (collect is not None) + [f"metric {m}" for m, _ in metrics] + plugins.names
            raise ConfigError("sweep", ", ".join(sent),
                              f"cannot be sent to the worker processes ({type(exc).__name__}: {exc}); "
                              "define them at the top level of a module, file or notebook") from None
        self._loaded = None

    def __getstate__(self):
        return {"payload": self.payload}

    def __setstate__(self, state):
        self.payload = state["payload"]
        self._loaded = None

    def __call__(self, config_json: str, seed: int):
        import pickle

        from ..simulation import simulate
        from ..config import SimConfig
        from ..metrics import compute_metrics
        from ..plugins import register

        if self._loaded is None:
            self._loaded = pickle.loads(self.payload)
            register(self._loaded[2])
        collect, metrics, _, backend = self._loaded
        config = SimConfig.from_dict(json.loads(config_json))
        result = simulate(config, int(seed), collect=collect, backend=backend)
        extras: dict[str, object] = {}
        if collect is not None:
            from ..collect import columns_from_frame, encode_collected

            extras["collected"] = encode_collected(columns_from_frame(result.collected, config.run.dt))
        if metrics:
            extras["metrics"] = compute_metrics(result, metrics)
        return result.to_json(), extras
