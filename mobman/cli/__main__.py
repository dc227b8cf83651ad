"""``python -m mobman.cli ...``: the ``mobman`` command."""

import sys

from mobman.cli.app import main

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
