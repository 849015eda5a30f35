"""Monte Carlo and grid studies over scenario fields, run on Dask.

  coop sweep --study FILE [--scheduler ADDRESS | --workers N] [--out DIR]

A study file (YAML, ``study.Study``) names a base scenario and distributions
over scenario fields. Each sample has its own seed and values
(``sampling``), applied as scenario text, so the scenario's validation
applies to every sample and the ``scenario_text`` column reruns any row by
hand (``coop simulate --scenario NAME --scenario-text TEXT``). A worker
runs one sample as one call of the study's ``kind`` (``worker``):
``simulate`` (``coopmanip.diagrams.run.simulate.simulate``; its summary is the
row) or a dotted name ``package.module:function`` taking a scenario and
returning a dict (an analysis, e.g. Choi's stability test). The runner
(``runner``) submits the samples to a Dask cluster and journals each row as
it arrives, so a stopped study resumes; the table (``table``) and figures
(``figures``) are made from the journal.

Modules: ``study`` (schema, validation), ``sampling`` (seeds, values, field
paths), ``worker`` (one sample), ``table`` (journal, table, success),
``figures``, ``runner`` (cluster, progress, ``run_study``), and the
subcommand in ``diagrams/cli/sweep.py``.
"""

from coopmanip.diagrams.analysis.sweep.runner import Cluster, run_study
from coopmanip.diagrams.analysis.sweep.sampling import (
    SampleTask,
    make_tasks,
    num_samples,
    sample_seed,
    sample_values,
)
from coopmanip.diagrams.analysis.sweep.study import Criterion, Parameter, Study, load_study, validate_study
from coopmanip.diagrams.analysis.sweep.table import TIMING_COLUMNS, read_journal, read_table
from coopmanip.diagrams.analysis.sweep.worker import run_sample
from coopmanip.diagrams.config.errors import StudyError

__all__ = [
    "TIMING_COLUMNS", "Cluster", "Criterion", "Parameter", "SampleTask", "Study", "StudyError",
    "load_study", "make_tasks", "num_samples", "read_journal", "read_table", "run_sample",
    "run_study", "sample_seed", "sample_values", "validate_study",
]
