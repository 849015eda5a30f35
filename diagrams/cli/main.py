"""coop: simulate and analyse cooperative manipulation in Drake.

  coop simulate [--scenario NAME | --scenario-file F] [--scenario-text YAML]
                [--duration S] [--out DIR] [--meshcat] [--no-figures]
  coop compare [scenario options] [--variants sensorless adaptive]
  coop sweep --study FILE [--scheduler ADDRESS | --workers N] [--out DIR]
  coop stability [scenario options] [--pose X Z THETA | --trajectory [N] | --grid NX NZ]
                 [--extent DX DZ] [--drake | --no-drake] [--finite-difference]
  coop bench [--out FILE] [--duration S] [--repeats N] [--scaling-duration S]
             [--study-samples N] [--study-duration S]
             [--spatial-duration S] [--spatial-run-duration S]
             [--long-run-durations SHORT LONG] [--quick]

Exit codes: 0 done; 2 bad input (one line, nothing written); 1 a run stopped
by the divergence guard or a failing simulation; 3 a programming error inside
a run (its traceback is printed); 130 Ctrl-C. A stopped run leaves its log so
far, marked incomplete.
"""

import argparse
import sys
import traceback
from pathlib import Path

from coopmanip.diagrams.analysis.compare import DEFAULT_VARIANTS, compare, format_table
from coopmanip.diagrams.cli.arguments import add_scenario_options, scenario_from_args
from coopmanip.diagrams.cli.bench import register as register_bench
from coopmanip.diagrams.cli.stability import register as register_stability
from coopmanip.diagrams.cli.sweep import register as register_sweep
from coopmanip.diagrams.config.errors import (
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    EXIT_PROGRAMMING_ERROR,
    RunCrashed,
    RunInterrupted,
    RunStopped,
    ScenarioError,
)
from coopmanip.diagrams.run.simulate import simulate
from coopmanip.diagrams.station.viewer import StartMeshcat


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        print(f"coop: error: {message}", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def _replacing(out):
    return " (replacing the earlier result there)" if out.exists() else ""


def _cmd_simulate(args):
    scenario = scenario_from_args(args)
    out = args.out or Path("out") / scenario.name
    meshcat = None
    if args.meshcat:
        meshcat = StartMeshcat(announce=True)
    announcement = (f"simulating '{scenario.name}' ({scenario.controller.type}) for {scenario.duration:g} s "
                    f"into {out}/{_replacing(out)}")
    summary = simulate(scenario, out_dir=out, meshcat=meshcat, figures=not args.no_figures,
                       on_built=lambda _: print(announcement, flush=True))
    violation = summary.get("max_grasp_violation_m")  # None with the grasp open (Choi's "open")
    grasp = "grasp open" if violation is None else f"max grasp violation {violation * 1e6:.1f} um"
    print(f"wrote {out}/  (real-time factor {summary['real_time_factor']:.2f}, {grasp})")
    if args.meshcat:
        input("press Enter to stop the live view ")
    return 0


def _cmd_compare(args):
    scenario = scenario_from_args(args)
    out = args.out or Path("out") / f"{scenario.name}.compare"
    rows = compare(scenario, variants=args.variants, out_dir=out)
    print(format_table(rows))
    print(f"wrote {out}/{_replacing(out)}")
    return 0


def make_parser():
    parser = _Parser(prog="coop", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    simulate_parser = commands.add_parser("simulate", help="run a scenario and write its results")
    add_scenario_options(simulate_parser, duration=True)
    simulate_parser.add_argument("--meshcat", action="store_true", help="serve a live view on localhost")
    simulate_parser.add_argument("--no-figures", action="store_true",
                                 help="write the log, the summary and the scenario but no figures (about 2 s less)")
    simulate_parser.set_defaults(run=_cmd_simulate)
    compare_parser = commands.add_parser(
        "compare", help="run Kawasaki variants side by side (default: sensorless against adaptive) "
        "and write a figure and a table")
    add_scenario_options(compare_parser, out_default="out/<scenario name>.compare", duration=True)
    compare_parser.add_argument("--variants", nargs="+", default=list(DEFAULT_VARIANTS), metavar="VARIANT",
                                help=f"Kawasaki variants (default: {' '.join(DEFAULT_VARIANTS)})")
    compare_parser.set_defaults(run=_cmd_compare)
    register_sweep(commands)
    register_stability(commands)
    register_bench(commands)
    return parser


def main(argv=None):
    args = make_parser().parse_args(argv)
    try:
        return args.run(args)
    except ScenarioError as e:
        print(f"coop: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RunInterrupted as e:
        where = f"; the log up to then is in {e.out_dir}/, marked incomplete" if e.out_dir is not None else ""
        print(f"coop: interrupted at t = {e.time:.4f} s{where}", file=sys.stderr)
        return e.exit_code
    except RunStopped as e:
        print(f"coop: error: {e}", file=sys.stderr)
        if isinstance(e, RunCrashed) and e.__cause__ is not None:
            print("".join(traceback.format_exception(e.__cause__)), file=sys.stderr, end="")
        if e.out_dir is not None:
            print(f"coop: the log up to then is in {e.out_dir}/, marked incomplete", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print("coop: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as e:  # noqa: BLE001 - anything else is a bug, not bad input nor physics
        traceback.print_exception(e, file=sys.stderr)
        print(f"coop: error: a programming error ({type(e).__name__}: {e}); please report it", file=sys.stderr)
        return EXIT_PROGRAMMING_ERROR


if __name__ == "__main__":
    sys.exit(main())
