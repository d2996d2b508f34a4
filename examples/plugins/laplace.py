"""A sound-noise form as a plug-in file: Laplace noise of the paper form's variance, per sample.

Importing this file registers the form ``laplace`` (``comm.noise_form = "laplace"``):

    swarmforage experiment examples/plugins/noise_forms.toml --quick     # [experiment] plugins
    swarmforage run --plugin examples/plugins/laplace.py --set comm.noise_form='"laplace"'

or, from Python, ``import`` it (or ``swarmforage.core.imports.load_module(path, ...)``) before
building a config. The paper form's noise is Gaussian, ε ~ N(0, (c·x)²) per term, so a
listener's sum has variance ``(c·x)²·V`` with ``V = Σ_j A_ij²`` (SPEC §4); this form keeps
that variance and changes the distribution to Laplace, which a block cannot aggregate into
one draw, so it gives ``reading`` (this step's noisy sums) and is drawn per sample
(docs/extending.md, "Noise forms"). tests/test_models_noise.py checks it step by step
against a plain Python reference.
"""

import math

from swarmforage.core import rng
from swarmforage.core.jit import kernel_jit
from swarmforage.models.noise import NoiseForm, register_noise_form


@kernel_jit(inline="always")
def unit_laplace(u01):
    """A unit-variance Laplace draw from ``u01 ~ U[0, 1)`` by inverting its CDF:
    ``z = −sgn(u)·ln(1 − 2|u|)/√2`` with ``u = u01 − ½``."""
    u = u01 - 0.5
    return -math.copysign(math.log(max(1.0 - 2.0 * abs(u), 1e-300)), u) / math.sqrt(2.0)


@kernel_jit(inline="always")
def laplace_reading(k_step, xy, bcast, S, V, comm, R):
    """``R[k, i] = S[k, i] + sqrt((c·x)²·V[k, i])·z`` for both signals ``k`` of every listener
    ``i``, ``z`` a unit Laplace draw keyed by (step, robot, signal); ``comm.noise = ((c·x)²,)``."""
    coef = comm.noise[0]
    for i in range(S.shape[1]):
        kr = rng.robot_key(k_step, i)
        for k in range(2):
            R[k, i] = S[k, i] + math.sqrt(coef * V[k, i]) * unit_laplace(rng.uniform(kr, rng.NOISE_SAMPLE, k))


LAPLACE = NoiseForm("laplace", lambda c: ((c.noise_rel_std * c.noise) ** 2,), reading=laplace_reading)
register_noise_form(LAPLACE)
