"""Drake's linearization of Choi's loop at rest (docs/drake_notes.md), for the stability check.

``MakeLinearizationDiagram(scenario)`` is the simulated loop reduced to what
``Linearize`` can take: the discrete SAP plant built with
``use_sampled_output_ports = False``, the feed-through controller
(``ChoiDecouplingController``) and a constant desired configuration (a
``ConstantVectorSource``, its value a parameter), single-rate; the object's
joint state goes to the controller through the permutation of the task
space's ``object_joint_order`` (a ``MatrixGain``: spatially the free joint's
(rpy, p, w, v) into (p, rpy, v, w), planar the identity), and the spatial
plant's state has 36 entries (the spatial reference scenario's probe, with a
quaternion joint, had 37). It is built once; every configuration is a new state in the same context
(``linearize_at``), and the Jacobian of the discrete update,
A = d x[n+1] / d x[n], comes from one AutoDiffXd copy of the diagram made
once, evaluated as ``Linearize`` evaluates it (``Linearize`` converts the
diagram again at every call; the tests check that both give the same A).

The configuration with alpha = 0 is not quite an equilibrium of the discrete
plant: the SAP welds carry the weights by a deflection (micrometres), which
they have not taken at rest. Linearized there, the loop shows a spurious
stiffness (slow modes at up to 0.27 rad/s with all object gains zero, where
the rigid loop has none): the welds' geometric stiffness depends on the load
they carry. So the state is first moved to the fixed point of the discrete update
(``settle``): at rest, Newton's iteration on the positions, its Jacobian by
differences of the double update. Along modes slower than
``SETTLE_STIFFNESS_FLOOR`` (the marginal ones among them) the state is left
where it is. ``settle_by_simulation`` is the earlier way, simulating the
loop for 0.2 s (~400 updates where the fixed point takes ~12), kept for
the tests' comparison.

``finite_difference_update_jacobian``: central differences of the same
update, a check of the AutoDiffXd gradient (an option; the tests use it).
``drake_eigenvalues`` maps the discrete eigenvalues z to log(z)/h and
matches the slow ones to the analytic eigenvalues.
"""

import copy
import dataclasses as dc
import itertools
import math
import time

import numpy as np
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain

from coopmanip.diagrams.controllers.choi.wiring import (
    CONTROLLER_NAME,
    MakeChainModel,
    chain_layout_of,
    choi_gains,
    close_grasp,
    release_grasp,
)
from coopmanip.diagrams.station.station import AddPlantWithArmsAndObject
from coopmanip.systems.choi import closed_chain as cc
from coopmanip.systems.choi.controller import ChoiDecouplingController
from coopmanip.systems.choi.stability import MARGINAL_FLOOR

# Angle (rad) by which the object is turned off the arms' grasp: with a
# weld's rotation error exactly zero, the AutoDiffXd gradient of the SAP weld
# constraint was wrong (by ~470 in d v'/d q, in about a third of the poses of
# a 10 x 10 grid; central differences of the same discrete update
# disagreed). 1e-12 rad changes the update's Jacobian by ~1e-9 and makes the
# gradient agree with the differences to ~1e-6.
WELD_ANGLE_OFFSET = 1e-12
# The fixed point is reached when max |v[n+1]| is below this (rad/s; |f(x) -
# x| is at most that times max(1, h)): simulating for 0.2 s, as before, left
# ~1e-7, and its eigenvalues agreed with the fixed point's to 1e-5 1/s.
SETTLE_TOLERANCE = 1e-9
# Newton steps allowed (one or two are taken).
SETTLE_MAX_STEPS = 10
# Directions of the positions whose stiffness (d v[n+1] / d q over h, 1/s^2)
# is below this are not settled: a mode slower than 1 rad/s would not have
# settled in the 0.2 s simulation either, and along the marginal modes of
# zero object gains any position is at rest.
SETTLE_STIFFNESS_FLOOR = 1.0
# Simulated time (s) of ``settle_by_simulation``.
SETTLE_SIMULATION_TIME = 0.2
# Step of the central differences (rad, rad/s).
FINITE_DIFFERENCE_STEP = 1e-7


@dc.dataclass
class LinearizationDiagram:
    """The loop of Choi's controller, ready for linearization at any pose.

    Attributes:
        scenario: the scenario (a copy with the sampled output ports off).
        diagram: plant + controller + constant desired configuration.
        context: the diagram's context, reused for every configuration.
        plant, controller, desired: handles (``desired`` the source of x_d).
        model: the plant's StationModel.
        layout: the ChainLayout.
        chain_model: the controller's own model (a ChainModel).
        autodiff: (AutoDiffXd diagram, its context), made on first use.
    """

    scenario: object
    diagram: object
    context: object
    plant: object
    controller: object
    desired: object
    model: object
    layout: cc.ChainLayout
    chain_model: object
    autodiff: tuple = None

    @property
    def time_step(self):
        return self.plant.time_step()

    def state_indices(self, closed):
        """Indices into the diagram's state (the plant's [q; v]) of the modes
        that belong to the chain: all of them closed, the arms' open."""
        nq = self.plant.num_positions()
        q = np.concatenate(list(self.layout.arm_q) + ([self.layout.object_q] if closed else []))
        v = np.concatenate(list(self.layout.arm_v) + ([self.layout.object_v] if closed else []))
        return np.concatenate([q, nq + v])


def object_state_permutation(task_space):
    """P (2m x 2m): the object state in the task space's layout = P (the
    object joint's positions, velocities)."""
    order = np.asarray(task_space.object_joint_order)
    return np.eye(2 * task_space.m)[np.concatenate([order, task_space.m + order])]


def MakeLinearizationDiagram(scenario, *, chain_model=None, add_plant=AddPlantWithArmsAndObject):
    """The single-rate discrete loop of Choi's controller (module docstring).

    Args:
        chain_model: the controller's model to reuse (a ChainModel of the
            same scenario), or None to make one.
        add_plant: the scene builder, ``add_plant(builder, scenario)`` ->
            StationModel (the station's).
    """
    s = copy.deepcopy(scenario)
    s.plant.use_sampled_output_ports = False
    builder = DiagramBuilder()
    model = add_plant(builder, s)
    plant = model.plant
    chain = chain_model or MakeChainModel(s, add_plant=add_plant)
    layout = chain_layout_of(s, model)
    controller = builder.AddNamedSystem(
        CONTROLLER_NAME,
        ChoiDecouplingController(chain.plant, chain.layout, choi_gains(s, chain.layout), model_owner=chain),
    )
    for name in layout.arm_names:
        instance = model.arm_instances[name]
        builder.Connect(plant.get_state_output_port(instance), controller.GetInputPort(f"{name}.estimated_state"))
        builder.Connect(controller.GetOutputPort(f"{name}.actuation"), plant.get_actuation_input_port(instance))
    reorder = builder.AddNamedSystem("object.state_layout", MatrixGain(object_state_permutation(model.task_space)))
    builder.Connect(plant.get_state_output_port(model.object_instance), reorder.get_input_port())
    builder.Connect(reorder.get_output_port(), controller.GetInputPort("object.estimated_state"))
    desired = builder.AddNamedSystem("desired", ConstantVectorSource(np.zeros(2 * layout.size())))
    builder.Connect(desired.get_output_port(), controller.GetInputPort("desired_state"))
    diagram = builder.Build()
    return LinearizationDiagram(scenario=s, diagram=diagram, context=diagram.CreateDefaultContext(), plant=plant,
                                controller=controller, desired=desired, model=model, layout=layout,
                                chain_model=chain)


def set_configuration(lin, x, *, closed):
    """Puts ``lin.context`` at rest at the configuration x (Choi's order,
    alpha(x) = 0), the desired configuration x, with the grasp closed (welds
    on) or open (welds off, object locked), the controller's gains to match."""
    context = lin.context
    context.SetTime(0.0)
    plant_context = lin.plant.GetMyMutableContextFromRoot(context)
    x_plant = np.array(x, dtype=float)
    size = lin.layout.size()
    # The object's last pose entry, an angle (planar theta, spatial the yaw).
    x_plant[size - 1] += WELD_ANGLE_OFFSET
    cc.set_choi_state(lin.plant, plant_context, lin.layout, x_plant, np.zeros(size))
    if closed:
        close_grasp(lin.plant, plant_context, lin.model)
    else:
        release_grasp(lin.plant, plant_context, lin.model)
    lin.controller.set_closed(lin.controller.GetMyMutableContextFromRoot(context), closed)
    lin.desired.get_mutable_source_value(lin.desired.GetMyMutableContextFromRoot(context)).SetFromVector(
        np.concatenate([x, np.zeros(size)]))


def _state(lin):
    return lin.context.get_discrete_state_vector().CopyToVector()


def discrete_update(lin, state=None):
    """f(state): the diagram's discrete update at ``lin.context`` (with its
    state replaced by ``state`` if given), double."""
    if state is not None:
        lin.context.SetDiscreteState(state)
    return lin.diagram.EvalUniquePeriodicDiscreteUpdate(lin.context).get_vector(0).CopyToVector()


def update_jacobian(lin):
    """(A, f): d x[n+1] / d x[n] and x[n+1] at ``lin.context``, by the
    AutoDiffXd copy of the diagram (what ``Linearize`` computes)."""
    if lin.autodiff is None:
        diagram_ad = lin.diagram.ToAutoDiffXd()
        lin.autodiff = (diagram_ad, diagram_ad.CreateDefaultContext())
    diagram_ad, context_ad = lin.autodiff
    context_ad.SetTimeStateAndParametersFrom(lin.context)
    context_ad.SetDiscreteState(InitializeAutoDiff(_state(lin)).flatten())
    f = diagram_ad.EvalUniquePeriodicDiscreteUpdate(context_ad).get_vector(0).CopyToVector()
    return ExtractGradient(f), ExtractValue(f).ravel()


def _rest_velocity(lin, q):
    """v[n+1] from the state (q, 0): zero exactly at a fixed point (then
    q[n+1] = q + h v[n+1] = q too)."""
    nq = lin.plant.num_positions()
    return discrete_update(lin, np.concatenate([q, np.zeros(lin.plant.num_velocities())]))[nq:]


def settle(lin, *, tolerance=SETTLE_TOLERANCE, eps=FINITE_DIFFERENCE_STEP):
    """Moves ``lin.context``'s state to the fixed point of the discrete update
    at rest (module docstring).

    The unknowns are the positions q (at a fixed point v = 0): Newton's
    iteration on v[n+1](q, 0) = 0 with its Jacobian by forward differences
    (nq double updates, once), the singular values below
    h ``SETTLE_STIFFNESS_FLOOR`` dropped.

    Returns:
        {"iterations", "residual" (max |v[n+1]| along the settled
        directions), "moved" (max |q - q_0|)}.
    """
    nq = lin.plant.num_positions()
    q0 = _state(lin)[:nq]
    q = q0.copy()
    r = _rest_velocity(lin, q)
    J = np.column_stack([(_rest_velocity(lin, q + eps * e) - r) / eps for e in np.eye(nq)])
    U, sigma, Vt = np.linalg.svd(J)
    keep = sigma > lin.time_step * SETTLE_STIFFNESS_FLOOR
    U, sigma, Vt = U[:, keep], sigma[keep], Vt[keep]
    iterations = 0
    while np.abs(U @ (U.T @ r)).max() > tolerance:
        if iterations == SETTLE_MAX_STEPS:
            raise RuntimeError(f"the discrete update has no fixed point near the configuration "
                               f"(max |v[n+1]| = {np.abs(r).max():.3g} after {iterations} steps)")
        q = q - Vt.T @ ((U.T @ r) / sigma)
        r = _rest_velocity(lin, q)
        iterations += 1
    lin.context.SetDiscreteState(np.concatenate([q, np.zeros(lin.plant.num_velocities())]))
    return {"iterations": iterations, "residual": float(np.abs(U @ (U.T @ r)).max()),
            "moved": float(np.abs(q - q0).max())}


def settle_by_simulation(lin, duration=SETTLE_SIMULATION_TIME):
    """The loop simulated for ``duration`` with the desired configuration held
    (the weld modes, slowest ~60 1/s, die out; the state moves by about a
    micrometre); the clock is reset to 0."""
    simulator = Simulator(lin.diagram, lin.context)
    simulator.AdvanceTo(duration)
    lin.context.SetTime(0.0)


def finite_difference_update_jacobian(lin, eps=FINITE_DIFFERENCE_STEP):
    """d x[n+1] / d x[n] of the diagram's discrete update by central
    differences (double), at ``lin.context`` (left as it was)."""
    x0 = _state(lin)
    columns = []
    for k in range(len(x0)):
        f = []
        for sign in (1.0, -1.0):
            x = x0.copy()
            x[k] += sign * eps
            f.append(discrete_update(lin, x))
        columns.append((f[0] - f[1]) / (2 * eps))
    lin.context.SetDiscreteState(x0)
    return np.column_stack(columns)


def linearize_at(lin, x, *, closed, finite_difference=False):
    """The update Jacobian at the settled configuration x.

    Returns:
        {"A", "settle" (``settle``'s numbers), "linearize_s" (settling and
        Jacobian, wall time), and with ``finite_difference`` "A_fd"}.
    """
    start = time.perf_counter()
    set_configuration(lin, x, closed=closed)
    info = settle(lin)
    A, _ = update_jacobian(lin)
    out = {"A": A, "settle": info, "linearize_s": time.perf_counter() - start}
    if finite_difference:
        out["A_fd"] = finite_difference_update_jacobian(lin)
    return out


def match_eigenvalues(analytic, drake):
    """Pairs each analytic eigenvalue with one Drake eigenvalue (a one-to-one
    assignment minimizing the total distance, over every permutation up to
    7 modes, greedily beyond); returns the Drake ones in the analytic order."""
    analytic, drake = np.asarray(analytic), np.asarray(drake)
    m = len(analytic)
    if m <= 7:
        cost = np.abs(analytic[:, None] - drake[None, :])
        perms = _permutations(m)
        best = perms[np.argmin(cost[np.arange(m), perms].sum(axis=1))]
        return drake[best]
    left = list(range(len(drake)))
    out = []
    for a in analytic:
        j = min(left, key=lambda k: abs(a - drake[k]))
        left.remove(j)
        out.append(drake[j])
    return np.array(out)


_PERMUTATIONS = {}


def _permutations(m):
    """Every permutation of range(m), (m! x m)."""
    if m not in _PERMUTATIONS:
        _PERMUTATIONS[m] = np.array(list(itertools.permutations(range(m))), dtype=int).reshape(-1, m)
    return _PERMUTATIONS[m]


def drake_eigenvalues(lin, linearization, analytic, *, closed):
    """Drake's modes at a configuration, from ``linearize_at``'s result.

    Returns:
        {"slow": [...] matched to ``analytic``, "fast": [...] (the compliant
        weld), "fixture": [...] (open chain: the locked object),
        "relative_error": per matched pair |l_D - l_A| / max(|l_A|, floor),
        "max_relative_error", "max_absolute_error", "separation": min |fast|
        / max |slow|, "max_real_part" of the slow modes,
        "fast_max_real_part", "fixture_coupling", "linearize_s", "settle",
        and with finite differences "linearize_vs_finite_difference"} with
        eigenvalues as log(z)/h (complex numbers).
    """
    A = linearization["A"]
    h = lin.time_step
    keep = lin.state_indices(closed)
    rest = np.setdiff1d(np.arange(A.shape[0]), keep)

    def continuous(z):
        z = np.asarray(z, dtype=complex)
        with np.errstate(divide="ignore"):
            return np.log(z) / h

    lam = continuous(np.linalg.eigvals(A[np.ix_(keep, keep)]))
    order = np.argsort(np.abs(lam))
    m = len(analytic)
    slow, fast = lam[order[:m]], lam[order[m:]]
    slow = match_eigenvalues(analytic, slow)
    analytic = np.asarray(analytic)
    absolute = np.abs(slow - analytic)
    rel = absolute / np.maximum(np.abs(analytic), MARGINAL_FLOOR)
    finite_fast = np.abs(fast[np.isfinite(fast)])
    out = {
        "slow": slow,
        "fast": fast,
        "fixture": continuous(np.linalg.eigvals(A[np.ix_(rest, rest)])) if len(rest) else np.array([]),
        "relative_error": rel,
        "max_relative_error": float(rel.max()),
        "max_absolute_error": float(absolute.max()),
        "separation": float(finite_fast.min() / np.abs(slow).max()) if len(finite_fast) else math.inf,
        "max_real_part": float(slow.real.max()),
        "fast_max_real_part": float(fast.real[np.isfinite(fast.real)].max()) if len(fast) else -math.inf,
        "fixture_coupling": float(np.abs(A[np.ix_(keep, rest)]).max()) if len(rest) else 0.0,
        "linearize_s": linearization["linearize_s"],
        "settle": linearization["settle"],
    }
    if "A_fd" in linearization:
        A_fd = linearization["A_fd"]
        # max |A - A_fd| / max |A_fd|: the AutoDiffXd gradient against
        # central differences of the same discrete update.
        out["linearize_vs_finite_difference"] = float(np.abs(A - A_fd).max() / np.abs(A_fd).max())
    return out
