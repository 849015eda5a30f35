# Reliability (issue 6): a 200 g block (four times the paper's) on the
# paper's circle, with the paper's zero initial estimates.
name: reliability_heavy
duration: 15.0
log_period: 0.002
object:
  mass: 0.2
controller:
  type: kawasaki
  kawasaki:
    variant: adaptive
