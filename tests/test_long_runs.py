"""Long runs in bounded memory: the log streamed to disk during the run
(diagrams/results/log_store.py) is the log the loggers would have held, bit for bit,
also when the run stops early, and the run's resident memory does not grow
with the simulated time.

The 10-minute measurement itself is ``python -m benchmarks.long_run`` (about
20 minutes of wall time), not a test.
"""

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from coopmanip.diagrams.config.errors import RunInterrupted
from coopmanip.diagrams.results.writer import INCOMPLETE_MARKER, collect_log
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import make_simulator, run_built, simulate

ROOT = Path(__file__).resolve().parents[1]
# The run loop's chunk (simulate.CHUNK_S): the loggers are drained
# after each.
CHUNK_S = 0.25
# The keys kawasaki_metrics adds to the log after the run (computed, not logged).
DERIVED = {"lyapunov.V", "object.wrench_external", "object.wrench_internal", "object.position_desired"}


def kawasaki(duration, **extra):
    scenario = load_scenario(name="kawasaki_experiment", text="{visualization: {record: false}}")
    scenario.duration = duration
    scenario.trajectory.revolutions = int(np.ceil(duration / scenario.trajectory.period))
    for key, value in extra.items():
        setattr(scenario, key, value)
    return scenario


def unstreamed_log(scenario):
    """The log as the loggers hold it at the end of a run never drained,
    advanced in the run loop's chunks."""
    built = MakeCooperativeDiagram(scenario)
    simulator, _ = make_simulator(scenario, built)
    simulator.Initialize()
    t = 0.0
    while t < scenario.duration - 1e-12:
        t = min(scenario.duration, t + CHUNK_S)
        simulator.AdvanceTo(t)
    return collect_log(built, simulator.get_context())


@pytest.fixture(scope="module")
def reference():
    """(scenario, log) of a 2 s kawasaki_experiment without streaming."""
    scenario = kawasaki(2.0)
    return scenario, unstreamed_log(scenario)


def assert_same_log(log, reference, samples=None):
    """``log`` holds every signal of ``reference`` (its first ``samples``
    samples), the same bits, shapes and dtypes, as plain arrays."""
    assert set(log) - DERIVED == set(reference)
    for name, expected in reference.items():
        expected = expected[:samples]
        got = log[name]
        assert type(got) is np.ndarray, name
        assert got.dtype == expected.dtype and got.shape == expected.shape, name
        assert np.array_equal(got, expected), name  # bit for bit: nothing is recomputed


@pytest.mark.slow
@pytest.mark.parametrize("where", ["beside the results", "temporary, in memory"])
def test_streamed_log_is_bit_identical(reference, tmp_path, where):
    scenario, expected = reference
    assert len(expected["time"]) == 4001  # t = 0 .. 2 s every 0.5 ms: 8 chunks drained
    spool_dir = tmp_path if where == "beside the results" else None
    log, summary, _ = run_built(scenario, MakeCooperativeDiagram(scenario), spool_dir=spool_dir)
    assert summary["complete"]
    # The spool's files are anonymous: never a trace of them beside the
    # results, and the maps stay readable once the spool is closed.
    assert list(tmp_path.iterdir()) == []
    assert_same_log(log, expected)
    log["time"][0] = -1.0  # writable like any log, and nothing written back
    assert expected["time"][0] == 0.0


def test_stopped_run_writes_the_log_so_far(reference, tmp_path):
    """Ctrl-C at t = 0.6 s (two chunks drained, the third half full): the
    incomplete log.npz is the first 0.6 s of the unstreamed log, and nothing
    else is beside it."""
    scenario, expected = reference
    stop = 0.6

    def interrupt(root):
        raise KeyboardInterrupt

    out_dir = tmp_path / "run"
    with pytest.raises(RunInterrupted) as caught:
        simulate(scenario, out_dir=out_dir, progress=None,
                 on_built=lambda built: built.events.append((stop, interrupt)))
    samples = round(stop / scenario.controller.control_period) + 1
    assert caught.value.log["time"][-1] == pytest.approx(stop, abs=1e-12)
    assert_same_log(caught.value.log, expected, samples)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    assert (out_dir / INCOMPLETE_MARKER).exists()
    with np.load(out_dir / "log.npz") as data:
        assert_same_log({k: data[k] for k in data.files}, expected, samples)


@pytest.mark.slow
def test_a_killed_run_leaves_no_spool(tmp_path):
    """SIGKILL in the middle of the run loop (after its first progress line,
    some chunks streamed): nothing is left beside the results, neither the
    results folder (never written) nor any spool."""
    process = subprocess.Popen(
        [sys.executable, "-m", "coopmanip.diagrams.cli.main", "simulate", "--duration", "20",
         "--out", str(tmp_path / "run"), "--scenario-text", "{visualization: {record: false}}"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        line = ""
        while not line.strip().startswith("t =") and time.monotonic() < deadline:
            line = process.stderr.readline()
            if not line and process.poll() is not None:
                break
        assert line.strip().startswith("t ="), line
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == -signal.SIGKILL
    assert list(tmp_path.iterdir()) == []


def status_kb(field):
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise KeyError(field)


@pytest.mark.slow
def test_memory_stays_flat_over_a_long_run(tmp_path):
    """10 s of kawasaki_experiment with every control tick logged: unstreamed,
    the loggers alone would grow by about 1.8 MB per simulated second
    (measured 2.5 MB/s of resident memory, their buffers doubling). Streamed, the loggers never hold more than a chunk and the
    resident memory does not grow with the simulated time."""
    scenario = kawasaki(10.0)
    built = MakeCooperativeDiagram(scenario)
    period = scenario.controller.control_period
    doubles = 1 + sum(logger.get_input_port().size() for logger in built.loggers.values())
    # Some 115 doubles (over 900 B) a sample at 2 kHz: 1.8 MB per simulated
    # second (the count grows with the signals the controllers export).
    unstreamed_growth_kb_per_s = doubles * 8 / period / 1024
    assert unstreamed_growth_kb_per_s > 1000.0
    probes = []
    held = []
    seen = set()

    def probe(root):
        probes.append((root.get_time(), status_kb("VmRSS")))
        held.append(max(logger.FindLog(root).num_samples() for logger in built.loggers.values()))
        seen.update(p.name for p in tmp_path.iterdir())

    # A probe every simulated second, half way through a chunk; the first 4 s
    # left out: the loggers' buffers, Drake's caches and numpy's pools settle.
    # Six probes over the 40 chunks of the last 6 s: unstreamed, the loggers
    # would add 11 MB between the first and the last.
    built.events.extend((t + 0.1, probe) for t in range(4, 10))
    log, summary, _ = run_built(scenario, built, spool_dir=tmp_path)
    assert summary["complete"] and len(log["time"]) == 20001
    assert max(held) <= round(CHUNK_S / period) + 1
    assert seen == set()  # streaming, yet nothing to clean up if the process dies
    t, rss = np.array(probes, dtype=float).T
    slope_kb_per_s = np.polyfit(t, rss, 1)[0]
    # Measured on 20 s: 0.2 kB/s, 4 kB from the lowest probe to the highest (the
    # allocator's noise, not the log). 50 kB/s is a margin of more than ten
    # and 3 % of what the loggers alone would add unstreamed.
    bound_kb_per_s = 50.0
    assert bound_kb_per_s < 0.05 * unstreamed_growth_kb_per_s
    assert slope_kb_per_s < bound_kb_per_s, (slope_kb_per_s, rss)
    assert rss.max() - rss.min() < 16 * bound_kb_per_s
