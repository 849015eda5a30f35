"""Shared fixtures: the Kawasaki closed-loop runs several test modules read
(simulated once per session), progress lines for the long ones, and how the
suite is spread over two processes (pytest-xdist, ``-n 2 --dist loadgroup``:
the Makefile's ``make test``).

pytest captures file descriptor 2, so a line written to ``sys.__stderr__``
alone would only show with a failing test: ``progress_stream`` suspends the
capture for each line and writes it through pytest's terminal reporter, as
pytest's own live logging does, and the user sees a long fixture at work.
"""

import sys
import threading
import time

import pytest

from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run

_LOCK = threading.Lock()


class ProgressStream:
    """A text stream that shows each complete line written to it on the
    terminal, past pytest's capture, prefixed with ``label``; progress lines
    ("t = ...") at most every ``interval`` seconds."""

    def __init__(self, config, label, interval=10.0):
        self._capture = config.pluginmanager.getplugin("capturemanager")
        self._reporter = config.pluginmanager.getplugin("terminalreporter")
        self._label = label
        self._interval = interval
        self._last = -float("inf")
        self._partial = ""

    def write(self, text):
        self._partial += text
        *lines, self._partial = self._partial.split("\n")
        for line in lines:
            line = line.strip()
            if not line:
                continue
            if line.startswith("t ="):
                if time.monotonic() - self._last < self._interval:
                    continue
                self._last = time.monotonic()
            self.line(line)
        return len(text)

    def line(self, text):
        text = f"[{self._label}] {text}"
        with _LOCK:
            if self._capture is None or self._reporter is None:
                print(text, file=sys.__stderr__, flush=True)
                return
            with self._capture.global_and_fixture_disabled():
                self._reporter.ensure_newline()
                self._reporter.write_line(text)

    def flush(self):
        pass


# Test modules that read the same session runs (``kawasaki_runs``) run in one
# process, so that no run is simulated twice; every other module is a group
# of its own, so its module fixtures run once.
SHARED_RUNS = {"test_compare": "kawasaki_experiment_runs", "test_kawasaki_closed_loop": "kawasaki_experiment_runs",
               "test_readme_numbers": "kawasaki_experiment_runs"}
# The groups whose long runs dominate the suite (measured with --durations),
# started first so that none of them is what the other process waits for
# at the end.
LONGEST_FIRST = ("test_reliability", "kawasaki_experiment_runs", "test_spatial_kawasaki", "test_cross_checks",
                 "test_faults", "test_redundant_kawasaki_wired", "test_long_runs", "test_composite_wiring",
                 "test_friction_kawasaki", "test_bench", "test_cluster", "test_spatial_mixed", "test_examples",
                 "test_figures", "test_bumpless_return", "test_spatial_faults", "test_sweep", "test_guard",
                 "test_stability", "test_spatial_choi")


def _group(item):
    module = item.module.__name__.rpartition(".")[2]
    return SHARED_RUNS.get(module, module)


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Groups the tests for pytest-xdist's ``loadgroup`` (one group per
    module, the modules sharing runs together) and puts the longest first;
    without xdist only the order changes."""
    for item in items:
        item.add_marker(pytest.mark.xdist_group(_group(item)))
    rank = {group: i for i, group in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(_group(item), len(rank)))


@pytest.fixture(scope="session")
def progress_stream(pytestconfig):
    """``progress_stream(label)``: a ProgressStream for a long fixture."""
    return lambda label: ProgressStream(pytestconfig, label)


class KawasakiRuns:
    """Kawasaki runs of the paper's experiment (``kawasaki_experiment``),
    simulated on first use and kept for the session: ``get(variant, text,
    duration)`` returns (scenario, log, summary, built)."""

    def __init__(self, progress_stream):
        self._runs = {}
        self._progress = progress_stream

    def get(self, variant, text="", duration=15.0):
        key = (variant, text, duration)
        if key not in self._runs:
            scenario = load_scenario(text=[
                f"{{controller: {{kawasaki: {{variant: {variant}}}}}, duration: {duration}}}", text])
            progress = self._progress(f"kawasaki {variant} {text}".strip())
            progress.line(f"simulating {duration:g} s (once per session)")
            start = time.perf_counter()
            log, summary, built = run(scenario, progress=progress)
            progress.line(f"done in {time.perf_counter() - start:.0f} s")
            self._runs[key] = scenario, log, summary, built
        return self._runs[key]


@pytest.fixture(scope="session")
def kawasaki_runs(progress_stream):
    return KawasakiRuns(progress_stream)
