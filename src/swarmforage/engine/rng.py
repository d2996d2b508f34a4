"""Re-export of :mod:`swarmforage.core.rng` (the random streams live in the bottom layer)."""

from ..core.rng import *  # noqa: F401,F403
from ..core.rng import (AVOID, CONTROLLER, GOLDEN, GOLDEN2, NOISE, NOISE_TERM, TUMBLE, VISION, mix64, normal, robot_key,  # noqa: F401
                        step_key, uniform)
