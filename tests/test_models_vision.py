"""Detector models are plug-ins: one registered from a test (no file under engine/ changed) runs where the chain runs.

The model registered here, ``memoryless``, sees each target in view independently at every
vision update with a fixed probability ``p_detect`` — the chain's stationary rate without its
memory. Its one field is its own config dataclass, ``vision.detector_params``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from swarmforage import ConfigError, SimConfig, simulate
from swarmforage.core import rng
from swarmforage.core.jit import kernel_jit
from swarmforage.engine.perception import make_update_vision
from swarmforage.models.vision import DETECTORS, DetectorModel, register_detector

from .engine_helpers import prepared

Z = 4.0  # tolerances: 4 standard errors (two-sided miss probability 6e-5 per check)


@dataclass(frozen=True)
class MemorylessConfig:
    p_detect: float = 0.5  # probability of seeing a target in view at each vision update

    def __post_init__(self):
        if isinstance(self.p_detect, bool) or not isinstance(self.p_detect, (int, float)) \
                or not 0.0 <= self.p_detect <= 1.0:
            raise ConfigError("vision.detector_params.p_detect", self.p_detect, "must be a number in [0, 1]")


@kernel_jit(inline="always")
def memoryless_detect(was_seen, k_robot, target, det):
    return rng.uniform(k_robot, rng.VISION, target) < det[0]


MEMORYLESS = DetectorModel("memoryless", params=lambda v: (float(v.detector_params.p_detect),),
                           detect=memoryless_detect, draws=lambda det: 0.0 < det[0] < 1.0, config=MemorylessConfig)


@pytest.fixture(scope="module", autouse=True)
def _registered():
    register_detector(MEMORYLESS)
    yield


def small(**vision):
    return SimConfig.from_dict({"swarm": {"n_robots": 12}, "run": {"max_time": 300.0}, "vision": vision})


def test_memoryless_runs_is_deterministic_and_differs_from_the_chain():
    mine = small(detector="memoryless", detector_params={"p_detect": 0.5})
    a, b = simulate(mine, 5), simulate(mine, 5)
    assert a.to_json() == b.to_json()
    chain = simulate(small(p_s2s=0.9, p_u2s=0.1), 5)  # the same stationary rate, P_s = 0.5, with memory
    assert a.robot_distance.tobytes() != chain.robot_distance.tobytes()
    assert a.picked > 0


def test_memoryless_with_p_1_is_the_perfect_chain_bit_for_bit():
    """Seeing every target in view at every update is the default (perfect) chain: same place, same result."""
    mine = simulate(small(detector="memoryless", detector_params={"p_detect": 1.0}), 9)
    default = simulate(small(), 9)
    assert mine.pick_times.tobytes() == default.pick_times.tobytes()
    assert mine.robot_distance.tobytes() == default.robot_distance.tobytes()


def _persistence(vision: dict, updates: int = 5000):
    """One still robot with M = 40 targets in view: share seen, and share seen again after a seen update."""
    g = np.random.default_rng(1)
    M = 40
    ang = g.uniform(-math.pi, math.pi, M)
    rad = g.uniform(0.3, 2.5, M)
    targets = np.column_stack([10 + rad * np.cos(ang), 10 + rad * np.sin(ang)])
    cfg = SimConfig.from_dict({"world": {"name": "custom", "arena_side": 50.0, "targets": targets.tolist(),
                                         "starts": [[10.0, 10.0, 0.0]]},
                               "swarm": {"n_robots": 1}, "vision": vision})
    run, st, pr = prepared(cfg, 77)
    update = make_update_vision(DETECTORS[cfg.vision.detector])
    prev = np.zeros(M, dtype=bool)
    seen_total = again = was = 0
    for k in range(updates):
        update(np.uint64(rng.step_key(pr.seed, k)), st.xy, st.heading, st.mode, pr.targets, st.picked, pr.grid_nx,
               pr.cell, pr.half, pr.cell_start, pr.cell_items, pr.range2, pr.skin, pr.fov_full, pr.fov_half,
               pr.fov_bug, pr.detector, pr.draws, st.seen, st.seen_list, st.seen_cnt, st.scratch,
               st.cand, st.cand_cnt, st.cand_at)
        now = st.seen[0].astype(bool)
        seen_total += now.sum()
        again += (now & prev).sum()
        was += prev.sum()
        prev = now
    return seen_total / (updates * M), again / was, was


def test_memoryless_forgets_where_the_chain_remembers():
    """P(seen | seen at the previous update): p_detect = 0.5 for the memoryless model, P_s2s = 0.9 for the chain.

    Memoryless: every (target, update) is an independent Bernoulli(0.5), so the share seen has
    SE = sqrt(0.25 / (N·M)) and the share seen again after a seen update, over ``was`` such
    pairs, SE = sqrt(0.25 / was). The chain's share seen again is P_s2s = 0.9 (same stationary
    rate 0.5), far outside those bounds.
    """
    p, p_again, was = _persistence({"detector": "memoryless", "detector_params": {"p_detect": 0.5}})
    assert abs(p - 0.5) < Z * math.sqrt(0.25 / (5000 * 40))
    assert abs(p_again - 0.5) < Z * math.sqrt(0.25 / was)
    _, chain_again, chain_was = _persistence({"p_s2s": 0.9, "p_u2s": 0.1})
    assert abs(chain_again - 0.9) < Z * math.sqrt(0.09 / chain_was)


def test_detector_fields_are_its_own_and_enter_the_key():
    cfg = small(detector="memoryless", detector_params={"p_detect": 0.3})
    assert isinstance(cfg.vision.detector_params, MemorylessConfig)
    assert cfg.to_dict()["vision"]["detector_params"] == {"p_detect": 0.3}
    assert SimConfig.from_toml(cfg.to_toml()) == cfg
    assert SimConfig.from_dict(cfg.to_dict()).key() == cfg.key()
    other = cfg.replace(vision={"detector_params": {"p_detect": 0.4}})
    assert other.key() != cfg.key()
    assert "detector" not in small().to_dict()["vision"]  # the default chain leaves the key alone


@pytest.mark.parametrize("vision, field", [
    ({"detector": "memoryless", "detector_params": {"p_detect": 1.5}}, "vision.detector_params.p_detect"),
    ({"detector": "memoryless", "detector_params": {"bogus": 1}}, "vision.detector_params.bogus"),
    ({"detector": "memoryless", "p_s2s": 0.5}, "vision.p_s2s"),
    ({"detector_params": {"p_detect": 0.5}}, "vision.detector_params"),
    ({"detector": "sonar"}, "vision.detector"),
])
def test_bad_detector_settings_are_config_errors(vision, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        small(**vision)
