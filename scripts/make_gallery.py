#!/usr/bin/env python
"""Regenerate the gallery in viz/: the default comparison's figures, Table 2 and the animation.

The command ``exopin gallery`` from a source checkout (the same options and outputs).
Help and examples: ``python scripts/make_gallery.py --help``, module
:mod:`exopin.cli.cmd_gallery`.
"""

from exopin.cli.cmd_gallery import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
