"""Controllers, found by name in one registry: the three built-ins and any a user registers.

Each controller is one module with a :data:`CONTROLLER` record
(:class:`~swarmforage.controllers.base.Controller`): ``repatt`` (:mod:`.repatt`), ``rw``
(:mod:`.random_walk`), ``alns`` route following (:mod:`.route`) and the network ``mlp`` (:mod:`.mlp`, config in :mod:`swarmforage.controllers.mlp_config`); its config class is beside
it, in a numba-free module (:mod:`.repatt_config`, :mod:`.random_walk_config`,
:mod:`.route_config`). The registry and its functions are in :mod:`.registry`
(:func:`register_controller`, :func:`get_controller`, :func:`load_controller`, ``CONTROLLERS``);
this package imports them on first use, so that a config module can be imported without
compiling a controller. docs/extending.md shows a complete example.
"""

from __future__ import annotations

__all__ = ["Controller", "CONTROLLERS", "BUILT_IN", "register_controller", "get_controller", "load_controller",
           "load_controllers_from_env", "ENV"]


def __getattr__(name: str):
    if name in __all__:
        from . import registry

        return getattr(registry, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
