"""`python -m gcs_planner.cli`: the same as the gcs-planner command."""

import sys

from gcs_planner.cli import main

sys.exit(main())
