"""The controller registry: the one place that knows which controllers exist.

``controller_for(scenario)`` gives the registry object (a
``diagrams.controller_base.Controller``) of ``scenario.controller.type``.
A new controller is one module with its object plus one line here, or, from
outside the package, ``register(name, controller)``.
"""

import difflib

from coopmanip.diagrams.config.errors import ScenarioError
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


def register(name, controller):
    """Adds (or replaces) the controller ``controller.type: name`` selects."""
    if not (isinstance(name, str) and name.isidentifier()):
        raise ValueError(f"a controller name must be an identifier, not {name!r}")
    CONTROLLERS[name] = controller


def unregister(name):
    """Removes a controller added with ``register``."""
    CONTROLLERS.pop(name, None)


def controller_for(scenario):
    """The registry object of ``scenario.controller.type``, its ``check``
    passed.

    Raises:
        ScenarioError: no such controller (with the nearest name), or the
            controller cannot run the scenario.
    """
    name = scenario.controller.type
    controller = CONTROLLERS.get(name)
    if controller is None:
        close = difflib.get_close_matches(str(name), list(CONTROLLERS), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ScenarioError("controller.type", name, f"is not a controller{hint}; have: {', '.join(CONTROLLERS)}")
    controller.check(scenario)
    return controller
