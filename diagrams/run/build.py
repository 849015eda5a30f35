"""The whole run as one Diagram: station, hardware layer, controllers,
loggers, visualizer.

``MakeCooperativeDiagram`` builds the station once, checks the controller's
desired path against it (before anything runs or is written), then asks the
scenario's controller (``diagrams/controllers/registry.py``) to add its systems and its
run hooks.
"""

import dataclasses as dc
import math

from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams
from pydrake.systems.framework import DiagramBuilder, PortDataType
from pydrake.systems.primitives import LogVectorOutput

from coopmanip.diagrams.controllers.registry import controller_for
from coopmanip.diagrams.station.hardware import AddPlantFriction, AddSensorLayer
from coopmanip.diagrams.station.pads import PAD_PORTS
from coopmanip.diagrams.station.station import OBJECT_NAME, MakeStation


@dc.dataclass
class CooperativeDiagram:
    """The built diagram and handles into it."""

    diagram: object
    station: object
    model: object
    # The registry object of the scenario's controller.
    controller: object
    controllers: dict
    loggers: dict
    visualizer: object = None
    # The sensor and actuator layer (diagrams/station/hardware.py) the controllers
    # are wired to.
    interface: object = None
    # Puts a new root context in the state the run starts from, or None.
    prepare_context: object = None
    # [(time, change(root_context))]: changes the run makes at those times
    # (Choi's grasp switch).
    events: list = dc.field(default_factory=list)


def station_signals(scenario):
    """Names of the station outputs that are logged."""
    names = []
    for arm in scenario.arm_names():
        names += [f"{arm}.state_estimated", f"{arm}.wrench_measured"]
    for arm in scenario.arms:
        if arm.grasp.kind == "friction":
            names += [f"{arm.name}.{port}" for port in PAD_PORTS]
    names.append(f"{OBJECT_NAME}.state_estimated")
    return names


# The most samples a run logs when ``log_period`` is 0 (automatic): a 60 s run
# at 0.5 ms logs every tick, a 10-minute run every 10th (about 1 kB a
# sample with the Kawasaki signals, so at most ~0.12 GB of log.npz).
MAX_AUTOMATIC_LOG_SAMPLES = 120_000


def logging_period(scenario):
    """The loggers' period: ``scenario.log_period`` if set, else the control
    period, or the smallest whole multiple of it that keeps a long run within
    ``MAX_AUTOMATIC_LOG_SAMPLES`` samples."""
    if scenario.log_period:
        return scenario.log_period
    h = scenario.controller.control_period
    ticks = max(1, math.ceil(scenario.duration / (h * MAX_AUTOMATIC_LOG_SAMPLES) - 1e-9))
    return ticks * h


def MakeCooperativeDiagram(scenario, *, meshcat=None):
    """Builds the run's diagram; ``meshcat`` (optional) gets a visualizer.

    Every station output and every controller output port is logged (by a
    ``VectorLogSink`` at ``logging_period(scenario)``: by default the control
    period, coarser for long runs),
    keyed "{system}.{port}" for controllers' outputs and by the station's
    exported name otherwise. The controllers read the station through the
    sensor layer (diagrams/station/hardware.py) when the scenario has one; what they
    read is logged as "measured.{port}", the torque applied after
    saturation as "{arm}.actuation_applied".

    Raises:
        ScenarioError: the scenario's controller does not exist or cannot run
            it, an arm cannot take its grasp, or the desired path takes an arm
            out of reach or near a singularity.
    """
    controller = controller_for(scenario)
    builder = DiagramBuilder()
    station_diagram, model = MakeStation(scenario)
    controller.check_path(scenario, model)
    station = builder.AddNamedSystem("station", station_diagram)
    AddPlantFriction(builder, scenario, station, model)
    interface = AddSensorLayer(builder, scenario, station, model)
    controllers = controller.add_systems(builder, scenario, interface if interface.active else station, model)
    period = logging_period(scenario)
    loggers = {}
    for name in station_signals(scenario):
        loggers[name] = _log(builder, station.GetOutputPort(name), name, period)
    for name, port in interface.signals.items():
        loggers[name] = _log(builder, port, name, period)
    for system_name, system in controllers.items():
        for i in range(system.num_output_ports()):
            port = system.get_output_port(i)
            if port.get_data_type() != PortDataType.kVectorValued:
                continue
            key = f"{system_name}.{port.get_name()}"
            if system_name.endswith(".controller") and port.get_name() == "actuation":
                key = f"{system_name[: -len('.controller')]}.actuation"
            elif port.get_name().endswith(".actuation"):
                key = port.get_name()
            loggers[key] = _log(builder, port, key, period)
    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder,
            station.GetOutputPort("query_object"),
            meshcat,
            MeshcatVisualizerParams(publish_period=scenario.visualization.publish_period),
        )
    diagram = builder.Build()
    diagram.set_name("cooperative_manipulation")
    built = CooperativeDiagram(
        diagram=diagram,
        station=station,
        model=model,
        controller=controller,
        controllers=controllers,
        loggers=loggers,
        visualizer=visualizer,
        interface=interface,
    )
    hooks = controller.hooks(scenario, built)
    built.prepare_context = hooks.prepare_context
    built.events = list(hooks.events)
    return built


def _log(builder, port, name, period):
    logger = LogVectorOutput(port, builder, period)
    logger.set_name(f"log[{name}]")
    return logger
