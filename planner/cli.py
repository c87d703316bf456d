"""Compatibility: the command line moved to ``torso_cli`` (``torso_cli.main.main``)."""
from __future__ import annotations

import sys

from torso_cli.main import build_parser, main

__all__ = ["build_parser", "main"]

if __name__ == "__main__":
    sys.exit(main())
