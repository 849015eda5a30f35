"""Command-line argument types and the scenario options every subcommand
shares (``--scenario``, ``--scenario-file``, ``--scenario-text``, ``--out``)."""

import argparse
import math
from pathlib import Path

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.scenario import DEFAULT_SCENARIO, named_scenarios
from coopmanip.diagrams.run.scenarios import load_scenario


def positive_int(text):
    """A whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1: {value}")
    return value


def positive_float(text):
    """A finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0 or not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, not {text}")
    return value


def add_scenario_options(parser, *, out_default="out/<scenario name>", duration=False):
    """Adds the scenario options to ``parser`` (and ``--duration`` if asked)."""
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--scenario", metavar="NAME",
                        help=f"a named scenario ({', '.join(named_scenarios())}; default: {DEFAULT_SCENARIO})")
    source.add_argument("--scenario-file", metavar="FILE", type=Path, help="a scenario YAML file")
    parser.add_argument("--scenario-text", metavar="YAML", action="append",
                        help="YAML applied on top, e.g. '{object: {mass: 0.1}}'; repeated, "
                             "each on top of the ones before")
    parser.add_argument("--out", metavar="DIR", type=Path,
                        help=f"output folder (default: {out_default}; an existing one is replaced)")
    if duration:
        parser.add_argument("--duration", type=positive_float, metavar="S",
                            help="simulated time in s (default: the scenario's duration)")


def scenario_from_args(args):
    """The scenario the options of ``add_scenario_options`` name, validated."""
    scenario = load_scenario(name=args.scenario, filename=args.scenario_file, text=args.scenario_text)
    duration = getattr(args, "duration", None)
    if duration is not None:
        if not (math.isfinite(duration) and duration > 0):
            raise ScenarioError("duration", duration, "must be a finite number > 0")
        scenario.duration = duration
    return scenario
