"""A run's results on disk: the log, the summary, the atomic writer.

Everything a command writes goes through ``write_results``: into a temporary
sibling folder first, renamed into place only once complete (the summary
last of all), so a failed or killed run never leaves a folder that looks
complete. A stopped run's folder holds its log so far, a summary with
``"complete": false`` and an ``INCOMPLETE`` marker. Given the scenario, the
folder holds it resolved and the run's provenance too
(``diagrams/results/provenance.py``).
"""

import json
import math
import shutil
import tempfile
from pathlib import Path

import numpy as np

from coopmanip.diagrams.results.provenance import record_files

# Name of the marker file of a run that did not finish.
INCOMPLETE_MARKER = "INCOMPLETE"


def collect_log(built, root_context, *, spool=None, in_memory=False):
    """{"time": t, name: samples x size} from every logger of ``built``.

    Args:
        spool: the run's ``LogSpool`` (diagrams/results/log_store.py) when the run
            streamed its log to disk: the whole log then comes from it (the
            loggers hold only what was not yet drained), and the spool is
            removed.
        in_memory: with ``spool``, copy the arrays into memory instead of
            mapping the (removed) spool files.
    """
    if spool is not None:
        return spool.collect(root_context, in_memory=in_memory)
    log = {}
    for name, logger in built.loggers.items():
        data = logger.FindLog(root_context)
        if "time" not in log:
            log["time"] = data.sample_times().copy()
        log[name] = data.data().T.copy()
    return log


def finite_or_null(value):
    """``value`` with every NaN and infinity replaced by None (JSON null),
    through dicts, lists and numpy scalars and arrays."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite_or_null(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_null(v) for v in value]
    return value


def write_results(out_dir, log, summary, *, scenario=None, html=None, figures=None, files=None,
                  summary_name="summary.json"):
    """Writes the results into ``out_dir`` atomically: everything goes into a
    temporary sibling folder, renamed into place only once complete (the
    summary last of all). An existing ``out_dir`` is replaced then.

    Args:
        log: arrays for ``log.npz`` (nothing written if empty).
        summary: the JSON summary (NaN and infinities written as null).
        scenario: the scenario that produced the result, written resolved
            (``scenario.yaml``) with ``provenance.json``; None: neither.
        html: the meshcat replay, or None.
        figures: {file name: writer(path)}.
        files: {file name: text}.

    Returns:
        The resolved ``out_dir``.
    """
    out_dir = Path(out_dir).resolve()
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.partial-", dir=out_dir.parent))
    try:
        tmp.chmod(0o755)
        if log:
            np.savez(tmp / "log.npz", **log)
        if html is not None:
            (tmp / "recording.html").write_text(html)
        for name, text in {**(record_files(scenario) if scenario is not None else {}), **(files or {})}.items():
            (tmp / name).write_text(text)
        for name, writer in (figures or {}).items():
            writer(tmp / name)
        (tmp / summary_name).write_text(json.dumps(finite_or_null(summary), indent=2) + "\n")
        if out_dir.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.old-", dir=out_dir.parent))
            out_dir.rename(old / out_dir.name)
            tmp.rename(out_dir)
            shutil.rmtree(old)
        else:
            tmp.rename(out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out_dir


def write_incomplete_results(out_dir, stopped, *, scenario=None):
    """Writes a stopped run's log and summary (``"complete": false``) and an
    ``INCOMPLETE`` marker (and the resolved ``scenario``), atomically as
    every result."""
    log = {k: np.asarray(v) for k, v in (stopped.log or {}).items()}
    marker = f"{stopped}\nThis run did not finish: log.npz and summary.json stop at that time.\n"
    stopped.out_dir = write_results(out_dir, log, stopped.summary, scenario=scenario,
                                    files={INCOMPLETE_MARKER: marker})
    return stopped.out_dir
