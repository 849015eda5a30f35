"""The object's rigid-body model in regressor form (K 6-7, docs/kawasaki.md).

Planar: M_o = diag(m, m, I), C_o = 0, g_o = (0, m g, 0), sigma_o = (m, I), and
M_o v' + C_o v + g_o = Y_o(v') sigma_o with
Y_o = [[v'_x, 0], [v'_z + g, 0], [0, v'_theta]].
"""

import numpy as np

STANDARD_GRAVITY = 9.81


def object_regressor(vd, gravity=STANDARD_GRAVITY):
    """Y_o (3 x 2) of K 7 for the planar object; it depends on v' alone."""
    return np.array([[vd[0], 0.0], [vd[1] + gravity, 0.0], [0.0, vd[2]]])


def object_mass_matrix(sigma_o):
    """M_o = diag(m, m, I)."""
    m, inertia = sigma_o
    return np.diag([m, m, inertia])
