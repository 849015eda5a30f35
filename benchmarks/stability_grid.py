"""Time of Choi's stability analysis over a 10 x 10 grid of object poses.

  python -m benchmarks.stability_grid [--scenario NAME] [--repeat R] [--drake]

Prints the wall time of ``diagrams.stability.analyze(..., at="grid")`` for
100 poses (analytic: residuals, reduced eigenvalues, Lyapunov condition),
the best of R repeats, and with ``--drake`` also the time with Drake's
Linearize (plus its finite-difference check) at every pose. Not a test: the
numbers depend on the machine and its load.
"""

import argparse
import time

from coopmanip.diagrams.scenario import load_scenario
from coopmanip.diagrams.stability import analyze


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="choi_closed")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--drake", action="store_true", help="also time Linearize at every pose")
    args = parser.parse_args(argv)
    scenario = load_scenario(name=args.scenario)
    times = []
    for _ in range(args.repeat):
        start = time.perf_counter()
        report = analyze(scenario, at="grid", grid=(10, 10), drake=False)
        times.append(time.perf_counter() - start)
    s = report["summary"]
    for chain, entry in s.items():
        print(f"{chain}: {entry['reachable']}/{entry['poses']} reachable, verdicts {entry.get('verdicts')}, "
              f"certified {entry.get('certified')}")
    print(f"100-pose grid, analytic: best {min(times):.3f} s of {args.repeat} "
          f"({1e3 * min(times) / 100:.2f} ms per pose and chain)")
    if args.drake:
        start = time.perf_counter()
        report = analyze(scenario, at="grid", grid=(10, 10), drake=True)
        elapsed = time.perf_counter() - start
        entry = next(iter(report["summary"].values()))
        print(f"100-pose grid with Drake Linearize: {elapsed:.2f} s; max relative error of the slow modes "
              f"{entry.get('max_drake_relative_error'):.2e}")


if __name__ == "__main__":
    main()
