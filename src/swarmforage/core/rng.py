"""Counter-based random numbers: every draw is a pure function of (seed, step, robot, purpose, index).

A draw never depends on the order robots are processed in, on threads or processes, or
on which other draws were made, so a simulation is reproducible from its seed alone and a
slow reference implementation can reproduce any single draw.

The hash is the splitmix64 finaliser (Steele, Lea & Flood 2014) chained over the key
fields::

    k_step  = mix(mix(seed + φ) ^ step)
    k_robot = mix(k_step ^ (robot + 1)·φ)
    u       = mix(k_robot ^ (purpose·2^40 + index)·φ') >> 11 · 2^-53      ∈ [0, 1)

Normals use Box–Muller on two such uniforms (indices 2·index and 2·index + 1).
"""

from __future__ import annotations

import numpy as np
from numba import uint64

from .jit import kernel_jit

GOLDEN = np.uint64(0x9E3779B97F4A7C15)
GOLDEN2 = np.uint64(0xD1B54A32D192ED03)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_S40 = np.uint64(40)
_INV53 = 1.0 / 9007199254740992.0  # 2^-53
TWO_PI = 6.283185307179586

# Purposes: one per kind of random decision (the 'purpose' field of the key).
VISION = 1  # index = target
TUMBLE = 2  # index 0: tumble or not; normal index 1: tumble angle
NOISE = 3  # normal index k: block noise of signal k (0 repulsion, 1 attraction)
AVOID = 4  # index 0: side, 1: angle, 2: escape length, 3: abandon
NOISE_TERM = 5  # original noise form: normal index = source robot (its relative std s_j)
CONTROLLER = 6  # a registered controller's own draws (index: its choice); the built-ins use TUMBLE
NOISE_SAMPLE = 7  # a non-Gaussian noise form's per-sample draws (index: its choice; models.noise)


@kernel_jit
def mix64(z):
    """splitmix64 finaliser of a uint64."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@kernel_jit
def step_key(seed, step):
    """Key of one step of one run (``seed``, ``step`` non-negative integers)."""
    return mix64(mix64(uint64(seed) + GOLDEN) ^ uint64(step))


@kernel_jit
def robot_key(k_step, robot):
    """Key of one robot within a step."""
    return mix64(k_step ^ (uint64(robot + 1) * GOLDEN))


@kernel_jit
def uniform(k_robot, purpose, index):
    """U[0, 1) draw number ``index`` for ``purpose`` under a robot key."""
    h = mix64(k_robot ^ ((uint64(purpose) << _S40) + uint64(index)) * GOLDEN2)
    return float(h >> _S11) * _INV53


@kernel_jit
def normal(k_robot, purpose, index):
    """N(0, 1) draw (Box–Muller): ``sqrt(−2 ln(1 − u1)) · cos(2π u2)``."""
    u1 = uniform(k_robot, purpose, 2 * index)
    u2 = uniform(k_robot, purpose, 2 * index + 1)
    return np.sqrt(-2.0 * np.log(1.0 - u1)) * np.cos(TWO_PI * u2)
