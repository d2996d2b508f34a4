"""Controllers as parameters of the kernel: Random Walk, RepAtt and route following (ALNS).

The kernel branches on the integer code; everything else a controller needs is data in
the kernel's parameters (gains, routes).
"""

#: Controller name -> kernel code. Random Walk is RepAtt with all gains 1 (SPEC §5) and
#: skips the sound computation, which cannot change its decisions.
CONTROLLER_CODES = {"rw": 0, "repatt": 1, "alns": 2}
