# One scheme for both chains (C §3): the free arms (open-chain gains) move to
# the grasp while the block rests in its fixture; at grasp_time the welds
# close, the fixture lets go and the closed-chain gains (C 11) take over;
# then the arms carry the block to goal_pose. Run with `coop simulate --scenario choi_mode_switch`.
name: choi_mode_switch
duration: 5.0
trajectory:
  type: hold
controller:
  type: choi
  choi:
    mode: switch
    decoupling: arm_arm
    arm_damping: [0.3, 0.3, 0.3]
    arm_stiffness: [2.0, 2.0, 2.0]
    object_damping: [80.0, 80.0, 1.0]
    object_stiffness: [500.0, 500.0, 5.0]
    schedule:
      approach_offset:
        arm_a: [0.25, -0.3, 0.2]
        arm_b: [-0.25, 0.3, -0.2]
      approach_time: 1.0
      grasp_time: 1.5
      goal_pose: [0.02, 0.135, 0.15]
      carry_start: 2.0
      carry_time: 1.5
