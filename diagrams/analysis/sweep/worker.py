"""One sample, as a Dask worker runs it: the scenario from the sample's
text, the study's kind called on it, the result flattened into a journal row
(with the sample's resolved scenario, ``resolved_scenario``: the YAML that
``coop simulate --scenario-file`` reruns).

A sample that raises is a row with its error and traceback, never an
exception: a failing sample is a result of the study, not its end.
"""

import dataclasses as dc
import time
import traceback

import numpy as np

from coopmanip.diagrams.analysis.sweep.kinds import KINDS, resolve_kind
from coopmanip.diagrams.analysis.sweep.sampling import load_sample_scenario, plain
from coopmanip.diagrams.config.scenario import scenario_yaml
from coopmanip.diagrams.run.build import MakeCooperativeDiagram


def warm(task):
    """Pays a worker process's one-off costs before the study's first sample
    (the imports, and for a simulation the arm models and their regressors,
    which the process keeps): builds ``task``'s diagram once. Returns the
    seconds it took."""
    start = time.perf_counter()
    function = resolve_kind(task.kind)
    if function is KINDS["simulate"]:
        MakeCooperativeDiagram(load_sample_scenario(task))
    return time.perf_counter() - start


def run_sample(task):
    """Runs one sample (a SampleTask); returns its journal row."""
    start = time.perf_counter()
    row = {**task.identity(), "values": task.values, "resolved_scenario": ""}
    try:
        scenario = load_sample_scenario(task)
        row["resolved_scenario"] = scenario_yaml(scenario)
        result = resolve_kind(task.kind)(scenario)
        row.update(status="ok", error="", metrics=flatten(_as_dict(result)))
    except Exception as e:  # noqa: BLE001 - any failure of a sample is that sample's row
        row.update(status="failed", error=f"{type(e).__name__}: {e}", traceback=traceback.format_exc(),
                   metrics={})
    row["sample_wall_time_s"] = time.perf_counter() - start
    return row


def failed_row(task, error):
    """The row of a sample whose task never returned (its worker died, or it
    was cancelled)."""
    what = f"{type(error).__name__}: {error}" if isinstance(error, BaseException) else str(error)
    return {**task.identity(), "values": task.values, "resolved_scenario": "", "status": "failed", "error": what,
            "metrics": {}, "sample_wall_time_s": 0.0}


def _as_dict(result):
    if dc.is_dataclass(result):
        return dc.asdict(result)
    if hasattr(result, "_asdict"):
        return result._asdict()
    if isinstance(result, dict):
        return result
    raise TypeError(f"a sample's function must return a dict, not {type(result).__name__}")


def flatten(data, prefix=""):
    """{"a.b": x, "c[0]": y} of nested dicts and lists, JSON-ready: numpy
    scalars become Python's, a complex z becomes "z.real" and "z.imag",
    anything else that is not a number, string or None becomes its str()."""
    out = {}

    def visit(name, value):
        value = plain(value)
        if isinstance(value, dict):
            for key, item in value.items():
                visit(f"{name}.{key}" if name else str(key), item)
        elif isinstance(value, (list, tuple, np.ndarray)):
            for i, item in enumerate(value):
                visit(f"{name}[{i}]", item)
        elif isinstance(value, complex):
            out[f"{name}.real"], out[f"{name}.imag"] = value.real, value.imag
        elif value is None or isinstance(value, (bool, int, float, str)):
            out[name] = value
        else:
            out[name] = str(value)

    visit(prefix, data)
    return out
