"""The caller's plug-ins, carried to a sweep's worker processes by value.

A sweep's workers are fresh processes (spawned, or Dask workers) that know only the
built-in controllers, noise forms and detector models. :func:`swarmforage.sweep` finds the
plug-ins registered in the calling process that its grid names (:func:`named_by`: a
``controller.kind``, ``comm.noise_form`` or ``vision.detector`` that is not built in),
packs them with its run function (cloudpickle; a function defined in a notebook, a script
or a file loaded by path travels by value, one in an importable module by reference), and
each worker registers them (:func:`register`) before it reads its first configuration. So
a noise form or a detector defined in a notebook cell reaches the workers exactly as a
custom metric does.

Registering again in the worker rebuilds the same compiled functions from their Python
source, with the same identities (``core/jit.py``), so a run gives the same result in a
worker as in the caller (``tests/test_plugins.py``). A plug-in loaded from a file by path
travels with the file's name and content digest too (:attr:`Plugins.files`): a worker that
finds the file unchanged loads it and registers the file's own objects, which numba's disk
cache serves (a copy by value compiles again in every worker: ``core/imports.py``); an edited
or missing file leaves the copy by value, so the worker still runs the caller's code. On the command line the coordinator
imports the plug-in files first — a TOML experiment's ``[experiment] plugins``, ``run
--plugin`` — and its sweep carries what its grid names the same way; a controller can also be
named by its file (``--controller``, ``$SWARMFORAGE_CONTROLLERS``; docs/extending.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any, Callable, Iterable, Mapping

__all__ = ["Plugins", "in_use", "named_by", "register", "register_defined"]


@dataclass(frozen=True)
class Plugins:
    """Registered plug-in objects: ``Controller``, ``NoiseForm`` and ``DetectorModel`` instances."""

    controllers: tuple = ()
    noise_forms: tuple = ()
    detectors: tuple = ()
    #: ``(module name, path, content SHA-256)`` of each file (loaded by path) they come from
    files: tuple = field(default=(), compare=False)

    def __bool__(self) -> bool:
        return bool(self.controllers or self.noise_forms or self.detectors)

    @property
    def names(self) -> list[str]:
        """``["controller levy", "noise form laplace", ...]``, for messages."""
        return ([f"controller {c.name}" for c in self.controllers] + [f"noise form {f.name}" for f in self.noise_forms]
                + [f"detector {d.name}" for d in self.detectors])

    def identities(self) -> dict[str, str]:
        """``{"noise form laplace": identity, ...}``: each plug-in's name and the identity of the
        source of its compiled functions and their helpers, and of its flags (16 hex digits;
        ``source_identity`` of the record, :func:`swarmforage.core.jit.source_identity`): an
        edit to that source gives a new one, loading the same file from another folder does not."""
        objects = [*self.controllers, *self.noise_forms, *self.detectors]
        return dict(zip(self.names, (o.source_identity for o in objects)))


def _field(config: Mapping[str, Any], section: str, name: str, default: str) -> str:
    fields = config.get(section) if isinstance(config, Mapping) else None
    value = fields.get(name, default) if isinstance(fields, Mapping) else default
    return value if isinstance(value, str) else default


def in_use(configs: Iterable[Mapping[str, Any]]) -> Plugins:
    """The registered plug-ins, other than the built-in ones, that the config dicts ``configs`` name."""
    from .controllers import BUILT_IN as BUILT_IN_CONTROLLERS, CONTROLLERS
    from .models.noise import BUILT_IN as BUILT_IN_FORMS, NOISE_FORMS
    from .models.vision import BUILT_IN as BUILT_IN_DETECTORS, DETECTORS

    kinds, forms, detectors = set(), set(), set()
    for config in configs:
        kinds.add(_field(config, "controller", "kind", "repatt"))
        forms.add(_field(config, "comm", "noise_form", "paper"))
        detectors.add(_field(config, "vision", "detector", "markov"))
    found = Plugins(
        controllers=tuple(CONTROLLERS[k] for k in sorted(kinds - set(BUILT_IN_CONTROLLERS)) if k in CONTROLLERS),
        noise_forms=tuple(NOISE_FORMS[f] for f in sorted(forms - set(BUILT_IN_FORMS)) if f in NOISE_FORMS),
        detectors=tuple(DETECTORS[d] for d in sorted(detectors - set(BUILT_IN_DETECTORS)) if d in DETECTORS))
    return _with_files(found)


def _module_of(record) -> str | None:
    """The module of the first compiled function of the frozen record ``record`` (a controller's
    ``decide``, a noise form's ``variance`` or ``reading``, a detector's ``detect``)."""
    from .core.jit import is_compiled, python_function

    for f in fields(record):
        value = getattr(record, f.name)
        if is_compiled(value):
            return python_function(value).__module__
    return None


def _objects(plugins: Plugins) -> list:
    return [*plugins.controllers, *plugins.noise_forms, *plugins.detectors]


def _with_files(plugins: Plugins) -> Plugins:
    """``plugins`` with :attr:`Plugins.files` set from the modules its records were loaded from."""
    from dataclasses import replace

    from .core.imports import loaded_file_identity

    files = {loaded_file_identity(m) for m in map(_module_of, _objects(plugins)) if m is not None}
    return replace(plugins, files=tuple(sorted(f for f in files if f is not None)))


def _file_twins(plugins: Plugins) -> dict[int, Any]:
    """``{id(record): the same record from its own file}`` for each of ``plugins`` whose file
    (:attr:`Plugins.files`) is here unchanged and defines, at its top level, a record of the
    same type, name and code identity; the others are left out (their copy by value is used)."""
    from .core.imports import load_file_if_unchanged

    twins: dict[int, Any] = {}
    for module_name, path, content in plugins.files:
        module = load_file_if_unchanged(module_name, path, content)
        if module is None:
            continue
        for record in _objects(plugins):
            if _module_of(record) != module_name:
                continue
            for value in list(vars(module).values()):
                if type(value) is type(record) and value.name == record.name and value.identity == record.identity:
                    twins[id(record)] = value
                    break
    return twins


def named_by(base, axes: Mapping[str, Iterable[Any]]) -> Plugins:
    """The registered plug-ins a grid names: those of the ``base`` :class:`~swarmforage.config.SimConfig`
    and those each axis value sets (an ``algorithm`` label through its overrides); names are
    per axis, so the grid's product need not be built."""
    from .config import legacy_gains
    from .experiments.algorithms import algorithm_overrides

    configs: list[Mapping[str, Any]] = [base.to_dict()]
    for axis, values in axes.items():
        for value in values:
            if axis == "algorithm":
                configs.append(algorithm_overrides(value, legacy_gains(base.controller)))
            elif "." in axis:
                section, fld = axis.split(".", 1)
                configs.append({section: {fld: value}})
    return in_use(configs)


def register(plugins: Plugins) -> None:
    """Register each of ``plugins`` in this process (a worker), replacing one of the same name;
    one from a file that is here unchanged is registered from that file (module docstring).

    The caller's version wins: a long-lived worker (a Dask cluster kept between sweeps) may
    hold an older version of a plug-in edited since, and the engine is keyed by the code's
    identity (:mod:`swarmforage.core.jit`), so the new version compiles its own engine.
    """
    from .controllers import register_controller
    from .models.noise import register_noise_form
    from .models.vision import register_detector

    twins = _file_twins(plugins)
    for controller in plugins.controllers:
        register_controller(twins.get(id(controller), controller))
    for form in plugins.noise_forms:
        register_noise_form(twins.get(id(form), form))
    for model in plugins.detectors:
        register_detector(twins.get(id(model), model))


def register_defined(module) -> list[str]:
    """Register each ``Controller``, ``NoiseForm`` and ``DetectorModel`` defined at the top level
    of ``module`` (a ``--plugin`` file, a TOML experiment's ``plugins``) whose name is not
    registered yet; a file that registers its plug-ins itself is left as it is. Returns
    :attr:`Plugins.names` of those registered here.

    So ``--plugin examples/controllers/levy.py`` makes ``levy`` a ``controller.kind`` (and an
    algorithm label) just as ``--controller examples/controllers/levy.py:LEVY`` does.
    """
    from .controllers import CONTROLLERS, Controller, register_controller
    from .models.noise import NOISE_FORMS, NoiseForm, register_noise_form
    from .models.vision import DETECTORS, DetectorModel, register_detector

    kinds: tuple[tuple[type, Mapping[str, Any], Callable[[Any], Any], str], ...] = (
             (Controller, CONTROLLERS, register_controller, "controller"),
             (NoiseForm, NOISE_FORMS, register_noise_form, "noise form"),
             (DetectorModel, DETECTORS, register_detector, "detector"))
    done = []
    for value in list(vars(module).values()):
        for record_type, registry, register_one, what in kinds:
            name = getattr(value, "name", None)
            if type(value) is record_type and name not in registry and _module_of(value) == module.__name__:
                register_one(value)
                done.append(f"{what} {name}")
    return done
