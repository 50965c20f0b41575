"""``python -m gcsplan.simvehicle``: the simulated vehicle, until Ctrl-C."""

import sys

from gcsplan.simvehicle.cli import main

sys.exit(main())
