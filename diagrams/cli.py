"""coop: simulate and analyse cooperative manipulation in Drake.

  coop simulate [--scenario NAME | --scenario-file F] [--scenario-text YAML]
                [--duration S] [--out DIR] [--meshcat]
  coop compare [scenario options] [--variants sensorless adaptive]

Bad input prints one line and exits with code 2; no output folder is made.
"""

import argparse
import sys
from pathlib import Path

from diagrams.scenario import DEFAULT_SCENARIO, ScenarioError, load_scenario, named_scenarios

EXIT_BAD_INPUT = 2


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
        if not args.duration > 0:
            raise ScenarioError("duration", args.duration, "must be a finite number > 0")
        scenario.duration = args.duration
    return scenario


def _cmd_simulate(args):
    from diagrams.simulate import preflight, simulate

    scenario = _scenario_from(args)
    preflight(scenario)
    out = args.out or Path("out") / scenario.name
    meshcat = None
    if args.meshcat:
        from diagrams.viewer import StartMeshcat

        meshcat = StartMeshcat()
        print(f"live view: {meshcat.web_url()}", flush=True)
    print(f"simulating '{scenario.name}' ({scenario.controller.type}) for {scenario.duration:g} s", flush=True)
    summary = simulate(scenario, out_dir=out, meshcat=meshcat)
    print(f"wrote {out}/  (real-time factor {summary['real_time_factor']:.2f}, "
          f"max grasp violation {summary['max_grasp_violation_m'] * 1e6:.1f} um)")
    if args.meshcat:
        input("press Enter to stop the live view ")
    return 0


def _cmd_compare(args):
    from diagrams.compare import compare, format_table
    from diagrams.scenario import KAWASAKI_VARIANTS
    from diagrams.simulate import preflight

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
    return parser


def main(argv=None):
    args = make_parser().parse_args(argv)
    try:
        return args.run(args)
    except ScenarioError as e:
        print(f"coop: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
