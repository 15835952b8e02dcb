"""``python -m sim.cli``: the ``rover`` command line (:func:`sim.cli.console_main`)."""

import sys

from sim.cli import console_main

sys.exit(console_main())
