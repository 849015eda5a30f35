# Choi's scheme on the open chain (C §3): the grasp is released, the block
# sits in its fixture, and the two free arms move with the off-diagonal gains
# zero from an offset start to their grasp configuration and hold there.
# The grasp is released in the plant context before the run.
name: choi_open
duration: 2.0
trajectory:
  type: hold
controller:
  type: choi
  choi:
    mode: open
    arm_damping: [0.3, 0.3, 0.3]
    arm_stiffness: [2.0, 2.0, 2.0]
    schedule:
      approach_offset:
        arm_a: [0.25, -0.3, 0.2]
        arm_b: [-0.25, 0.3, -0.2]
      approach_time: 1.0
