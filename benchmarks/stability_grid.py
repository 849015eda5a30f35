"""Time of Choi's stability analysis over a grid of object poses.

  python -m benchmarks.stability_grid [--scenario NAME] [--grid NX NZ] [--repeat R] [--drake]
                                      [--finite-difference]

Prints, for the closed chain over the grid of ``coop stability --grid``:

- the analytic check (``Analyzer.analytic_batch``: gains, decoupling
  residuals, reduced eigenvalues, Lyapunov condition, all poses in one
  pass): configurations per second, best of R, by the wall clock and by the
  process's CPU time (which another job on the machine inflates less);
- with ``--drake``, the Drake check at every reachable pose on the one
  linearization diagram (settle to the fixed point, AutoDiffXd Jacobian,
  eigenvalues; with ``--finite-difference`` also the central differences):
  milliseconds per configuration, median and worst, wall and CPU, and the
  one-time cost of building the diagram and its AutoDiffXd copy.

Not a test: the numbers depend on the machine and its load (printed).
"""

import argparse
import os
import time

import numpy as np

from coopmanip.diagrams.analysis.stability import DEFAULT_GRID, Analyzer, grid_poses
from coopmanip.diagrams.run.scenarios import load_scenario


def _clocks():
    return time.perf_counter(), time.process_time()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="choi_closed")
    parser.add_argument("--grid", type=int, nargs=2, default=list(DEFAULT_GRID), metavar=("NX", "NZ"))
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--drake", action="store_true", help="also time the Drake check at every pose")
    parser.add_argument("--finite-difference", action="store_true",
                        help="with --drake: include the central-difference check of each Jacobian")
    args = parser.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    scenario = load_scenario(name=args.scenario)
    analyzer = Analyzer(scenario)
    _, _, poses = grid_poses(scenario, shape=tuple(args.grid))
    analyzer.analytic_batch(poses[:1], True)  # first-call costs outside the timing
    walls, cpus = [], []
    for _ in range(args.repeat):
        wall, cpu = _clocks()
        results = analyzer.analytic_batch(poses, True)
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    reachable = [r for r in results if r["reachable"]]
    verdicts = {v: sum(r["verdict"] == v for r in reachable) for v in sorted({r["verdict"] for r in reachable})}
    print(f"{len(poses)} poses, {len(reachable)} reachable, verdicts {verdicts}, "
          f"certified {sum(r['lyapunov']['certified'] for r in reachable)}")
    print(f"analytic: {len(poses) / min(walls):,.0f} configurations/s by the wall clock, "
          f"{len(poses) / min(cpus):,.0f} by CPU time (best of {args.repeat})")
    if not args.drake:
        return
    wall, _ = _clocks()
    analyzer.add_drake(dict(reachable[0]))  # builds the diagram and its AutoDiffXd copy, once
    print(f"linearization diagram and AutoDiffXd copy built (with a first configuration) in "
          f"{1e3 * (time.perf_counter() - wall):.0f} ms wall")
    walls, cpus, errors = [], [], []
    for r in reachable:
        wall, cpu = _clocks()
        analyzer.add_drake(r, finite_difference=args.finite_difference)
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
        errors.append(r["eigenvalues_drake"]["max_relative_error"])
    print(f"Drake check{' with finite differences' if args.finite_difference else ''}: "
          f"{1e3 * np.median(walls):.1f} ms per configuration by the wall clock (worst {1e3 * max(walls):.1f}), "
          f"{1e3 * np.median(cpus):.1f} ms by CPU time (worst {1e3 * max(cpus):.1f}), over {len(reachable)} poses; "
          f"max relative error of the slow modes {max(errors):.2e}")


if __name__ == "__main__":
    main()
