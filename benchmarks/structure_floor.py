"""How much of the Kawasaki tick is numerics, and how much the diagram's structure.

  python -m benchmarks.structure_floor [--duration S] [--repeats N]

(from the checkout's root). An experiment, not a test: the simulations it
runs with frozen numerics are physically meaningless; only their cost is.

The Kawasaki pipeline's Python work is of two kinds:

- numerics: the pure functions the systems wrap (Y_q and the adaptive law,
  K 23's reference, the object reference model, the distributor, the desired
  motion, the wrist wrench's rotation);
- structure: Drake calling each system's callbacks (28 a tick: two
  evaluations of every term, see ``benchmarks.update_sampling``), the port
  evaluations and state reads inside them, the cache values, the loggers.

This times the plant alone, the pipeline as is, the pipeline with Y_q
replaced by its first value, and the pipeline with every one of those pure
functions replaced by its first result (per system instance): what remains
is the cost of the structure alone, the floor that no faster numerics can go
below.
"""

import argparse
import contextlib
import statistics
import time

from pydrake.systems.analysis import Simulator

import coopmanip.systems.common.desired_trajectory as trajectory
import coopmanip.systems.hardware.wrist_sensor as sensor
import coopmanip.systems.kawasaki.arm_controller as arm
import coopmanip.systems.kawasaki.force_distributor as distributor
import coopmanip.systems.kawasaki.object_reference_model as reference
from coopmanip.diagrams.analysis.bench import bench_scenario
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.systems.arms.arm_regressor import ArmRegressor

# (owner, attribute) of every pure function the Kawasaki systems call per tick.
NUMERICS = {
    "Y_q": (ArmRegressor, "joint_regressor"),
    "adaptive law": (arm, "adaptive_law_terms"),
    "arm reference (K 23)": (arm, "arm_reference_terms"),
    "object reference (K 13-16)": (reference, "object_reference_terms"),
    "distribution (K 17-18)": (distributor.ObjectFrameDistribution, "__call__"),
    "desired motion": (trajectory.CircleReference, "__call__"),
    "wrist wrench rotation": (sensor, "planar_wrench"),
}


def _first_result(function, methodlike):
    """``function`` that computes once per first argument (a system's own
    object for methods) and then returns that first result."""
    results = {}

    def frozen(*args, **kwargs):
        key = id(args[0]) if methodlike and args else None
        if key not in results:
            results[key] = function(*args, **kwargs)
        return results[key]

    return frozen


@contextlib.contextmanager
def frozen(names):
    saved = {name: getattr(*NUMERICS[name]) for name in names}
    try:
        for name in names:
            owner, attribute = NUMERICS[name]
            setattr(owner, attribute, _first_result(saved[name], methodlike=isinstance(owner, type)))
        yield
    finally:
        for name in names:
            setattr(*NUMERICS[name], saved[name])


def cpu_us_per_tick(controller, duration):
    scenario = bench_scenario(controller, duration=duration)
    simulator = Simulator(MakeCooperativeDiagram(scenario).diagram)
    simulator.Initialize()
    start = time.process_time()
    simulator.AdvanceTo(duration)
    return 1e6 * (time.process_time() - start) / (duration / scenario.controller.control_period)


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds a run (default 2)")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each, interleaved (default 3)")
    args = parser.parse_args()
    kawasaki = "{type: kawasaki, kawasaki: {variant: adaptive}}"
    cases = [
        ("plant alone", "{type: none}", []),
        ("Kawasaki adaptive", kawasaki, []),
        ("  with Y_q frozen", kawasaki, ["Y_q"]),
        ("  with every pure function frozen", kawasaki, list(NUMERICS)),
    ]
    times = {name: [] for name, _, _ in cases}
    for _ in range(args.repeats):
        for name, controller, names in cases:
            with frozen(names):
                times[name].append(cpu_us_per_tick(controller, args.duration))
    plant = statistics.median(times["plant alone"])
    for name, _, _ in cases:
        us = statistics.median(times[name])
        print(f"{name:36s} {us:6.0f} us/tick (CPU, median of {args.repeats})  {us / plant:4.2f} x plant alone")


if __name__ == "__main__":
    main()
