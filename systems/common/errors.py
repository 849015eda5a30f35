"""The error types the numerical layer raises (``diagrams/config/errors.py`` adds
the run-level ones and re-exports these, so the project has one list)."""


class KinematicsError(ValueError):
    """A pose an arm cannot take (out of reach, or near a singularity)."""


class RegressorDerivationError(RuntimeError):
    """An arm model the regressor derivation cannot parametrize."""


class ModelNotFoundError(FileNotFoundError):
    """A model file that is not where its package should have put it."""


class ArmModelError(ValueError):
    """An arm's model file that does not parse, or lacks what an arm needs
    (the named grasp frame, a chain of joints from its base to that frame)."""
