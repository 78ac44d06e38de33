"""``python -m hrl``."""

import sys

from hrl.cli import main

sys.exit(main())
