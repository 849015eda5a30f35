"""The run's signal log with bounded memory: Drake's VectorLogs streamed to disk.

A ``VectorLogSink`` keeps every sample of the run in memory (over 900 B a
control tick for kawasaki_experiment: 1.8 MB per simulated second at 0.5 ms),
and reading it back out copied all of it once more. ``LogSpool.drain``,
called by the run loop after every chunk, appends each logger's new samples
to a raw float64 file per signal and ``Clear()``s the log (which keeps its
capacity), so the process holds at most a chunk of samples whatever the
duration.
``LogSpool.collect`` drains the rest and maps the files back as the log
dict ``{"time": (N,), name: (N, size)}``: the same arrays, bit for bit, as
reading the loggers at the end of an undrained run.

The spool is a set of anonymous files (``tempfile.TemporaryFile``: unlinked
as soon as they are made) on the file system of the folder given: nothing of
it is ever visible on disk, and whatever ends the run, an error, Ctrl-C, a
SIGTERM or a SIGKILL, the kernel frees its space once the process (or the
last array mapped over it) lets go. The maps ``collect`` returns stay valid
after the spool is closed; ``collect(in_memory=True)`` copies the arrays into
memory instead, for callers that keep many logs (each mapped array holds a
file descriptor).
"""

import tempfile

import numpy as np


class LogSpool:
    """The samples of ``loggers`` ({name: VectorLogSink}) of one run (one
    root context), in anonymous files in ``folder`` (None: the temporary
    folder, which may be a tmpfs, that is memory)."""

    def __init__(self, loggers, *, folder=None):
        self._loggers = dict(loggers)
        # Signal: its size (None: the times); "time" first, as collect_log.
        self._sizes = {"time": None}
        self._sizes.update({name: logger.get_input_port().size() for name, logger in self._loggers.items()})
        # Open for the whole run, closed by close().
        self._files = {name: tempfile.TemporaryFile(dir=folder) for name in self._sizes}  # noqa: SIM115
        # Samples written per signal. Loggers of one diagram publish
        # together, but a run stopped inside a publish could leave them
        # apart: each signal keeps its own count, as reading the loggers did.
        self.counts = dict.fromkeys(self._sizes, 0)

    def _append(self, name, values):
        # Drake's data() is column-major (size, N), so its transpose is a
        # C-contiguous (N, size) view: written without a copy.
        self._files[name].write(np.ascontiguousarray(values, dtype=np.float64).data)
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
        ``in_memory``); the spool is closed."""
        try:
            self.drain(root_context)
            if not self._loggers:
                return {}
            log = {}
            for name, size in self._sizes.items():
                shape = (self.counts[name],) if size is None else (self.counts[name], size)
                log[name] = _read(self._files[name], shape, in_memory)
            return log
        finally:
            self.close()

    def close(self):
        """Frees the spool (idempotent); maps returned earlier stay valid."""
        for f in self._files.values():
            f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _read(f, shape, in_memory):
    f.flush()
    if shape[0] == 0:
        return np.empty(shape)
    if in_memory:
        f.seek(0)
        return np.fromfile(f, dtype=np.float64, count=int(np.prod(shape))).reshape(shape)
    # "c": writable like the arrays of an undrained run, never written back.
    # The map holds its own descriptor of the file, and the plain ndarray
    # view keeps the map alive through its base.
    return np.memmap(f, dtype=np.float64, mode="c", shape=shape).view(np.ndarray)
