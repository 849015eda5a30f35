"""Numbers computed from a run's log (the arrays of ``log.npz``)."""

import numpy as np

from systems.grasp import rotate_planar


def grasp_violation(log, scenario, arm_kinematics):
    """Per arm, the distance (m) and angle (rad) between the wrist sensor
    frame and its grasp point on the block, at every log sample."""
    r_o = log["object.state_estimated"][:, :3]
    result = {}
    for arm in scenario.arms:
        kin = arm_kinematics[arm.name]
        n = kin.num_joints
        r_i = kin.forward(log[f"{arm.name}.state_estimated"][:, :n])
        p_oc = rotate_planar(r_o[:, 2], arm.grasp.position).T
        distance = np.linalg.norm(r_i[:, :2] - (r_o[:, :2] + p_oc), axis=1)
        angle = np.angle(np.exp(1j * (r_i[:, 2] - r_o[:, 2] - arm.grasp.angle)))
        result[arm.name] = (distance, np.abs(angle))
    return result


def rms(x, axis=0):
    x = np.asarray(x)
    return np.sqrt(np.mean(x * x, axis=axis))
