"""A sound-noise form with its own field and a per-source hook: each received broadcast lost with probability p.

Importing this file registers the form ``dropout`` (``comm.noise_form = "dropout"``), whose one
field is ``comm.noise_params.p``:

    swarmforage run --plugin examples/plugins/dropout.py \\
        --set comm.noise_form='"dropout"' --set comm.noise_params='{"p": 0.3}'

Each term ``A_ij`` of a listener's sums (SPEC §4) is dropped, independently per (step,
source, listener), with probability ``p``: the ``heard`` hook returns ``-1`` (not heard: the
source leaves the listener's count too) or ``1`` (heard as is). The terms that are heard
carry the paper form's Gaussian noise, ``ε ~ N(0, (c·x)²)`` per term, so ``variance`` is the
paper form's ``W = (c·x)²·V`` over the heard terms (docs/extending.md, "Noise forms").
``p = 0`` is the paper form bit for bit; ``p = 1`` hears nothing.
"""

from dataclasses import dataclass

from swarmforage.core import rng
from swarmforage.core.errors import ConfigError
from swarmforage.core.jit import kernel_jit
from swarmforage.models.noise import HEARD, NoiseForm, paper_variance, register_noise_form


@dataclass(frozen=True)
class DropoutConfig:
    """``comm.noise_params`` of the dropout form."""

    p: float = 0.1  # probability that one received broadcast is lost, per (step, source, listener)

    def __post_init__(self):
        if isinstance(self.p, bool) or not isinstance(self.p, (int, float)) or not 0.0 <= self.p <= 1.0:
            raise ConfigError("comm.noise_params.p", self.p, "must be a number in [0, 1]")


@kernel_jit(inline="always")
def dropout_heard(listener, source, k, a, k_source, noise):
    """Gain of one received term: ``-1`` (lost) with probability ``p = noise[1]``, else ``1``."""
    return -1.0 if rng.uniform(k_source, HEARD, listener) < noise[1] else 1.0


DROPOUT = NoiseForm("dropout", lambda c: ((c.noise_rel_std * c.noise) ** 2, float(c.noise_params.p)),
                    variance=paper_variance, heard=dropout_heard, config=DropoutConfig)
register_noise_form(DROPOUT)
