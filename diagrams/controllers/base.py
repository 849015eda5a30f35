"""What the rest of the project asks of a controller: the registry protocol.

Every controller (``none``, ``hold``, ``kawasaki``, ``choi``, or one a user
registers) is one object of a ``Controller`` subclass, listed once in
``diagrams/controllers/registry.py``. The loader, the builder, the run and the
reports ask it, and nothing else dispatches on ``controller.type``.

A controller owns its configuration: ``config_type`` (a dataclass, or None
for a controller without parameters) types its section of the scenario,
``controller.<name>`` in YAML and ``scenario.controller.<name>`` in code;
``task_spaces`` says where it runs; ``validate`` checks its section (and
what else it needs of the scenario) when it is the one selected.
"""

import dataclasses as dc


@dc.dataclass
class RunHooks:
    """What a controller changes about a run beyond its systems.

    Attributes:
        prepare_context: ``f(root_context)`` putting a new root context in the
            state the run starts from, or None.
        events: ``[(time, f(root_context))]``, changes the run makes at those
            times (Choi's grasp switch).
    """

    prepare_context: object = None
    events: list = dc.field(default_factory=list)


class Controller:
    """Base of the registry's controller objects; override what applies."""

    # The dataclass of the controller's section ``controller.<name>``
    # (defaults for every field; float, int, bool, str, list[...],
    # dict[str, ...] and nested dataclasses), or None: no section.
    config_type = None
    # The task spaces (``scenario.task_space``) the controller runs in.
    task_spaces = ("planar", "spatial")

    def config(self, scenario):
        """This controller's section of ``scenario`` (the selected one's:
        ``scenario.controller.<controller.type>``), an object of ``config_type``."""
        return scenario.controller.sections[scenario.controller.type]

    def validate(self, scenario, config):
        """Raises ScenarioError naming the first field of ``config`` (the
        scenario's ``controller.<name>``, already of ``config_type``; None
        without one) or of the scenario that this controller cannot run,
        before anything is built. The shared sections are already checked
        (diagrams/config/validation.py); the checks of
        diagrams/config/checks.py name the field as every other message
        (the section's path: ``f"controller.{scenario.controller.type}"``)."""

    def label(self, scenario):
        """The summary's ``controller`` entry, e.g. ``"kawasaki/adaptive"``."""
        return scenario.controller.type

    def check_path(self, scenario, model):
        """Raises ScenarioError if the desired motion takes an arm out of
        reach or near a singularity (``model``: the station's StationModel)."""

    def add_systems(self, builder, scenario, station, model):
        """Adds the controller's systems between the ``station`` ports (the
        station, or the sensor and actuator layer standing in for it).

        Returns:
            {name: system} of what it added.
        """
        raise NotImplementedError

    def hooks(self, scenario, built):
        """The RunHooks of a run of ``built`` (a CooperativeDiagram)."""
        return RunHooks()

    def metrics(self, scenario, built, log):
        """{key: value} the controller adds to the run's summary."""
        return {}

    def figures(self, scenario, built, log):
        """{file name: writer(path)} of the controller's figures."""
        return {}
