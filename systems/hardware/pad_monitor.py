"""A friction pad's contact, measured from the plant every tick: slip, contact wrench, utilization.

The pad frame P (systems/common/friction_cone.py: origin at the pad's centre
on its contact face, z the inward normal) is fixed in the wrist sensor body
S at X_SP. From the plant's ``body_poses`` and ``contact_results``:

- ``pad_slip`` (5): (d_x, d_y, ψ, d_z, tilt) of systems/common/pad_slip.py,
  the pad on the object's face since the grasp closed: X_OP⁰ is stored when
  the simulation initializes (the grasp is closed at t = 0) and ``close``
  stores it again (a grasp that closes later);
- ``contact_wrench`` (6): F = (f, τ), force first, world frame, the wrench
  the pad applies to the object with τ about the pad's centre: the sum over
  the pad's contacts with the object of Drake's contact force. A
  hydroelastic contact's ``F_Ac_W`` acts on the body of geometry M at the
  contact surface's centroid c, so the object receives ±F_Ac_W (+ when the
  object's geometry is M) and τ = τ_c + (c − p_WP) × f (``shift_moment``);
  a point contact's force acts on body B at its contact point;
- ``friction_utilization`` (5): (N, u_t, u_τ, combined, cop_ratio) of
  systems/common/friction_cone.py's ``utilization`` of that wrench (N ≤ 0:
  no contact, the utilizations infinite).

The wrist sensor (wrist_sensor.py) reads the same wrench through the weld
of the massless sensor body, about the sensor frame's origin (the
undeformed pad face, the pressed depth d_z behind the contact surface);
both come from the same SAP step.
"""

import numpy as np
from pydrake.common.value import Value
from pydrake.math import RigidTransform
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from coopmanip.systems.common.friction_cone import shift_moment, utilization
from coopmanip.systems.common.pad_slip import pad_slip

SLIP_SIZE = 5
WRENCH_SIZE = 6
UTILIZATION_SIZE = 5



def _sign(pad_id, object_ids, first, second):
    """The sign of the reported contact force (between geometries ``first``
    and ``second``: M and N, or A and B) as the pad's force on the object
    (module docstring): −1 if ``first`` is the pad and ``second`` the object,
    +1 the other way round, None if the contact is not between them."""
    if first == pad_id and second in object_ids:
        return -1.0
    if second == pad_id and first in object_ids:
        return 1.0
    return None

def pad_contact_wrench(results, pad_id, object_ids, p_WP):
    """(f, τ about p_WP) the pad (geometry ``pad_id``) applies to the object
    (geometries ``object_ids``) in ``results`` (a ContactResults), world frame
    (module docstring)."""
    f_total, tau_total = np.zeros(3), np.zeros(3)
    for i in range(results.num_hydroelastic_contacts()):
        info = results.hydroelastic_contact_info(i)
        surface = info.contact_surface()
        sign = _sign(pad_id, object_ids, surface.id_M(), surface.id_N())
        if sign is None:
            continue
        F = info.F_Ac_W()
        f = sign * F.translational()
        f_total += f
        tau_total += shift_moment(sign * F.rotational(), f, surface.centroid(), p_WP)
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        pair = info.point_pair()
        sign = _sign(pad_id, object_ids, pair.id_A, pair.id_B)
        if sign is None:
            continue
        f = sign * info.contact_force()
        f_total += f
        tau_total += np.cross(info.contact_point() - p_WP, f)
    return f_total, tau_total


class PadMonitor(LeafSystem):
    """One pad's slip, contact wrench and friction utilization (module docstring).

    .. pydrake_system::

        name: PadMonitor
        input_ports:
        - body_poses
        - contact_results
        output_ports:
        - pad_slip
        - contact_wrench
        - friction_utilization

    Args:
        sensor_body_index, object_body_index: the bodies (into ``body_poses``).
        X_SP: the pad frame in the sensor body's frame.
        pad_id: the pad's GeometryId; object_ids: the object's collision
            GeometryIds.
        mu: the pair's friction coefficient; mu_t: its torsional coefficient (m).
        pad: the pad's shape (DiskPad or RectanglePad) for the centre of pressure.
    """

    def __init__(self, *, sensor_body_index, object_body_index, X_SP, pad_id, object_ids, mu, mu_t, pad):
        super().__init__()
        self._sensor = int(sensor_body_index)
        self._object = int(object_body_index)
        self._X_SP = RigidTransform(X_SP)
        self._pad_id = pad_id
        self._object_ids = set(object_ids)
        self._coefficients = {"mu": float(mu), "mu_t": float(mu_t), "pad": pad}
        self._poses = self.DeclareAbstractInputPort("body_poses", Value[list[RigidTransform]]())
        self._contacts = self.DeclareAbstractInputPort("contact_results", Value[ContactResults]())
        # X_OP when the grasp closed: p (3), then R (9, row by row).
        self._closed = self.DeclareDiscreteState(np.concatenate([np.zeros(3), np.eye(3).ravel()]))
        self.DeclareInitializationDiscreteUpdateEvent(self._close_at_start)
        self._wrench = self.DeclareCacheEntry(
            "contact wrench", ValueProducer(allocate=Value[object]().Clone, calc=self._calc_wrench),
            {self._poses.ticket(), self._contacts.ticket()})
        self.DeclareVectorOutputPort("pad_slip", BasicVector(SLIP_SIZE), self._calc_slip,
                                     prerequisites_of_calc={self._poses.ticket(), self.all_state_ticket()})
        self.DeclareVectorOutputPort("contact_wrench", BasicVector(WRENCH_SIZE), self._calc_contact_wrench,
                                     prerequisites_of_calc={self._wrench.ticket()})
        self.DeclareVectorOutputPort("friction_utilization", BasicVector(UTILIZATION_SIZE),
                                     self._calc_utilization, prerequisites_of_calc={self._wrench.ticket()})

    def _frames(self, context):
        poses = self._poses.Eval(context)
        return poses[self._object], poses[self._sensor] @ self._X_SP

    def pad_on_object(self, context):
        """X_OP now (the pad frame in the object frame)."""
        X_WO, X_WP = self._frames(context)
        return X_WO.inverse() @ X_WP

    def _closing_pose(self, context):
        X_OP = self.pad_on_object(context)
        return np.concatenate([X_OP.translation(), X_OP.rotation().matrix().ravel()])

    def close(self, context):
        """Stores X_OP of ``context`` (this system's, mutable) as the closing pose."""
        context.get_mutable_discrete_state(self._closed).SetFromVector(self._closing_pose(context))

    def _close_at_start(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._closed).SetFromVector(self._closing_pose(context))

    def _calc_slip(self, context, output):
        closed = context.get_discrete_state(self._closed).get_value()
        X_OP = self.pad_on_object(context)
        identity = np.eye(3)
        # Both poses in the object frame: X_WO = identity for the two.
        s = pad_slip((np.zeros(3), identity, closed[:3], closed[3:].reshape(3, 3)),
                     (np.zeros(3), identity, X_OP.translation(), X_OP.rotation().matrix()))
        output.SetFromVector([s.tangential[0], s.tangential[1], s.twist, s.normal, s.tilt])

    def _calc_wrench(self, context, value):
        _, X_WP = self._frames(context)
        f, tau = pad_contact_wrench(self._contacts.Eval(context), self._pad_id, self._object_ids,
                                    X_WP.translation())
        value.set_value((f, tau, X_WP.rotation().matrix()))

    def _calc_contact_wrench(self, context, output):
        f, tau, _ = self._wrench.Eval(context)
        output.SetFromVector(np.concatenate([f, tau]))

    def _calc_utilization(self, context, output):
        f, tau, R_WP = self._wrench.Eval(context)
        u = utilization(f, tau, R_WP, **self._coefficients)
        output.SetFromVector([u.normal, u.tangential, u.torsional, u.combined, u.cop_ratio])
