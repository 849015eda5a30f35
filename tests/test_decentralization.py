"""Decentralization (K §3): no arm controller reads a port of another arm.

The check walks the built diagram's connections, so it sees the wiring that
actually runs, not the wiring code.
"""

import pytest
from pydrake.systems.framework import DiagramBuilder

from coopmanip.diagrams.build import MakeCooperativeDiagram
from coopmanip.diagrams.kawasaki import AddKawasakiControllers
from coopmanip.diagrams.scenario import load_scenario
from coopmanip.diagrams.station import MakeStation


def foreign_reads(diagram, arm_names):
    """[(controller input, source)] where an arm controller reads a signal of
    another arm. Sources are named "{system}.{port}"."""
    station = diagram.GetSubsystemByName("station")
    violations = []
    for (sink, sink_port), (source, source_port) in diagram.connection_map().items():
        name = sink.get_name()
        if not name.endswith(".controller"):
            continue
        arm = name[: -len(".controller")]
        if arm not in arm_names:
            continue
        port = source.get_output_port(source_port).get_name()
        source_name = source.get_name()
        label = f"{source_name}.{port}"
        if source is station:
            other_prefix = port.split(".")[0]
        else:
            # A system of another arm ("arm_b.controller"), or an arm's share
            # of a shared system ("force_distributor" port "arm_b.wrench_desired").
            other_prefix = source_name.split(".")[0] if source_name.split(".")[0] in arm_names else port.split(".")[0]
        if other_prefix in arm_names and other_prefix != arm:
            violations.append((f"{name}.{sink.get_input_port(sink_port).get_name()}", label))
    return violations


@pytest.mark.parametrize("scenario_name", ["kawasaki_experiment", "three_arms_hold"])
def test_no_arm_controller_reads_another_arm(scenario_name):
    scenario = load_scenario(name=scenario_name, text="{controller: {type: kawasaki}}")
    built = MakeCooperativeDiagram(scenario)
    names = scenario.arm_names()
    # Each controller really is wired (the walk sees every input).
    for arm in names:
        controller = built.controllers[f"{arm}.controller"]
        inputs = [(s, p) for (s, p) in built.diagram.connection_map() if s is controller]
        assert len(inputs) == controller.num_input_ports() == 6
    assert foreign_reads(built.diagram, names) == []


def test_the_walk_catches_a_miswired_controller():
    scenario = load_scenario(text="{controller: {type: kawasaki}}")
    builder = DiagramBuilder()
    station_diagram, model = MakeStation(scenario)
    station = builder.AddNamedSystem("station", station_diagram)
    original_connect = builder.Connect

    def swap_wrench(output, input):
        # Feed arm_a's controller the wrist wrench of arm_b.
        if output.get_name() == "arm_a.wrench_measured":
            output = station.GetOutputPort("arm_b.wrench_measured")
        return original_connect(output, input)

    builder.Connect = swap_wrench
    AddKawasakiControllers(builder, scenario, station, model)
    builder.Connect = original_connect
    diagram = builder.Build()
    assert foreign_reads(diagram, scenario.arm_names()) == [
        ("arm_a.controller.wrench_measured", "station.arm_b.wrench_measured")
    ]
