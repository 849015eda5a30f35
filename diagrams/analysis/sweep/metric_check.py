"""The study's metric names checked before the first sample runs.

A metric names an entry of a sample's result as the table flattens it
(``a.b`` for nested dicts, ``a[i]`` and ``a[-i]`` for lists). Which entries
a result has depends on the kind and the controller, so one short probe of
the study's first sample (its scenario for a few control periods, for
``simulate``; the analysis itself for an analysis) gives the names; a list
that grows with the run (a per-revolution entry, ``*_per_cycle_*``) has as
many entries as complete revolutions of the desired path the sample's
duration covers, which the scenario says. Each name of ``metrics`` and
``success`` must exist (the nearest one is suggested) and, for a list entry,
be within what the duration produces.
"""

import dataclasses as dc
import difflib
import math
import re

import numpy as np

from coopmanip.diagrams.analysis.sweep.kinds import KINDS, resolve_kind
from coopmanip.diagrams.analysis.sweep.sampling import load_sample_scenario, plain
from coopmanip.diagrams.config.errors import StudyError

# Control periods a simulate probe runs: enough for every metric to exist.
PROBE_PERIODS = 4
# Samples tried until one probe runs.
PROBE_SAMPLES = 3
_INDEXED = re.compile(r"(.*)\[(-?\d+)\]")


def result_shape(result):
    """({flattened scalar name}, {list name: length}) of a result."""
    scalars, lists = set(), {}

    def visit(name, value):
        value = plain(value)
        if isinstance(value, dict):
            for key, item in value.items():
                visit(f"{name}.{key}" if name else str(key), item)
        elif isinstance(value, (list, tuple, np.ndarray)):
            lists[name] = len(value)
            for i, item in enumerate(value):
                visit(f"{name}[{i}]", item)
        elif isinstance(value, complex):
            scalars.update({f"{name}.real", f"{name}.imag"})
        else:
            scalars.add(name)

    visit("", result)
    return scalars, lists


def covered_revolutions(scenario):
    """Complete revolutions of the desired path a run of ``scenario`` covers
    (what the per-revolution entries hold): a circle's, at most its count."""
    t = scenario.trajectory
    full = math.floor(scenario.duration / t.period + 1e-9)
    return min(full, max(1, t.revolutions)) if t.type == "circle" else full


def probe(study, tasks):
    """(the sample's scenario, the result shape) of the first of the study's
    first samples whose short probe runs; None if none does (a sample that
    fails is a row of the study, not a bad study: the check is left to
    the rows then)."""
    function = resolve_kind(study.kind)
    for task in tasks[:PROBE_SAMPLES]:
        try:
            scenario = load_sample_scenario(task)
            probe_scenario = scenario
            if function is KINDS["simulate"]:
                short = min(scenario.duration, PROBE_PERIODS * scenario.controller.control_period)
                probe_scenario = dc.replace(scenario, duration=short,
                                            visualization=dc.replace(scenario.visualization, record=False))
            return scenario, result_shape(function(probe_scenario))
        except Exception:  # noqa: BLE001, S112 - a failing sample is its row's business
            continue
    return None


def check_metrics(study, tasks):
    """Raises StudyError naming the first metric of ``metrics`` or
    ``success`` that a sample's result will not have (with the nearest
    name), or that its duration cannot produce."""
    names = [(f"metrics[{i}]", name) for i, name in enumerate(study.metrics)]
    names += [(f"success[{i}].metric", c.metric) for i, c in enumerate(study.success)]
    if not names or not tasks:
        return
    probed = probe(study, tasks)
    if probed is None:
        return
    sample, (scalars, lists) = probed
    for field, name in names:
        m = _INDEXED.fullmatch(name)
        base, index = (m.group(1), int(m.group(2))) if m else (name, None)
        if name in scalars or (index is None and base in lists):
            continue
        if index is None or base not in lists:
            known = sorted(scalars | set(lists))
            close = difflib.get_close_matches(name, known, n=1) or difflib.get_close_matches(base, known, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise StudyError(field, name, f"is not a metric of a '{study.kind}' sample{hint}")
        length = lists[base]
        if "per_cycle" in base:
            length = covered_revolutions(sample)
        if not (-length <= index < length):
            if "per_cycle" in base:
                t = sample.trajectory
                why = (f"a run of {sample.duration:g} s covers {length} complete revolution"
                       f"{'' if length == 1 else 's'} of the {t.period:g} s path: entry {index} does not exist")
            else:
                why = f"has {length} entries"
            raise StudyError(field, name, why)
