"""`python -m hfsim` is the `hfsim` command."""

import sys

from .cli import main

sys.exit(main())
