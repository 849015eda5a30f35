"""The bench's cases: the reference runs, how each diagram is built, and their timing."""

import copy
import dataclasses as dc
import gc
import math
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from coopmanip.diagrams.config.scenario import ArmConfig, GraspConfig
from coopmanip.diagrams.run.build import MakeCooperativeDiagram, logging_period, station_signals
from coopmanip.diagrams.run.scenarios import load_scenario, validate
from coopmanip.diagrams.run.simulate import make_simulator as make_run_simulator
from coopmanip.diagrams.station.station import MakeStation

BENCH_SCENARIO = "kawasaki_experiment"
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

    return MakeCooperativeDiagram(scenario)


def build_bare_plant(scenario):
    """The station alone, its actuation inputs to be fixed at zero, nothing
    logged; returns (diagram, a function fixing the inputs in a context)."""

    station, _ = MakeStation(scenario)

    def fix_inputs(context):
        for arm in scenario.arm_names():
            port = station.GetInputPort(f"{arm}.actuation")
            port.FixValue(context, np.zeros(port.size()))

    return station, fix_inputs


def build_held_plant(scenario):
    """The station alone, its actuation inputs fixed at the torques the
    scenario's controller commands at the start (for the hold controller:
    gravity compensation and J^T F_i^d, with a friction grasp's squeeze),
    nothing logged: the plant's own cost per tick while it holds the object
    (with zero torques a friction grasp opens and its pads stop costing).
    Returns (diagram, a function fixing the inputs in a context)."""
    built = MakeCooperativeDiagram(scenario)
    context = built.diagram.CreateDefaultContext()
    if built.prepare_context is not None:
        built.prepare_context(context)
    held = built.diagram.GetSubsystemByName("station")
    station_context = held.GetMyContextFromRoot(context)
    torques = {arm: np.array(held.GetInputPort(f"{arm}.actuation").Eval(station_context))
               for arm in scenario.arm_names()}
    station, _ = MakeStation(scenario)

    def fix_inputs(context):
        for arm, tau in torques.items():
            station.GetInputPort(f"{arm}.actuation").FixValue(context, tau)

    return station, fix_inputs


def build_inverse_dynamics_reference(scenario, *, kp=100.0, kd=20.0):
    """The station held at its start pose by Drake's C++
    ``InverseDynamicsController``, one per arm on the arm's own model
    (its arm kind's ``make_plant``), logged like every run (station outputs and actuation
    at the control period). Not a cooperative controller: the reference of
    what compiled control code costs on this plant."""

    builder = DiagramBuilder()
    station_diagram, model = MakeStation(scenario)
    station = builder.AddNamedSystem("station", station_diagram)
    period = logging_period(scenario)
    for arm in scenario.arms:
        arm_plant = model.arm_kinds[arm.name].make_plant()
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

