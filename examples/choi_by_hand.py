"""Choi's dynamic decoupling of two cooperating arms, wired by hand.

The two arms hold the block (the closed chain, welds on) and carry it round
the reference circle of ``choi_closed``. The controller,

    u = -K_1(x) x' - K_2(x) x + C_hat                                  (C 8)

with the off-diagonal gains of C 10-11 that decouple the arms from each
other, has its own model of the chain (``MakeChainModel``: the same arms and
object as the station); the desired configuration x_d(t) satisfies the
closure alpha(x_d) = 0 (``ChoiReference``). The closed loop is
x'' + (P K_1 + R) x' + P K_2 x = 0 (C 9).

Before the run it checks the loop's stability at the start pose: the
eigenvalues of the loop linearized on the constraint manifold and the
sufficient Lyapunov condition of C 13-23 (``analyze`` of
``coopmanip.diagrams.analysis.stability``, what ``coop stability`` prints).
Then it simulates, records a Meshcat replay (``recording.html``) and prints
the final object error.
"""

import argparse
from pathlib import Path

import numpy as np
from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from coopmanip.diagrams.analysis.stability import analyze
from coopmanip.diagrams.controllers.choi.schedule import ChoiReference, make_schedule
from coopmanip.diagrams.controllers.choi.wiring import MakeChainModel, choi_gains
from coopmanip.diagrams.results.log_metrics import grasp_violation
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.station.station import MakeStation
from coopmanip.diagrams.station.viewer import StartMeshcat
from coopmanip.systems.choi.controller import ChoiDecouplingController


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=4.0, help="simulated time (s); 3 s per revolution")
    parser.add_argument("--out", type=Path, default=Path("out/choi_by_hand"), help="folder for the replay")
    args = parser.parse_args()
    scenario = load_scenario(name="choi_closed")

    # C 9-23 at the start pose, analytic only (drake=True also linearizes the
    # discrete Drake loop, ~0.3 s more).
    (result,) = analyze(scenario, at="pose", drake=False)["results"]
    ly = result["lyapunov"]
    print(f"stability at the start pose: {result['verdict']}, max real part {result['max_real_part']:.4f} 1/s; "
          f"Lyapunov condition (C 13-23, lambda_2 < Lambda_2): lambda_2 = {ly['lambda_2']:.4g}, "
          f"Lambda_2 = {ly['Lambda_2']:.4g}, {'certified' if ly['certified'] else 'not certified'}")

    builder = DiagramBuilder()
    station_diagram, model = MakeStation(scenario)
    station = builder.AddNamedSystem("station", station_diagram)
    chain = MakeChainModel(scenario)  # the controller's own model of arms and object
    controller = builder.AddNamedSystem("choi.controller", ChoiDecouplingController(
        chain.plant, chain.layout, choi_gains(scenario), closed=True, model_owner=chain))
    reference = builder.AddNamedSystem("choi.reference", ChoiReference(make_schedule(scenario, chain.layout)))
    for name in scenario.arm_names():
        builder.Connect(station.GetOutputPort(f"{name}.state_estimated"),
                        controller.GetInputPort(f"{name}.estimated_state"))
        builder.Connect(controller.GetOutputPort(f"{name}.actuation"), station.GetInputPort(f"{name}.actuation"))
    builder.Connect(station.GetOutputPort("object.state_estimated"), controller.GetInputPort("object.estimated_state"))
    builder.Connect(reference.get_output_port(), controller.GetInputPort("desired_state"))

    h = scenario.controller.control_period
    logs = {key: LogVectorOutput(station.GetOutputPort(key), builder, h)
            for key in ["object.state_estimated"] + [f"{name}.state_estimated" for name in scenario.arm_names()]}
    logs["desired_state"] = LogVectorOutput(reference.get_output_port(), builder, h)
    meshcat = StartMeshcat()
    visualizer = MeshcatVisualizer.AddToBuilder(builder, station.GetOutputPort("query_object"), meshcat,
                                                MeshcatVisualizerParams(publish_period=1 / 32))
    diagram = builder.Build()

    simulator = Simulator(diagram)
    simulator.Initialize()
    visualizer.StartRecording(set_transforms_while_recording=False)
    simulator.AdvanceTo(args.duration)
    visualizer.StopRecording()
    visualizer.PublishRecording()
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "recording.html").write_text(meshcat.StaticHtml())

    root = simulator.get_context()
    log = {key: logger.FindLog(root).data().T for key, logger in logs.items()}
    # x = (q_1, q_2, x_0): the object's desired pose is entries 6-8.
    error = log["object.state_estimated"][:, :3] - log["desired_state"][:, 6:9]
    position_error = np.linalg.norm(error[:, :2], axis=1)
    violation = max(d.max() for d, _ in grasp_violation(log, scenario, model).values())
    print(f"simulated {args.duration:.3f} s; replay in {args.out / 'recording.html'}")
    print(f"max object position error (mm): {1e3 * position_error.max():.4f}")
    print(f"final object position error (mm): {1e3 * position_error[-1]:.4f}")
    print(f"final object angle error (rad): {abs(error[-1, 2]):.3e}")
    print(f"max grasp violation (m): {violation:.3e}")


if __name__ == "__main__":
    main()
