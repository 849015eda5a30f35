# k = 3: a third arm (a copy of arm A's model) holds the block's top face from
# above; the hold controller keeps the chain still.
name: three_arms_hold
duration: 2.0
trajectory:
  type: hold
controller:
  type: hold
arms:
  - name: arm_a
    model: package://coop/arms/arm_a.sdf
    base: [-0.12, 0.0]
    grasp: {position: [-0.022, 0.0], angle: 0.0}
    elbow: up
  - name: arm_b
    model: package://coop/arms/arm_b.sdf
    base: [0.12, 0.0]
    grasp: {position: [0.022, 0.0], angle: 3.141592653589793}
    elbow: up
  - name: arm_c
    model: package://coop/arms/arm_a.sdf
    base: [0.06, 0.30]
    grasp: {position: [0.0, 0.022], angle: -1.5707963267948966}
    elbow: up
