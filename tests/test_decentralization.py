"""Decentralization (K §3, K A2): each arm controller reads only its own
arm's station outputs, the object state and the shared references.

The check walks the built diagram's connections back from every input of
every arm controller, through any number of intermediate systems (the
sensor layer's adders, gains, encoders and delays, the force distributor,
the object reference model...), to the station: it sees the wiring that
actually runs, not the wiring code, and a foreign signal mixed in anywhere
upstream is found.
"""

import pytest
from pydrake.systems.framework import DiagramBuilder

from coopmanip.diagrams.controllers.kawasaki.wiring import AddKawasakiControllers, arm_gains, object_gains
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.station.hardware import AddSensorLayer
from coopmanip.diagrams.station.station import OBJECT_NAME, MakeStation

OBJECT_STATE = f"{OBJECT_NAME}.state_estimated"


def station_reads(diagram, system):
    """{input port name: {station output: path}} of ``system``: every station
    output any input reaches going back through the diagram's connections,
    with one path to it ("system.port <- ... <- station.output")."""
    station = diagram.GetSubsystemByName("station")
    feeds = {}
    for (sink, sink_port), source in diagram.connection_map().items():
        feeds.setdefault(sink, {})[int(sink_port)] = (source[0], int(source[1]))
    reads = {}
    for i in range(system.num_input_ports()):
        start = f"{system.get_name()}.{system.get_input_port(i).get_name()}"
        found = {}
        # Depth-first over (system, input index), each visited once: the
        # diagram may hold loops (station -> friction -> station).
        stack = [(system, i, start)]
        seen = set()
        while stack:
            sink, port, path = stack.pop()
            if (id(sink), port) in seen or port not in feeds.get(sink, {}):
                continue
            seen.add((id(sink), port))
            source, source_port = feeds[sink][port]
            label = f"{source.get_name()}.{source.get_output_port(source_port).get_name()}"
            if source is station:
                found.setdefault(source.get_output_port(source_port).get_name(), f"{path} <- {label}")
                continue
            for j in range(source.num_input_ports()):
                stack.append((source, j, f"{path} <- {label}"))
        reads[system.get_input_port(i).get_name()] = found
    return reads


def foreign_reads(diagram, arm_names):
    """[path] of every station output an arm controller reaches that is not
    its own arm's state or wrench, or the object state."""
    violations = []
    for arm in arm_names:
        allowed = {f"{arm}.state_estimated", f"{arm}.wrench_measured", OBJECT_STATE}
        controller = diagram.GetSubsystemByName(f"{arm}.controller")
        for found in station_reads(diagram, controller).values():
            violations += [path for output, path in sorted(found.items()) if output not in allowed]
    return violations


@pytest.mark.parametrize(
    "scenario_name, text",
    [
        ("kawasaki_experiment", ""),
        ("three_arms_hold", "{controller: {type: kawasaki}}"),
        # Every sensor effect: the controllers read through adders, gains,
        # encoders, a delay and saturations (diagrams/station/hardware.py).
        ("reliability_noise", ("{actuators: {torque_limit: {all: [1, 1, 1]}}, "
                               "plant_friction: {coulomb: {all: [0.01, 0.01, 0.01]}}}")),
    ],
)
def test_no_arm_controller_reads_another_arm(scenario_name, text):
    scenario = load_scenario(name=scenario_name, text=text)
    built = MakeCooperativeDiagram(scenario)
    names = scenario.arm_names()
    for arm in names:
        controller = built.controllers[f"{arm}.controller"]
        reads = station_reads(built.diagram, controller)
        # Each controller really is wired, and the walk reaches the station:
        # its own state and wrench and the object state, through the
        # reference chain (desired wrench, reference model) too.
        assert len(reads) == controller.num_input_ports() == 6
        assert set(reads["estimated_state"]) == {f"{arm}.state_estimated"}
        assert set(reads["wrench_measured"]) == {f"{arm}.wrench_measured"}
        assert set(reads["object.estimated_state"]) == {OBJECT_STATE}
        assert set(reads["wrench_desired"]) == {OBJECT_STATE}
        assert set(reads["desired_state"]) == set()  # the trajectory reads nothing
    assert foreign_reads(built.diagram, names) == []


def test_the_hold_controllers_read_only_their_own_arm():
    scenario = load_scenario(name="three_arms_hold")
    built = MakeCooperativeDiagram(scenario)
    for arm in scenario.arm_names():
        reads = station_reads(built.diagram, built.controllers[f"{arm}.controller"])
        assert reads == {"estimated_state": {f"{arm}.state_estimated": f"{arm}.controller.estimated_state "
                                                                      f"<- station.{arm}.state_estimated"}}
    assert foreign_reads(built.diagram, scenario.arm_names()) == []


def _miswired(swap):
    """The reliability_noise diagram (controllers behind the sensor layer)
    with ``swap(output, input)`` choosing what each connection really takes."""
    scenario = load_scenario(name="reliability_noise")
    builder = DiagramBuilder()
    station_diagram, model = MakeStation(scenario)
    station = builder.AddNamedSystem("station", station_diagram)
    original_connect = builder.Connect

    def connect(output, input):
        return original_connect(swap(station, output, input), input)

    builder.Connect = connect
    interface = AddSensorLayer(builder, scenario, station, model)
    AddKawasakiControllers(builder, scenario, interface, model, object_gains=object_gains(scenario),
                           arm_gains=arm_gains(scenario))
    builder.Connect = original_connect
    return builder.Build(), scenario


def test_the_walk_catches_a_controller_miswired_inside_the_sensor_layer():
    def swap(station, output, input):
        # arm_a's wrist-sensor adder (bias + noise) sums arm_b's wrench: the
        # controller's own input comes from an arm_a system, two systems
        # away from the foreign signal.
        if output.get_name() == "arm_a.wrench_measured" and input.get_system().get_name() == "arm_a.wrench_sensor":
            return station.GetOutputPort("arm_b.wrench_measured")
        return output

    diagram, scenario = _miswired(swap)
    assert foreign_reads(diagram, scenario.arm_names()) == [
        "arm_a.controller.wrench_measured <- arm_a.wrench_sensor.sum <- station.arm_b.wrench_measured"
    ]


def test_the_walk_catches_a_foreign_signal_several_systems_upstream():
    def swap(station, output, input):
        # The object-state chain (noise adder, delay, offset adder) fed
        # arm_b's state instead of the object's at its first adder: every arm
        # controller, the reference model and the distributor read it.
        if output.get_name() == OBJECT_STATE and input.get_system().get_name() == "object.pose_sensor":
            return station.GetOutputPort("arm_b.state_estimated")
        return output

    diagram, scenario = _miswired(swap)
    violations = foreign_reads(diagram, scenario.arm_names())
    # arm_a reads arm_b's state through its object state and its desired
    # wrench (distributor <- reference model <- delayed object state);
    # arm_b's own state is allowed to it.
    assert len(violations) == 2 and all(v.startswith("arm_a.controller.") for v in violations), violations
    assert any("object.estimated_state" in v and "object.pose_delay" in v and v.endswith("station.arm_b.state_estimated")
               for v in violations), violations


@pytest.mark.parametrize("scenario_name", ["kawasaki_experiment", "reliability_noise", "spatial_kawasaki",
                                           "spatial_kawasaki_friction"])
def test_each_arms_cross_checks_and_object_layer_read_no_other_arm(scenario_name):
    """With the pose and wrist-bias checks (docs/identification.md) every arm
    has its own pose check, momentum observer and copy of the object layer:
    the walk goes through them and finds no other arm's signal."""
    scenario = load_scenario(name=scenario_name, text="{faults: {detection: {pose_check: true, bias_check: true}}}")
    built = MakeCooperativeDiagram(scenario)
    assert foreign_reads(built.diagram, scenario.arm_names()) == []
    for arm in scenario.arm_names():
        own = {OBJECT_STATE, f"{arm}.state_estimated", f"{arm}.wrench_measured", f"{arm}.net_actuation"}
        for name in (f"{arm}.pose_check", f"{arm}.momentum_observer"):
            reads = station_reads(built.diagram, built.diagram.GetSubsystemByName(name))
            assert set().union(*reads.values()) <= own, (name, reads)
        reads = station_reads(built.diagram, built.controllers[f"{arm}.controller"])
        for port in ("object.estimated_state", "wrench_desired"):
            assert all(f"{arm}.pose_check" in path for path in reads[port].values()
                       if path.endswith(OBJECT_STATE)), reads[port]
