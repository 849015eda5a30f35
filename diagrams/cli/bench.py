"""``coop bench``: the subcommand's options (what it measures: diagrams/analysis/bench/suite.py)."""

import argparse
import json
import sys
from pathlib import Path

from coopmanip.diagrams.analysis.bench import suite
from coopmanip.diagrams.analysis.bench.report import format_report
from coopmanip.diagrams.analysis.bench.run_length import DEFAULT_DURATIONS, check_durations
from coopmanip.diagrams.analysis.bench.suite import DEFAULT_OUT, BenchOptions, run_bench
from coopmanip.diagrams.cli.arguments import positive_float, positive_int
from coopmanip.diagrams.config.errors import EXIT_BAD_INPUT


def register(subparsers):
    """Adds the ``bench`` subcommand to the CLI's subparsers."""
    parser = subparsers.add_parser(
        "bench", help="time the reference runs side by side and profile a control tick",
        description=suite.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--out", metavar="FILE", type=Path, default=DEFAULT_OUT,
                        help=f"where to write the JSON results (default {DEFAULT_OUT})")
    parser.add_argument("--duration", metavar="S", type=positive_float,
                        help="simulated seconds of each main run (default: the scenario's 15 s)")
    parser.add_argument("--repeats", metavar="N", type=positive_int, default=3,
                        help="timed runs per case, the median is reported (default 3)")
    parser.add_argument("--scaling-duration", metavar="S", type=positive_float, default=2.0,
                        help="simulated seconds of each scaling run (default 2)")
    parser.add_argument("--study-samples", metavar="N", type=positive_int, default=4,
                        help="samples of the study throughput (default 4)")
    parser.add_argument("--study-duration", metavar="S", type=positive_float, default=3.0,
                        help="simulated seconds of each study sample (default 3)")
    parser.add_argument("--spatial-duration", metavar="S", type=positive_float, default=2.0,
                        help="simulated seconds of each timed spatial run (default 2)")
    parser.add_argument("--spatial-run-duration", metavar="S", type=positive_float,
                        help="simulated seconds of the whole spatial_kawasaki run (default: its 12 s)")
    parser.add_argument("--long-run-durations", metavar="S", type=positive_float, nargs=2,
                        default=list(DEFAULT_DURATIONS),
                        help="simulated seconds of the long-run case's short and long run, whole numbers of "
                             "0.25 s chunks, the long at least twice the short (default 15 120)")
    parser.add_argument("--quick", action="store_true",
                        help="a fast look: 2 s main runs, 1 s scaling runs, one run each, no long-run case")
    parser.set_defaults(run=_cmd_bench)
    return parser


def _cmd_bench(args):
    options = BenchOptions(duration=args.duration, repeats=args.repeats,
                           scaling_duration=args.scaling_duration, scaling_repeats=args.repeats,
                           study_samples=args.study_samples, study_duration=args.study_duration,
                           spatial_duration=args.spatial_duration, spatial_run_duration=args.spatial_run_duration,
                           long_run_durations=tuple(args.long_run_durations), spool_dir=str(args.out.parent))
    try:
        check_durations(*args.long_run_durations)
    except ValueError as e:
        short_s, long_s = args.long_run_durations
        print(f"coop: error: --long-run-durations {short_s:g} {long_s:g}: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.quick:
        options = BenchOptions(duration=args.duration or 2.0, repeats=1, scaling_duration=1.0,
                               scaling_repeats=1, profile_duration=0.25, study_samples=2, study_duration=0.5,
                               spatial_duration=0.5, spatial_run_duration=1.0, long_run_durations=None)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    result = run_bench(options)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(format_report(result))
    print(f"\nwrote {args.out}")
    return 0
