"""``python -m grasp_affordance`` is the ``grasp-affordance`` command."""

import sys

from grasp_affordance.cli.main import main

sys.exit(main())
