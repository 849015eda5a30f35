"""The arm kinds of a scenario: each arm entry (``ArmConfig``) as a systems/arms/arm_kind.py ``ArmKind``.

``arm_kind(arm, task_space)`` is what the station, the controllers and the
reports ask for an arm: its own-model plant, kinematics, regressor, start IK
and limits. Kinds are cached by what defines them (the model file, tool frame
and offset; the base, the seed, the elbow branch and the name), and their
``ArmModel`` by the model file and tool frame: a model file is read, and its
regressor derived, once per process however many arms and stations use it (a
sweep's later samples reuse them). Both are immutable once built.

Bad input is named by its field (``arms_of``): a model file that does not
exist or does not parse (``arms[i].model``), a tool frame the model does not
have (``arms[i].tool_frame``), an IK seed of the wrong length
(``arms[i].ik_guess``).
"""

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.systems.arms.arm_kind import ArmKind
from coopmanip.systems.arms.arm_model import ArmModel, ToolFrameError
from coopmanip.systems.common.errors import ArmModelError, KinematicsError, ModelNotFoundError

_MODELS = {}
_KINDS = {}


def _model_key(arm):
    return (arm.model, arm.tool_frame, tuple(float(v) for v in arm.tool_offset))


def arm_model(arm):
    """The ``ArmModel`` of an arm entry (cached)."""
    key = _model_key(arm)
    if key not in _MODELS:
        _MODELS[key] = ArmModel(arm.model, tool_frame=arm.tool_frame, tool_offset=arm.tool_offset)
    return _MODELS[key]


def arm_kind(arm, task_space):
    """The ``ArmKind`` of an arm entry in ``task_space`` (cached; module docstring).

    Raises:
        ModelNotFoundError, ArmModelError (ToolFrameError), KinematicsError:
            as ``ArmModel`` and ``ArmKind`` (``arms_of`` names the field).
    """
    key = (task_space.name, arm.name, _model_key(arm), tuple(float(v) for v in arm.base),
           tuple(float(v) for v in arm.ik_guess), arm.elbow)
    if key not in _KINDS:
        _KINDS[key] = ArmKind(arm_model(arm), name=arm.name, task_space=task_space, base=arm.base,
                              ik_guess=arm.ik_guess, elbow=arm.elbow)
    return _KINDS[key]


def arms_of(scenario):
    """{arm name: ArmKind} of every arm of the scenario, in order.

    Raises:
        ScenarioError: naming ``arms[i].model``, ``arms[i].tool_frame`` or
            ``arms[i].ik_guess`` and its value.
    """
    task_space = task_space_of(scenario)
    kinds = {}
    for i, arm in enumerate(scenario.arms):
        try:
            kinds[arm.name] = arm_kind(arm, task_space)
        except ToolFrameError as e:
            raise ScenarioError(f"arms[{i}].tool_frame", arm.tool_frame, str(e)) from None
        except (ModelNotFoundError, ArmModelError) as e:
            raise ScenarioError(f"arms[{i}].model", arm.model, str(e)) from None
        except KinematicsError as e:
            raise ScenarioError(f"arms[{i}].ik_guess", list(arm.ik_guess), str(e)) from None
    return kinds


def MakeArmPlant(arm, task_space):
    """A new continuous plant of one arm alone, welded at its base: the model
    an arm's own controller has of its arm (nothing of the others)."""
    return arm_kind(arm, task_space).make_plant()
