"""Closed-loop runs kept for the life of a fixture, so that several tests read
one simulation: ``RunCache(scenario_of).get(*args)`` simulates
``scenario_of(*args)`` on first use and returns (scenario, log, summary,
built) after that. Calls that name the same scenario share a run however
they spell it: the key is the arguments bound to ``scenario_of``'s signature,
defaults filled in (``get()`` and ``get("")`` are one run when the default
is ``""``)."""

import inspect

from coopmanip.diagrams.run.simulate import run


class RunCache:
    def __init__(self, scenario_of):
        self._scenario_of = scenario_of
        self._signature = inspect.signature(scenario_of)
        self._runs = {}

    def get(self, *args, **kwargs):
        bound = self._signature.bind(*args, **kwargs)
        bound.apply_defaults()
        key = tuple(bound.arguments.values())
        if key not in self._runs:
            scenario = self._scenario_of(*bound.args, **bound.kwargs)
            log, summary, built = run(scenario)
            self._runs[key] = scenario, log, summary, built
        return self._runs[key]
