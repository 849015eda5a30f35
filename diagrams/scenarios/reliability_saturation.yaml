# Reliability (issue 6): joint torque limits of 0.4 N m. Holding the block
# asks up to 0.39 N m of arm_b's second joint on the circle and more in the
# first tenth of a second, when the wrist sensors have not read the grasp yet
# and the force terms of K 23 kick: the summary's `torque_saturation` says
# when and where the commands were clipped.
name: reliability_saturation
duration: 6.0
log_period: 0.002
trajectory:
  revolutions: 2
controller:
  type: kawasaki
  kawasaki:
    variant: adaptive
actuators:
  # N m per joint, every arm.
  torque_limit: {all: [0.4, 0.4, 0.4]}
