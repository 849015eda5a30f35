"""The planar arm reference of K 23 compiled (numba), for the compiled law.

``PlanarTaskSpace.arm_reference_motion`` on Python floats is the form the
task space gives the generic code path (systems/kawasaki/terms.py
``arm_reference_terms``); this is the same arithmetic, operation for
operation and in the same order, so that the compiled law of
systems/kawasaki/law_kernel.py can take the reference inside its one call
instead of receiving it from Python:

    e_o   = r^d - r (the angle wrapped into (-pi, pi])       (K 13)
    r'_or = r'^d + rho e_o,  r''_or = r''^d + rho (r'^d - r')
    p     = R(theta) p^O
    r'_ir = W_i^T r'_or,  r''_ir = W_i^T r''_or + (d/dt W_i^T) r'_or   (K 23)

``tests/test_fast_paths.py`` holds it equal to the Python form bit for bit,
across the wrap of the angle error. Compiled once per installation
(``cache=True``).
"""

import math

import numba
import numpy as np


@numba.njit(cache=True)
def arm_reference(r, v, r_d, v_d, a_d, rho, p_object):
    """(r'_ir, r''_ir) of the object pose r = (x, z, theta) and twist v, the
    desired pose, twist and acceleration, rho and the grasp point p^O."""
    e_theta = r_d[2] - r[2]
    # Python's float % takes the divisor's sign, as numba's does: the wrap
    # of rotations.wrap_angle, exact inside.
    if not -math.pi < e_theta <= math.pi:
        e_theta = math.pi - (math.pi - e_theta) % (2 * math.pi)
    e_x, e_z = r_d[0] - r[0], r_d[1] - r[1]
    x, z, w = v_d[0] + rho * e_x, v_d[1] + rho * e_z, v_d[2] + rho * e_theta
    a_x, a_z, a_w = a_d[0] + rho * (v_d[0] - v[0]), a_d[1] + rho * (v_d[1] - v[1]), a_d[2] + rho * (v_d[2] - v[2])
    c, s = math.cos(r[2]), math.sin(r[2])
    p_x, p_z = c * p_object[0] - s * p_object[1], s * p_object[0] + c * p_object[1]
    turn = w * v[2]
    rd_r = np.empty(3)
    rd_r[0], rd_r[1], rd_r[2] = x - w * p_z, z + w * p_x, w
    rdd_r = np.empty(3)
    rdd_r[0], rdd_r[1], rdd_r[2] = a_x - a_w * p_z - turn * p_x, a_z + a_w * p_x - turn * p_z, a_w
    return rd_r, rdd_r
