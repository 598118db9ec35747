"""The CDRM's rigid-body chain as a Pinocchio model: the reference library that tests hold
the screw-theory Newton-Euler against, and the ``pinocchio.rnea`` row of the benchmark."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from cdrm_cosim.families.cdrm.model import CdrmRobot


def build_model(robot: CdrmRobot, payload: float = 0.0) -> pin.Model:
    """Universal joints as RY then RZ joints, crosses and links as bodies; ``payload`` (kg)
    is a point mass at the tip. Joint friction is not part of the model."""
    params = robot.params
    inertia, pitch = params.inertia, params.geometry.link_pitch
    model = pin.Model()
    model.gravity.linear = np.array(params.geometry.gravity)
    parent = 0
    for i in range(robot.n_joints):
        placement = pin.SE3(np.eye(3), np.array([pitch if i else 0.0, 0.0, 0.0]))
        cross = model.addJoint(parent, pin.JointModelRY(), placement, f"u{i + 1}_pitch")
        model.appendBodyToJoint(
            cross, pin.Inertia(inertia.cross_mass, np.zeros(3), np.diag(inertia.cross_inertia)), pin.SE3.Identity()
        )
        link = model.addJoint(cross, pin.JointModelRZ(), pin.SE3.Identity(), f"u{i + 1}_yaw")
        model.appendBodyToJoint(
            link,
            pin.Inertia(inertia.link_mass, np.array([inertia.link_com_offset, 0.0, 0.0]), np.diag(inertia.link_inertia)),
            pin.SE3.Identity(),
        )
        parent = link
    if payload:
        model.appendBodyToJoint(
            parent, pin.Inertia(payload, np.array([pitch, 0.0, 0.0]), np.zeros((3, 3))), pin.SE3.Identity()
        )
    return model
