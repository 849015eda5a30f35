"""Two fresh runs side by side, one started late: does a second cost more at a late time, or after a long history?

  python -m benchmarks.start_time_pair [--duration 60] [--start-times 0,30] [--chunks 12]

(from the checkout's root). One kawasaki_experiment diagram per start time
(``--duration`` sets the logging rule and the circle's revolutions), built
one after the other, each context's time set to its start before
``Initialize``; then they advance 0.25 s chunks in turn (the order reversed
every chunk), each drained as the run loop drains it, for ``--chunks``
chunks. Prints each run's CPU seconds and its ratio to the first. A run
started at 30 s has a late clock (event times, the reference's phase) but no
history: with the start times equal it measures the pairing's own offset
between two diagrams built one after the other.
"""

import argparse
import os
import tempfile
import time

import numpy as np

from coopmanip.diagrams.results.log_store import LogSpool
from coopmanip.diagrams.run.build import MakeCooperativeDiagram, logging_period
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import CHUNK_S, make_simulator


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--start-times", default="0,30")
    parser.add_argument("--chunks", type=int, default=12)
    args = parser.parse_args(argv)
    starts = [float(x) for x in args.start_times.split(",")]
    runs = []
    with tempfile.TemporaryDirectory(dir="out") as folder:
        for t0 in starts:
            scenario = load_scenario(name="kawasaki_experiment", text="{visualization: {record: false}}")
            scenario.duration = args.duration
            scenario.trajectory.revolutions = int(np.ceil(args.duration / scenario.trajectory.period))
            built = MakeCooperativeDiagram(scenario)
            simulator, _ = make_simulator(scenario, built)
            simulator.get_mutable_context().SetTime(t0)
            spool = LogSpool(built.loggers, folder=folder)
            simulator.Initialize()
            runs.append({"t0": t0, "t": t0, "simulator": simulator, "spool": spool, "cpu": []})
        for k in range(args.chunks):
            for run in runs if k % 2 == 0 else runs[::-1]:
                cpu = time.process_time()
                run["t"] += CHUNK_S
                run["simulator"].AdvanceTo(run["t"])
                run["spool"].drain(run["simulator"].get_mutable_context())
                run["cpu"].append(time.process_time() - cpu)
        for run in runs:
            run["spool"].close()
    first = np.array(runs[0]["cpu"])
    print(f"log every {1e3 * logging_period(scenario):g} ms, {args.chunks} chunks each, load {os.getloadavg()[0]:.1f}")
    for i, run in enumerate(runs):
        cpu = np.array(run["cpu"])
        print(f"  run {i} from t = {run['t0']:g} s: CPU {cpu.sum():.2f} s, over run 0: {cpu.sum() / first.sum():.4f} "
              f"(median per chunk {np.median(cpu / first):.4f})")


if __name__ == "__main__":
    main()
