# Reliability (issue 6): the block is 50 % heavier (75 g) than the model the
# controller starts from (50 g, the nominal block), and so is its inertia;
# `--scenario-text "{object: {mass: 0.025}}"` makes both 50 % lower.
name: reliability_mass_mismatch
duration: 15.0
log_period: 0.002
object:
  # The true block: 75 g, and the inertia of a solid 30 x 30 mm box of that
  # mass (1.125e-5 kg m^2), 50 % above the nominal block's too.
  mass: 0.075
controller:
  type: kawasaki
  kawasaki:
    variant: adaptive
    # sigma_o^(0) = (m, I) of the nominal 50 g block.
    object_initial_estimate: [0.05, 7.5e-6]
