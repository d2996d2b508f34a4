"""The controllers by name: the three built-ins and any a user registers, in one registry.

:data:`CONTROLLERS` is :data:`swarmforage.core.registry.CONTROLLERS` (a read-only mapping
``kind -> Controller``; its checks are in :mod:`swarmforage.core.registry`): ``repatt``
(:mod:`.repatt`), ``rw`` (:mod:`.random_walk`) and ``alns`` route following (:mod:`.route`), each
a module with a :data:`CONTROLLER` record, loaded on first use. A user's controller is registered
the same way (:func:`register_controller`), from Python or from a file (:func:`load_controller`,
``--controller path/to/file.py:NAME`` on the command line); its source is remembered in
``$SWARMFORAGE_CONTROLLERS`` so that worker processes started later (sweeps) find it too.
docs/extending.md shows a complete example.
"""

from __future__ import annotations

import sys

from ..core.imports import loaded_file
from ..core.registry import CONTROLLERS
from .base import Controller

__all__ = ["Controller", "CONTROLLERS", "BUILT_IN", "register_controller", "get_controller", "load_controller",
           "load_controllers_from_env", "ENV"]

#: Environment variable listing the sources (``path.py:NAME`` or ``module:NAME``, separated by ``;``) of registered controllers.
ENV = CONTROLLERS.env
#: The built-in controllers' names (a registered controller may not take one).
BUILT_IN: tuple[str, ...] = CONTROLLERS.built_in


def register_controller(controller: Controller, *, source: str | None = None) -> Controller:
    """Make ``controller`` available by its name everywhere a built-in one is (run, sweeps, store, recordings).

    ``source`` (``"path/to/file.py:NAME"`` or ``"package.module:NAME"``; found from the
    controller's module when omitted, if it is importable) is added to ``$SWARMFORAGE_CONTROLLERS``
    so that worker processes load it too.
    """
    if isinstance(controller, Controller):
        source = source or controller.source or _source_of(controller)
    return CONTROLLERS.register(controller, source=source)


def _source_of(controller: Controller) -> str | None:
    module = getattr(controller.decide, "py_func", controller.decide).__module__
    mod = sys.modules.get(module)
    if mod is None or module == "__main__":
        return None
    for name, value in vars(mod).items():
        if value is controller:
            path = loaded_file(module)  # a file loaded by path (--controller, --plugin, experiment.plugins)
            mod_spec = getattr(mod, "__spec__", None)
            if path is None and mod_spec is not None and mod_spec.name == module:
                return f"{module}:{name}"
            path = path or getattr(mod, "__file__", None)
            return f"{path}:{name}" if path else None
    return None


def get_controller(kind: str) -> Controller:
    """The registered controller of ``kind`` (those of ``$SWARMFORAGE_CONTROLLERS`` loaded first); a
    ConfigError naming the registered kinds if there is none."""
    return CONTROLLERS.lookup(kind)


def load_controller(spec: str) -> Controller:
    """Import ``"path/to/file.py:NAME"`` or ``"package.module:NAME"`` and register the Controller ``NAME`` found there."""
    return CONTROLLERS.load(spec, "--controller", "swarmforage_user")


def load_controllers_from_env() -> None:
    """Register every controller listed in ``$SWARMFORAGE_CONTROLLERS`` (in a worker process)."""
    CONTROLLERS.load_env()
