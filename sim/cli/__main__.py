"""``python -m sim.cli``: the ``rover`` command line."""

import sys

from sim.cli import main

sys.exit(main())
