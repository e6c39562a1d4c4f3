"""Ground-truth contact wrench from the plant's contact results.

.. pydrake_system::

    name: ContactWrenchSensor
    input_ports:
    - contact_results
    - body_poses
    output_ports:
    - wrench

- `contact_results`: the plant's ContactResults.
- `body_poses`: the plant's body poses (to find the TCP).
- `wrench` (6): [m; f], the total contact spatial force exerted on the tool by everything it
  touches, shifted to the TCP and expressed in the world frame.
"""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import BasicVector, LeafSystem


class ContactWrenchSensor(LeafSystem):
    def __init__(self, tool_body_index, tool_geometry_ids, X_BT: RigidTransform):
        """`tool_geometry_ids`: the tool's collision geometries (hydroelastic contacts are
        reported per geometry); `X_BT`: the TCP in the tool body frame."""
        super().__init__()
        self._body = tool_body_index
        self._geometries = set(tool_geometry_ids)
        self._p_BT = X_BT.translation()
        self._contact = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults()))
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareVectorOutputPort("wrench", BasicVector(6), self._calc)

    def _calc(self, context, output):
        results = self._contact.Eval(context)
        X_WB = self._poses.Eval(context)[int(self._body)]
        p_WT = X_WB.multiply(self._p_BT)
        torque, force = np.zeros(3), np.zeros(3)

        def add(f_W, p_WC):
            nonlocal torque, force
            force = force + f_W
            torque = torque + np.cross(p_WC - p_WT, f_W)

        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            F = info.F_Ac_W()  # on the body of geometry M, at the centroid C
            if surface.id_M() in self._geometries:
                sign = 1.0
            elif surface.id_N() in self._geometries:
                sign = -1.0
            else:
                continue
            torque = torque + sign * F.rotational()
            add(sign * F.translational(), surface.centroid())
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            f = info.contact_force()  # on body B, at the contact point
            if info.bodyB_index() == self._body:
                add(f, info.contact_point())
            elif info.bodyA_index() == self._body:
                add(-f, info.contact_point())
        output.SetFromVector(np.concatenate([torque, force]))
