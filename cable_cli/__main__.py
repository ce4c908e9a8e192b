"""``python -m cable_cli``: the same as ``cable-envs``."""

import sys

from .main import main

sys.exit(main())
