"""The run's signal log with bounded memory: Drake's VectorLogs streamed to disk.

A ``VectorLogSink`` keeps every sample of the run in memory (848 B a control
tick for kawasaki_experiment: 1.7 MB per simulated second at 0.5 ms), and
reading it back out copied all of it once more. ``LogSpool.drain``, called by
the run loop after every chunk, appends each logger's new samples to a raw
float64 file per signal and ``Clear()``s the log (which keeps its capacity),
so the process holds at most a chunk of samples whatever the duration.
``LogSpool.collect`` drains the rest and maps the files back as the log
dict ``{"time": (N,), name: (N, size)}``: the same arrays, bit for bit, as
reading the loggers at the end of an undrained run.

The spool is a hidden folder; it is gone once ``collect`` returns (or
``close`` runs, on any failure): the maps it returns stay valid because an
unlinked file lives on while it is mapped (POSIX), and the disk is freed when
the last array over it is dropped. ``collect(in_memory=True)`` copies the
arrays into memory instead, for callers that keep many logs (each mapped
array holds a file descriptor).
"""

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np


class LogSpool:
    """The samples of ``loggers`` ({name: VectorLogSink}) of one run (one
    root context), on disk in a new folder under ``folder`` (None: the
    temporary folder)."""

    def __init__(self, loggers, *, folder=None, prefix=".log-spool-"):
        self._loggers = dict(loggers)
        self._sizes = {name: logger.get_input_port().size() for name, logger in self._loggers.items()}
        self.folder = Path(tempfile.mkdtemp(prefix=prefix, dir=folder))
        # One file per signal, by position: logger names hold dots and
        # brackets, and two names must never map to one file.
        self._paths = {"time": self.folder / "time.f64"}
        self._paths.update({name: self.folder / f"{i:03d}.f64" for i, name in enumerate(self._loggers)})
        self._files = {}
        # Samples written per signal. Loggers of one diagram publish
        # together, but a run stopped inside a publish could leave them
        # apart: each signal keeps its own count, as reading the loggers did.
        self.counts = dict.fromkeys(self._paths, 0)

    def _append(self, name, values):
        f = self._files.get(name)
        if f is None:
            f = self._files[name] = open(self._paths[name], "wb")  # noqa: SIM115 - open for the run
        # Drake's data() is column-major (size, N), so its transpose is a
        # C-contiguous (N, size) view: written without a copy.
        f.write(np.ascontiguousarray(values, dtype=np.float64).data)
        self.counts[name] += len(values)

    def drain(self, root_context):
        """Moves every logger's samples so far (in ``root_context``) to disk
        and clears the loggers."""
        first = True
        for name, logger in self._loggers.items():
            log = logger.FindMutableLog(root_context)
            if first:  # the first logger's times, as collect_log took them
                if log.num_samples():
                    self._append("time", log.sample_times())
                first = False
            if log.num_samples():
                self._append(name, log.data().T)
                log.Clear()  # after the write: data() is a view into the log

    def collect(self, root_context, *, in_memory=False):
        """The whole log, ``{"time": t, name: samples x size}`` (plain
        ndarrays: copy-on-write maps of the spool, or copies in memory with
        ``in_memory``); the spool is removed."""
        try:
            self.drain(root_context)
            self._close_files()
            if not self._loggers:
                return {}
            log = {}
            for name in self._paths:
                shape = (self.counts[name],) if name == "time" else (self.counts[name], self._sizes[name])
                log[name] = _read(self._paths[name], shape, in_memory)
            return log
        finally:
            self.close()

    def _close_files(self):
        for f in self._files.values():
            f.close()
        self._files = {}

    def close(self):
        """Removes the spool (idempotent); maps returned earlier stay valid."""
        self._close_files()
        shutil.rmtree(self.folder, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _read(path, shape, in_memory):
    if shape[0] == 0 or not os.path.exists(path):
        return np.empty(shape)
    if in_memory:
        return np.fromfile(path, dtype=np.float64).reshape(shape)
    # "c": writable like the arrays of an undrained run, never written back.
    # The plain ndarray view keeps the map alive through its base.
    return np.memmap(path, dtype=np.float64, mode="c", shape=shape).view(np.ndarray)
