#!/usr/bin/env python
"""Write the generated blocks of the README and the docs from the files scripts write; check them.

    python scripts/sync_readme.py                 # rewrite every block of every document
    python scripts/sync_readme.py --check         # fail (exit 2) if a block differs; warn on stale
    python scripts/sync_readme.py --stale         # only list stale committed results
    python scripts/sync_readme.py --compare DIR   # fail if a reproduction in DIR differs from viz/

The documents are README.md and every page of docs/ with a generated block; see
exopin.reports.readme (DOCUMENTS, main) and --help.
"""

from exopin.cli.common import run
from exopin.reports.readme import main

if __name__ == "__main__":
    run(main)
