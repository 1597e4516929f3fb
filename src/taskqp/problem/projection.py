"""Hard equality constraints held at the position level: a Gauss–Newton correction per step.

A hard constraint row ``J v = d`` holds the *velocity*; its position-level
meaning is ``e(q⁺) = e(q) + Δt d`` (for a task at its target and ``gain=1``:
``e(q⁺) = 0``). The two agree to first order only, so a large step of the rest
of the stack moves a "hard" foot by the curvature of its kinematics times the
step squared (about 0.1 mm on Talos for a 10 cm hand target at gain 0.3).

:class:`ConstraintProjector` closes that gap after the solve. It integrates the
velocity to the configuration it reaches, ``q₁ = q ⊕ v Δt``, evaluates the hard
frame and CoM constraints there, and while their residual exceeds the tolerance
takes Gauss–Newton steps on their own rows: the minimum-norm correction
``δq = −J⁺ r`` (:class:`MinimumNorm`: the truncated-SVD pseudoinverse of
:mod:`taskqp.linalg`, by a Cholesky factor where that provably is the same),
within the velocity box the solve kept. A correction that would cross the box
is replaced by the box's least squares (an exact QP), and ``limited`` names the
joints that stopped it. The corrected velocity ``(q₁' ⊖ q) / Δt`` is what the
solver returns, so integrating it lands on the constraints, whoever
integrates: the library's scenario runner, a user's loop, a robot's velocity
controller holding ``v`` for ``Δt``.

With the one-call step (:mod:`taskqp.kernel.step`) a step's projection runs in
C++ (``cpp/step/projection.cpp``) when every projected row is a plain frame or
CoM task's on a model without Pinocchio mimic joints: the same evaluations,
corrections and report, at a fraction of the cost; this module's Python is the
fallback and the reference the tests hold it to.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import pinocchio as pin

from .. import kernel
from .._lapack import lapack
from .._validation import plain
from ..backends.factory import get_backend
from ..backends.qp import QP
from ..configuration import Configuration
from ..exceptions import InvalidInputError
from ..kernel import step as step_kernel
from ..limits.configuration import ConfigurationLimit
from ..linalg import DEFAULT_EPS, truncated_pinv
from ..tasks.com import ComTask
from ..tasks.frame import FrameTask
from ..tasks.task import BaseTask, Task
from .frame_rows import FrameBatch, _support_columns, batchable
from .hard import _joint_names

#: Below this (m or rad), a correction's step is treated as exactly on its bound.
_BOUND_SLACK = 1e-15
#: Within this of a side (rad or m), a bounded correction counts as stopped by it.
_AT_BOUND = 1e-12
#: Times a correction that makes the residual worse is halved before giving up on it.
_HALVINGS = 2
#: A correction that shrinks the residual less than this (a large one, far from the
#: constraint) has the next one evaluate the Jacobian again instead of reusing it.
_REUSE_RATE = 0.1


def _contiguous(a: np.ndarray) -> np.ndarray:
    """``a`` as the C++ projection reads it (float64, contiguous), copied only if need be."""
    return np.ascontiguousarray(a, dtype=np.float64)


#: Corrections :meth:`ConstraintProjector.project` allows (a configuration moved by
#: anything, possibly far from its constraints, not the end of one control step).
PROJECT_ITERATIONS = 10


@dataclass(frozen=True)
class ConstraintProjection:
    """Settings of the position-level projection onto the hard equality constraints.

    Args:
        tolerance: Largest residual left on a projected constraint after a step:
            the norm of a task's position rows (m) and of its orientation rows
            (rad) each. A step whose residual is already within it is left exactly
            as the solve returned it. The default, 1e-7, is a tenth of a
            micrometre: a tighter one corrects more steps (a corrected step
            costs about a quarter of a Talos solve in C++, a solve in Python).
        max_iterations: Gauss–Newton corrections per step at most (the first
            evaluates the constraints' Jacobian, the later ones reuse it).
    """

    tolerance: float = 1e-7
    max_iterations: int = 3

    def __post_init__(self) -> None:
        tol = self.tolerance
        if not isinstance(tol, (int, float)) or not np.isfinite(tol) or tol <= 0:
            raise InvalidInputError(
                f"ConstraintProjection tolerance must be a number > 0 (m or rad), got "
                f"{plain(tol)}; the default 1e-7 holds a foot to a tenth of a micrometre"
            )
        its = self.max_iterations
        if isinstance(its, bool) or not isinstance(its, (int, np.integer)) or its < 1:
            raise InvalidInputError(
                f"ConstraintProjection max_iterations must be an integer >= 1, got {its!r}"
            )


def as_projection(value: Any) -> ConstraintProjection | None:
    """``project_constraints=`` as settings: True (defaults), False/None (off), or settings."""
    if value is True:
        return ConstraintProjection()
    if value is False or value is None:
        return None
    if isinstance(value, ConstraintProjection):
        return value
    raise InvalidInputError(
        f"project_constraints must be True, False or a tq.ConstraintProjection(...), got {value!r}"
    )


@dataclass
class ProjectionReport:
    """What the projection did at one step (``solver.last_result.projection``).

    Attributes:
        iterations: Gauss–Newton corrections applied (0: the step already met the
            tolerance, and the velocity is the solve's own).
        position_residual: Largest norm of a projected task's position rows after
            the step (m).
        orientation_residual: Largest norm of a frame task's orientation rows after
            the step (rad).
        initial_position_residual, initial_orientation_residual: The same at the
            configuration the solve's velocity alone reaches (m, rad): the drift
            the projection removed.
        converged: Both residuals within the tolerance.
        limited: Joints held at a bound of the velocity box during the
            correction (the correction could not use them further).
        correction: Velocity added to the solve's answer (nv; rad/s or m/s), None
            when ``iterations == 0``.
        tasks: Names of the constraints projected.
        skipped: Why the step was not projected (None: it was), e.g. the solve
            softened the hard rows (``on_infeasible="soften"``).
    """

    iterations: int = 0
    position_residual: float = 0.0
    orientation_residual: float = 0.0
    initial_position_residual: float = 0.0
    initial_orientation_residual: float = 0.0
    converged: bool = True
    limited: list[str] = field(default_factory=list)
    correction: np.ndarray | None = None
    tasks: list[str] = field(default_factory=list)
    skipped: str | None = None

    @property
    def residual(self) -> float:
        """The larger of the two residuals (m or rad)."""
        return max(self.position_residual, self.orientation_residual)

    def __repr__(self) -> str:
        return (
            f"ProjectionReport(iterations={self.iterations}, position_residual="
            f"{self.position_residual:.3g} m, orientation_residual="
            f"{self.orientation_residual:.3g} rad, initial {self.initial_position_residual:.3g} m "
            f"/ {self.initial_orientation_residual:.3g} rad, converged={self.converged}, "
            f"limited: {len(self.limited)} joint(s)"
            + (f", skipped: {self.skipped}" if self.skipped else "")
            + ")"
        )


def projectable(task: BaseTask) -> bool:
    """Frame (absolute or relative) and CoM tasks: error-feedback rows, exact Jacobians."""
    return isinstance(task, (FrameTask, ComTask)) and isinstance(task, Task) and task.feedback_rows


class _Constraints:
    """The projected rows of a layout's hard constraints, evaluated at a configuration.

    Plain frame tasks are evaluated by the kernel's frame batch in one call
    (error and Jacobian together); CoM and relative-frame tasks by their own
    methods. Rows are stacked frames first, in a fixed order.
    """

    def __init__(self, blocks: list[tuple[Task, np.ndarray, int]], cfg: Configuration) -> None:
        picked = []
        for task, kept, _ in blocks:
            size = 6 if isinstance(task, FrameTask) else 3
            rows = kept[kept < size]  # a frame task's damping rows hold no position
            if rows.size:
                picked.append((task, rows))
        framed = [(t, r) for t, r in picked if batchable(t, cfg)]
        self.others = [(t, r) for t, r in picked if not batchable(t, cfg)]
        self.tasks = [t for t, _ in framed] + [t for t, _ in self.others]
        self.names = [task.name for task in self.tasks]  # for the reports
        self.row_sets = [r for _, r in framed] + [r for _, r in self.others]
        sizes = [r.size for r in self.row_sets]
        self.m = int(sum(sizes))
        self.m_frames = int(sum(r.size for _, r in framed))
        self.nv = cfg.nv
        self.A = np.zeros((self.m_frames, self.nv))
        self.b = np.zeros(self.m_frames)
        starts = np.cumsum([0, *sizes])
        self.starts = starts
        self.batch = (
            FrameBatch(
                [(cast(FrameTask, t), int(starts[i]), r) for i, (t, r) in enumerate(framed)],
                cfg,
                self.A,
                self.b,
            )
            if framed
            else None
        )
        # Each task's rows are sorted: its position rows (m) first, then orientation (rad);
        # ``_cuts`` starts each non-empty run, ``_pos_sums``/``_rot_sums`` index the runs.
        cuts: list[int] = []
        self._pos_sums: list[int] = []
        self._rot_sums: list[int] = []
        for i, rows in enumerate(self.row_sets):
            start, stop = int(starts[i]), int(starts[i + 1])
            mid = start + int(np.count_nonzero(rows < 3))
            if mid > start:
                self._pos_sums.append(len(cuts))
                cuts.append(start)
            if stop > mid:
                self._rot_sums.append(len(cuts))
                cuts.append(mid)
        self._cuts = np.array(cuts, dtype=np.intp)
        self._triples = bool(cuts) and np.array_equal(self._cuts, 3 * np.arange(len(cuts)))
        self._triples = self._triples and self.m == 3 * len(cuts)
        self._thirds = range(0, self.m, 3)
        self.target = np.zeros(self.m)
        self.has_target = False
        #: Every row a plain frame task's: evaluated by :meth:`frame_residuals` on a bare
        #: ``pin.Data`` (no Configuration update, no other frame's placement).
        self.frames_only = not self.others and self.batch is not None
        self._frame_ids = [cfg.frame_id(cast(FrameTask, t).frame) for t, _ in framed]
        self._framed = [cast(FrameTask, t) for t, _ in framed]
        self._coms = [cast(ComTask, t) for t, _ in self.others]
        self.compiled = self._compile(cfg, framed, cuts) if self.m else None

    def _compile(
        self, cfg: Configuration, framed: list[tuple[Task, np.ndarray]], cuts: list[int]
    ) -> Any:
        """The C++ projection of these rows (``taskqp._step.Projection``), or None.

        Only plain frame (batched) and CoM tasks, on a model the step can copy
        (:func:`taskqp.kernel.step.copies`), with the step built.
        """
        model = cfg.model
        if (
            not step_kernel.available()
            or not step_kernel.copies(model)
            or any(type(t) is not ComTask for t, _ in self.others)
        ):
            return None
        k = len(framed)
        starts = np.array(self.starts[:k], dtype=np.int64)
        kept = np.zeros((k, 6), dtype=np.uint8)
        for i, (_, rows) in enumerate(framed):
            kept[i, rows] = 1
        supports = [_support_columns(model, fid) for fid in self._frame_ids]
        offsets = np.cumsum([0, *[c.size for c in supports]]).astype(np.int64)
        flat = np.concatenate(supports).astype(np.int64) if supports else np.zeros(0, np.int64)
        com_starts = np.array(self.starts[k : len(self.tasks)], dtype=np.int64)
        com_kept = np.zeros((len(self.others), 3), dtype=np.uint8)
        for i, (_, rows) in enumerate(self.others):
            com_kept[i, rows] = 1
        segments = np.zeros((len(self.tasks), 3), dtype=np.int64)
        for i, rows in enumerate(self.row_sets):
            start = int(self.starts[i])
            mid = start + int(np.count_nonzero(rows < 3))
            segments[i] = (start, mid, int(self.starts[i + 1]))
        self._frame_targets = np.zeros((k, 4, 4))
        self._com_targets = np.zeros((len(self.others), 3))
        robot = step_kernel.robot_of(model)
        return step_kernel.module().Projection(
            robot,
            self.m,
            starts,
            kept,
            flat,
            offsets,
            np.array(self._frame_ids, dtype=np.int64),
            com_starts,
            com_kept,
            segments.ravel(),
        )

    def correct_compiled(
        self,
        q0: np.ndarray,
        v: np.ndarray,
        dt: float,
        lower: np.ndarray,
        upper: np.ndarray,
        settings: ConstraintProjection,
        eps: float,
    ) -> tuple[np.ndarray | None, tuple[Any, ...]] | None:
        """:meth:`ConstraintProjector.correct`'s projection in C++ (targets set).

        Returns ``(corrected v or None, (iterations, position, orientation,
        initial position, initial orientation, converged, limited indices))``, or
        None when the C++ projection cannot answer (a target missing, the box QP
        failed): the caller projects in Python then, which raises or answers.
        """
        ft, ct = self._frame_targets, self._com_targets
        for i, task in enumerate(self._framed):
            if task.target is None:
                return None
            ft[i] = task.target.homogeneous
        for i, com in enumerate(self._coms):
            if com.target is None:
                return None
            ct[i] = com.target
        compiled = self.compiled
        if compiled is None:
            return None
        out = np.empty(v.shape[0])
        its, pos, rot, pos0, rot0, converged, failed, limited = compiled.correct(
            q0,
            v,
            dt,
            _contiguous(lower),
            _contiguous(upper),
            ft,
            ct,
            self.target if self.has_target else _NONE,
            settings.tolerance,
            int(settings.max_iterations),
            eps,
            out,
        )
        if failed:
            return None
        return (out if its else None), (its, pos, rot, pos0, rot0, converged, limited)

    def set_targets(self, cfg: Configuration | None, dt: float) -> None:
        """The ``e(q⁺)`` each row asks for at the step from ``cfg`` (None: ``e = 0``)."""
        self.has_target = False
        if cfg is None:
            return
        for i, task in enumerate(self.tasks):
            t = _position_target(task, self.row_sets[i], cfg, dt)
            if t is not None:
                if not self.has_target:
                    self.target[:] = 0.0
                    self.has_target = True
                self.target[self.starts[i] : self.starts[i + 1]] = t

    def residuals(self, cfg: Configuration) -> tuple[np.ndarray, float, float]:
        """``e(q) − target`` of every row, and the worst task's position (m) and angle (rad).

        ``cfg``'s kinematics up to date (:meth:`Configuration.update`); the frame
        rows' Jacobian comes with it (:meth:`jacobian`).
        """
        r = np.empty(self.m)
        if self.batch is not None:
            self.batch.fill_errors(cfg.data)
            np.negative(self.b, out=r[: self.m_frames])
        n = len(self.tasks) - len(self.others)
        for k, (task, rows) in enumerate(self.others):
            i = n + k
            r[self.starts[i] : self.starts[i + 1]] = task.compute_error(cfg)[rows]
        return self._norms(r)

    def frame_residuals(
        self, model: Any, data: Any, q: np.ndarray
    ) -> tuple[np.ndarray, float, float]:
        """:meth:`residuals` of frame-only rows at ``q``, with their Jacobian (:meth:`jacobian`).

        Pinocchio's joint Jacobians (with the forward kinematics), the tasks' frame
        placements, then one call of the kernel's frame batch for the errors and
        the Jacobian together: a check costs about what a kinematics update does,
        and a correction needs no second evaluation for its Jacobian.
        """
        pin.computeJointJacobians(model, data, q)
        for fid in self._frame_ids:
            pin.updateFramePlacement(model, data, fid)
        batch = cast(FrameBatch, self.batch)
        batch.fill_errors(data)
        return self._norms(np.negative(self.b))

    def _norms(self, r: np.ndarray) -> tuple[np.ndarray, float, float]:
        """``r − target``, and its worst task's position (m) and orientation (rad) norms."""
        if self.has_target:
            r -= self.target
        # One reduction for every task's two sums of squares (position, orientation).
        if self._triples:  # every run three rows long (whole frame and CoM tasks)
            x = r.tolist()  # a dozen numbers: plain floats beat numpy's per-call cost
            sums = [x[i] * x[i] + x[i + 1] * x[i + 1] + x[i + 2] * x[i + 2] for i in self._thirds]
        else:
            sums = np.add.reduceat(r * r, self._cuts).tolist() if self._cuts.size else []
        pos = max([sums[i] for i in self._pos_sums], default=0.0)
        rot = max([sums[i] for i in self._rot_sums], default=0.0)
        return r, math.sqrt(pos), math.sqrt(rot)

    def jacobian(self, cfg: Configuration) -> np.ndarray:
        """The rows' Jacobian (m x nv) at the configuration of the last evaluation.

        (:meth:`residuals` at ``cfg``, or :meth:`frame_residuals` for frame-only rows.)
        """
        if not self.others:
            return self.A.copy()
        parts = [self.A] if self.batch is not None else []
        parts += [task.compute_jacobian(cfg)[rows] for task, rows in self.others]
        return np.vstack(parts)


class ConstraintProjector:
    """Projects a step's end configuration onto the hard frame and CoM constraints.

    Args:
        settings: Tolerance and iterations.
        eps: Singular-value threshold of the pseudoinverse (the solver's ``eps``).
    """

    def __init__(self, settings: ConstraintProjection, eps: float = DEFAULT_EPS) -> None:
        self.settings = settings
        self.eps = float(eps)
        self.report: ProjectionReport | None = None
        self._scratch: Configuration | None = None
        self._rows: _Constraints | None = None
        self._key: tuple[Any, ...] = ()
        self._blocks: list[Any] | None = None  # the blocks list _select last saw, and its model
        self._model: Any = None
        self._names: list[str] | None = None  # per tangent index, for ``limited``
        #: Project in C++ where the one-call step can (False: always the Python reference).
        self.compiled = True
        #: Whether the last :meth:`correct` projected in C++.
        self.last_compiled = False

    # ------------------------------------------------------------ set-up
    def _scratch_for(self, cfg: Configuration) -> Configuration:
        """A configuration of ``cfg``'s robot with its own data: the trial steps move it."""
        scratch = self._scratch
        if scratch is None or scratch.model is not cfg.model:
            scratch = self._scratch = Configuration(cfg.robot, cfg.q)
        return scratch

    def _select(
        self, blocks: list[tuple[BaseTask, np.ndarray, int]], cfg: Configuration
    ) -> _Constraints | None:
        """The projected rows of the layout's hard equality blocks (kept per layout)."""
        if blocks is self._blocks and cfg.model is self._model:
            return self._rows  # the same list as the last step's (Solver keeps it per layout)
        self._blocks, self._model = blocks, cfg.model
        # By content: a recompiled layout's arrays may reuse a freed array's id.
        key = (id(cfg.model), *((id(t), kept.tobytes(), i) for t, kept, i in blocks))
        if key != self._key:
            picked = [(cast(Task, t), kept, i) for t, kept, i in blocks if projectable(t)]
            rows = _Constraints(picked, cfg)
            self._rows = rows if rows.m else None
            self._key = key
        return self._rows

    # ------------------------------------------------------------- steps
    def correct(
        self,
        cfg: Any,
        v: np.ndarray,
        dt: float,
        blocks: list[tuple[BaseTask, np.ndarray, int]],
        lower: np.ndarray,
        upper: np.ndarray,
        rows_held: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """The velocity whose step ``cfg.q ⊕ v' dt`` lands on the hard constraints.

        Args:
            cfg: The configuration solved at (its kinematics current).
            v: The solve's velocity (nv).
            dt: Control period (s).
            blocks: ``(task, rows of positive cost, first row in E)`` of each hard
                equality constraint (:meth:`ProblemLayout.hard_equality_rows`).
            lower, upper: The velocity box the solve kept (nv, ±inf where free).
            rows_held: ``(E, d)``, the hard equality rows of the solve: when ``v``
                does not hold them (``on_infeasible="soften"`` made them a soft
                level, because they contradict each other or the limits), there is
                no configuration to project on, and ``v`` is returned as it is
                (``report.skipped`` says so).

        Returns ``v`` itself when the step already meets the tolerance; the
        report is in :attr:`report`.
        """
        self.last_compiled = False
        rows = self._select(blocks, cfg) if isinstance(cfg, Configuration) else None
        if rows is None:
            self.report = None
            return v
        if rows_held is not None and not _holds(*rows_held, v):
            self.report = ProjectionReport(
                converged=False,
                tasks=list(rows.names),
                skipped="the solve did not hold the hard rows (softened): nothing to project on",
            )
            return v
        rows.set_targets(cfg, dt)
        q0 = cfg._q
        model = cfg.model
        if self.compiled and rows.compiled is not None:
            answer = rows.correct_compiled(q0, v, dt, lower, upper, self.settings, self.eps)
            if answer is not None:
                corrected, (its, pos, rot, pos0, rot0, converged, limited) = answer
                report = ProjectionReport(
                    iterations=int(its),
                    position_residual=pos,
                    orientation_residual=rot,
                    initial_position_residual=pos0,
                    initial_orientation_residual=rot0,
                    converged=bool(converged),
                    limited=self._limited_names(model, cfg.nv, limited),
                    tasks=list(rows.names),
                )
                if corrected is not None:
                    report.correction = corrected - v
                    v = corrected
                self.report = report
                self.last_compiled = True
                return v
        q1 = pin.integrate(model, q0, v * dt)
        # The step's displacement, bounded as the velocity box bounds v.
        q, report = self._project(cfg, q1, rows, (lower, upper, v, dt))
        if report.iterations:
            corrected = pin.difference(model, q0, q) / dt
            report.correction = corrected - v
            v = corrected
        self.report = report
        return v

    def project(
        self,
        cfg: Configuration,
        blocks: list[tuple[BaseTask, np.ndarray, int]],
        lower: np.ndarray,
        upper: np.ndarray,
    ) -> ProjectionReport:
        """Move ``cfg`` onto its hard constraints (``e = 0`` on their rows), in place.

        ``lower``/``upper`` (nv) bound the displacement from ``cfg.q`` (rad or m).
        Up to :data:`PROJECT_ITERATIONS` corrections (or the settings' own, if more).
        """
        rows = self._select(blocks, cfg)
        if rows is None:
            self.report = ProjectionReport()
            return self.report
        rows.set_targets(None, 0.0)
        q, report = self._project(
            cfg,
            cfg._q,
            rows,
            (lower, upper, None, 1.0),
            max(PROJECT_ITERATIONS, self.settings.max_iterations),
        )
        if report.iterations:
            cfg.update(q)
        self.report = report
        return report

    def _project(
        self,
        cfg: Configuration,
        q: np.ndarray,
        rows: _Constraints,
        box: tuple[np.ndarray, np.ndarray, np.ndarray | None, float],
        max_iterations: int | None = None,
    ) -> tuple[np.ndarray, ProjectionReport]:
        """Gauss–Newton from ``q`` while the residual exceeds the tolerance; ``(q', report)``.

        ``box = (lower, upper, v, dt)`` bounds the displacement from ``q`` by
        ``(lower − v) dt ≤ δq ≤ (upper − v) dt`` (``v`` None: by ``lower, upper``).
        The Jacobian is evaluated at the first correction and reused by the
        later ones (a chord step: at the few micrometres left after the first,
        it shrinks the residual as fast as a new Jacobian would), unless a
        correction shrank the residual less than tenfold.
        """
        scratch = self._scratch_for(cfg)
        model, data = scratch.model, scratch.data

        def evaluate(q: np.ndarray) -> tuple[np.ndarray, float, float]:
            if rows.frames_only:
                return rows.frame_residuals(model, data, q)
            scratch._move_to(q)
            return rows.residuals(scratch)

        r, pos, rot = evaluate(q)
        tol = self.settings.tolerance
        if max(pos, rot) <= tol:  # the usual step: no correction, and nothing more to pay
            return q, ProjectionReport(
                position_residual=pos,
                orientation_residual=rot,
                initial_position_residual=pos,
                initial_orientation_residual=rot,
                tasks=list(rows.names),
            )
        report = ProjectionReport(
            initial_position_residual=pos,
            initial_orientation_residual=rot,
            tasks=list(rows.names),
        )
        lower, upper, v, dt = box
        # Bounds on the whole displacement (nv; ±inf where free, which compares as free).
        lo, hi = (lower, upper) if v is None else ((lower - v) * dt, (upper - v) * dt)
        moved = np.zeros(cfg.nv)  # the correction so far
        step: _BoundedStep | None = None
        budget = self.settings.max_iterations if max_iterations is None else max_iterations
        limited: set[int] = set()  # tangent indices a bound stopped, over every correction
        while max(pos, rot) > tol and report.iterations < budget:
            if step is None:  # the Jacobian at q (the last evaluation's); later ones reuse it
                step = _BoundedStep(rows.jacobian(scratch), self.eps)
            dq = step(r, lo - moved, hi - moved)
            # Halve a step that the curvature makes worse than staying (never seen on
            # Talos below 20 cm hand jumps, but a Gauss-Newton step may overshoot).
            for _ in range(_HALVINGS + 1):
                trial = pin.integrate(model, q, dq)
                r_new, pos_new, rot_new = evaluate(trial)
                if max(pos_new, rot_new) < max(pos, rot):
                    break
                dq = 0.5 * dq
            else:
                break  # no step helped: stay
            limited |= step.limited
            if max(pos_new, rot_new) > _REUSE_RATE * max(pos, rot):
                step = None  # the reused Jacobian converges too slowly: a new one next
            moved += dq
            q, r, pos, rot = trial, r_new, pos_new, rot_new
            report.iterations += 1
        report.position_residual, report.orientation_residual = pos, rot
        report.converged = max(pos, rot) <= tol
        report.limited = self._limited_names(model, cfg.nv, sorted(limited))
        return q, report

    def _limited_names(self, model: Any, nv: int, limited: Sequence[int]) -> list[str]:
        """The joint names of tangent indices ``limited`` (sorted), for the report."""
        if not limited:
            return []
        if self._names is None or len(self._names) != nv:
            self._names = _joint_names(model, nv)
        return [self._names[i] for i in limited]


#: A hard row counts as held by the solve within this (relative to 1 + max |v|).
_HELD = 1e-6


def _holds(E: np.ndarray, d: np.ndarray, v: np.ndarray) -> bool:
    """True if ``E v = d`` within :data:`_HELD` (relative): the solve kept its hard rows."""
    if not E.shape[0]:
        return True
    return float(np.max(np.abs(E @ v - d))) <= _HELD * (1.0 + float(np.max(np.abs(v))))


def position_bounds(limits: Sequence[Any], cfg: Configuration) -> tuple[np.ndarray, np.ndarray]:
    """Displacement bounds (nv; rad or m) from ``cfg.q`` to the ``ConfigurationLimit`` limits.

    The whole distance to each limit (not the limit's per-step fraction), and 0 on
    a side the joint is already past: a projection never pushes a joint further out.
    """
    lower, upper = np.full(cfg.nv, -np.inf), np.full(cfg.nv, np.inf)
    for limit in limits:
        if isinstance(limit, ConfigurationLimit):
            iq, iv, q_min, q_max = limit._limits(cfg)
            q = cfg._q[iq]
            lower[iv] = np.maximum(lower[iv], np.minimum(0.0, q_min - q))
            upper[iv] = np.minimum(upper[iv], np.maximum(0.0, q_max - q))
    return lower, upper


def _position_target(
    task: Task, rows: np.ndarray, cfg: Configuration, dt: float
) -> np.ndarray | None:
    """``e(q⁺)`` the row ``J v = −(gain/dt) e + b_ff`` asks for: ``(1 − gain) e + dt b_ff``.

    None (zero) for a dead-beat task without feed-forward, the usual hard
    constraint: its error is then not needed at the start of the step.
    """
    ff = task.compute_feedforward(cfg) if task.has_feedforward else None
    if task.gain == 1.0 and ff is None:
        return None
    target = np.zeros(rows.size)
    if task.gain != 1.0:
        target += (1.0 - task.gain) * task.compute_error(cfg)[rows]
    if ff is not None:
        target += dt * np.asarray(ff)[rows]
    return target


#: The Gram route of :class:`MinimumNorm` only below this condition number of ``J Jᵀ``.
_GRAM_CONDITION = 1e8


class MinimumNorm:
    """``δq = −J⁺ r`` for one ``J`` (m x n) and any ``r``: the truncated pseudoinverse's answer.

    When every singular value of ``J`` is above ``eps`` the truncated
    pseudoinverse (:func:`~taskqp.linalg.truncated_pinv`) inverts them all and
    equals ``Jᵀ (J Jᵀ)⁻¹``: a Cholesky factor of the small ``J Jᵀ`` (m x m)
    instead of an SVD, several times cheaper for Talos' two soles (12 x 38).
    That is known without the SVD: ``λ_min(J Jᵀ) > eps²`` exactly when
    ``J Jᵀ − eps² I`` has a Cholesky factor. The same test at ``trace/1e8``
    keeps the Gram route to condition numbers below 1e8 (where squaring ``J``
    costs no digits that matter). Otherwise, or for a tall ``J``, the
    truncated SVD itself.
    """

    def __init__(self, J: np.ndarray, eps: float = DEFAULT_EPS) -> None:
        self.J = J
        self.factor: np.ndarray | None = None
        self.pinv: np.ndarray | None = None
        m, n = J.shape
        if 0 < m <= n:
            lp = lapack()
            G = J @ J.T
            # λ_min(G) above the threshold iff G − threshold·I has a Cholesky factor.
            threshold = max(eps * eps, float(G.trace()) / _GRAM_CONDITION)
            shifted = G.copy()
            shifted.flat[:: m + 1] -= threshold
            if lp.dpotrf(shifted, overwrite_a=1)[1] == 0:
                c, info = lp.dpotrf(G)
                if info == 0:
                    self.factor = c
        if self.factor is None:
            self.pinv = truncated_pinv(J, eps)

    def __call__(self, r: np.ndarray) -> np.ndarray:
        if self.factor is not None:
            y, _ = lapack().dpotrs(self.factor, r)
            return -(self.J.T @ y)
        return -(cast(np.ndarray, self.pinv) @ r)


class _BoundedStep:
    """``δq`` with ``J δq ≈ −r`` inside ``lo ≤ δq ≤ hi``, for one ``J`` (one step).

    The minimum-norm answer ``−J⁺ r`` (truncated SVD, computed once per step:
    the later iterations of a step reuse the first one's Jacobian, a chord
    step as cheap as an evaluation) when it fits the box. Otherwise the box's
    least squares, ``min ½‖J δq + r‖² + ½ μ‖δq‖²`` with ``μ = eps²``, solved by
    an exact active-set QP: never outside the box, and never a larger
    linearised residual than not moving (``δq = 0`` is feasible).
    """

    def __init__(self, J: np.ndarray, eps: float) -> None:
        self.J = J
        self.mu = max(eps * eps, 1e-12)
        self.minimum_norm = MinimumNorm(J, eps)
        self.limited: set[int] = set()  # tangent indices a bound stopped
        self._H: np.ndarray | None = None  # the box problem's Hessian, made on first need

    def __call__(self, r: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """The correction for residual ``r`` within ``lo ≤ δq ≤ hi`` (nv; ±inf where free)."""
        dq = self.minimum_norm(r)
        # Whole vectors, no index: an infinite side never binds.
        if not (np.any(dq < lo - _BOUND_SLACK) or np.any(dq > hi + _BOUND_SLACK)):
            return dq
        lb, ub = np.minimum(lo, 0.0), np.maximum(hi, 0.0)  # 0 stays feasible
        J = self.J
        if self._H is None:
            self._H = J.T @ J
            self._H.flat[:: J.shape[1] + 1] += self.mu
        dq = np.clip(_box_qp(self._H, J.T @ r, lb, ub), lb, ub)  # the solver's rounding
        at = ((dq <= lb + _AT_BOUND) & np.isfinite(lb)) | ((dq >= ub - _AT_BOUND) & np.isfinite(ub))
        self.limited.update(np.flatnonzero(at).tolist())
        return dq


_NONE = np.zeros(0)


def _box_qp(H: np.ndarray, g: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """``argmin ½ xᵀHx + gᵀx`` over ``lb ≤ x ≤ ub`` (H positive definite), exactly.

    The kernel's dense QP called directly (the backend interface's checks cost
    ten times its solve at this size, and its answer is checked here by the
    clip and by the residual the caller measures); the default backend
    without a built kernel.
    """
    if kernel.available():
        empty = np.zeros((0, H.shape[0]))
        status, _, x, *_ = kernel.module().solve_qp(H, g, empty, _NONE, empty, _NONE, _NONE, lb, ub)
        if status == 0:
            return np.asarray(x)
    return cast(np.ndarray, get_backend(None).solve(QP(H, g, lb=lb, ub=ub)))
