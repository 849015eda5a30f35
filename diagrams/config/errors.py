"""The project's error types and the exit codes the command line gives them.

- ``ScenarioError`` (and ``StudyError``, ``ScenarioTypeError``): bad input,
  found before anything runs or is written. Exit code 2.
- ``RunStopped``: a run that ended before its duration, carrying its log so
  far. ``DivergenceError`` (the divergence guard, or a failure of the
  simulation itself: the plant refusing a NaN, a singular solve in a diverged
  loop) exits 1; ``RunInterrupted`` (Ctrl-C) exits 130; ``RunCrashed`` (a
  programming error inside a system: a ``TypeError``, an ``IndexError``...)
  exits 3 and prints its traceback, since it is a bug to fix, not a physical
  outcome.
"""

from coopmanip.systems.common.errors import (
    ArmModelError,
    KinematicsError,
    ModelNotFoundError,
    RegressorDerivationError,
)

# The numerical layer's errors, listed here too so that this module is the
# project's one list of error types.
__all__ = [
    "EXIT_BAD_INPUT", "EXIT_INTERRUPTED", "EXIT_PROGRAMMING_ERROR", "EXIT_RUN_FAILED",
    "ArmModelError", "DivergenceError", "KinematicsError", "ModelNotFoundError", "RegressorDerivationError",
    "RunCrashed", "RunInterrupted", "RunStopped", "ScenarioError", "ScenarioTypeError", "StudyError",
]

EXIT_BAD_INPUT = 2
# A run the divergence guard (or the simulation) stopped; its log so far is
# written, marked incomplete.
EXIT_RUN_FAILED = 1
# A programming error inside a run (its traceback is printed; the log so far
# is written, marked incomplete).
EXIT_PROGRAMMING_ERROR = 3
# Ctrl-C (SIGINT), as shells report it.
EXIT_INTERRUPTED = 130


class ScenarioError(ValueError):
    """An input field holds a value the project cannot run with."""

    def __init__(self, field, value, why):
        super().__init__(f"scenario field '{field}' = {value!r}: {why}")
        self.field = field
        self.value = value


class ScenarioTypeError(ScenarioError):
    """A scenario field given a value of the wrong type (a word for a number,
    a number for a list): "controller.kawasaki.rho: expected a number, got
    'fast'", and where the text came from."""

    def __init__(self, field, value, expected, *, source=None):
        shown = repr(value)
        if len(shown) > 60:
            shown = shown[:57] + "..."
        where = f" (in {source})" if source else ""
        ValueError.__init__(self, f"{field}: expected {expected}, got {shown}{where}")
        self.field = field
        self.value = value
        self.expected = expected


class StudyError(ScenarioError):
    """A study file or option holds a value the sweep cannot run with."""

    def __init__(self, field, value, why):
        what = "option" if field.startswith("--") else "study field"
        ValueError.__init__(self, f"{what} '{field}' = {value!r}: {why}")
        self.field = field
        self.value = value


class RunStopped(BaseException):
    """A run that ended before its duration, with what it had logged.

    Raised as one of its kinds: ``DivergenceError`` (a RuntimeError),
    ``RunCrashed`` (a RuntimeError, with the original exception as its
    cause) or ``RunInterrupted`` (a KeyboardInterrupt, which ``except
    Exception`` does not swallow).
    """

    exit_code = EXIT_RUN_FAILED

    def __init__(self, message, *, time, signal, log=None, summary=None, built=None):
        super().__init__(message)
        self.time = time
        self.signal = signal
        self.log = log
        self.summary = summary
        self.built = built
        # Where its incomplete results were written, if they were.
        self.out_dir = None


class DivergenceError(RunStopped, RuntimeError):
    """The divergence guard (or a failure inside the simulation) stopped a run."""


class RunCrashed(RunStopped, RuntimeError):
    """A programming error inside a run; ``__cause__`` is the original."""

    exit_code = EXIT_PROGRAMMING_ERROR


class RunInterrupted(RunStopped, KeyboardInterrupt):
    """A run stopped by SIGINT (Ctrl-C); still a KeyboardInterrupt."""

    exit_code = EXIT_INTERRUPTED
