"""``python -m torso_planner.cli ...`` is ``torso ...``."""
import sys

from torso_planner.cli.main import main

sys.exit(main())
