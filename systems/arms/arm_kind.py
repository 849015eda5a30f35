"""The arm kind: everything the project derives from one arm's model file, base and grasp frame.

One ``ArmKind`` per arm of a scenario (docs/adding_an_arm.md), from its
model file (``ArmModel``: the chain, the treated text, the Pinocchio model;
systems/arms/arm_model.py), its base pose X_WB (the task space's pose vector
of the base: planar (x, z), spatial (x, y, z, roll, pitch, yaw)), its
grasp frame on the arm side (``tool_frame`` plus ``tool_offset``, where the
wrist sensor body is welded), an optional IK seed and, for a planar arm, its
elbow branch. From it come:

- ``add_to(plant)``: the arm in the station's plant (the sensor body at the
  grasp frame, the base weld, the actuators);
- ``plant``: the arm's own-model plant, continuous, base welded, nothing of
  the other arms (the model its controller has; ``make_plant`` a fresh one);
- ``kinematics``: the grasp frame's kinematics in the task space, with the
  interface of systems/arms/pinocchio_kinematics.py (``num_joints``,
  ``pose``, ``world_poses``, ``forward``, ``jacobian``, ``jacobian_dot``,
  ``jacobian_and_derivative``, ``inverse``, ``inverse_kinematics``,
  ``position_limits``);
- ``regressor``: the joint-space Slotine–Li regressor Y_q of K 25 (the
  interface of systems/arms/pinocchio_regressor.py), with the reflected rotor
  inertias and the joint damping the Drake plant has;
- ``solve(X_WG, guess)``: the inverse kinematics with the checks every start
  and every path sample passes (joint limits, σ_min(J) ≥
  ``MIN_SINGULAR_VALUE``): the one conditioning check of the project;
  ``start(X_WG)`` solves it from the seed.

**Implementations.** By default, the kinematics is Pinocchio's (damped
least-squares IK from the seed, ``ik_guess`` or the middle of the joint
ranges) and the regressor Pinocchio's numerical one (base parameters by QR,
systems/arms/pinocchio_regressor.py), for any arm. A task space may register
a fast path (``FAST_PATHS``, by task-space name), chosen here, never by the
callers. The plane has one: for an arm whose joints all turn about −y with
its links along x (``link_lengths_from_plant`` checks), the closed forms of
systems/arms/planar_arm.py (J, J̇ in one pass over the links, the 3 × 3
inverse, IK on the elbow branch) and the symbolic regressor of
systems/arms/arm_regressor.py.

**Why the planar arms keep the symbolic regressor** (measured, README design
notes). The arm adaptation σ̂_i' = −Γ_i Y_iᵀ s_i with a scalar Γ_i is not
invariant under a change of the base-parameter basis: Pinocchio's QR basis
β_P = T β_S (T not orthogonal) gives another trajectory. Pinocchio's
regressor can be put in the symbolic basis, Y_S = Y_std A⁺ with β_S = A π
(A from the two regressors at random states; ``symbolic_basis``), and it then
agrees with the symbolic one to 2e-15 of its scale, but finding A needs
the symbolic derivation anyway, and the planar experiment reproduces bit for
bit only with the regressor it was run with. Pinocchio's planar regressor
is a cross-check in the tests (its Y σ against Drake's inverse dynamics).
"""

import math

import numpy as np

from coopmanip.systems.arms import null_space as ns
from coopmanip.systems.arms.arm_model import SENSOR_BODY
from coopmanip.systems.arms.arm_regressor import ArmRegressor
from coopmanip.systems.arms.pinocchio_kinematics import PinocchioArmKinematics
from coopmanip.systems.arms.pinocchio_model import mass_matrix
from coopmanip.systems.arms.pinocchio_regressor import PinocchioArmRegressor
from coopmanip.systems.arms.planar_arm import PlanarArm, link_lengths_from_plant
from coopmanip.systems.common.errors import ArmModelError, KinematicsError
from coopmanip.systems.common.rotations import pose_vector
from coopmanip.systems.common.task_space import PLANAR, SPATIAL

# The start posture of a redundant arm (``ArmKind.nominal_posture``): where
# the joint-limit barrier starts inside each limit (rad), its weight (1/rad²),
# and the largest step (rad) of the posture-resolved inverse kinematics.
POSTURE_MARGIN = 0.3
POSTURE_BARRIER = 5.0
MAX_POSTURE_STEP = 0.3

# Smallest singular value of an arm's task Jacobian accepted at the start and
# along a desired path (units of J: m and 1; the UR5's at the spatial
# reference start is 0.197).
MIN_SINGULAR_VALUE = 0.01


def planar_fast_path(kind):
    """(PlanarArm, its regressor factory, the regressor's name) of a planar
    arm of revolute joints about −y along x, or None for another structure
    (module docstring)."""
    plant = kind.plant
    try:
        base, lengths = link_lengths_from_plant(plant, plant.GetModelInstanceByName(kind.name),
                                                sensor_frame=SENSOR_BODY)
    except KinematicsError:
        return None
    lower, upper = kind.model.position_limits
    kinematics = PlanarArm(base=base, lengths=lengths, elbow=kind.elbow, lower=tuple(lower), upper=tuple(upper))
    return kinematics, lambda: ArmRegressor(kind.make_plant()), "symbolic"


# Per task-space name: the pose vector of a RigidTransform (``forward``), and
# a fast path or None.
_POSE_VECTOR = {"planar": PLANAR.from_drake_pose, "spatial": pose_vector}
FAST_PATHS = {"planar": planar_fast_path}


class ArmKind:
    """One arm of a scenario, from its model file (module docstring).

    Args:
        model: the ``ArmModel`` of the arm's file and tool frame.
        name: the arm's name (its model instance in a plant).
        task_space: systems/common/task_space.py's PLANAR or SPATIAL.
        base: the base pose, the task space's ``base_size`` leading entries
            of a pose vector (the rest zero).
        ik_guess: joint positions the start IK begins from (empty: the
            middle of the joint ranges, 0 for an unlimited joint).
        elbow: the planar closed form's branch ("up" or "down").

    Raises:
        ArmModelError: fewer joints than the task space's m.
        KinematicsError: an ``ik_guess`` of the wrong length.
    """

    def __init__(self, model, *, name, task_space, base, ik_guess=(), elbow="up"):
        if model.num_joints < task_space.m:
            raise ArmModelError(f"has {model.num_joints} joints ({', '.join(model.joint_names)}); an arm in the "
                                f"{task_space.name} task space needs at least {task_space.m}")
        self.model = model
        self.name = name
        self.task_space = task_space
        self.elbow = elbow
        pose = np.zeros(task_space.pose_size)
        pose[: task_space.base_size] = base
        self.X_WB = task_space.world_pose(pose)
        n = model.num_joints
        if len(ik_guess) not in (0, n):
            raise KinematicsError(f"has {len(ik_guess)} entries; the arm has {n} joints "
                                  f"({', '.join(model.joint_names)})")
        lower, upper = model.position_limits
        limited = np.isfinite(lower) & np.isfinite(upper)
        middle = np.zeros(n)
        middle[limited] = (lower[limited] + upper[limited]) / 2
        self.seed = np.asarray(ik_guess, dtype=float) if len(ik_guess) else middle
        self._plant = None
        self._pinocchio_data = None
        fast = FAST_PATHS.get(task_space.name)
        chosen = fast(self) if fast is not None else None
        if chosen is None:
            chosen = (PinocchioArmKinematics(model.pinocchio, frame=SENSOR_BODY, X_WB=self.X_WB,
                                             task_space=task_space, pose_vector=_POSE_VECTOR[task_space.name]),
                      self._pinocchio_regressor, "pinocchio")
        self.kinematics, self._make_regressor, label = chosen
        self._regressor_key = (label, tuple(self.X_WB.rotation().matrix().ravel().tolist()))

    @property
    def num_joints(self):
        return self.model.num_joints

    @property
    def joint_names(self):
        return self.model.joint_names

    @property
    def position_limits(self):
        """(lower, upper) joint limits (±inf where the model has none)."""
        return self.model.position_limits

    @property
    def effort_limits(self):
        return self.model.effort_limits

    @property
    def plant(self):
        """The arm's own-model plant (continuous, base welded at X_WB), built
        once; shared: do not modify it (``make_plant`` makes a new one)."""
        if self._plant is None:
            self._plant = self.make_plant()
        return self._plant

    def make_plant(self, *, time_step=0.0):
        """A new own-model plant (``ArmModel.make_plant``)."""
        return self.model.make_plant(name=self.name, X_WB=self.X_WB, time_step=time_step)

    def add_to(self, plant, *, parser=None, visuals=True):
        """Adds the arm to a station's unfinalized plant; returns its model instance."""
        return self.model.add_to(plant, name=self.name, X_WB=self.X_WB, parser=parser, visuals=visuals)

    @property
    def regressor(self):
        """Y_q of K 25 (module docstring), one per model file, implementation
        and base orientation (gravity in the base frame): shared by every arm
        of the same model so placed."""
        return self.model.cached(self._regressor_key, self._make_regressor)

    def _pinocchio_regressor(self):
        return PinocchioArmRegressor(self.model.pinocchio, R_WB=self.X_WB.rotation().matrix())

    def solve(self, X_WG, *, guess=None, min_singular_value=MIN_SINGULAR_VALUE):
        """q placing the grasp frame at X_WG, within the joint limits and with
        σ_min(J) ≥ ``min_singular_value``.

        Args:
            guess: joint positions to start from (None: the seed); the planar
                closed form needs none.

        Raises:
            KinematicsError: out of reach, past a limit, or near-singular.
        """
        q = self.kinematics.inverse_kinematics(X_WG, guess=self.seed if guess is None else guess)
        lower, upper = self.position_limits
        outside = np.flatnonzero((q < lower) | (q > upper))
        if len(outside):
            j = int(outside[0])
            raise KinematicsError(f"joint {j + 1} ({self.joint_names[j]}) at {q[j]:.4f} rad is past its limits "
                                  f"[{lower[j]:.4f}, {upper[j]:.4f}]")
        singular = np.linalg.svd(self.kinematics.jacobian(q), compute_uv=False)
        if singular[-1] < min_singular_value:
            condition = singular[0] / singular[-1] if singular[-1] > 0 else math.inf
            raise KinematicsError(
                f"near-singular (smallest singular value of J {singular[-1]:.4f} < {min_singular_value}, "
                f"condition number {condition:.3g})")
        return q

    def start(self, X_WG):
        """The start configuration: ``solve`` from the seed; for a redundant
        arm (more joints than the task space's m) the self-motion then moves
        to the posture that is best for the nominal-posture objective
        (``nominal_posture``: the middle of the joint ranges, a barrier near
        the limits) with the grasp frame held (``resolve_redundancy``)."""
        q = self.solve(X_WG)
        if self.num_joints > self.task_space.m:
            q = resolve_redundancy(self.kinematics, X_WG, q, self.nominal_posture())
            q = self.solve(X_WG, guess=q)
        return q

    def nominal_posture(self, *, gain=1.0, margin=POSTURE_MARGIN, barrier_weight=POSTURE_BARRIER):
        """The self-motion's objective Φ of a redundant arm (systems/arms/
        null_space.py): the middle of the joint ranges, weighted by their
        width, with a barrier from ``margin`` (0.3 rad) inside each limit;
        ν = −``gain`` ∇Φ."""
        lower, upper = self.position_limits
        return ns.PostureObjective.mid_range(lower, upper, gain=gain, margin=margin, barrier_weight=barrier_weight)

    def mass_matrix(self, q):
        """H(q) of the arm's own model (n × n): Pinocchio's CRBA on the model
        built from the own-model plant (its reflected rotor inertias
        included), equal to ``plant``'s CalcMassMatrix to rounding
        (tests/test_redundant_kawasaki_wired.py)."""
        if self._pinocchio_data is None:
            self._pinocchio_data = self.model.pinocchio.createData()
        return mass_matrix(self.model.pinocchio, self._pinocchio_data, q)


def resolve_redundancy(kinematics, X_WG, guess, objective, *, iterations=200):
    """q with the grasp frame at X_WG and the posture objective stationary
    along null(J): at each step a Gauss-Newton step on the pose error plus a
    Newton step of Φ within the null space,
    Δq = J⁺ e − Z (Zᵀ ∇²Φ Z)⁻¹ Zᵀ ∇Φ, Z an orthonormal basis of null(J)
    (steps of at most 0.3 rad, so a far guess walks).

    Raises:
        KinematicsError: no convergence in ``iterations`` steps.
    """
    q = np.array(guess, dtype=float)
    for _ in range(iterations):
        e = SPATIAL.pose_error(X_WG, kinematics.pose(q))
        J = kinematics.jacobian(q)
        Z = ns.null_space_basis(J)
        g, h = objective.gradient(q), objective.hessian_diagonal(q)
        if np.linalg.norm(e) < 1e-12 and np.linalg.norm(Z.T @ g) < 1e-10:
            return q
        step = ns.pseudo_inverse(J) @ e - Z @ np.linalg.solve(Z.T @ (h[:, None] * Z), Z.T @ g)
        q = q + step * min(1.0, MAX_POSTURE_STEP / np.linalg.norm(step))
    raise KinematicsError(f"the posture-resolved inverse kinematics did not converge in {iterations} steps "
                          f"(the grasp frame {np.linalg.norm(e):.2e} from the target)")


def symbolic_basis(symbolic, pinocchio_regressor, *, samples=40, seed=1):
    """A with β_S = A π: the symbolic regressor's base parameters as
    combinations of Pinocchio's standard ones, from both regressors at random
    states (Y_std = Y_S A, least squares, exact to rounding); Y_S = Y_std A⁺
    is then Pinocchio's regressor in the symbolic basis (module docstring).
    Inertial columns only."""
    rng = np.random.default_rng(seed)
    n = symbolic.num_velocities
    b = symbolic.num_inertial_parameters
    Y_S, Y_std = [], []
    for _ in range(samples):
        q, v, v_r, a_r = rng.uniform(-np.pi, np.pi, n), *rng.normal(size=(3, n))
        Y_S.append(symbolic.joint_regressor(q, v, v_r, a_r)[:, :b])
        Y_std.append(pinocchio_regressor.standard_regressor(q, v, v_r, a_r))
    A, *_ = np.linalg.lstsq(np.vstack(Y_S), np.vstack(Y_std), rcond=None)
    return A

