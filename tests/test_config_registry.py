"""One registry per plug-in kind (core.registry): the same checks for controllers, noise forms and
detectors, protected built-ins, lookups that name the allowed names, keys with the code identity,
and a config module that checks a kind without importing the controllers or the models."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import pytest

from swarmforage.config import ConfigError, SimConfig
from swarmforage.core.jit import kernel_jit
from swarmforage.core.registry import CONTROLLERS, DETECTORS, NOISE_FORMS, Registry

ROOT = Path(__file__).resolve().parents[1]


def _run(code: str, **env) -> str:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT / "src"), **env}, cwd=ROOT)
    return out.stdout.strip()


@pytest.mark.parametrize("registry", [CONTROLLERS, NOISE_FORMS, DETECTORS], ids=lambda r: r.kind)
def test_every_kind_has_the_same_checks(registry: Registry):
    with pytest.raises(ConfigError, match=f"{registry.kind} = 'str': must be a swarmforage"):
        registry.register("not a record")
    with pytest.raises(ConfigError, match=rf"{registry.field} = 'nope': must be one of {', '.join(registry.built_in)}"):
        registry.lookup("nope")
    with pytest.raises(ConfigError, match=f"{registry.field} = 3"):
        registry.lookup(3)
    assert registry.get("nope") is None  # the mapping's get: nothing loaded, no error
    name = registry.built_in[0]
    record = registry[name]
    assert registry.register(record) is record  # the built-in itself may be registered again
    clash = dataclasses.replace(record)  # an equal but other record under the built-in's name
    with pytest.raises(ConfigError, match=f"{registry.field} = '{name}': is a built-in {registry.kind}"):
        registry.register(clash)
    assert registry[name] is record
    bad_name = dataclasses.replace(record, name="9 lives")
    with pytest.raises(ConfigError, match="must be letters, digits"):
        registry.register(bad_name)
    assert list(registry)[:len(registry.built_in)] == list(registry.built_in)


def test_a_controller_config_must_name_its_kind():
    repatt = CONTROLLERS["repatt"]
    other = dataclasses.replace(repatt, name="mislabelled-test")  # its config's kind defaults to "repatt"
    with pytest.raises(ConfigError, match="RepAttConfig.kind = 'repatt': a controller config's field kind must default"):
        CONTROLLERS.register(other)
    assert "mislabelled-test" not in CONTROLLERS

    @dataclasses.dataclass(frozen=True)
    class Kindless:
        p: float = 1.0

    with pytest.raises(ConfigError, match="Kindless.kind = None: a controller config's field kind must default"):
        CONTROLLERS.register(dataclasses.replace(repatt, name="kindless-test", config=Kindless))


@kernel_jit(inline="always")
def _detect_always(was_seen, k_robot, target, det):
    return True


@kernel_jit(inline="always")
def _detect_never(was_seen, k_robot, target, det):
    return False


def test_keys_include_the_code_identity():
    from swarmforage.models.vision import DetectorModel, register_detector

    register_detector(DetectorModel("keyed-test", params=lambda v: (0.5,), detect=_detect_always))
    first = DETECTORS.key("keyed-test")
    register_detector(DetectorModel("keyed-test", params=lambda v: (0.5,), detect=_detect_never))
    second = DETECTORS.key("keyed-test")  # the same name, other code: another key
    assert first.startswith("keyed-test@") and second.startswith("keyed-test@") and first != second
    assert DETECTORS.key("markov") == "markov@" + DETECTORS["markov"].identity
    assert NOISE_FORMS.key("paper") != NOISE_FORMS.key("original")


def test_config_checks_kinds_without_importing_controllers_or_models():
    code = ("import sys; from swarmforage.config import SimConfig, RandomWalkConfig\n"
            "c = SimConfig.from_dict({'controller': {'kind': 'alns', 'plan_iterations': 40}, 'comm': {'noise_form': 'original'}})\n"
            "r = SimConfig().replace(controller={'kind': 'rw'})\n"
            "assert type(r.controller) is RandomWalkConfig and type(c.controller).__module__ == 'swarmforage.controllers.route_config'\n"
            "loaded = sorted(m for m in sys.modules if m.startswith(('swarmforage.controllers.', 'swarmforage.models', 'numba')))\n"
            "print(loaded)")
    assert _run(code) == str(["swarmforage.controllers.random_walk_config", "swarmforage.controllers.repatt_config",
                              "swarmforage.controllers.route_config"])


def test_a_worker_finds_the_controllers_of_the_environment():
    """The registry loads $SWARMFORAGE_CONTROLLERS on a miss: a fresh process validates a registered kind."""
    levy = ROOT / "examples" / "controllers" / "levy.py"
    code = ("from swarmforage.config import SimConfig; from swarmforage.controllers import get_controller\n"
            "c = SimConfig.from_dict({'controller': {'kind': 'levy', 'mu': 2.0}})\n"
            "print(c.controller.mu, get_controller('levy').name)")
    assert _run(code, SWARMFORAGE_CONTROLLERS=f"{levy}:LEVY") == "2.0 levy"
    with pytest.raises(subprocess.CalledProcessError) as e:
        _run(code, SWARMFORAGE_CONTROLLERS="")
    assert "controller.kind = 'levy': must be one of repatt, rw, alns" in e.value.stderr


def test_committed_motion_is_declared_on_the_record():
    from swarmforage.config import CONTROLLERS as LEGACY_KINDS, MOTION_FIELDS

    for kind in CONTROLLERS.built_in:  # the three with the shared legacy section; mlp's section has none
        assert CONTROLLERS[kind].committed_motion == (MOTION_FIELDS if kind in LEGACY_KINDS else ())
    from examples.controllers.levy import LEVY

    assert LEVY.committed_motion == ()
    from swarmforage.engine.state import engine_behaviour

    cfg = SimConfig.from_profile("original", controller={"pick_time": 2.0, "abandon_prob": 0.25})
    assert engine_behaviour(cfg, MOTION_FIELDS) == {"pick_time": 2.0, "escape_min": 0.0, "escape_max": 1.0,
                                                    "escape_run": "homing_or_abandon", "abandon_prob": 0.25}
    # undeclared: the section's values are not read, the profile's defaults apply
    assert engine_behaviour(cfg, ("escape_run",)) == {"pick_time": 5.0, "escape_min": 0.0, "escape_max": 1.0,
                                                      "escape_run": "homing_or_abandon", "abandon_prob": 0.5}


def test_the_names_config_had_still_resolve():
    from swarmforage import config
    from swarmforage.controllers.repatt_config import RepAttConfig

    assert config.RepAttConfig is RepAttConfig is CONTROLLERS["repatt"].config
    from swarmforage.controllers.mlp_config import MLPConfig

    assert config.BUILTIN_CONTROLLER_CONFIGS == {"repatt": RepAttConfig, "rw": config.RandomWalkConfig,
                                                 "alns": config.RouteConfig, "mlp": MLPConfig}
    assert config.NOISE_FORMS[:2] == ("paper", "original") and config.DETECTOR_CONFIGS["markov"] is None
    assert SimConfig().controller == RepAttConfig()
    with pytest.raises(AttributeError):
        config.NoSuchName  # noqa: B018
