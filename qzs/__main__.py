"""`python -m qzs`: the same as the `qzs` command."""

import sys

from .cli import main

sys.exit(main())
