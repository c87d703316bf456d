"""``python -m torso_cli ...`` is ``torso ...``."""
import sys

from torso_cli.main import main

sys.exit(main())
