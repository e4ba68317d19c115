"""``python -m fblin.cli``."""

import sys

from .main import main

sys.exit(main())
