"""Two arms and one object as a closed kinematic chain, in either task space (C 1-7, docs/choi.md).

Pure functions over a ``MultibodyPlant`` at a context (double or AutoDiffXd)
and over Choi's coordinates

    x = (q_1, q_2, x_0)  (n_1 + n_2 + m),  x' = (q_1', q_2', x_0'),

n_i joints of arm i (n_i >= m: a redundant arm has n_i > m), m and x_0 those
of the task space (systems/common/task_space.py: x_0 is the object's pose
vector, its velocity coordinates the object's twist, linear first,
docs/conventions.md; the object joint's own coordinates are reordered by the
task space's ``object_joint_order``). Wherever x is differentiated or
multiplied (alpha_x, M, P, R, the gains) it is in velocity coordinates. They
give the terms of C 2

    M(x) x'' = u - C(x, x') + G(x) F,

with M = blockdiag(H_1, H_2, M_0), C the bias (Coriolis, gravity and joint
damping: everything but actuation and grasp forces), F = (F_1, F_2) the
grasp wrenches **on the arms** (Choi's sign, opposite of Kawasaki's), and
G, the constraint alpha(x) of C 3-4, alpha_x and alpha_x' from the arms'
kinematics (``systems.choi.chain_kinematics``); and the constrained dynamics
of C 6-7 as corrected by docs/choi.md,

    x'' = P (u - C) - R x',
    P = M^{-1} [I - G (alpha_x M^{-1} G)^{-1} alpha_x M^{-1}],
    R = M^{-1} G (alpha_x M^{-1} G)^{-1} alpha_x',

for any block sizes. Since alpha_x = blockdiag(L_1^{-1}, L_2^{-1}) G^T holds
everywhere (the grasp vectors are taken through each arm's own kinematics),
P G = 0 identically, P is symmetric and P = N (N^T M N)^{-1} N^T for any
basis N of null(alpha_x) (``chain_kinematics.manifold_basis``, of dimension
m + sum_i (n_i - m): the object's motion and each arm's self-motion).

The open chain (two free arms, no object) has x = (q_1, q_2), P = M^{-1} and
R = 0 (docs/choi.md).

Every function here accepts float or AutoDiffXd arrays (numpy ``object``
arrays); ``chain_terms_from`` also stacks of states (float, x of shape
(..., n_1 + n_2 + m)): the stability analysis evaluates a grid of
configurations in one pass. Nothing is cached and nothing is mutated except
the context given to ``set_choi_state`` or ``mass_matrices``.
"""

import dataclasses as dc
import functools

import numpy as np

from coopmanip.systems.choi import chain_kinematics as ck
from coopmanip.systems.choi.arm_chains import arm_chain


@dc.dataclass(frozen=True)
class ChainLayout:
    """Where two arms and the object sit in a plant, and their kinematics.

    Attributes:
        arm_names: the arms, in Choi's order (arm 1, arm 2).
        arm_q: per arm, the plant position indices of its joints.
        arm_v: per arm, the plant velocity indices of its joints.
        object_q: plant position indices of x_0, in the task space's
            pose-vector order.
        object_v: plant velocity indices of x_0', in its twist order.
        kinematics: per arm, the station's kinematics object (its inverse
            kinematics is the schedule's).
        chains: per arm, its grasp kinematics for any scalar
            (systems/choi/arm_chains.py).
        grasp_positions: per arm, p_oci^O in the object frame (the task
            space's position entries).
        grasp_orientations: per arm, the grasp frame's orientation in the
            object frame, in the task space's terms (planar the angle,
            spatial R_OC).
        joint_damping: per arm, the viscous damping of its joints (N m s/rad).
        num_positions: the plant's number of positions.
        num_velocities: the plant's number of velocities.
        task_space: systems/common/task_space.py's task space.
    """

    arm_names: tuple
    arm_q: tuple
    arm_v: tuple
    object_q: np.ndarray
    object_v: np.ndarray
    kinematics: tuple
    chains: tuple
    grasp_positions: tuple
    grasp_orientations: tuple
    joint_damping: tuple
    num_positions: int
    num_velocities: int
    task_space: object

    # Cached (``functools.cached_property`` writes the instance's __dict__,
    # which a frozen dataclass allows): the control tick asks a dozen times.
    @functools.cached_property
    def arm_sizes(self):
        """(n_1, n_2): the joints of each arm."""
        return tuple(len(q) for q in self.arm_q)

    @property
    def n(self):
        """The joints of each arm when both have as many.

        Raises:
            ValueError: the arms have different numbers of joints.
        """
        n1, n2 = self.arm_sizes
        if n1 != n2:
            raise ValueError(f"the arms have {n1} and {n2} joints: no common n (use arm_sizes)")
        return n1

    @property
    def m(self):
        """Task dimension m."""
        return self.task_space.m

    @functools.cached_property
    def num_arm_joints(self):
        """n_1 + n_2."""
        return sum(self.arm_sizes)

    @functools.cached_property
    def _offsets(self):
        n1, n2 = self.arm_sizes
        return (0, n1, n1 + n2, n1 + n2 + self.m)

    def offsets(self, closed=True):
        """Start of each block of x, and its end: (0, n_1, n_1 + n_2[, n_1 + n_2 + m])."""
        return self._offsets if closed else self._offsets[:3]

    def size(self, closed=True):
        """Length of x: n_1 + n_2 + m closed, n_1 + n_2 open."""
        return self.num_arm_joints + (self.m if closed else 0)

    @functools.cached_property
    def _plant_indices(self):
        """{(closed, "q" or "v"): the plant indices of x or x' (read-only)},
        and {closed: np.ix_ of the velocity indices}: made once, the control
        tick reads them three times."""
        out = {}
        for closed in (True, False):
            for which, arms, obj in (("q", self.arm_q, self.object_q), ("v", self.arm_v, self.object_v)):
                idx = np.concatenate(list(arms) + ([obj] if closed else []))
                idx.setflags(write=False)
                out[closed, which] = idx
            out[closed, "ix"] = np.ix_(out[closed, "v"], out[closed, "v"])
        return out

    @functools.cached_property
    def joint_damping_vector(self):
        """The viscous damping of every plant velocity (zero off the arms), read-only."""
        damping = np.zeros(self.num_velocities)
        for vi, d in zip(self.arm_v, self.joint_damping):
            damping[vi] = d
        damping.setflags(write=False)
        return damping


def chain_layout(plant, *, arm_names, arm_instances, object_instance, kinematics, grasp_frames, task_space):
    """Builds the ChainLayout of two arms and an object in ``plant``.

    Args:
        plant: a finalized MultibodyPlant (any scalar type).
        arm_names: the two arms' names, in Choi's order.
        arm_instances: {name: ModelInstanceIndex}.
        object_instance: the object's ModelInstanceIndex (its one joint with
            m velocities, coordinates in the task space's
            ``object_joint_order``).
        kinematics: {name: the station's kinematics object of the arm}.
        grasp_frames: {name: X_OC}, the grasp frame in the object frame.
        task_space: the station's task space.

    Raises:
        ValueError: not two arms, or an arm with fewer than m joints.
    """
    if len(arm_names) != 2:
        raise ValueError(f"Choi's closed chain has two arms, not {len(arm_names)}")
    m = task_space.m
    arm_q, arm_v, damping = [], [], []
    for name in arm_names:
        joints = [plant.get_joint(j) for j in plant.GetJointIndices(arm_instances[name])]
        joints = [j for j in joints if j.num_velocities() == 1]
        arm_q.append(np.array([j.position_start() for j in joints]))
        arm_v.append(np.array([j.velocity_start() for j in joints]))
        damping.append(np.array([float(j.default_damping()) for j in joints]))
        if len(joints) < m:
            raise ValueError(f"arm {name} has {len(joints)} joints; the {task_space.name} chain needs at least {m}")
    (obj,) = [plant.get_joint(j) for j in plant.GetJointIndices(object_instance)
              if plant.get_joint(j).num_velocities() == m]
    order = np.asarray(task_space.object_joint_order)
    grasps = [task_space.frame_parts(grasp_frames[name]) for name in arm_names]
    return ChainLayout(
        arm_names=tuple(arm_names),
        arm_q=tuple(arm_q),
        arm_v=tuple(arm_v),
        object_q=obj.position_start() + order,
        object_v=obj.velocity_start() + order,
        kinematics=tuple(kinematics[name] for name in arm_names),
        chains=tuple(arm_chain(kinematics[name]) for name in arm_names),
        grasp_positions=tuple(np.asarray(p, dtype=float) for p, _ in grasps),
        grasp_orientations=tuple(R for _, R in grasps),
        joint_damping=tuple(damping),
        num_positions=plant.num_positions(),
        num_velocities=plant.num_velocities(),
        task_space=task_space,
    )


def _indices(layout, closed, which):
    return layout._plant_indices[bool(closed), which]


def choi_state(layout, q, v, *, closed=True):
    """(x, x') in Choi's order from plant positions q and velocities v."""
    q, v = np.asarray(q), np.asarray(v)
    return q[_indices(layout, closed, "q")], v[_indices(layout, closed, "v")]


def set_choi_state(plant, context, layout, x, xdot, *, closed=True):
    """Writes Choi's (x, x') into a plant context (the other coordinates stay)."""
    q = np.array(plant.GetPositions(context))
    v = np.array(plant.GetVelocities(context))
    q[_indices(layout, closed, "q")] = x
    v[_indices(layout, closed, "v")] = xdot
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)


# --- C 1-2 and C 6-7: the dynamics ---------------------------------------------


def mass_matrix(plant, context, layout, *, closed=True):
    """M = blockdiag(H_1, H_2, M_0) (C 2) in Choi's order (rotor inertia included)."""
    M = plant.CalcMassMatrix(context)
    return M[_indices(layout, closed, "ix")]


def mass_matrices(plant, context, layout, X, *, closed=True):
    """M (C 2) at every configuration of the stack X (..., size) (float):
    the positions are written into ``context`` one after the other."""
    X = np.asarray(X, dtype=float)
    idx_q, idx_v = _indices(layout, closed, "q"), _indices(layout, closed, "v")
    q = np.array(plant.GetPositions(context))
    flat = X.reshape(-1, X.shape[-1])
    out = np.empty((len(flat), plant.num_velocities(), plant.num_velocities()))
    for k, x in enumerate(flat):
        q[idx_q] = x
        plant.SetPositions(context, q)
        out[k] = plant.CalcMassMatrix(context)
    return out[:, idx_v[:, None], idx_v[None, :]].reshape(X.shape[:-1] + (len(idx_v), len(idx_v)))


def bias(plant, context, layout, *, closed=True):
    """C = C(q, v) v - tau_g(q) + D v (C 2): every generalized force on the
    chain except actuation and the grasp wrenches."""
    idx = _indices(layout, closed, "v")
    v = plant.GetVelocities(context)
    full = plant.CalcBiasTerm(context) - plant.CalcGravityGeneralizedForces(context)
    return (full + layout.joint_damping_vector * v)[idx]


@dc.dataclass
class ChainTerms:
    """Every term of C 1-7 at one state, or at a stack of states (float or
    AutoDiffXd arrays, leading dimensions the stack's).

    For the open chain G, alpha_x, alpha_x_dot and W_pinv are None,
    P = M^{-1}, R = 0. ``W_pinv`` is W^+ = W^T (W W^T)^{-1} (K 18) of
    W = [W_1 W_2], with the same grasp vectors as G. ``C`` is None where the
    caller did not need the bias (the linearization at rest).
    """

    closed: bool
    x: np.ndarray
    xdot: np.ndarray
    M: np.ndarray
    C: np.ndarray
    J: list
    Jdot: list
    p_oc: list
    G: np.ndarray
    alpha_x: np.ndarray
    alpha_x_dot: np.ndarray
    P: np.ndarray
    R: np.ndarray
    W_pinv: np.ndarray = None
    task_space: object = None

    @functools.cached_property
    def arm_sizes(self):
        """(n_1, n_2): the joints of each arm."""
        return tuple(J.shape[-1] for J in self.J)

    @property
    def m(self):
        """The task dimension."""
        return self.J[0].shape[-2]

    @functools.cached_property
    def _offsets(self):
        n1, n2 = self.arm_sizes
        return (0, n1, n1 + n2) + ((n1 + n2 + self.m,) if self.closed else ())

    def offsets(self):
        """Start of each block of x, and its end (``ChainLayout.offsets``)."""
        return self._offsets

    def accelerations(self, u):
        """x'' = P (u - C) - R x' (C 7) at one state; ``u`` has n_1 + n_2 + m
        (closed) or n_1 + n_2 entries, or those of the arms only (the object
        row is then zero)."""
        u = np.asarray(u)
        if u.shape[0] < self.C.shape[0]:
            u = np.concatenate([u, np.zeros(self.C.shape[0] - u.shape[0])])
        return self.P @ (u - self.C) - self.R @ self.xdot


def chain_terms_from(layout, x, xdot, M, C=None, *, closed=True):
    """C 1-7 from the state (x, x') and the plant's M and C in Choi's order
    (one state, or stacks with M of shape (..., size, size)); returns
    ChainTerms."""
    frames = ck.arm_frames(layout, x, xdot)
    J, Jdot = [f[2] for f in frames], [f[3] for f in frames]
    Minv = ck.matrix_inverse(M)
    if not closed:
        return ChainTerms(False, x, xdot, M, C, J, Jdot, None, None, None, None, Minv, np.zeros_like(Minv),
                          task_space=layout.task_space)
    p = ck.grasp_vectors(layout, x, frames=frames)
    G = ck.grasp_map(layout, x, J=J, p=p)
    Ax = ck.constraint_jacobian(layout, x, J=J, p=p)
    Axd = ck.constraint_jacobian_dot(layout, x, xdot, Jdot=Jdot, p=p, J=J)
    # C 7, corrected (docs/choi.md), with the shared factors computed once:
    # P = M^{-1} [I - G S alpha_x M^{-1}], R = M^{-1} G S alpha_x',
    # S = (alpha_x M^{-1} G)^{-1}.
    mm = ck.matmul
    MinvG = mm(Minv, G)
    S = ck.matrix_inverse(mm(Ax, MinvG))
    MinvGS = mm(MinvG, S)
    P = Minv - mm(MinvGS, mm(Ax, Minv))
    R = mm(MinvGS, Axd)
    W = -G[..., layout.num_arm_joints :, :]
    W_T = ck.matrix_transpose(W)
    W_pinv = mm(W_T, ck.matrix_inverse(mm(W, W_T)))
    return ChainTerms(True, x, xdot, M, C, J, Jdot, p, G, Ax, Axd, P, R, W_pinv, task_space=layout.task_space)


def chain_terms(plant, context, layout, *, closed=True):
    """Evaluates C 1-7 at the state in ``context``; returns ChainTerms."""
    q, v = plant.GetPositions(context), plant.GetVelocities(context)
    x, xdot = choi_state(layout, q, v, closed=closed)
    M = mass_matrix(plant, context, layout, closed=closed)
    C = bias(plant, context, layout, closed=closed)
    return chain_terms_from(layout, x, xdot, M, C, closed=closed)
