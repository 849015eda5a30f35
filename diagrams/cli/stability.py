"""``coop stability``: the subcommand's options (the report: diagrams/analysis/stability_report.py)."""

import argparse
from pathlib import Path

from coopmanip.diagrams.analysis import stability_report
from coopmanip.diagrams.analysis.stability import DEFAULT_EXTENT, DEFAULT_GRID, DEFAULT_SAMPLES, analyze
from coopmanip.diagrams.analysis.stability_report import DEFAULT_SCENARIO, table, write_report
from coopmanip.diagrams.cli.arguments import add_scenario_options, positive_int, scenario_from_args


def _cmd_stability(args):
    if args.scenario is None and args.scenario_file is None:
        args.scenario = DEFAULT_SCENARIO
    scenario = scenario_from_args(args)
    at = "grid" if args.grid else "trajectory" if args.trajectory else "pose"
    drake = False if args.no_drake else True if args.drake else None
    report = analyze(
        scenario, at=at, pose=args.pose, samples=args.trajectory or DEFAULT_SAMPLES,
        grid=tuple(args.grid) if args.grid else DEFAULT_GRID,
        extent=tuple(args.extent) if args.extent else DEFAULT_EXTENT, drake=drake,
        finite_difference=args.finite_difference,
    )
    out = args.out or Path("out") / f"{scenario.name}_stability"
    print(table(report))
    write_report(report, out, scenario=scenario)
    print(f"wrote {out}/stability.json and stability.png (and scenario.yaml, provenance.json)")
    return 0


def register(subparsers):
    """Adds ``coop stability``."""
    p = subparsers.add_parser(
        "stability", help="stability of Choi's scheme: decoupling, eigenvalues, Lyapunov condition",
        description=stability_report.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_scenario_options(p, out_default="out/<scenario name>_stability")  # default scenario: choi_closed
    where = p.add_mutually_exclusive_group()
    where.add_argument("--pose", type=float, nargs="+", metavar="V",
                       help="one object pose, X Z THETA (planar) or X Y Z ROLL PITCH YAW (spatial) "
                            "(default: the scenario's start)")
    where.add_argument("--trajectory", type=positive_int, nargs="?", const=DEFAULT_SAMPLES, metavar="N",
                       help=f"N poses along the desired path (default {DEFAULT_SAMPLES})")
    where.add_argument("--grid", type=positive_int, nargs=2, metavar=("NX", "NZ"),
                       help="a grid of object positions about the start")
    p.add_argument("--extent", type=float, nargs=2, metavar=("DX", "DZ"),
                   help=f"grid half-widths in m (default {DEFAULT_EXTENT[0]} {DEFAULT_EXTENT[1]})")
    drake = p.add_mutually_exclusive_group()
    drake.add_argument("--drake", action="store_true", help="linearize the Drake diagram on grids too")
    drake.add_argument("--no-drake", action="store_true", help="analytic only")
    p.add_argument("--finite-difference", action="store_true",
                   help="check every Drake Jacobian against central differences of the same update")
    p.set_defaults(run=_cmd_stability)
    return p
