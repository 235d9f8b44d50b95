"""``python -m sensorimotor.cli``: the command line (:func:`sensorimotor.cli.main`)."""

import sys

from sensorimotor.cli import main

sys.exit(main())
