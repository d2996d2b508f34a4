"""Sound-noise forms as plug-ins: each is one entry of :data:`NOISE_FORMS`, applied at one place.

A form gives, per step, the noise variance ``W[k, i]`` of listener ``i``'s noise-free sum
``S[k, i]`` of signal ``k`` (SPEC §4); the engine calls its ``variance`` function once per
step, right after the sums, and the average filter (:func:`~swarmforage.models.comm.filter_sample`)
turns the block's summed variance into one Gaussian draw per (listener, signal, block). A new
form is a :class:`NoiseForm` registered with :func:`register_noise_form`: its ``params``
turns the comm section into a tuple of numbers, its ``variance`` is a compiled function
``variance(k_step, xy, bcast, V, comm, W)`` (``comm`` the engine's
:class:`~swarmforage.engine.state.CommParams`, whose ``noise`` field is that tuple). No file
under ``engine/`` changes: the engine is compiled around whichever form a run uses.

Gaussian and other forms. Aggregating a block into one draw is exact only for Gaussian
noise (a sum of independent Gaussians is Gaussian; :mod:`swarmforage.models.comm`), so it
is an optimisation of the Gaussian forms (``paper``, ``original``, which give ``variance``).
A form with any other distribution gives ``reading`` instead and is drawn per sample:
``reading(k_step, xy, bcast, S, V, comm, R)`` writes ``R[k, i]``, this step's noisy reading
of listener ``i``'s sum of signal ``k`` (``S``, ``V`` the noise-free sums and sums of
squares), and the filter averages those readings with no draw of its own. Its draws should
use ``rng.robot_key(k_step, i)`` with the purpose ``rng.NOISE_SAMPLE``.

Per-source hook. A form may also give ``heard(listener, source, k, a, k_source, noise) -> g``,
called once per received broadcast (source ``j ≠ i`` broadcasting signal ``k``, 0 repulsion
or 1 attraction) right after the noise-free sums and before ``variance``/``reading``: ``a``
is the term's noise-free intensity ``A_ij`` (SPEC §4), ``k_source`` the source's key of the
step (``rng.robot_key(k_step, j)``; draw with ``rng.uniform(k_source, HEARD, listener)``),
``noise`` the form's tuple. It returns the term's gain ``g``, i.e. ``B_ij = g·A_ij``: ``1``
heard as is (the sums are not touched, so a form that returns 1 everywhere changes no bit),
``0 ≤ g ≠ 1`` heard scaled, ``g < 0`` not heard at all (the source leaves the count
``cnt[k, i]`` too). The sums are corrected term by term
(:func:`~swarmforage.models.comm.make_heard_pass`): ``S += (g − 1)·a``, ``V += (g² − 1)·a²``
(``g < 0``: ``S −= a``, ``V −= a²``, ``cnt −= 1``). ``variance`` or ``reading`` then acts on
the corrected sums. Only engines whose form has ``heard`` compile the pass.

Own fields. A form's own fields are a frozen dataclass, ``NoiseForm.config``; a configuration
gives them as ``comm.noise_params`` (a table; validated on construction into that class, and
in the key only when given), and ``params`` reads them from ``comm_config.noise_params``.

Forms:

- ``paper``: ε ~ N(0, (c·x)²) per term, so ``W = (c·x)²·Σ_j A_j² = (c·x)²·V``;
- ``original``: per term a relative std ``s_j ~ N(μ·x, σ·x)``, so ``W = Σ_j s_j² A_j²``
  (:func:`~swarmforage.models.comm.term_variance_original`).
"""

from __future__ import annotations

from dataclasses import dataclass, is_dataclass
from typing import Callable

from ..core.errors import ConfigError
from ..core.jit import CompiledIdentities, digest, kernel_jit
from ..core.registry import NOISE_FORMS as _REGISTRY
from .comm import term_variance_original

__all__ = ["NoiseForm", "NOISE_FORMS", "BUILT_IN", "HEARD", "register_noise_form", "noise_form"]

#: The ``rng`` purpose of a ``heard`` hook's draws (beside those of :mod:`swarmforage.core.rng`);
#: index: the listener, under the source's key.
HEARD = 8


@dataclass(frozen=True)
class NoiseForm(CompiledIdentities):
    """One noise form: ``params(comm_config) -> tuple`` and either a compiled ``variance`` (a
    Gaussian form, aggregated per block) or a compiled ``reading`` (any other form, drawn per
    sample); optionally a compiled per-source ``heard`` and the dataclass ``config`` of its own
    fields (``comm.noise_params``); see the module docstring.
    """

    name: str
    params: Callable
    variance: object = None
    reading: object = None
    heard: object = None
    config: type | None = None

    def __post_init__(self):
        if (self.variance is None) == (self.reading is None):
            raise ConfigError(f"noise form {self.name}", "variance/reading",
                              "give exactly one: variance (Gaussian, block draws) or reading (per-sample draws)")

    @property
    def gaussian(self) -> bool:
        """Whether the form is Gaussian (one aggregated draw per filter block) rather than drawn per sample."""
        return self.reading is None

    def _identity(self, of: Callable[..., str]) -> str:
        """The identity (by ``of``) of the compiled function and its helpers: a form registered again
        under the same name with other code compiles another engine
        (:class:`~swarmforage.core.jit.CompiledIdentities`)."""
        kind = "variance" if self.gaussian else "reading"
        ident = kind + ":" + of(self.variance if self.gaussian else self.reading)
        if self.heard is not None:
            ident += "|heard:" + of(self.heard)
        return digest(ident)


@kernel_jit(inline="always")
def paper_variance(k_step, xy, bcast, V, comm, W):
    """``W[k, i] = (c·x)²·V[k, i]`` (``comm.noise = ((c·x)²,)``)."""
    coef = comm.noise[0]
    for i in range(V.shape[1]):
        W[0, i] = coef * V[0, i]
        W[1, i] = coef * V[1, i]


@kernel_jit(inline="always")
def original_variance(k_step, xy, bcast, V, comm, W):
    """``W[k, i] = Σ_j s_ij² A_ij²``, ``s_ij ~ N(μ·x, σ·x)`` (``comm.noise = (x, μ, σ)``); 0 when ``x = 0``."""
    x = comm.noise[0]
    if x > 0.0:
        term_variance_original(xy, bcast, comm.A0, comm.Ae, comm.alpha, x, comm.noise[1], comm.noise[2], k_step, W)
    else:
        W[:, :] = 0.0


PAPER = NoiseForm("paper", lambda c: ((c.noise_rel_std * c.noise) ** 2,), paper_variance)
ORIGINAL = NoiseForm("original", lambda c: (c.noise, c.orig_noise_mean, c.orig_noise_std), original_variance)

#: name -> noise form: the registry of :mod:`swarmforage.core.registry` (``paper`` and
#: ``original`` built in, declared there as ``PAPER`` and ``ORIGINAL`` of this module).
NOISE_FORMS = _REGISTRY
#: The built-in forms' names.
BUILT_IN: tuple[str, ...] = NOISE_FORMS.built_in


def register_noise_form(form: NoiseForm) -> None:
    """Add a noise form for this process (its name becomes a valid ``comm.noise_form``); a built-in
    form's name is refused (the study's runs depend on them). Checks: :mod:`swarmforage.core.registry`."""
    NOISE_FORMS.register(form)


def noise_form(name: str) -> NoiseForm:
    """The registered noise form ``name`` (a ConfigError naming the registered ones if unknown)."""
    return NOISE_FORMS.lookup(name)
