"""``python -m sensorimotor``: the command line (:mod:`sensorimotor.cli`)."""

import sys

from sensorimotor.cli import main

sys.exit(main())
