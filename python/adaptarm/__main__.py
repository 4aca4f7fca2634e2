"""``python -m adaptarm``: the same command line as the ``adaptarm`` script."""

import sys

from .cli import main

sys.exit(main())
