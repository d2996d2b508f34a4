"""Controllers, found by name in one registry: the three built-ins and any a user registers.

Each controller is one module with a :data:`CONTROLLER` record
(:class:`~swarmforage.controllers.base.Controller`): ``repatt`` (:mod:`.repatt`), ``rw``
(:mod:`.random_walk`), ``alns`` route following (:mod:`.route`) and the neural network ``mlp`` (:mod:`.mlp`). A user's controller is
registered the same way (:func:`register_controller`), from Python or from a file
(:func:`load_controller`, ``--controller path/to/file.py:NAME`` on the command line); its
source is remembered in ``$SWARMFORAGE_CONTROLLERS`` so that worker processes started later
(sweeps) find it too. docs/extending.md shows a complete example.
"""

from __future__ import annotations

import os
import sys

from ..config import ConfigError, controller_config_class, register_controller_config
from ..core.imports import load_spec, loaded_file
from . import mlp, random_walk, repatt, route
from .base import Controller

__all__ = ["Controller", "CONTROLLERS", "BUILT_IN", "register_controller", "get_controller", "load_controller",
           "load_controllers_from_env", "ENV"]

#: Environment variable listing the sources (``path.py:NAME`` or ``module:NAME``, separated by ``;``) of registered controllers.
ENV = "SWARMFORAGE_CONTROLLERS"
_SEP = ";"
_LOADED: set[str] = set()  # sources loaded in this process

CONTROLLERS: dict[str, Controller] = {c.name: c for c in (repatt.CONTROLLER, random_walk.CONTROLLER, route.CONTROLLER,
                                                          mlp.CONTROLLER)}
#: The built-in controllers' names (a registered controller may not take one).
BUILT_IN: tuple[str, ...] = tuple(CONTROLLERS)


def register_controller(controller: Controller, *, source: str | None = None) -> Controller:
    """Make ``controller`` available by its name everywhere a built-in one is (run, sweeps, store, recordings).

    ``source`` (``"path/to/file.py:NAME"`` or ``"package.module:NAME"``; found from the
    controller's module when omitted, if it is importable) is added to ``$SWARMFORAGE_CONTROLLERS``
    so that worker processes load it too.
    """
    if not isinstance(controller, Controller):
        raise ConfigError("controller", type(controller).__name__, "must be a swarmforage Controller")
    if controller.name in CONTROLLERS and CONTROLLERS[controller.name] is not controller \
            and controller.name in BUILT_IN:
        raise ConfigError("controller.name", controller.name, "is a built-in controller; choose another name")
    register_controller_config(controller.name, controller.config)
    CONTROLLERS[controller.name] = controller
    source = source or controller.source or _source_of(controller)
    if source:
        _LOADED.add(source)
        listed = [s for s in os.environ.get(ENV, "").split(_SEP) if s]
        if source not in listed:
            os.environ[ENV] = _SEP.join(listed + [source])
    return controller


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
    """The registered controller of ``kind``."""
    controller_config_class(kind)  # loads controllers named in the environment; a clear error if unknown
    if kind not in CONTROLLERS:
        raise ConfigError("controller.kind", kind, "must be one of " + ", ".join(CONTROLLERS))
    return CONTROLLERS[kind]


def load_controller(spec: str) -> Controller:
    """Import ``"path/to/file.py:NAME"`` or ``"package.module:NAME"`` and register the Controller ``NAME`` found there."""
    if not isinstance(spec, str) or ":" not in spec:
        raise ConfigError("--controller", spec, "must be a name, or path/to/file.py:NAME (a Controller in that file)")
    module, name, path, _ = load_spec(spec, "--controller", "swarmforage_user")
    where = str(path) if path is not None else spec.rpartition(":")[0]
    source = f"{path}:{name}" if path is not None else spec
    controller = getattr(module, name, None)
    if not isinstance(controller, Controller):
        raise ConfigError("--controller", spec, f"{where} has no Controller named {name}")
    return register_controller(controller, source=source)


def load_controllers_from_env() -> None:
    """Register every controller listed in ``$SWARMFORAGE_CONTROLLERS`` (in a worker process)."""
    for spec in [s for s in os.environ.get(ENV, "").split(_SEP) if s]:
        if spec not in _LOADED:
            load_controller(spec)
