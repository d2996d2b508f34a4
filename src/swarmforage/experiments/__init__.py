"""The study's experiments (SPEC §8) as data, and the machinery that runs them.

``registry`` names them (gains, queue, foraging, robustness, scalability, vision-foraging,
vision-1d); each has its own module with its grid, normalisation, table and figure; ``user``
builds one from TOML; ``sweep`` runs what the store lacks; ``reproduce`` runs them all and
writes the report. Importing this package imports no kernel and no plotting library.
"""

from .base import Experiment, GridOptions
from .registry import get, names

__all__ = ["Experiment", "GridOptions", "get", "names", "resolve_experiment"]


def __getattr__(name):  # lazy: a user experiment's module imports the tables and figures
    if name == "resolve_experiment":
        from .user import resolve_experiment

        return resolve_experiment
    raise AttributeError(name)
