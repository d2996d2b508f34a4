"""swarmforage: a fast, faithful simulator and experiment toolkit for swarm foraging robots.

The public API::

    from swarmforage import SimConfig, simulate
    result = simulate(SimConfig(), seed=7)
    result.t_90
"""

from .config import ConfigError, SimConfig
from .result import RunResult
from .simulation import Simulation, simulate
from .version import __version__

__all__ = ["SimConfig", "ConfigError", "RunResult", "simulate", "Simulation", "register_controller",
           "Controller", "sweep", "register_metric", "register_reporter", "Collect", "__version__",
           "tune", "TuneResult", "evolve", "Categorical", "Integer", "Real"]


def __getattr__(name):  # lazy: the viewers import matplotlib, the controllers numba, the batch API pandas
    if name in ("record", "animate"):
        from . import viz

        return getattr(viz, name)
    if name == "sweep":
        from .batch import sweep

        return sweep
    if name in ("tune", "TuneResult", "Categorical", "Integer", "Real"):  # docs/design.md
        from . import design

        return getattr(design, name)
    if name == "register_metric":
        from .metrics import register_metric

        return register_metric
    if name in ("register_reporter", "Collect"):
        from . import collect

        return getattr(collect, name)
    if name in ("register_controller", "Controller", "load_controller"):
        from . import controllers

        return getattr(controllers, name)
    if name == "evolve":
        from .design.evolve import evolve

        return evolve
    raise AttributeError(name)
