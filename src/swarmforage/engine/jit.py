"""Re-export of :mod:`swarmforage.core.jit` (the kernel decorator lives in the bottom layer)."""

from ..core.jit import kernel_jit, stable_dispatcher

__all__ = ["kernel_jit", "stable_dispatcher"]
