"""Robust modifications of the adaptation laws K 15 and K 28.

The paper's laws sigma^' = -Gamma Y^T s are pure integrators: with a
disturbance the regressor cannot explain (a biased force sensor, unmodelled
friction, noise) nothing stops the estimates from drifting. Two classical
remedies (Ioannou & Sun, "Robust Adaptive Control", ch. 8; Slotine & Li,
"Applied Nonlinear Control", §8.7), both off by default as in the paper:

- sigma-modification (leakage towards a prior sigma_0, here the initial
  estimate):

      sigma^' = -Gamma (Y^T s + sigma_gain (sigma^ - sigma_0)).

  The estimate stays in a ball around sigma_0 whose radius scales with the
  disturbance over sigma_gain; the price is a bias of the estimates (and of
  the tracking) even without disturbance. The leak rate is Gamma sigma_gain
  (1/s).

- projection onto a box [lower, upper]: after each explicit-Euler update
  the estimate is clipped into the box. For a box (a convex set whose
  normal cone is spanned by the active coordinates) this is the discrete
  form of the projection operator, and it never increases the distance to
  any sigma inside the box, so the Lyapunov argument of K 35-36 survives
  when the true parameters lie in it. Nothing changes while the estimate is
  inside.

``RobustAdaptation.step`` is what the discrete systems call once a control
period.
"""

import dataclasses as dc

import numpy as np

NONE = "none"
SIGMA_MODIFICATION = "sigma_modification"
PROJECTION = "projection"
TYPES = (NONE, SIGMA_MODIFICATION, PROJECTION)


def sigma_modification_rate(rate, sigma, sigma_0, Gamma, sigma_gain):
    """The sigma-modified rate: ``rate - Gamma sigma_gain (sigma - sigma_0)``,
    with ``rate = -Gamma Y^T s`` the paper's (Gamma a diagonal as a vector or
    a scalar)."""
    return np.asarray(rate) - np.asarray(Gamma) * sigma_gain * (np.asarray(sigma) - np.asarray(sigma_0))


def project_box(sigma, lower, upper):
    """The Euclidean projection of ``sigma`` onto the box [lower, upper]."""
    return np.minimum(np.maximum(np.asarray(sigma), lower), upper)


@dc.dataclass(frozen=True)
class RobustAdaptation:
    """One estimator's robust modification.

    The adaptation gain Gamma is not held here: the system that adapts holds
    it (with its other gains) and passes it to ``step``.

    Attributes:
        type: "sigma_modification" or "projection" ("none" is the paper's law).
        sigma_0: the prior of the sigma-modification (the initial estimate).
        sigma_gain: the sigma-modification gain (>= 0): a scalar, or a diagonal
            as a vector.
        lower, upper: the projection box.
    """

    type: str = NONE
    sigma_0: object = None
    sigma_gain: object = 0.0
    lower: object = None
    upper: object = None

    def __post_init__(self):
        if self.type not in TYPES:
            raise ValueError(f"robust adaptation type {self.type!r} is not one of {TYPES}")
        if self.type == SIGMA_MODIFICATION and self.sigma_0 is None:
            raise ValueError("sigma-modification needs sigma_0")
        if self.type == PROJECTION and (self.lower is None or self.upper is None):
            raise ValueError("projection needs lower and upper bounds")

    def step(self, sigma, increment, h, *, Gamma):
        """sigma^ after one explicit-Euler period ``h``, modified.

        Args:
            sigma: sigma^ now.
            increment: the paper's step h (-Gamma Y^T s), as the caller
                computes it (so that inside the box projection reproduces the
                paper's update bit for bit).
            h: the period.
            Gamma: the caller's adaptation gain (diagonal as a vector, or a
                scalar).
        """
        if self.type == SIGMA_MODIFICATION:
            return sigma + increment + h * sigma_modification_rate(
                0.0, sigma, self.sigma_0, Gamma, self.sigma_gain)
        if self.type == PROJECTION:
            return project_box(sigma + increment, self.lower, self.upper)
        return sigma + increment


def from_config(config, *, sigma_0, sigma_gain, lower, upper):
    """A RobustAdaptation from the scenario's ``controller.kawasaki.robust``,
    or None for "none" (the paper's law)."""
    if config.type == NONE:
        return None
    return RobustAdaptation(type=config.type, sigma_0=np.asarray(sigma_0, dtype=float),
                            sigma_gain=np.asarray(sigma_gain, dtype=float), lower=np.asarray(lower, dtype=float),
                            upper=np.asarray(upper, dtype=float))
