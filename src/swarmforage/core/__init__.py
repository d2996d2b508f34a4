"""The bottom layer: errors, the kernel decorator and the counter-based random streams.

Every other module may import these; they import nothing of swarmforage. ``errors`` loads
no numba, so ``import swarmforage.config`` stays light.
"""
