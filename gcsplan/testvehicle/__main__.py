"""``python -m gcsplan.testvehicle``: the simulated vehicle, until Ctrl-C."""

import sys

from gcsplan.testvehicle.cli import main

sys.exit(main())
