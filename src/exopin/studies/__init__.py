"""Monte Carlo studies over sampled plants and patients: sampling, execution, resume, statistics.

A study runs chosen controllers on chosen trajectories over N sampled scenarios
(:mod:`.sampling`), one run per (sample, trajectory, controller) (:mod:`.runs`), in this process,
a process pool or a Dask cluster (:mod:`.executor`), keeps a journal so that it resumes
(:mod:`.journal`), and reports statistics and paired comparisons (:mod:`.statistics`,
:mod:`.report`, :mod:`.plots`). ``scripts/robustness.py`` is its command line.
"""

from exopin.studies.executor import Backend, DaskBackend, InlineBackend, PoolBackend, open_backend
from exopin.studies.journal import Journal
from exopin.studies.montecarlo import Study, StudyResult, impedance_tables, run_specs, run_study
from exopin.studies.objective import Objective
from exopin.studies.outputs import markdown, samples_csv, summarise_study, verdicts, write_outputs
from exopin.studies.runs import RunResult, RunSpec, evaluate_run
from exopin.studies.sampling import STREAMS, Sample, ScenarioDistribution, draw_sample, draw_samples
from exopin.studies.statistics import Paired, compare, describe, paired, proportion, summarise

__all__ = [
    "STREAMS",
    "Backend",
    "DaskBackend",
    "InlineBackend",
    "Journal",
    "Objective",
    "Paired",
    "PoolBackend",
    "RunResult",
    "RunSpec",
    "Sample",
    "ScenarioDistribution",
    "Study",
    "StudyResult",
    "compare",
    "describe",
    "draw_sample",
    "draw_samples",
    "evaluate_run",
    "impedance_tables",
    "markdown",
    "open_backend",
    "paired",
    "proportion",
    "run_specs",
    "run_study",
    "samples_csv",
    "summarise",
    "summarise_study",
    "verdicts",
    "write_outputs",
]
