"""``python -m breather``: the same as the ``breather`` command."""

import sys

from breather.cli import main

sys.exit(main())
