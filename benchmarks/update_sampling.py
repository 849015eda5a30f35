"""What sampling the Kawasaki controllers' state updates with the actuation would save.

  python -m benchmarks.update_sampling [--duration S] [--repeats N]

(from the checkout's root). An experiment, not a change: the library's
default is untouched.

How a tick runs today. The SAP plant advances by an *unrestricted* update
(its sampled outputs are abstract state), and Drake handles unrestricted
updates before discrete ones. At a tick t_n:

1. the plant steps x_n -> x_{n+1}, reading tau(t_n, x_n, c_n) (c: the
   controllers' own state: sigma^, eta, the force filter);
2. the controllers' and the object reference model's *discrete* updates then
   run at (t_n, x_{n+1}, c_n): the plant state already stepped, time not yet;
3. the loggers publish at (t_{n+1}, x_{n+1}, c_{n+1}), which is also what step
   1 of the next tick reads.

So every term of K 13-29 is evaluated twice a tick, at two different
contexts: the cost of this ordering is about half the controllers' time.
What it buys: c_{n+1} already uses the plant sample x_{n+1} (and the wrist
reading of that step), so the torque at t_{n+1} sees integrators and
estimates that are up to date.

The alternative measured here declares those updates as unrestricted
updates too, so that they run with the plant's, at (t_n, x_n, c_n): the
explicit Euler step on the same sample as the torque, one evaluation a
tick, but the estimates, the force integral and the force filter then lag
the plant by one more tick. That changes the discrete-time law (not its
equations), so it is the lead's decision; this prints its cost and how far
its trajectories are from the default's.
"""

import argparse
import contextlib
import statistics
import time

import numpy as np
from pydrake.systems.framework import LeafSystem

from coopmanip.diagrams.analysis.bench import bench_scenario
from coopmanip.diagrams.run.simulate import run
from coopmanip.systems.kawasaki.arm_controller import AdaptiveArmController
from coopmanip.systems.kawasaki.object_reference_model import ObjectReferenceModel

STATEFUL = (AdaptiveArmController, ObjectReferenceModel)


def _declare_as_unrestricted(self, period_sec, offset_sec, update):
    """DeclarePeriodicDiscreteUpdateEvent's signature, declaring an
    unrestricted update that writes the same discrete state."""

    def unrestricted(context, state):
        update(context, state.get_mutable_discrete_state())

    return LeafSystem.DeclarePeriodicUnrestrictedUpdateEvent(self, period_sec, offset_sec, unrestricted)


@contextlib.contextmanager
def same_sample_updates():
    """While active, the Kawasaki systems built declare their state updates
    as unrestricted updates (sampled with the plant's step)."""
    for cls in STATEFUL:
        cls.DeclarePeriodicDiscreteUpdateEvent = _declare_as_unrestricted
    try:
        yield
    finally:
        for cls in STATEFUL:
            del cls.DeclarePeriodicDiscreteUpdateEvent


def simulate(duration, same_sample):
    scenario = bench_scenario("{type: kawasaki, kawasaki: {variant: adaptive}}", duration=duration)
    with same_sample_updates() if same_sample else contextlib.nullcontext():
        cpu = time.process_time()
        log, summary, _ = run(scenario)
        cpu = time.process_time() - cpu
    return log, summary, cpu


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=15.0, help="simulated seconds (default 15)")
    parser.add_argument("--repeats", type=int, default=2, help="runs of each, interleaved (default 2)")
    args = parser.parse_args()
    walls = {False: [], True: []}
    cpus = {False: [], True: []}
    results = {}
    for _ in range(args.repeats):
        for same_sample in (False, True):
            log, summary, cpu = simulate(args.duration, same_sample)
            walls[same_sample].append(summary["wall_time_s"])
            cpus[same_sample].append(cpu)
            results[same_sample] = (log, summary)
    ticks = args.duration / 5e-4
    for same_sample, name in ((False, "default (updates after the plant step)"),
                              (True, "same sample as the actuation")):
        wall = statistics.median(walls[same_sample])
        _, summary = results[same_sample]
        errors = summary.get("object_position_error_rms_per_cycle_m", [])
        print(f"{name:40s} wall {wall:6.2f} s ({1e6 * wall / ticks:5.0f} us/tick, real-time factor "
              f"{args.duration / wall:4.2f}), CPU {statistics.median(cpus[same_sample]):6.2f} s; "
              f"object error rms per revolution (mm): {[round(1e3 * e, 3) for e in errors]}; "
              f"max grasp violation {1e6 * summary['max_grasp_violation_m']:.1f} um")
    a, b = results[False][0], results[True][0]
    print("largest |signal| (default, same sample), and the largest difference between the two runs:")
    for key in ("object.state_estimated", "arm_a.actuation", "arm_a.wrench_measured", "arm_b.wrench_measured",
                "arm_a.controller.parameter_estimate", "object.reference_model.parameter_estimate"):
        print(f"  {key:45s} {np.abs(a[key]).max():9.4g} {np.abs(b[key]).max():9.4g} "
              f"{np.abs(a[key] - b[key]).max():9.3g}")


if __name__ == "__main__":
    main()
