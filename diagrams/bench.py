"""coop bench: the reference runs side by side, and where a control tick goes.

  coop bench [--out FILE] [--duration S] [--repeats N] [--scaling-duration S]
             [--quick]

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
real-time factor, the ratio to (1), and a per-tick breakdown of the wall time
spent in every Python system of the diagram, measured by a profiling hook in
a separate, shorter run (so in "profiled" microseconds, inflated by the hook
roughly in proportion to the number of Python calls).

Then the scaling tables (plant alone and ``adaptive`` for 2, 3, 4 arms, and
at 1, 2, 4 kHz with the plant stepping at the control period), the
throughput of Choi's stability analysis (analytic check and Drake
``Linearize`` check), and the targets, each a ratio measured in this run.

Writes everything to ``--out`` (default ``out/bench.json``) and prints the
tables. The numbers are the machine's and its load's: nothing here is a test.
"""

import argparse
import copy
import dataclasses as dc
import gc
import json
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from coopmanip.diagrams.arguments import positive_float, positive_int
from coopmanip.diagrams.errors import ScenarioError
from coopmanip.diagrams.scenario import ArmConfig, GraspConfig, load_scenario, validate

BENCH_SCENARIO = "kawasaki_experiment"
DEFAULT_OUT = Path("out") / "bench.json"

# The targets of the performance issue: (key, what, how it is compared, bound).
TARGETS = (
    ("kawasaki_ratio", "adaptive pipeline / plant alone", "<=", 2.0),
    ("choi_ratio", "Choi (closed chain) / plant alone", "<=", 1.5),
    ("analytic_configurations_per_s", "analytic stability check, configurations/s", ">=", 1000.0),
    ("linearize_ms_per_configuration", "Linearize stability check, ms/configuration", "<=", 100.0),
    ("kawasaki_real_time_factor", "kawasaki_experiment (15 s) real-time factor", ">=", 3.0),
)

# Arms added for the scaling table: arm C holds the block's top face from
# above (as in three_arms_hold), arm D its bottom face from below. Both are
# copies of arm A's model, elbow up, reachable with well-conditioned Jacobians
# at the start pose.
_EXTRA_ARMS = (
    ArmConfig(name="arm_c", model="package://coop/arms/arm_a.sdf", base=[0.06, 0.30],
              grasp=GraspConfig(position=[0.0, 0.022], angle=-math.pi / 2), elbow="up"),
    ArmConfig(name="arm_d", model="package://coop/arms/arm_a.sdf", base=[-0.06, -0.06],
              grasp=GraspConfig(position=[0.0, -0.022], angle=math.pi / 2), elbow="up"),
)


class Unavailable(RuntimeError):
    """A bench case whose parts do not exist (yet) in this checkout."""


# --- The runs -----------------------------------------------------------------


def bench_scenario(controller, *, arms=2, rate_hz=None, duration=None):
    """The bench's copy of ``kawasaki_experiment`` with ``controller`` (a YAML
    mapping for ``controller:``), ``arms`` arms (2 to 4) and the plant and the
    controllers at ``rate_hz`` (default: the scenario's 2 kHz)."""
    texts = ["{visualization: {record: false}}", f"{{controller: {controller}}}"]
    if rate_hz is not None:
        period = 1.0 / rate_hz
        texts.append(f"{{plant: {{time_step: {period!r}}}, controller: {{control_period: {period!r}}}}}")
    scenario = load_scenario(name=BENCH_SCENARIO, text=texts)
    if not 2 <= arms <= 2 + len(_EXTRA_ARMS):
        raise ValueError(f"the bench has scenarios of 2 to {2 + len(_EXTRA_ARMS)} arms, not {arms}")
    scenario.arms = scenario.arms + [copy.deepcopy(a) for a in _EXTRA_ARMS[: arms - 2]]
    if duration is not None:
        scenario.duration = duration
    validate(scenario)
    return scenario


def build_cooperative(scenario):
    """The diagram ``coop simulate`` runs (no visualizer): a
    ``CooperativeDiagram``."""
    from coopmanip.diagrams.build import MakeCooperativeDiagram

    return MakeCooperativeDiagram(scenario)


def build_bare_plant(scenario):
    """The station alone, its actuation inputs to be fixed at zero, nothing
    logged; returns (diagram, a function fixing the inputs in a context)."""
    from coopmanip.diagrams.station import MakeStation

    station, _ = MakeStation(scenario)

    def fix_inputs(context):
        for arm in scenario.arm_names():
            port = station.GetInputPort(f"{arm}.actuation")
            port.FixValue(context, np.zeros(port.size()))

    return station, fix_inputs


def build_choi(scenario):
    """Choi's closed-chain controller as ``coop simulate`` builds it."""
    try:
        return build_cooperative(scenario)
    except (NotImplementedError, ImportError, ScenarioError) as e:
        raise Unavailable(f"Choi's controller cannot be built by MakeCooperativeDiagram ({e})") from None


def build_inverse_dynamics_reference(scenario, *, kp=100.0, kd=20.0):
    """The station held at its start pose by Drake's C++
    ``InverseDynamicsController``, one per arm on the arm's own model
    (``MakeArmPlant``), logged like every run (station outputs and actuation
    at the control period). Not a cooperative controller: the reference of
    what compiled control code costs on this plant."""
    from pydrake.systems.controllers import InverseDynamicsController

    from coopmanip.diagrams.build import station_signals
    from coopmanip.diagrams.station import MakeArmPlant, MakeStation

    builder = DiagramBuilder()
    station_diagram, model = MakeStation(scenario)
    station = builder.AddNamedSystem("station", station_diagram)
    period = scenario.log_period or scenario.controller.control_period
    for arm in scenario.arms:
        arm_plant = MakeArmPlant(arm)
        n = arm_plant.num_positions()
        controller = builder.AddNamedSystem(
            f"{arm.name}.controller",
            InverseDynamicsController(arm_plant, kp=np.full(n, kp), ki=np.zeros(n), kd=np.full(n, kd),
                                      has_reference_acceleration=False),
        )
        desired = builder.AddNamedSystem(
            f"{arm.name}.desired_state",
            ConstantVectorSource(np.concatenate([model.initial_positions[arm.name], np.zeros(n)])),
        )
        builder.Connect(station.GetOutputPort(f"{arm.name}.state_estimated"),
                        controller.get_input_port_estimated_state())
        builder.Connect(desired.get_output_port(), controller.get_input_port_desired_state())
        builder.Connect(controller.get_output_port_control(), station.GetInputPort(f"{arm.name}.actuation"))
        LogVectorOutput(controller.get_output_port_control(), builder, period)
    for name in station_signals(scenario):
        LogVectorOutput(station.GetOutputPort(name), builder, period)
    return builder.Build()


@dc.dataclass(frozen=True)
class Case:
    """One row of the bench: a scenario and how to build its diagram."""

    key: str
    label: str
    scenario: object
    # scenario -> a CooperativeDiagram, a Diagram, or (Diagram, fix_inputs(context)).
    build: object

    def make(self):
        """(diagram, fix_inputs or None, CooperativeDiagram or None)."""
        built = self.build(self.scenario)
        if isinstance(built, tuple):
            return built[0], built[1], None
        if isinstance(built, Diagram):
            return built, None, None
        return built.diagram, None, built

    @property
    def ticks_per_second(self):
        return 1.0 / self.scenario.controller.control_period


def make_simulator(case):
    """(diagram, an initialized Simulator) of ``case``, set up as
    ``diagrams.simulate.run_built`` sets up a run (prepared context, seeded
    noise sources, the divergence guard as the monitor)."""
    diagram, fix_inputs, built = case.make()
    if built is not None:
        from coopmanip.diagrams.simulate import make_simulator as make_run_simulator

        simulator, _ = make_run_simulator(case.scenario, built)
    else:
        simulator = Simulator(diagram)
    if fix_inputs is not None:
        fix_inputs(simulator.get_mutable_context())
    simulator.Initialize()
    return diagram, simulator


def time_once(case, duration):
    """(wall, CPU) seconds of one simulation of ``duration`` (building
    excluded). The CPU time of this process is less sensitive than the wall
    time to other processes competing for the cores."""
    _, simulator = make_simulator(case)
    gc.collect()
    wall, cpu = time.perf_counter(), time.process_time()
    simulator.AdvanceTo(duration)
    return time.perf_counter() - wall, time.process_time() - cpu


def time_cases(cases, duration, repeats, progress=None):
    """{key: {"wall": [s] * repeats, "cpu": [s] * repeats}}; the cases
    interleaved per repeat."""
    times = {case.key: {"wall": [], "cpu": []} for case in cases}
    for r in range(repeats):
        for case in cases:
            wall, cpu = time_once(case, duration)
            times[case.key]["wall"].append(wall)
            times[case.key]["cpu"].append(cpu)
            if progress is not None:
                print(f"  [{r + 1}/{repeats}] {case.key:12s} {duration:g} s simulated in {wall:6.2f} s "
                      f"(real-time factor {duration / wall:5.2f}, CPU {cpu:6.2f} s)",
                      file=progress, flush=True)
    return times


# --- Where a tick goes ----------------------------------------------------------


def python_systems(diagram):
    """(name, system) of every LeafSystem written in Python in ``diagram``
    and its sub-diagrams."""
    for system in diagram.GetSystems():
        if isinstance(system, Diagram):
            yield from python_systems(system)
        elif not type(system).__module__.startswith("pydrake"):
            yield system.get_name(), system


class PythonSystemProfiler:
    """Wall time spent in each Python system's callbacks, exclusive of the
    other systems' (a ``sys.setprofile`` hook).

    A callback is a Python function entered directly from a pydrake call
    (the simulator, a port's ``Eval``): Drake calling back into Python. When
    its ``self`` (argument or closure variable) is one of the diagram's
    Python systems, the clock runs for that system until the callback
    returns, except while a nested callback of another system runs (a port
    evaluation that computes an upstream system's output). Time outside every
    callback is Drake's: the plant, the C++ systems, the framework.

    The hook itself costs time on every Python and C call; the figures are
    "profiled" microseconds, larger than the unprofiled cost.
    """

    FRAMEWORK = "(plant, C++ systems, framework)"

    def __init__(self, diagram):
        self._owner_of = {id(system): name for name, system in python_systems(diagram)}
        self._systems = [system for _, system in python_systems(diagram)]  # kept alive for the ids
        self.seconds = dict.fromkeys(list(self._owner_of.values()) + [self.FRAMEWORK], 0.0)
        self.callbacks = dict.fromkeys(self._owner_of.values(), 0)
        self._c_calls = []  # the Python frames blocked in a C call, innermost last
        self._owners = []  # (callback frame, system name), innermost last
        self._current = self.FRAMEWORK
        self._since = 0.0

    def __enter__(self):
        self._since = time.perf_counter()
        sys.setprofile(self._hook)
        return self

    def __exit__(self, *exc):
        sys.setprofile(None)
        self._charge(time.perf_counter())
        return False

    def _charge(self, now):
        self.seconds[self._current] += now - self._since
        self._since = now

    def _hook(self, frame, event, arg):
        if event == "c_call":
            self._c_calls.append(frame)
        elif event in ("c_return", "c_exception"):
            if self._c_calls:
                self._c_calls.pop()
        elif event == "call":
            if self._c_calls and self._c_calls[-1] is frame.f_back:
                owner = self._owner_of.get(id(_self_of(frame)))
                if owner is not None:
                    self._charge(time.perf_counter())
                    self._owners.append((frame, owner))
                    self._current = owner
                    self.callbacks[owner] += 1
        elif event == "return" and self._owners and self._owners[-1][0] is frame:
            self._charge(time.perf_counter())
            self._owners.pop()
            self._current = self._owners[-1][1] if self._owners else self.FRAMEWORK


def _self_of(frame):
    code = frame.f_code
    if "self" in code.co_varnames[: code.co_argcount] or "self" in code.co_freevars:
        return frame.f_locals.get("self")
    return None


def profile_case(case, duration, *, warmup=0.05):
    """Per-tick profile of ``case``: {"us_per_tick": {system: us},
    "callbacks_per_tick": {system: n}, "total_us_per_tick": us}."""
    diagram, simulator = make_simulator(case)
    simulator.AdvanceTo(warmup)
    ticks = duration * case.ticks_per_second
    profiler = PythonSystemProfiler(diagram)
    with profiler:
        simulator.AdvanceTo(warmup + duration)
    us = {name: 1e6 * s / ticks for name, s in profiler.seconds.items()}
    return {
        "us_per_tick": dict(sorted(us.items(), key=lambda kv: -kv[1])),
        "callbacks_per_tick": {name: n / ticks for name, n in profiler.callbacks.items()},
        "total_us_per_tick": sum(us.values()),
    }


def function_profile(case, duration, *, top=15, warmup=0.05):
    """The ``top`` functions by own time (cProfile), per tick, in profiled µs."""
    import cProfile
    import pstats

    _, simulator = make_simulator(case)
    simulator.AdvanceTo(warmup)
    profile = cProfile.Profile()
    profile.enable()
    simulator.AdvanceTo(warmup + duration)
    profile.disable()
    ticks = duration * case.ticks_per_second
    rows = []
    for (filename, line, name), (_, calls, own, cumulative, _) in pstats.Stats(profile).stats.items():
        where = name if filename == "~" else f"{_short_path(filename)}:{line}({name})"
        rows.append({"function": where, "calls_per_tick": calls / ticks, "own_us_per_tick": 1e6 * own / ticks,
                     "cumulative_us_per_tick": 1e6 * cumulative / ticks})
    rows.sort(key=lambda r: -r["own_us_per_tick"])
    return rows[:top]


def _short_path(filename):
    parts = Path(filename).parts
    for anchor in ("site-packages", "main"):
        if anchor in parts:
            return "/".join(parts[parts.index(anchor) + 1 :])
    return "/".join(parts[-2:])


# --- Stability analysis throughput ---------------------------------------------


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
    try:
        from coopmanip.diagrams import stability
        from coopmanip.diagrams.choi import MakeLinearizationDiagram

        analyzer = stability.Analyzer(scenario)
    except (ImportError, AttributeError) as e:
        raise Unavailable(f"Choi's stability analysis is not importable ({e!r})") from None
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


# --- The whole bench -----------------------------------------------------------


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


def main_cases():
    kawasaki = "{type: kawasaki, kawasaki: {variant: adaptive}}"
    return [
        Case("bare_plant", "station only, inputs fixed at zero, no logging", bench_scenario("{type: none}"),
             build_bare_plant),
        Case("plant", "(1) plant alone, zero torque", bench_scenario("{type: none}"), build_cooperative),
        Case("kawasaki", "(2) Kawasaki et al., adaptive", bench_scenario(kawasaki), build_cooperative),
        Case("kawasaki_log10", "(2), logged every 10th tick", _logged_every(bench_scenario(kawasaki), 10),
             build_cooperative),
        Case("choi", "(3) Choi, closed chain", bench_scenario("{type: choi, mode: closed}"), build_choi),
        Case("idc", "(4) Drake InverseDynamicsController", bench_scenario("{type: none}"),
             build_inverse_dynamics_reference),
    ]


def _logged_every(scenario, ticks):
    scenario.log_period = ticks * scenario.controller.control_period
    return scenario


def _available(cases):
    """(cases that build, {key: why not})."""
    ok, missing = [], {}
    for case in cases:
        try:
            case.make()
        except Unavailable as e:
            missing[case.key] = str(e)
            continue
        ok.append(case)
    return ok, missing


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
    cases, missing = _available(main_cases())
    duration = options.duration or cases[0].scenario.duration
    _say(progress, f"main table: {duration:g} s simulated, {options.repeats} runs per case")
    times = time_cases(cases, duration, options.repeats, progress)
    runs = {}
    for case in main_cases():
        if case.key in missing:
            runs[case.key] = {"label": case.label, "available": False, "reason": missing[case.key]}
    for case in cases:
        runs[case.key] = _row(case, times[case.key], duration, times["plant"])
        _say(progress, f"profiling {case.key} ({options.profile_duration:g} s simulated)")
        runs[case.key]["profile"] = profile_case(case, options.profile_duration)
    result["runs"] = {case.key: runs[case.key] for case in main_cases()}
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
    try:
        choi_scenario = next(c.scenario for c in main_cases() if c.key == "choi")
        result["stability"] = {"available": True, **stability_throughput(choi_scenario)}
    except Unavailable as e:
        result["stability"] = {"available": False, "reason": str(e)}
    result["targets"] = evaluate_targets(result)
    result["machine"]["load_average_end"] = os.getloadavg()
    return result


def evaluate_targets(result):
    runs, stability = result["runs"], result["stability"]
    values = {
        "kawasaki_ratio": runs["kawasaki"].get("ratio_to_plant"),
        "choi_ratio": runs["choi"].get("ratio_to_plant"),
        "analytic_configurations_per_s": stability.get("analytic_configurations_per_s"),
        "linearize_ms_per_configuration": stability.get("linearize_ms_per_configuration"),
        "kawasaki_real_time_factor": runs["kawasaki"].get("real_time_factor"),
    }
    targets = []
    for key, what, relation, bound in TARGETS:
        value = values[key]
        met = None if value is None else (value <= bound if relation == "<=" else value >= bound)
        targets.append({"key": key, "what": what, "target": f"{relation} {bound:g}", "value": value,
                        "met": met})
    return targets


def machine():
    from importlib.metadata import PackageNotFoundError, version

    try:
        drake = version("drake")
    except PackageNotFoundError:
        drake = "?"
    return {
        "cores": len(os.sched_getaffinity(0)),
        "load_average_start": os.getloadavg(),
        "python": platform.python_version(),
        "drake": drake,
        "numpy": np.__version__,
        "platform": platform.platform(),
    }


def _say(progress, text):
    if progress is not None:
        print(text, file=progress, flush=True)


# --- Tables --------------------------------------------------------------------


def _table(header, rows, align=None):
    """A Markdown table; ``align`` one of "l", "r" per column (default: the
    first left, the others right)."""
    align = align or "l" + "r" * (len(header) - 1)
    rule = ["---" if a == "l" else "---:" for a in align]
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(rule) + " |"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return lines


def format_report(result):
    """The tables ``coop bench`` prints (Markdown)."""
    m = result["machine"]
    end_load = m.get("load_average_end", [math.nan])[0]
    lines = [(f"machine: {m['cores']} cores, Python {m['python']}, drake {m['drake']}, numpy {m['numpy']}; "
              f"load average {m['load_average_start'][0]:.2f} at start, {end_load:.2f} at the end")]
    runs = result["runs"]
    some = next(r for r in runs.values() if r.get("available"))
    lines += ["", (f"## kawasaki_experiment, {some['arms']} arms, {1e3 / some['control_rate_hz']:g} ms, "
                   f"{some['simulated_s']:g} s simulated (median of {len(some['wall_s_runs'])})"), ""]
    rows = []
    for row in runs.values():
        if not row.get("available"):
            rows.append([row["label"], f"not available: {row['reason']}", "", "", "", "", ""])
            continue
        rows.append([row["label"], f"{row['wall_s']:.2f}", f"{row['real_time_factor']:.2f}",
                     f"{row['us_per_tick']:.0f}", f"{row['ratio_to_plant']:.2f}", f"{row['cpu_s']:.2f}",
                     f"{row['cpu_ratio_to_plant']:.2f}"])
    lines += _table(["run", "wall (s)", "real-time factor", "µs per tick", "× plant alone", "CPU (s)",
                     "× plant, CPU"], rows)
    lines += ["", "## Per-tick cost of every Python system (profiled µs per tick; callbacks per tick)", ""]
    for row in runs.values():
        if "profile" not in row:
            continue
        p = row["profile"]
        lines += [f"{row['label']}: profiled total {p['total_us_per_tick']:.0f} µs per tick", ""]
        calls = p["callbacks_per_tick"]
        lines += _table(["system", "µs per tick", "callbacks per tick"], [
            [name, f"{us:.1f}", f"{calls[name]:.0f}" if name in calls else ""]
            for name, us in p["us_per_tick"].items()
        ])
        lines.append("")
    functions = result.get("kawasaki_functions") or []
    if functions:
        lines += ["Kawasaki adaptive, top functions by own time (cProfile, µs per tick):", ""]
        lines += _table(["function", "calls per tick", "own µs", "cumulative µs"], [
            [f"`{r['function']}`", f"{r['calls_per_tick']:.1f}", f"{r['own_us_per_tick']:.1f}",
             f"{r['cumulative_us_per_tick']:.1f}"]
            for r in functions
        ])
        lines.append("")
    options = result["options"]
    for axis, title, unit in (("arms", "number of arms", "arms"), ("rate", "control rate", "Hz")):
        table = result["scaling"][axis]
        if not table:
            continue
        lines += [(f"## Scaling with the {title} ({options['scaling_duration']:g} s simulated, "
                   f"median of {options['scaling_repeats']})"), ""]
        lines += _table(
            [unit, "plant µs/tick", "plant real-time factor", "adaptive µs/tick", "adaptive real-time factor",
             "× plant", "× plant, CPU"],
            [[r[axis], f"{r['plant_us_per_tick']:.0f}", f"{r['plant_real_time_factor']:.2f}",
              f"{r['kawasaki_us_per_tick']:.0f}", f"{r['kawasaki_real_time_factor']:.2f}",
              f"{r['ratio']:.2f}", f"{r['cpu_ratio']:.2f}"] for r in table],
            align="r" * 7,
        )
        lines.append("")
    s = result["stability"]
    lines += ["## Stability analysis throughput", ""]
    if s.get("available"):
        lines.append(f"- analytic check: {s['analytic_configurations_per_s']:.0f} configurations/s "
                     f"({s['analytic_configurations']} grid poses, {s['analytic_reachable']} reachable, "
                     f"in {s['analytic_s']:.2f} s)")
        lines.append(f"- Drake check: {s['linearize_ms_per_configuration']:.0f} ms per configuration "
                     f"(median of {s['linearize_configurations']}; of which the Linearize call "
                     f"{s['linearize_call_ms']:.0f} ms)")
    else:
        lines.append(f"not available: {s['reason']}")
    lines += ["", "## Targets", ""]
    lines += _table(["target", "bound", "measured", "met"], [
        [t["what"], t["target"], "n/a" if t["value"] is None else f"{t['value']:.4g}",
         "n/a" if t["met"] is None else ("yes" if t["met"] else "NO")]
        for t in result["targets"]
    ], align="lrrl")
    return "\n".join(lines)


# --- Command line --------------------------------------------------------------


def register(subparsers):
    """Adds the ``bench`` subcommand to the CLI's subparsers."""
    parser = subparsers.add_parser(
        "bench", help="time the reference runs side by side and profile a control tick",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--out", metavar="FILE", type=Path, default=DEFAULT_OUT,
                        help=f"where to write the JSON results (default {DEFAULT_OUT})")
    parser.add_argument("--duration", metavar="S", type=positive_float,
                        help="simulated seconds of each main run (default: the scenario's 15 s)")
    parser.add_argument("--repeats", metavar="N", type=positive_int, default=3,
                        help="timed runs per case, the median is reported (default 3)")
    parser.add_argument("--scaling-duration", metavar="S", type=positive_float, default=2.0,
                        help="simulated seconds of each scaling run (default 2)")
    parser.add_argument("--quick", action="store_true",
                        help="a fast look: 2 s main runs, 1 s scaling runs, one run each")
    parser.set_defaults(run=_cmd_bench)
    return parser


def _cmd_bench(args):
    options = BenchOptions(duration=args.duration, repeats=args.repeats,
                           scaling_duration=args.scaling_duration, scaling_repeats=args.repeats)
    if args.quick:
        options = BenchOptions(duration=args.duration or 2.0, repeats=1, scaling_duration=1.0,
                               scaling_repeats=1, profile_duration=0.25)
    result = run_bench(options)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(format_report(result))
    print(f"\nwrote {args.out}")
    return 0
