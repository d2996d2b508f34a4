"""``python -m swarmforage``: the same as the ``swarmforage`` command."""

import sys

from .cli import main

sys.exit(main())
