"""``python -m dualarm_alloc``: the command line, as ``dualarm-alloc``."""

import sys

from .cli import main

sys.exit(main())
