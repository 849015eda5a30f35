"""coop: simulate and analyse cooperative manipulation in Drake.

  coop simulate [--scenario NAME | --scenario-file F] [--scenario-text YAML]
                [--duration S] [--out DIR] [--meshcat]
  coop compare [scenario options] [--variants sensorless adaptive]
  coop sweep --study FILE [--scheduler ADDRESS | --workers N] [--out DIR]
  coop stability [scenario options] [--pose X Z THETA | --trajectory [N] | --grid NX NZ]
  coop bench [--out FILE] [--duration S] [--repeats N] [--quick]

Bad input prints one line and exits with code 2; no output folder is made.
A run stopped by the divergence guard exits with code 1, one stopped by
Ctrl-C with 130; both leave their log so far, marked incomplete.
"""

import argparse
import math
import sys
from pathlib import Path

from coopmanip.diagrams.bench import register as register_bench
from coopmanip.diagrams.guard import DivergenceError
from coopmanip.diagrams.scenario import DEFAULT_SCENARIO, ScenarioError, load_scenario, named_scenarios
from coopmanip.diagrams.stability import register as register_stability
from coopmanip.diagrams.sweep import register as register_sweep

EXIT_BAD_INPUT = 2
# A run the divergence guard (or the simulator) stopped; its log so far is
# written, marked incomplete.
EXIT_RUN_FAILED = 1
# Ctrl-C (SIGINT), as shells report it.
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        print(f"coop: error: {message}", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def _add_scenario_options(parser):
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--scenario", metavar="NAME",
                        help=f"a named scenario ({', '.join(named_scenarios())}; default {DEFAULT_SCENARIO})")
    source.add_argument("--scenario-file", metavar="FILE", type=Path, help="a scenario YAML file")
    parser.add_argument("--scenario-text", metavar="YAML",
                        help="YAML applied on top, e.g. '{object: {mass: 0.1}}'")
    parser.add_argument("--out", metavar="DIR", type=Path, help="output folder")


def _scenario_from(args):
    scenario = load_scenario(name=args.scenario, filename=args.scenario_file, text=args.scenario_text)
    if getattr(args, "duration", None) is not None:
        if not (math.isfinite(args.duration) and args.duration > 0):
            raise ScenarioError("duration", args.duration, "must be a finite number > 0")
        scenario.duration = args.duration
    return scenario


def _cmd_simulate(args):
    from coopmanip.diagrams.simulate import preflight, simulate

    scenario = _scenario_from(args)
    preflight(scenario)
    out = args.out or Path("out") / scenario.name
    meshcat = None
    if args.meshcat:
        from coopmanip.diagrams.viewer import StartMeshcat

        meshcat = StartMeshcat()
        print(f"live view: {meshcat.web_url()}", flush=True)
    print(f"simulating '{scenario.name}' ({scenario.controller.type}) for {scenario.duration:g} s", flush=True)
    summary = simulate(scenario, out_dir=out, meshcat=meshcat)
    violation = summary.get("max_grasp_violation_m")  # None with the grasp open (Choi's "open")
    grasp = "grasp open" if violation is None else f"max grasp violation {violation * 1e6:.1f} um"
    print(f"wrote {out}/  (real-time factor {summary['real_time_factor']:.2f}, {grasp})")
    if args.meshcat:
        input("press Enter to stop the live view ")
    return 0


def _cmd_compare(args):
    from coopmanip.diagrams.compare import compare, format_table
    from coopmanip.diagrams.scenario import KAWASAKI_VARIANTS
    from coopmanip.diagrams.simulate import preflight

    for variant in args.variants:
        if variant not in KAWASAKI_VARIANTS:
            raise ScenarioError("--variants", variant, f"must be among {KAWASAKI_VARIANTS}")
    scenario = _scenario_from(args)
    preflight(scenario)
    out = args.out or Path("out") / f"{scenario.name}.compare"
    rows = compare(scenario, variants=args.variants, out_dir=out)
    print(format_table(rows))
    print(f"wrote {out}/")
    return 0


def make_parser():
    parser = _Parser(prog="coop", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    simulate = commands.add_parser("simulate", help="run a scenario and write its results")
    _add_scenario_options(simulate)
    simulate.add_argument("--duration", type=float, metavar="S", help="simulated time (s)")
    simulate.add_argument("--meshcat", action="store_true", help="serve a live view on localhost")
    simulate.set_defaults(run=_cmd_simulate)
    compare = commands.add_parser("compare", help="run Kawasaki variants side by side (default: "
                                  "sensorless against adaptive) and write a figure and a table")
    _add_scenario_options(compare)
    compare.add_argument("--duration", type=float, metavar="S", help="simulated time (s)")
    compare.add_argument("--variants", nargs="+", default=["sensorless", "adaptive"], metavar="VARIANT")
    compare.set_defaults(run=_cmd_compare)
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
    except DivergenceError as e:
        print(f"coop: error: {e}", file=sys.stderr)
        if getattr(e, "out_dir", None) is not None:
            print(f"coop: the log up to then is in {e.out_dir}/, marked incomplete", file=sys.stderr)
        return EXIT_RUN_FAILED
    except KeyboardInterrupt as e:
        out = getattr(e, "out_dir", None)
        where = f"; the log up to then is in {out}/, marked incomplete" if out is not None else ""
        print(f"coop: interrupted{where}", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
