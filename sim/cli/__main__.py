"""``python -m sim.cli``: the ``rover`` command line.

The process ends right after the command: its objects are frozen out of the garbage collector
first (:func:`gc.freeze`), so that the interpreter's exit does not walk every object the command
made (0.1-0.2 s after a sweep). Files are closed and ``atexit`` handlers run as before.
"""

import gc
import sys

from sim.cli import main

status = main()
gc.freeze()
sys.exit(status)
