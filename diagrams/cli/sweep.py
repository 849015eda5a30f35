"""``coop sweep``: the subcommand's options and what it prints.

  coop sweep --study FILE [--scheduler ADDRESS | --workers N] [--out DIR]

Exits 0 when at least one sample ran, 1 when none did, 2 on bad input
(a StudyError or ScenarioError, raised before anything is written), 130 on
Ctrl-C (the rows so far stay in the journal and the table; a rerun resumes).
"""

from pathlib import Path

from coopmanip.diagrams.analysis.sweep.runner import run_study
from coopmanip.diagrams.analysis.sweep.study import load_study
from coopmanip.diagrams.cli.arguments import positive_int
from coopmanip.diagrams.config.errors import EXIT_INTERRUPTED


def _cmd_sweep(args):
    study = load_study(args.study)
    out = args.out or Path("out") / "sweeps" / study.name
    try:
        summary = run_study(study, out, scheduler=args.scheduler, workers=args.workers)
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    print(f"wrote {out}/results.csv: {summary['samples']} samples, {summary['ok']} ran, "
          f"{summary['failed']} failed, success rate {summary['success_rate']:.0%}")
    return 0 if summary["ok"] > 0 else 1


def register(subparsers):
    """Adds the ``sweep`` subcommand to the CLI's subparsers; returns its parser."""
    parser = subparsers.add_parser(
        "sweep", help="run a Monte Carlo or grid study on Dask",
        description="Runs a study (a base scenario and distributions over its fields) on Dask; "
                    "writes results.csv and figures. A rerun into the same --out resumes. "
                    "Exits 0 when at least one sample ran, 1 when none did, 2 on bad input.",
    )
    parser.add_argument("--study", metavar="FILE", type=Path, required=True, help="the study YAML file")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="a running Dask scheduler, e.g. tcp://host:8786 (default: a local cluster)")
    where.add_argument("--workers", metavar="N", type=positive_int,
                       help="worker processes of the local cluster (default: one per core)")
    parser.add_argument("--out", metavar="DIR", type=Path, help="output folder (default out/sweeps/NAME)")
    parser.set_defaults(run=_cmd_sweep)
    return parser
