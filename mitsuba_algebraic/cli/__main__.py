"""``python -m mitsuba_algebraic.cli``: the ``mitsuba-algebraic`` command."""
import sys

from . import main

sys.exit(main())
