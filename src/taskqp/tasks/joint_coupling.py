"""Linear relations between joint positions, e.g. two joints kept at the same angle."""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np

from .._validation import as_finite_vector, keyword_only
from ..configuration import AnyConfiguration
from ..exceptions import TaskDefinitionError, UnsupportedError
from ..robot import Robot
from .task import Task


class JointCouplingTask(Task):
    """``Σⱼ rⱼ qⱼ = offset`` over named one-DoF joints (rad for revolute, m for prismatic).

    One row: error ``e = Σⱼ rⱼ qⱼ − offset`` and Jacobian ``rⱼ`` in each joint's
    velocity column. ``ratios=[1, -1]`` keeps two joints at the same angle
    (Pink's ``JointCouplingTask``, whose offset is 0); several relations are
    several tasks.

    Args:
        joints: Joint names (one-DoF joints: revolute or prismatic).
        ratios: One ratio ``rⱼ`` per joint (unitless).
        offset: Right-hand side, in the joints' units.
        cost, gain, name: As for every :class:`Task`.
    """

    @keyword_only(
        2,
        "JointCouplingTask(joint_names, ratios, cost, configuration)",
        "JointCouplingTask(joints, ratios, offset=0.0, cost=1.0)",
    )
    def __init__(
        self,
        joints: Sequence[str],
        ratios: Sequence[float],
        *,
        offset: float = 0.0,
        cost: float = 1.0,
        gain: float = 1.0,
        name: str | None = None,
    ) -> None:
        super().__init__(cost, gain, name or "joint_coupling")
        self.joints = [str(j) for j in joints]
        self.ratios = as_finite_vector(ratios, f"ratios of {self.name!r}")
        if not self.joints or self.ratios.size != len(self.joints):
            raise TaskDefinitionError(
                f"{self.name!r}: give one ratio per joint ({len(self.joints)} joints, "
                f"{self.ratios.size} ratios)"
            )
        self.offset = float(offset)
        if not np.isfinite(self.offset):
            raise TaskDefinitionError(f"{self.name!r}: offset must be finite, got {offset!r}")
        self._indices: tuple[object, np.ndarray, np.ndarray] | None = None

    def _columns(self, configuration: AnyConfiguration) -> tuple[np.ndarray, np.ndarray]:
        """``(q indices, v indices)`` of the joints in this configuration's model."""
        model = getattr(configuration, "model", None)
        if model is None:
            raise UnsupportedError(
                f"{self.name!r} needs joint names, but the configuration is a plain joint "
                "vector; pass tq.Configuration(robot, q)"
            )
        if self._indices is not None and self._indices[0] is model:
            return self._indices[1], self._indices[2]
        iq, iv = [], []
        for name in self.joints:
            jid = cast(Robot, configuration.robot).joint_id(name)  # names near misses
            joint = model.joints[jid]
            if joint.nq != 1 or joint.nv != 1:
                raise UnsupportedError(
                    f"{self.name!r}: joint {name!r} is a {joint.shortname()} (nq={joint.nq}, "
                    f"nv={joint.nv}); couplings take one-DoF joints only"
                )
            iq.append(joint.idx_q)
            iv.append(joint.idx_v)
        self._indices = (model, np.array(iq), np.array(iv))
        return self._indices[1], self._indices[2]

    def compute_error(self, configuration: AnyConfiguration) -> np.ndarray:
        iq, _ = self._columns(configuration)
        return np.array([float(self.ratios @ configuration.q[iq]) - self.offset])

    def compute_jacobian(self, configuration: AnyConfiguration) -> np.ndarray:
        _, iv = self._columns(configuration)
        J = np.zeros((1, configuration.nv))
        J[0, iv] = self.ratios
        return J

    def __repr__(self) -> str:
        return f"JointCouplingTask({self.joints}, ratios={self.ratios.tolist()})"
