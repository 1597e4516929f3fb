"""Manipulability cost (Yoshikawa 1985): ``H(q) = −w(q)`` with ``w = √det(J Jᵀ)``."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pinocchio as pin

from .._validation import as_finite_matrix, plain
from ..configuration import AnyConfiguration, Configuration
from ..exceptions import ShapeError, TaskDefinitionError, UnsupportedError
from .cost import Cost, accepts_plain_q

JacobianFn = Callable[[np.ndarray], np.ndarray]

_METHODS = ("analytic", "finite_difference")


#: Pinocchio's Python bindings have kinematic Hessians from 3.9 on (placo pins 3.8).
HAS_KINEMATIC_HESSIANS = hasattr(pin, "computeJointKinematicHessians") and hasattr(
    pin, "getFrameKinematicHessian"
)


def frame_jacobian_derivatives(
    model: pin.Model,
    data: pin.Data,
    frame_id: int,
    reference: pin.ReferenceFrame = pin.LOCAL_WORLD_ALIGNED,
    q: np.ndarray | None = None,
) -> np.ndarray:
    """``dJ[k] = ∂J/∂δ_k`` (nv x 6 x nv) of a frame Jacobian, from Pinocchio's kinematic Hessian.

    ``δ`` is the tangent increment of ``q ⊕ δ`` (``pin.integrate``), so the
    result is also right on free-flyers. ``data`` must hold the joint Jacobians
    of the current ``q`` (``pin.computeJointJacobians``).

    A Pinocchio without kinematic Hessians in its Python bindings (3.8) gets
    central differences of the Jacobian along each tangent direction instead
    (step 1e-6, error ~1e-10 relative); that needs ``q``.

    Layout: Pinocchio stores the Hessian as a column-major tensor of dimensions
    (6, nv, nv) holding ``∂J[:, col]/∂δ_k`` at ``(row, col, k)``; its Python
    binding (Pinocchio 4.1) exposes that buffer with C strides, so the shape
    it reports does not index it. The buffer is therefore read in memory order
    and reshaped in Fortran order. Checked against finite differences of the
    Jacobian on Panda, Talos and the planar chain in ``tests/test_costs.py``.
    """
    # Pinocchio's kinematic Hessians refuse mimic joints ("does not support Joint
    # Mimic type"): such models take the finite differences too.
    mimic = bool(len(getattr(model, "mimicking_joints", ())))
    if not HAS_KINEMATIC_HESSIANS or mimic:
        if q is None:
            why = (
                "its kinematic Hessians do not take mimic joints"
                if mimic
                else "it has no kinematic Hessians"
            )
            raise UnsupportedError(
                f"pin {pin.__version__}: {why}; pass q to frame_jacobian_derivatives for "
                "its finite-difference fallback"
            )
        return _central_jacobian_derivatives(model, frame_id, reference, q)
    pin.computeJointKinematicHessians(model, data)
    raw = np.asarray(pin.getFrameKinematicHessian(model, data, frame_id, reference))
    nv = int(model.nv)
    tensor = raw.ravel(order="K").reshape((6, nv, nv), order="F")
    return np.ascontiguousarray(tensor.transpose(2, 0, 1))


def _central_jacobian_derivatives(
    model: pin.Model,
    frame_id: int,
    reference: pin.ReferenceFrame,
    q: np.ndarray,
    step: float = 1e-6,
) -> np.ndarray:
    """``(J(q ⊕ h e_k) − J(q ⊖ h e_k)) / 2h`` for each tangent direction k (nv x 6 x nv)."""
    nv = int(model.nv)
    scratch = model.createData()
    out = np.empty((nv, 6, nv))
    for k in range(nv):
        e = np.zeros(nv)
        e[k] = step
        plus, minus = pin.integrate(model, q, e), pin.integrate(model, q, -e)
        pin.computeJointJacobians(model, scratch, plus)
        pin.updateFramePlacements(model, scratch)
        Jp = pin.getFrameJacobian(model, scratch, frame_id, reference)
        pin.computeJointJacobians(model, scratch, minus)
        pin.updateFramePlacements(model, scratch)
        Jm = pin.getFrameJacobian(model, scratch, frame_id, reference)
        out[k] = (Jp - Jm) / (2.0 * step)
    return out


def manipulability_gradient_from_derivatives(J: np.ndarray, dJ: np.ndarray) -> np.ndarray:
    """``∂w/∂q_k`` of ``w = √det(J Jᵀ)`` given ``dJ[k] = ∂J/∂q_k`` (shape nv x m x n).

    With the thin SVD ``J = Σᵢ σᵢ uᵢ vᵢᵀ`` (m <= n), ``w = Πᵢ σᵢ`` and
    ``∂σᵢ = uᵢᵀ ∂J vᵢ``, hence

        ∂w/∂q_k = Σᵢ (Π_{j≠i} σⱼ) · uᵢᵀ (∂J/∂q_k) vᵢ.

    Away from singularities this equals the textbook
    ``w · tr((J Jᵀ)⁻¹ J (∂J/∂q_k)ᵀ)``, but it needs no inverse: when
    ``w → 0`` the gradient stays finite and bounded (its norm is at most
    ``Σᵢ Π_{j≠i} σⱼ · ‖∂J‖``). At an exact singularity ``w`` has a kink (like
    ``|x|``) and the value returned is the one-sided derivative picked by the
    SVD's sign choice, a valid direction of increase. With more rows than
    columns ``w ≡ 0`` and the gradient is zero.
    """
    m, n = J.shape
    if m > n:
        return np.zeros(dJ.shape[0])
    U, S, Vt = np.linalg.svd(J, full_matrices=False)
    # Products of all singular values but one, without dividing by a small σ.
    others = np.array([np.prod(np.delete(S, i)) for i in range(S.size)])
    sensitivity = np.einsum("ai,kab,ib->ki", U, dJ, Vt)
    return sensitivity @ others


class ManipulabilityCost(Cost):
    """``H(q) = −√det(J Jᵀ)``: minimising it raises Yoshikawa's manipulability.

    ``J`` is either a frame's Jacobian (rows optionally selected) or what a
    user function ``J(q)`` returns (e.g. a 2R arm's closed form). Descending H
    (``GradientTask``: ``v ≈ −α∇H = +α∇w``) is the textbook ``z = α ∇w``.

    The value is computed as ``√max(det(J Jᵀ), 0)``, the textbook formula
    (the clamp only removes round-off below zero at a singularity), so the
    forward-difference gradient matches a direct transcription to the last bit. Near ``w = 0``
    the determinant's round-off δ (~1e-16 times its scale) becomes ``δ / (2w)``
    on w, at most ``√δ`` (~1e-8 times the scale's square root) at ``w = 0``;
    the analytic gradient does not suffer from it.

    Two gradients (tangent space, size nv):

    * ``"analytic"``: :func:`manipulability_gradient_from_derivatives` with
      ``∂J/∂q`` from Pinocchio's kinematic Hessians (frames) or from a
      user-supplied ``jacobian_derivative`` (functions). Finite and bounded
      near singularities.
    * ``"finite_difference"``: forward differences
      ``(w(q ⊕ δ eᵢ) − w(q)) / δ`` (``pin.integrate`` on a model).

    Args:
        frame_or_jacobian_fn: A frame name, or a callable ``J(q) -> (m, nv) array``.
        rows: Rows of J to keep, e.g. ``[0, 1, 2]`` (linear part of a frame
            Jacobian) or ``[0, 1]`` (x, y of a planar chain). Default: all.
            ``det(J Jᵀ)`` of the full 6-row frame Jacobian does not depend on
            the reference frame; that of a row subset does.
        method: ``"analytic"`` or ``"finite_difference"``. Default: analytic
            when available (frames, or a function with ``jacobian_derivative``),
            else finite differences.
        delta: Finite-difference step (rad or m), > 0.
        reference: Pinocchio reference frame of a frame Jacobian; default
            ``LOCAL_WORLD_ALIGNED`` (frame origin velocity in world axes).
        jacobian_derivative: For a Jacobian function, ``dJ(q) -> (nv, m, nv)``
            with ``dJ[k] = ∂J/∂q_k``; enables the analytic gradient.
    """

    def __init__(
        self,
        frame_or_jacobian_fn: str | JacobianFn,
        rows: Sequence[int] | None = None,
        method: str | None = None,
        delta: float = 1e-6,
        reference: pin.ReferenceFrame = pin.LOCAL_WORLD_ALIGNED,
        jacobian_derivative: Callable[[np.ndarray], np.ndarray] | None = None,
        name: str = "manipulability",
    ) -> None:
        if isinstance(frame_or_jacobian_fn, str):
            self.frame: str | None = frame_or_jacobian_fn
            self.jacobian_fn: JacobianFn | None = None
        elif callable(frame_or_jacobian_fn):
            self.frame = None
            self.jacobian_fn = frame_or_jacobian_fn
        else:
            raise TaskDefinitionError(
                "ManipulabilityCost needs a frame name or a function J(q) -> array, got "
                f"{type(frame_or_jacobian_fn).__name__}"
            )
        if jacobian_derivative is not None and not callable(jacobian_derivative):
            raise TaskDefinitionError("jacobian_derivative must be a function dJ(q) -> array")
        self.jacobian_derivative = jacobian_derivative
        self.rows = None if rows is None else np.asarray(rows, dtype=int).reshape(-1)
        if self.rows is not None and self.rows.size == 0:
            raise TaskDefinitionError(f"{name}: rows is empty; keep at least one row")
        has_analytic = self.frame is not None or jacobian_derivative is not None
        if method is None:
            method = "analytic" if has_analytic else "finite_difference"
        if method not in _METHODS:
            raise TaskDefinitionError(
                f"{name}: unknown gradient method {method!r}; choose 'analytic' or "
                "'finite_difference'"
            )
        if method == "analytic" and not has_analytic:
            raise TaskDefinitionError(
                f"{name}: the analytic gradient of a Jacobian function needs "
                "jacobian_derivative=dJ (dJ(q)[k] = ∂J/∂q_k); or use method='finite_difference'"
            )
        self.method = method
        delta = float(delta)
        if not np.isfinite(delta) or delta <= 0.0:
            raise TaskDefinitionError(f"{name}: delta must be a positive step, got {plain(delta)}")
        self.delta = delta
        self.reference = reference
        self.name = name

    # ------------------------------------------------------------ jacobian
    def _select(self, J: np.ndarray) -> np.ndarray:
        if self.rows is None:
            return J
        if self.rows.max() >= J.shape[0] or self.rows.min() < -J.shape[0]:
            raise ShapeError(
                f"{self.name}: rows {self.rows.tolist()} out of range for a Jacobian with "
                f"{J.shape[0]} rows"
            )
        return J[self.rows]

    @accepts_plain_q
    def jacobian(self, configuration: AnyConfiguration) -> np.ndarray:
        """The Jacobian whose manipulability is measured (selected rows x nv)."""
        if self.frame is not None:
            J = configuration.get_frame_jacobian(self.frame, self.reference)
        else:
            J = as_finite_matrix(
                self.jacobian_fn(configuration.q),  # type: ignore[misc]  # set without a frame
                f"Jacobian returned by {self.name}'s function",
            )
        J = self._select(np.asarray(J, dtype=float))
        if J.shape[1] != configuration.nv:
            raise ShapeError(
                f"{self.name}: the Jacobian has {J.shape[1]} columns, the configuration nv="
                f"{configuration.nv}"
            )
        return J

    def _jacobian_derivatives(self, configuration: AnyConfiguration) -> np.ndarray:
        nv = configuration.nv
        if self.frame is not None:
            if not isinstance(configuration, Configuration):
                raise UnsupportedError(
                    f"{self.name}: frame {self.frame!r} needs a robot configuration"
                )
            dJ = frame_jacobian_derivatives(
                configuration.model,
                configuration.data,
                configuration.frame_id(self.frame),
                self.reference,
                configuration._q,
            )
        else:
            # Without a frame, analytic_gradient checked that a jacobian_derivative was given.
            dJ = np.asarray(
                self.jacobian_derivative(configuration.q),  # type: ignore[misc]
                dtype=float,
            )
            if dJ.ndim != 3 or dJ.shape[0] != nv or dJ.shape[2] != nv:
                raise ShapeError(
                    f"{self.name}: jacobian_derivative returned shape {dJ.shape}; expected "
                    f"(nv, m, nv) with nv={nv}"
                )
            if not np.all(np.isfinite(dJ)):
                raise ShapeError(f"{self.name}: jacobian_derivative returned NaN or inf")
        if self.rows is not None:
            dJ = dJ[:, self.rows, :]
        return dJ

    # --------------------------------------------------------------- values
    @accepts_plain_q
    def manipulability(self, configuration: AnyConfiguration) -> float:
        """``w = √det(J Jᵀ)`` (>= 0; units of J's rows multiplied)."""
        J = self.jacobian(configuration)
        return float(np.sqrt(max(np.linalg.det(J @ J.T), 0.0)))

    def value(self, configuration: AnyConfiguration) -> float:
        return -self.manipulability(configuration)

    @accepts_plain_q
    def analytic_gradient(self, configuration: AnyConfiguration) -> np.ndarray:
        """``∇H = −∇w`` from the Jacobian's derivatives (see the class docstring)."""
        if self.frame is None and self.jacobian_derivative is None:
            raise TaskDefinitionError(
                f"{self.name}: no analytic gradient without jacobian_derivative"
            )
        J = self.jacobian(configuration)
        return -manipulability_gradient_from_derivatives(
            J, self._jacobian_derivatives(configuration)
        )

    @accepts_plain_q
    def forward_difference_gradient(self, configuration: AnyConfiguration) -> np.ndarray:
        """``∇H`` by forward differences with step ``delta``."""
        return self.finite_difference_gradient(configuration, self.delta, central=False)

    def gradient(self, configuration: AnyConfiguration) -> np.ndarray:
        if self.method == "analytic":
            return self.analytic_gradient(configuration)
        return self.forward_difference_gradient(configuration)

    def __repr__(self) -> str:
        what = repr(self.frame) if self.frame is not None else "jacobian_fn"
        return f"ManipulabilityCost({what}, method={self.method!r})"
