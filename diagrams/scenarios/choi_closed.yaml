# Choi's dynamic decoupling (C 8-12) on the closed chain: the two arms hold
# the block and carry it once round the reference circle (docs/scenarios.md), with the
# arm-arm decoupling of C 10-11. Gains: systems/choi/controller.py.
name: choi_closed
duration: 4.0
trajectory:
  type: circle
  revolutions: 1
controller:
  type: choi
  choi:
    mode: closed
    decoupling: arm_arm
    arm_damping: [0.3, 0.3, 0.3]
    arm_stiffness: [2.0, 2.0, 2.0]
    object_damping: [80.0, 80.0, 1.0]
    object_stiffness: [500.0, 500.0, 5.0]
