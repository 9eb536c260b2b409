#!/usr/bin/env python
"""Regenerate the gallery in viz/: Fig 3, 5, 6 and Table 2 of the shipped default comparison, and
the recorded Meshcat animation of IMP-ASMC on the natural gait, indexed by viz/README.md; and the
README's tables of the longer studies: robustness_<gait>.md and robustness_verdicts.md from the
robustness study's summary.json, safety_<section>.md (effort, resist, start, realism, energy) from
the safety report's JSON (each kept as it is if its source is not there).

Runs all seven controllers on the shipped defaults (natural gait, 10 s, seed 1; about a minute per
core), or reuses a comparison already written by scripts/simulate.py with --from DIR. Records in
viz/provenance.json the commit and source hash each file was produced with (for a study's table:
those its summary records), so that `python scripts/sync_readme.py --stale` can flag stale ones.
The paper reproduction's tables (table2.md, paper_*.md) are written by
`scripts/reproduce_paper.py --gallery viz`.

Examples:
    python scripts/make_gallery.py                         # run, write results/gallery and viz/
    python scripts/make_gallery.py --from results          # reuse results/ (all seven controllers)
    python scripts/make_gallery.py --tables-only           # only the studies' tables (no runs)
"""

from exopin.cli.cmd_gallery import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
