"""What the rest of the project asks of a controller: the registry protocol.

Every controller (``none``, ``hold``, ``kawasaki``, ``choi``, or one a user
registers) is one object of a ``Controller`` subclass, listed once in
``diagrams/controllers/registry.py``. The builder, the run and the reports ask it, and
nothing else dispatches on ``controller.type``.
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

    def check(self, scenario):
        """Raises ScenarioError if ``scenario`` is not one this controller
        can run (beyond what ``validate`` checks), before anything is built."""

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
