"""The controller registry: the one place that knows which controllers exist.

An entry is a ``Controller`` object (``diagrams/controllers/base.py``) under its
name: its systems, and its configuration (``config_type``, the dataclass of
its section ``controller.<name>``), the task spaces it runs in and its own
validation. ``section_types()`` gives the loader the sections to type
(``diagrams/run/scenarios.py``), ``validate_controller(scenario)`` checks the
selected controller's section, and ``controller_for(scenario)`` gives the
object the builder asks. A new controller is one module with its object plus
one line here, or, from outside the package, ``register(name, controller)``:
it gets its YAML section, checked like the shipped ones.
"""

import difflib

from coopmanip.diagrams.config.checks import require
from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.typed_yaml import check_schema
from coopmanip.diagrams.controllers.choi.wiring import CHOI
from coopmanip.diagrams.controllers.hold import HOLD
from coopmanip.diagrams.controllers.kawasaki.wiring import KAWASAKI
from coopmanip.diagrams.controllers.none import NONE

CONTROLLERS = {
    "none": NONE,
    "hold": HOLD,
    "kawasaki": KAWASAKI,
    "choi": CHOI,
}
# Names a section may not take: the shared fields of ``controller``.
_SHARED_FIELDS = ("type", "control_period", "internal_force", "sections")


def register(name, controller):
    """Adds (or replaces) the controller ``controller.type: name`` selects;
    its ``config_type`` (if any) is its section ``controller.<name>``.

    Raises:
        ValueError: a name that is not an identifier or is a shared field.
        TypeError: a ``config_type`` the scenario's YAML cannot hold.
    """
    if not (isinstance(name, str) and name.isidentifier()):
        raise ValueError(f"a controller name must be an identifier, not {name!r}")
    if name in _SHARED_FIELDS:
        raise ValueError(f"'{name}' is a shared field of the controller section, not a controller name")
    if controller.config_type is not None:
        check_schema(controller.config_type, f"controller.{name}")
    CONTROLLERS[name] = controller


def unregister(name):
    """Removes a controller added with ``register``."""
    CONTROLLERS.pop(name, None)


def section_types():
    """{name: config dataclass} of every registered controller with a section."""
    return {name: c.config_type for name, c in CONTROLLERS.items() if c.config_type is not None}


def controller_named(name):
    """The registry object of ``name``.

    Raises:
        ScenarioError: no such controller (with the nearest name).
    """
    controller = CONTROLLERS.get(name)
    if controller is None:
        close = difflib.get_close_matches(str(name), list(CONTROLLERS), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ScenarioError("controller.type", name, f"is not a controller{hint}; have: {', '.join(CONTROLLERS)}")
    return controller


def validate_controller(scenario):
    """Checks the selected controller against ``scenario``: it exists, runs
    in the scenario's task space, and its own validation passes its section.
    Returns its registry object.

    Raises:
        ScenarioError: naming the field.
    """
    name = scenario.controller.type
    controller = controller_named(name)
    spaces = controller.task_spaces
    require(scenario.task_space in spaces, "controller.type", name,
            f"runs in the {' and '.join(spaces)} task space{'s' if len(spaces) > 1 else ''}, "
            f"not in the {scenario.task_space} one")
    config = None
    if controller.config_type is not None:
        config = scenario.controller.sections.get(name)
        require(isinstance(config, controller.config_type), f"controller.{name}", config,
                f"must be a {controller.config_type.__name__} (a scenario made in code has the shipped "
                "controllers' sections only: load it with load_scenario, diagrams/run/scenarios.py, "
                "or set scenario.controller.sections)")
    controller.validate(scenario, config)
    return controller


def controller_for(scenario):
    """The registry object of ``scenario.controller.type``, its validation
    passed (``validate_controller``)."""
    return validate_controller(scenario)
