"""``python -m breather``: the same as the ``breather`` command."""

import sys

from breather.cli import main

if __name__ == "__main__":  # not when a spawned helper process imports it
    sys.exit(main())
