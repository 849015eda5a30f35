"""coop bench: the reference runs side by side, and where a control tick goes.

  coop bench [--out FILE] [--duration S] [--repeats N] [--scaling-duration S]
             [--long-run-durations SHORT LONG] [--quick]

One run of the command measures, on ``kawasaki_experiment`` (two arms, the
plant and the controllers at 0.5 ms):

1. ``plant``: the plant alone with zero torque, built as ``coop simulate``
   builds every run (the station with its wrist sensors, every station
   output logged at the control period): the floor every controller adds to;
2. ``kawasaki``: the full Kawasaki et al. pipeline, variant ``adaptive``;
3. ``choi``: Choi's decoupling controller on the closed chain;
4. ``idc``: Drake's C++ ``InverseDynamicsController`` holding the same
   plant (one per arm, on the arm's own model, logged like the others): what
   compiled control costs;

and, for information, ``bare_plant``: the station with its actuation inputs
fixed at zero and nothing logged (no Python runs at all), and
``kawasaki_log10``: (2) with every signal logged at every 10th tick
(``log_period: 0.005``) instead of every tick: the share of logging.

For each run: wall time (median of ``--repeats`` runs, the runs of all cases
interleaved so that a change of the machine's load hits them alike), the
real-time factor, the ratio to (1), and a per-tick breakdown of the CPU time
spent in every Python system of the diagram, measured by a profiling hook in
a separate, shorter run (so in "profiled" microseconds, inflated by the hook
roughly in proportion to the number of Python calls).

Then the scaling tables (plant alone and ``adaptive`` for 2, 3, 4 arms, and
at 1, 2, 4 kHz with the plant stepping at the control period), the
throughput of Choi's stability analysis (analytic check and Drake
``Linearize`` check), the spatial tables (two UR5s, and two 7-joint
Pandas on the redundant laws: the plant alone against each scheme,
``--spatial-duration`` each), the long-run case (``run_length.py``: a 120 s
run through the run loop with a fresh 15 s run beside its first and its
last 15 s: does a simulated
second cost the same late in a run?; not with ``--quick``), and the
targets, each a ratio measured in this run.

Writes everything to ``--out`` (default ``out/bench.json``) and prints the
tables. The numbers are the machine's and its load's: nothing here is a test.
"""

import dataclasses as dc
import os
import statistics
import sys
from pathlib import Path

from coopmanip.diagrams.analysis.bench.cases import (
    BENCH_SCENARIO,
    Case,
    bench_scenario,
    build_bare_plant,
    build_cooperative,
    build_inverse_dynamics_reference,
    time_cases,
)
from coopmanip.diagrams.analysis.bench.profile import function_profile, profile_case
from coopmanip.diagrams.analysis.bench.report import evaluate_targets, machine
from coopmanip.diagrams.analysis.bench.run_length import DEFAULT_DURATIONS, run_length
from coopmanip.diagrams.analysis.bench.spatial import (
    grasp_cases,
    panda_cases,
    regressor_cost,
    spatial_cases,
    whole_run,
)
from coopmanip.diagrams.analysis.bench.study_throughput import study_throughput
from coopmanip.diagrams.analysis.stability import stability_throughput

DEFAULT_OUT = Path("out") / "bench.json"


@dc.dataclass
class BenchOptions:
    # Simulated seconds of each timed run of the main table (None: the
    # scenario's own 15 s).
    duration: float = None
    # Timed runs per case; the median is reported.
    repeats: int = 3
    # Simulated seconds of each scaling run.
    scaling_duration: float = 2.0
    # Timed runs per scaling entry.
    scaling_repeats: int = 3
    # Simulated seconds of each profiled run.
    profile_duration: float = 0.5
    # Samples, and simulated seconds of each, of the study throughput.
    study_samples: int = 4
    study_duration: float = 3.0
    # Simulated seconds of each timed spatial run, and of the whole
    # spatial_kawasaki run timed through simulate() (None: its 12 s).
    spatial_duration: float = 2.0
    spatial_run_duration: float = None
    # (short, long) simulated seconds of the long-run case; None: not run.
    long_run_durations: tuple = DEFAULT_DURATIONS
    # Where the long-run case streams its logs (a folder on disk; None: the
    # temporary folder).
    spool_dir: str = None


def main_cases():
    kawasaki = "{type: kawasaki, kawasaki: {variant: adaptive}}"
    return [
        Case("bare_plant", "station only, inputs fixed at zero, no logging", bench_scenario("{type: none}"),
             build_bare_plant),
        Case("plant", "(1) plant alone, zero torque", bench_scenario("{type: none}"), build_cooperative),
        Case("kawasaki", "(2) Kawasaki et al., adaptive", bench_scenario(kawasaki), build_cooperative),
        Case("kawasaki_log10", "(2), logged every 10th tick", _logged_every(bench_scenario(kawasaki), 10),
             build_cooperative),
        Case("choi", "(3) Choi, closed chain", bench_scenario("{type: choi, choi: {mode: closed}}"), build_cooperative),
        Case("idc", "(4) Drake InverseDynamicsController", bench_scenario("{type: none}"),
             build_inverse_dynamics_reference),
    ]


def _logged_every(scenario, ticks):
    scenario.log_period = ticks * scenario.controller.control_period
    return scenario


def _row(case, times, duration, plant_times=None):
    """A table row from the runs' times (and the plant alone's, for the ratios)."""
    wall, cpu = statistics.median(times["wall"]), statistics.median(times["cpu"])
    row = {
        "label": case.label,
        "available": True,
        "simulated_s": duration,
        "control_rate_hz": case.ticks_per_second,
        "arms": len(case.scenario.arms),
        "wall_s": wall,
        "wall_s_runs": times["wall"],
        "cpu_s": cpu,
        "cpu_s_runs": times["cpu"],
        "real_time_factor": duration / wall,
        "us_per_tick": 1e6 * wall / (duration * case.ticks_per_second),
        "ratio_to_plant": None,
        "cpu_ratio_to_plant": None,
    }
    if plant_times is not None:
        row["ratio_to_plant"] = wall / statistics.median(plant_times["wall"])
        row["cpu_ratio_to_plant"] = cpu / statistics.median(plant_times["cpu"])
    return row


def run_bench(options, progress=sys.stderr):
    """Runs every measurement; returns the bench.json dict."""
    result = {"machine": machine(), "options": dc.asdict(options)}
    cases = main_cases()
    duration = options.duration or cases[0].scenario.duration
    _say(progress, f"main table: {duration:g} s simulated, {options.repeats} runs per case")
    times = time_cases(cases, duration, options.repeats, progress)
    runs = {}
    for case in cases:
        runs[case.key] = _row(case, times[case.key], duration, times["plant"])
        _say(progress, f"profiling {case.key} ({options.profile_duration:g} s simulated)")
        runs[case.key]["profile"] = profile_case(case, options.profile_duration)
    result["runs"] = runs
    kawasaki_case = next(c for c in cases if c.key == "kawasaki")
    result["kawasaki_functions"] = function_profile(kawasaki_case, options.profile_duration)

    result["scaling"] = {"arms": [], "rate": []}
    kawasaki = "{type: kawasaki, kawasaki: {variant: adaptive}}"
    for axis, values in (("arms", (2, 3, 4)), ("rate", (1000, 2000, 4000))):
        for value in values:
            kwargs = {"arms": value} if axis == "arms" else {"rate_hz": value}
            pair = [
                Case("plant", "plant alone", bench_scenario("{type: none}", **kwargs), build_cooperative),
                Case("kawasaki", "adaptive", bench_scenario(kawasaki, **kwargs), build_cooperative),
            ]
            _say(progress, f"scaling: {axis} = {value}")
            w = time_cases(pair, options.scaling_duration, options.scaling_repeats, progress)
            plant_row = _row(pair[0], w["plant"], options.scaling_duration)
            kawasaki_row = _row(pair[1], w["kawasaki"], options.scaling_duration, w["plant"])
            result["scaling"][axis].append({
                axis: value,
                "plant_us_per_tick": plant_row["us_per_tick"],
                "kawasaki_us_per_tick": kawasaki_row["us_per_tick"],
                "plant_real_time_factor": plant_row["real_time_factor"],
                "kawasaki_real_time_factor": kawasaki_row["real_time_factor"],
                "ratio": kawasaki_row["ratio_to_plant"],
                "cpu_ratio": kawasaki_row["cpu_ratio_to_plant"],
            })

    _say(progress, "stability analysis throughput")
    choi_scenario = next(c.scenario for c in cases if c.key == "choi")
    result["stability"] = {"available": True, **stability_throughput(choi_scenario)}
    spatial = spatial_cases()
    _say(progress, f"spatial table: {options.spatial_duration:g} s simulated, {options.repeats} runs per case")
    spatial_times = time_cases(spatial, options.spatial_duration, options.repeats, progress)
    result["spatial"] = {
        "runs": {case.key: _row(case, spatial_times[case.key], options.spatial_duration,
                                spatial_times["spatial_plant"]) for case in spatial},
        "regressor": regressor_cost(spatial[1].scenario) | regressor_cost(cases[0].scenario),
    }
    grasp = grasp_cases()
    _say(progress, f"grasp table: {options.spatial_duration:g} s simulated, {options.repeats} runs per case")
    grasp_times = time_cases(grasp, options.spatial_duration, options.repeats, progress)
    result["grasp"] = {"runs": {case.key: _row(case, grasp_times[case.key], options.spatial_duration,
                                               grasp_times["plant_weld"]) for case in grasp}}
    panda = panda_cases()
    _say(progress, f"Panda table: {options.spatial_duration:g} s simulated, {options.repeats} runs per case")
    panda_times = time_cases(panda, options.spatial_duration, options.repeats, progress)
    result["spatial"]["panda_runs"] = {
        case.key: _row(case, panda_times[case.key], options.spatial_duration, panda_times["panda_plant"])
        for case in panda}
    result["spatial"]["regressor"] |= regressor_cost(panda[1].scenario)
    _say(progress, "the whole spatial_kawasaki run through simulate()")
    result["spatial"]["whole_run"] = whole_run(options.spatial_run_duration)
    _say(progress, f"study throughput: {options.study_samples} samples of {options.study_duration:g} s, "
         "direct, on 1 and on 2 workers")
    result["studies"] = study_throughput(samples=options.study_samples, duration=options.study_duration)
    if options.long_run_durations:
        short_s, long_s = options.long_run_durations
        _say(progress, f"long-run case: {long_s:g} s of {BENCH_SCENARIO}, a fresh {short_s:g} s run beside "
             "its first and its last window")
        result["run_length"] = run_length(options.long_run_durations, spool_dir=options.spool_dir,
                                          progress=progress)
    result["targets"] = evaluate_targets(result)
    result["machine"]["load_average_end"] = os.getloadavg()
    return result



def _say(progress, text):
    if progress is not None:
        print(text, file=progress, flush=True)
