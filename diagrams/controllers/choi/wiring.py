"""Wires Choi's controller into the station; its registry object ``CHOI``.

- ``AddChoiController(builder, scenario, station, model)`` adds the desired
  configuration source (``ChoiReference``, diagrams/controllers/choi/schedule.py) and
  ``ChoiDecouplingController`` (C 8-12) between the station's ports; the
  controller has its own model plant (``MakeChainModel``), the same arms and
  object as the station's, and its gains (``choi_gains``) from
  ``controller.choi``.
- ``ChoiController.hooks`` gives a run what each ``controller.choi.mode``
  needs. "closed" is the station as built (the grasp welded). "open" and
  "switch" change the plant context before the run: the arm welds are
  switched off (``SetConstraintActiveStatus``) and the block sits in its
  fixture, its locked joint (``Joint.Lock``: the planar joint, or the
  spatial box's free joint; no geometry, the block simply stays where it
  was put). In "switch" the arms move free
  (open-chain gains) from an offset start to their grasp configuration,
  then at ``schedule.grasp_time`` the welds are switched on, the fixture
  released and the controller's ``closed_chain`` parameter set
  (closed-chain gains), and the block is carried to ``schedule.goal_pose``.
- Metrics and figure: diagrams/controllers/choi/report.py.
"""

import dataclasses as dc

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.scenario import per_arm
from coopmanip.diagrams.config.validation import EVERY_ARM
from coopmanip.diagrams.controllers.base import Controller, RunHooks
from coopmanip.diagrams.controllers.choi.config import ChoiConfig
from coopmanip.diagrams.controllers.choi.report import choi_figure, choi_metrics
from coopmanip.diagrams.controllers.choi.schedule import REFERENCE_NAME, ChoiReference, make_schedule
from coopmanip.diagrams.controllers.choi.validation import validate_choi
from coopmanip.diagrams.station.station import OBJECT_NAME, AddPlantWithArmsAndObject
from coopmanip.systems.choi import closed_chain as cc
from coopmanip.systems.choi.controller import ChoiDecouplingController, ChoiGains, GainError

CONTROLLER_NAME = "choi.controller"


def choi_gains(scenario, layout=None):
    """The ChoiGains of ``controller.choi``, checked against the chain of
    ``layout`` if given (the arms' joints, the task space: self-motion gains
    only for redundant arms, empty for n = m).

    Raises:
        ScenarioError: naming the ``controller.choi`` field that does not fit.
    """
    c = scenario.controller.choi
    if layout is not None and c.mode != "closed":
        # The approach offsets, one per joint of the arm they move.
        offsets = per_arm(c.schedule.approach_offset, scenario.arm_names())
        for name, n in zip(layout.arm_names, layout.arm_sizes):
            key = name if name in c.schedule.approach_offset else EVERY_ARM
            if offsets[name] is not None and len(offsets[name]) != n:
                raise ScenarioError(f"controller.choi.schedule.approach_offset.{key}", offsets[name].tolist(),
                                    f"must have {n} entries (one per joint of {name})")
    try:
        gains = ChoiGains(arm_damping=tuple(c.arm_damping), arm_stiffness=tuple(c.arm_stiffness),
                          object_damping=tuple(c.object_damping), object_stiffness=tuple(c.object_stiffness),
                          decoupling=c.decoupling, self_motion_damping=tuple(c.self_motion_damping),
                          self_motion_stiffness=tuple(c.self_motion_stiffness))
        if layout is not None:
            gains.check_chain(layout.arm_sizes, layout.m)
    except GainError as e:
        raise ScenarioError(f"controller.choi.{e.field}", list(e.value) if isinstance(e.value, tuple) else e.value,
                            e.why) from None
    return gains


def chain_layout_of(scenario, model):
    """The ChainLayout of a StationModel's plant."""
    return cc.chain_layout(
        model.plant,
        arm_names=scenario.arm_names(),
        arm_instances=model.arm_instances,
        object_instance=model.object_instance,
        kinematics=model.arm_kinematics,
        grasp_frames=model.grasp_frames,
        task_space=model.task_space,
    )


@dc.dataclass
class ChainModel:
    """A plant of the scenario's arms and object, owned by ``diagram``."""

    diagram: object
    model: object
    layout: cc.ChainLayout

    @property
    def plant(self):
        return self.model.plant


def MakeChainModel(scenario, *, add_plant=AddPlantWithArmsAndObject):
    """The controller's (and the analysis') own model of the chain: a plant
    built exactly as the station's (``add_plant(builder, scenario)``, the
    station's scene builder), in a diagram of its own."""
    builder = DiagramBuilder()
    model = add_plant(builder, scenario)
    diagram = builder.Build()
    return ChainModel(diagram=diagram, model=model, layout=chain_layout_of(scenario, model))


def object_joint(plant, model):
    """The object's joint: its one joint with m velocities (the planar
    joint, or the spatial box's free joint)."""
    (joint,) = [plant.get_joint(j) for j in plant.GetJointIndices(model.object_instance)
                if plant.get_joint(j).num_velocities() == model.task_space.m]
    return joint


def release_grasp(plant, plant_context, model):
    """Open chain: arm welds off, the block held by its fixture (locked)."""
    for constraint in model.weld_constraints.values():
        plant.SetConstraintActiveStatus(plant_context, constraint, False)
    object_joint(plant, model).Lock(plant_context)


def close_grasp(plant, plant_context, model):
    """The grasp closes: arm welds on, fixture released."""
    for constraint in model.weld_constraints.values():
        plant.SetConstraintActiveStatus(plant_context, constraint, True)
    object_joint(plant, model).Unlock(plant_context)


def AddChoiController(builder, scenario, station, model):
    """Adds ChoiReference and ChoiDecouplingController; returns {name: system}.

    For the modes "open" and "switch" the run's context must be prepared too
    (``ChoiController.hooks``).
    """
    chain = MakeChainModel(scenario)
    schedule = make_schedule(scenario, chain.layout)
    controller = builder.AddNamedSystem(
        CONTROLLER_NAME,
        ChoiDecouplingController(chain.plant, chain.layout, choi_gains(scenario, chain.layout),
                                 closed=schedule.closed_at(0.0), model_owner=chain),
    )
    reference = builder.AddNamedSystem(REFERENCE_NAME, ChoiReference(schedule))
    for name in chain.layout.arm_names:
        builder.Connect(station.GetOutputPort(f"{name}.state_estimated"),
                        controller.GetInputPort(f"{name}.estimated_state"))
        builder.Connect(controller.GetOutputPort(f"{name}.actuation"),
                        station.GetInputPort(f"{name}.actuation"))
    builder.Connect(station.GetOutputPort(f"{OBJECT_NAME}.state_estimated"),
                    controller.GetInputPort("object.estimated_state"))
    builder.Connect(reference.get_output_port(), controller.GetInputPort("desired_state"))
    return {CONTROLLER_NAME: controller, REFERENCE_NAME: reference}


def prepare_context(built, root_context):
    """Puts the context in the state of an "open" or "switch" run at t = 0:
    the grasp released, the arms at their offset start, open-chain gains."""
    plant = built.model.plant
    plant_context = plant.GetMyMutableContextFromRoot(root_context)
    release_grasp(plant, plant_context, built.model)
    schedule = built.controllers[REFERENCE_NAME].schedule
    cc.set_choi_state(plant, plant_context, schedule.layout, schedule.arm_start(), np.zeros(schedule.layout.size()))
    controller = built.controllers[CONTROLLER_NAME]
    controller.set_closed(controller.GetMyMutableContextFromRoot(root_context), False)


def switch_to_closed(built, root_context):
    """The grasp closes (C §3: the object is detected and the gains change)."""
    plant = built.model.plant
    plant_context = plant.GetMyMutableContextFromRoot(root_context)
    close_grasp(plant, plant_context, built.model)
    controller = built.controllers[CONTROLLER_NAME]
    controller.set_closed(controller.GetMyMutableContextFromRoot(root_context), True)


class ChoiController(Controller):
    """Choi's dynamic decoupling of two arms (C 8-12), closed, open or switching."""

    config_type = ChoiConfig

    def validate(self, scenario, config):
        validate_choi(scenario, config)

    def label(self, scenario):
        c = scenario.controller.choi
        return f"choi/{c.mode}/{c.decoupling}"

    def check_path(self, scenario, model):
        layout = chain_layout_of(scenario, model)
        choi_gains(scenario, layout)
        make_schedule(scenario, layout)

    def add_systems(self, builder, scenario, station, model):
        return AddChoiController(builder, scenario, station, model)

    def hooks(self, scenario, built):
        c = scenario.controller.choi
        if c.mode == "closed":
            return RunHooks()
        events = []
        if c.mode == "switch":
            events.append((c.schedule.grasp_time, lambda root: switch_to_closed(built, root)))
        return RunHooks(prepare_context=lambda root: prepare_context(built, root), events=events)

    def metrics(self, scenario, built, log):
        return choi_metrics(scenario, built, log)

    def figures(self, scenario, built, log):
        return {"choi.png": choi_figure(scenario, built, log)}


CHOI = ChoiController()
