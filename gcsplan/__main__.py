"""``python -m gcsplan``."""

import sys

from gcsplan.cli import main

sys.exit(main())
