"""One registry per plug-in kind: controllers, noise forms and detector models, found by name.

A :class:`Registry` maps a name (the value of a configuration field: ``controller.kind``,
``comm.noise_form``, ``vision.detector``) to a record (a ``Controller``, a ``NoiseForm``, a
``DetectorModel``), with the same rules for every kind:

- a record must be an instance of the kind's record class and its ``name`` a word of letters,
  digits, ``-`` and ``_``; its ``config`` (the dataclass of its own fields, if it has one) must
  be a dataclass, and one with a field ``kind`` (a controller's must have one: its section's)
  must default it to the record's name;
- a built-in name is protected: only the built-in record itself may be registered under it;
- a lookup (:meth:`Registry.lookup`) of an unknown name is a :class:`~swarmforage.core.errors.ConfigError` naming the
  field, the value and every allowed name;
- :meth:`Registry.key` identifies a record by its name and, where it has one, its code identity
  (:class:`~swarmforage.core.jit.CompiledIdentities`), so a record registered again with other
  code has another key.

The registries live here, at the bottom, so that :mod:`swarmforage.config` checks a name with no
import of the layer that defines the records (``config`` registers nothing). The built-ins are
declared by the module path of their records, ``"package.module:NAME"``, and imported on first
use (like entry points): looking up ``repatt``'s config class imports the numba-free
``controllers/repatt_config.py``, not the compiled controller. The one place below the
controllers that names them, by path and never by import. Users' records are added by the
layer that defines them (``controllers.register_controller``, ``models.noise.register_noise_form``,
``models.vision.register_detector``). A registry with ``env`` also loads, on a lookup of a name it
lacks, every source ``path/to/file.py:NAME`` or ``module:NAME`` listed in that environment
variable (worker processes find the controllers their parent registered).
"""

from __future__ import annotations

import importlib
import os
import re
from collections.abc import Mapping
from dataclasses import fields, is_dataclass
from typing import Any, Iterator

from .errors import ConfigError

__all__ = ["Registry", "CONTROLLERS", "NOISE_FORMS", "DETECTORS", "by_path"]

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")
_SEP = ";"


def by_path(path: str) -> Any:
    """The object ``"package.module:NAME"`` names (importing the module)."""
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


class Registry(Mapping):
    """Records of one plug-in kind by name (a read-only mapping; :meth:`register` adds one).

    Parameters
    ----------
    kind : what a record is, in messages (``"controller"``).
    field : the configuration field that names one (``"controller.kind"``).
    record_type : ``"package.module:Class"`` of the records (imported when first needed).
    built_in : ``{name: "package.module:NAME"}`` of the built-in records, in the order
        messages list them.
    configs : ``{name: "package.module:NAME"}`` of the built-ins' config classes where they
        can be had without the record (numba-free modules); ``None`` for none beyond the section's.
    env : environment variable listing sources of registered records (``;``-separated).
    sections : a record's config is a whole configuration section (a controller's), so it must
        have the field ``kind``, defaulting to the record's name.
    """

    def __init__(self, kind: str, field: str, record_type: str, built_in: dict[str, str],
                 configs: dict[str, str | None] | None = None, env: str | None = None, sections: bool = False):
        self.kind = kind
        self.field = field
        self._record_type = record_type
        self._paths = dict(built_in)
        self._configs: dict[str, Any] = dict(configs or {})  # a path until first resolved, then the class
        self.built_in: tuple[str, ...] = tuple(built_in)
        self.env = env
        self.sections = sections
        self._records: dict[str, Any] = {}
        self._names: list[str] = list(built_in)  # order of first appearance
        self._sources: set[str] = set()  # sources loaded (or registered) in this process

    # -- the mapping ---------------------------------------------------------------
    def __getitem__(self, name: str) -> Any:
        if name not in self._records:
            if name not in self._paths:
                raise KeyError(name)
            record = by_path(self._paths[name])
            self._check(record, name)
            if name in self._configs and getattr(record, "config", None) is not self.config(name):
                raise ConfigError(f"{self.kind} {name} config", getattr(record, "config", None),
                                  f"must be the declared {self._configs[name]}")
            self._records[name] = record
        return self._records[name]

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._names))

    def __len__(self) -> int:
        return len(self._names)

    def __contains__(self, name: object) -> bool:
        return name in self._paths or name in self._records

    def __repr__(self) -> str:
        return f"Registry({self.kind}: {', '.join(self._names)})"

    # -- lookups ---------------------------------------------------------------
    def allowed(self) -> str:
        """``"must be one of a, b, c"``, the allowed names of an error message."""
        return "must be one of " + ", ".join(self._names)

    def lookup(self, name: Any) -> Any:
        """The record of ``name`` (sources in ``env`` loaded first if it is unknown), else a
        :class:`ConfigError` naming the field, the value and the allowed names. (``get`` is the
        mapping's: ``None`` for a name not registered, nothing loaded.)"""
        if isinstance(name, str) and name not in self:
            self.load_env()
        if not isinstance(name, str) or name not in self:
            raise ConfigError(self.field, name, self.allowed())
        return self[name]

    def config(self, name: Any) -> type | None:
        """The dataclass of ``name``'s own fields (its record's ``config``), without loading a
        built-in record whose config class is declared apart; a ConfigError for an unknown name."""
        if isinstance(name, str) and name in self._configs:
            if isinstance(self._configs[name], str):
                self._configs[name] = by_path(self._configs[name])
            return self._configs[name]
        return getattr(self.lookup(name), "config", None)

    def key(self, name: str) -> str:
        """``name``, then ``@`` and the record's code identity where it has one: two records of one
        name with other code have other keys."""
        identity = getattr(self.lookup(name), "identity", None)
        return name if identity is None else f"{name}@{identity}"

    # -- adding ---------------------------------------------------------------
    def record_type(self) -> type:
        return by_path(self._record_type)

    def _check(self, record: Any, name: str | None = None) -> None:
        cls = self.record_type()
        if not isinstance(record, cls):
            raise ConfigError(self.kind, type(record).__name__, f"must be a {cls.__module__}.{cls.__name__}")
        rname = getattr(record, "name", None)
        if not isinstance(rname, str) or not _NAME.match(rname):
            raise ConfigError(f"{self.kind} name", rname, "must be letters, digits, '-' or '_', starting with a letter")
        if name is not None and rname != name:
            raise ConfigError(f"{self.kind} name", rname, f"must be {name!r}, the name it is declared under")
        config = getattr(record, "config", None)
        if config is not None:
            if not (isinstance(config, type) and is_dataclass(config)):
                raise ConfigError(f"{self.kind} {rname} config", config, "must be a dataclass (of its own fields)")
            kind_field = next((f for f in fields(config) if f.name == "kind"), None)
            if (kind_field is not None or self.sections) and getattr(kind_field, "default", None) != rname:
                raise ConfigError(f"{config.__name__}.kind", getattr(kind_field, "default", None),
                                  f"a {self.kind} config's field kind must default to its name: kind: str = {rname!r}")

    def register(self, record: Any, *, source: str | None = None) -> Any:
        """Add ``record`` under its name for this process (checks in the module docstring); a built-in
        name is refused unless ``record`` is the built-in itself. ``source`` (where it was loaded
        from) is added to ``env`` so that worker processes started later load it too."""
        self._check(record)
        name = record.name
        if name in self.built_in and self[name] is not record:
            raise ConfigError(self.field, name, f"is a built-in {self.kind}; choose another name")
        self._records[name] = record
        if name not in self._names:
            self._names.append(name)
        if source and self.env:
            self._sources.add(source)
            listed = [s for s in os.environ.get(self.env, "").split(_SEP) if s]
            if source not in listed:
                os.environ[self.env] = _SEP.join(listed + [source])
        return record

    def load(self, spec: str, field: str, prefix: str) -> Any:
        """Import ``"path/to/file.py:NAME"`` or ``"package.module:NAME"`` and register the record ``NAME``
        found there; errors are ConfigErrors on ``field`` (the option that gave the spec)."""
        from .imports import load_spec

        if not isinstance(spec, str) or ":" not in spec:
            raise ConfigError(field, spec, f"must be a name, or path/to/file.py:NAME (a {self.kind} in that file)")
        module, name, path, _ = load_spec(spec, field, prefix)
        where = str(path) if path is not None else spec.rpartition(":")[0]
        record = getattr(module, name, None)
        cls = self.record_type()
        if not isinstance(record, cls):
            raise ConfigError(field, spec, f"{where} has no {cls.__name__} named {name}")
        return self.register(record, source=f"{path}:{name}" if path is not None else spec)

    def load_env(self) -> None:
        """Register every record whose source ``env`` lists and this process has not loaded."""
        if not self.env:
            return
        for spec in [s for s in os.environ.get(self.env, "").split(_SEP) if s]:
            if spec not in self._sources:
                self._sources.add(spec)
                self.load(spec, f"${self.env}", "swarmforage_user")


#: ``controller.kind`` -> :class:`~swarmforage.controllers.base.Controller`; the built-ins' config
#: classes are in the numba-free ``controllers/*_config.py``.
CONTROLLERS = Registry(
    "controller", "controller.kind", "swarmforage.controllers.base:Controller",
    built_in={"repatt": "swarmforage.controllers.repatt:CONTROLLER",
              "rw": "swarmforage.controllers.random_walk:CONTROLLER",
              "alns": "swarmforage.controllers.route:CONTROLLER",
              "mlp": "swarmforage.controllers.mlp:CONTROLLER"},
    configs={"repatt": "swarmforage.controllers.repatt_config:RepAttConfig",
             "rw": "swarmforage.controllers.random_walk_config:RandomWalkConfig",
             "alns": "swarmforage.controllers.route_config:RouteConfig",
             "mlp": "swarmforage.controllers.mlp_config:MLPConfig"},
    env="SWARMFORAGE_CONTROLLERS", sections=True)

#: ``comm.noise_form`` -> :class:`~swarmforage.models.noise.NoiseForm`.
NOISE_FORMS = Registry(
    "noise form", "comm.noise_form", "swarmforage.models.noise:NoiseForm",
    built_in={"paper": "swarmforage.models.noise:PAPER", "original": "swarmforage.models.noise:ORIGINAL"},
    configs={"paper": None, "original": None})

#: ``vision.detector`` -> :class:`~swarmforage.models.vision.DetectorModel`; ``markov``'s fields are
#: the section's own ``p_s2s``/``p_u2s``.
DETECTORS = Registry(
    "detector", "vision.detector", "swarmforage.models.vision:DetectorModel",
    built_in={"markov": "swarmforage.models.vision:MARKOV"},
    configs={"markov": None})
