"""Throughput of Choi's stability analysis: the analytic and the Drake check."""

import statistics
import time

from coopmanip.diagrams import stability
from coopmanip.diagrams.choi import MakeLinearizationDiagram
from coopmanip.diagrams.errors import ScenarioError


def stability_throughput(scenario, *, grid=(10, 10), linearizations=3):
    """Throughput of Choi's stability analysis (``diagrams.stability``) on
    the closed chain of ``scenario``.

    - Analytic check (``Analyzer.analytic``: gains, decoupling residuals,
      reduced eigenvalues, Lyapunov condition) over the default grid of
      object poses of ``coop stability --grid``: configurations per second
      (unreachable poses, refused at once, are counted as configurations).
    - Drake check at ``linearizations`` poses along the desired path: the
      linearization diagram is built and ``drake_eigenvalues`` run (which
      calls ``Linearize`` and, as a check of its gradient, central differences
      of the same update): milliseconds per configuration, and the
      ``Linearize`` call alone.
    """
    analyzer = stability.Analyzer(scenario)
    _, _, poses = stability.grid_poses(scenario, shape=grid)
    analyzer.analytic(poses[0], True)  # first-call costs outside the timing
    reachable = 0
    start = time.perf_counter()
    for pose in poses:
        try:
            analyzer.analytic(pose, True)
            reachable += 1
        except ScenarioError:
            pass
    analytic_s = time.perf_counter() - start

    path = stability.trajectory_poses(scenario, samples=linearizations)
    walls, linearize = [], []
    for pose in path:
        start = time.perf_counter()
        lin = MakeLinearizationDiagram(scenario, pose, closed=True, chain_model=analyzer.chain)
        d = stability.drake_eigenvalues(lin, analyzer.analytic(pose, True)["eigenvalues_analytic"])
        walls.append(time.perf_counter() - start)
        linearize.append(d["linearize_s"])
    return {
        "analytic_configurations": len(poses),
        "analytic_reachable": reachable,
        "analytic_s": analytic_s,
        "analytic_configurations_per_s": len(poses) / analytic_s,
        "linearize_configurations": len(path),
        "linearize_ms_per_configuration": 1e3 * statistics.median(walls),
        "linearize_call_ms": 1e3 * statistics.median(linearize),
    }

