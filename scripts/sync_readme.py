#!/usr/bin/env python
"""Write the README's generated blocks from the files scripts write; check them; flag stale results.

A block of README.md between '<!-- generated: FILE -->' and '<!-- end generated -->' holds FILE
(a path relative to the README's folder, e.g. viz/paper_natural.md); see exopin.reports.readme.

    python scripts/sync_readme.py                 # rewrite every block from its file
    python scripts/sync_readme.py --check         # fail (exit 2) if a block differs; warn on stale
    python scripts/sync_readme.py --stale         # only list the committed results made with
                                                  # another source than the current one
    python scripts/sync_readme.py --compare DIR   # fail if the reproduction in DIR (written by
                                                  # reproduce_paper.py --out DIR) differs from viz/

A stale result is a warning, not a failure (a study takes minutes): the warning names the command
that regenerates it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from exopin.cli.common import run

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--readme", default=str(ROOT / "README.md"), help="the Markdown file")
    p.add_argument("--gallery", default=str(ROOT / "viz"), help="the committed results (viz/)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="fail if a block differs; no writing")
    mode.add_argument("--stale", action="store_true", help="only list stale committed results")
    mode.add_argument(
        "--compare",
        metavar="DIR",
        help="fail if the paper reproduction's compact outputs in DIR differ from the gallery's",
    )
    args = p.parse_args(argv)

    from exopin.reports import readme
    from exopin.studies.paper import GALLERY_FILES

    # the repository's README must include its tables; another Markdown file, whatever it has
    required = readme.README_BLOCKS if Path(args.readme).resolve() == ROOT / "README.md" else ()

    if args.compare:
        diffs = readme.compare_outputs(args.compare, args.gallery, GALLERY_FILES)
        if diffs:
            print("".join(diffs), file=sys.stderr, end="")
            raise readme.ReadmeError(
                f"{len(diffs)} of the committed reproduction files in {args.gallery} differ from "
                f"what scripts/reproduce_paper.py writes now (diff above); regenerate with: "
                f"{readme.regenerate_hint('paper_')} && python scripts/sync_readme.py"
            )
        print(
            f"the reproduction in {args.compare} equals {args.gallery}: {', '.join(GALLERY_FILES)}"
        )
        return 0
    if args.check or args.stale:
        for line in readme.stale(args.gallery, exact=GALLERY_FILES):
            print(f"warning: {line}", file=sys.stderr)
        if args.stale:
            return 0
        readme.check(args.readme, required)
        print(f"{Path(args.readme).name}: every generated block equals its file")
        return 0
    changed = readme.sync(args.readme, required)
    print(
        f"{Path(args.readme).name}: rewrote {', '.join(changed)}"
        if changed
        else f"{Path(args.readme).name}: every generated block already equals its file"
    )
    return 0


if __name__ == "__main__":
    run(main)
