"""``python -m snake_taichi`` is the ``snake-taichi`` command."""

import sys

from .cli import main

sys.exit(main())
