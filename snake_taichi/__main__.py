"""``python -m snake_taichi`` is the ``snake-taichi`` command."""

import sys

from .apps.cli import main

sys.exit(main())
