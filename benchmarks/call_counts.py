"""Python calls a chunk, early against late in one run: does the work per simulated second change?

  python -m benchmarks.call_counts [--duration 60] [--early 1] [--late 20]

(from the checkout's root). One kawasaki_experiment run (``--duration`` sets
the logging rule; every tick logged up to 60 s) advanced in the run loop's
0.25 s chunks and drained after each; the chunk starting at ``--early`` and
the one starting at ``--late`` run under a ``sys.setprofile`` hook counting
every Python and C function call by name. Call counts do not depend on the
machine's load: equal counts mean the Python work of a late chunk is that of
an early one (a growth would then be per call, or inside Drake's C++).
Prints the totals and the functions whose counts differ.
"""

import argparse
import collections
import sys
import tempfile
import time

import numpy as np

from coopmanip.diagrams.results.log_store import LogSpool
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import CHUNK_S, make_simulator


def counted_chunk(simulator, spool, t_end):
    """(Counter of calls, CPU s) of one chunk under the counting hook."""
    counts = collections.Counter()

    def hook(frame, event, arg):
        if event == "call":
            counts[f"{frame.f_code.co_filename.rsplit('/', 1)[-1]}:{frame.f_code.co_name}"] += 1
        elif event == "c_call":
            counts[f"C:{getattr(arg, '__qualname__', repr(arg))}"] += 1

    cpu = time.process_time()
    sys.setprofile(hook)
    try:
        simulator.AdvanceTo(t_end)
        spool.drain(simulator.get_mutable_context())
    finally:
        sys.setprofile(None)
    return counts, time.process_time() - cpu


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--early", type=float, default=1.0)
    parser.add_argument("--late", type=float, default=20.0)
    args = parser.parse_args(argv)
    scenario = load_scenario(name="kawasaki_experiment", text="{visualization: {record: false}}")
    scenario.duration = args.duration
    scenario.trajectory.revolutions = int(np.ceil(args.duration / scenario.trajectory.period))
    built = MakeCooperativeDiagram(scenario)
    simulator, _ = make_simulator(scenario, built)
    found = {}
    with tempfile.TemporaryDirectory(dir="out") as folder, LogSpool(built.loggers, folder=folder) as spool:
        simulator.Initialize()
        t = 0.0
        while t < args.late + CHUNK_S - 1e-9:
            t += CHUNK_S
            counted = next((name for name, start in (("early", args.early), ("late", args.late))
                            if abs(t - CHUNK_S - start) < 1e-9), None)
            if counted is not None:
                steps = simulator.get_num_steps_taken()
                found[counted] = counted_chunk(simulator, spool, t) + (simulator.get_num_steps_taken() - steps,)
            else:
                simulator.AdvanceTo(t)
                spool.drain(simulator.get_mutable_context())
    (early, early_cpu, early_steps), (late, late_cpu, late_steps) = found["early"], found["late"]
    print(f"chunk from {args.early:g} s: {sum(early.values())} calls, {early_steps} steps, {early_cpu:.2f} CPU s (hooked)")
    print(f"chunk from {args.late:g} s: {sum(late.values())} calls, {late_steps} steps, {late_cpu:.2f} CPU s (hooked)")
    differ = sorted(set(early) | set(late), key=lambda k: -abs(late[k] - early[k]))
    for name in differ[:15]:
        if late[name] != early[name]:
            print(f"  {name}: {early[name]} -> {late[name]}")


if __name__ == "__main__":
    main()
