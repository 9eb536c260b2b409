"""``python -m exopin <command> [options]``: the ``exopin`` command (:mod:`exopin.cli.main`)."""

import sys

from exopin.cli.main import main

if __name__ == "__main__":
    sys.exit(main())
