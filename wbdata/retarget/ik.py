"""The retargeting IK: placo (pinocchio) QP inverse kinematics over a trajectory of frame targets.

One ``placo.KinematicsSolver`` per IK stage, all on one ``placo.RobotWrapper`` of the embedded G1 (free-floating
base), so switching stage costs nothing. Each stage holds soft position and orientation tasks for the config
entries with a non-zero cost in that stage (QP weight = cost^2, GMR/mink-style costs), a regularization task
(``damping``, GMR's solve_ik damping) and optionally a posture task.

Limits, always on:

- placo's joint position limits and joint velocity limits (``solver.dt = 1 / fps``, the model's speed limits times
  ``velocity_limit_scale``) bound every QP step;
- since a frame may take several steps, its end configuration is also bounded to the box
  ``max(lower, q_prev - v dt) <= q <= min(upper, q_prev + v dt)``, where ``q_prev`` is the previous frame's
  solution. So the output never moves a joint faster than its (scaled) limit between frames, whatever the iteration
  count. The box is the intersection of the position limits with the velocity budget, so it is written as the
  position limits themselves (two in-place writes into the model's limit vectors, which placo's joint-limit
  constraint reads each step): the same feasible set as a separate box constraint beside the limits, without its
  2 x 29 extra QP inequality rows (a separate ``JointSpaceHalfSpacesConstraint`` box made every step ~10 % dearer,
  measured on CMU 01_01; the output is bit-identical).

Adaptive damping (``solver.adaptive_damping``): a target that asks a limb to be longer than the robot's (a subject
whose scaled legs outgrow the G1's: the height-based scaling smpl24_pico used before segment lengths) is tracked
best with the knee straight, where the ankle's Jacobian along the knee vanishes. There Gauss-Newton steps with the plain damping jump across the
straight knee and back (each step the size of the velocity bound; measured on CMU 01_01 delivered as a 50 Hz PICO
recording: 39 % of frames still moving after 8 steps, 16 % after 100), so every warm-started frame halves a step that
reverses the previous one (the midpoint of a jump across the minimum) and raises its damping, lowering it again while
the steps agree; convergence is judged on the step rescaled to the configured damping (see ``_iterate``). A frame
that needs no reversal is solved exactly as without the option.

Streaming: the first frame starts from the config's standing pose placed under the first pelvis target (position
and heading) and iterates each stage to convergence (no velocity budget between frames yet, only per-step limits),
so it cannot collapse into a folded pose. Every later frame warm-starts (``solver.warm_start``: from the previous
solution, or from it moved on by the last frame-to-frame change, clipped to the frame's box: a constant-velocity
prediction, which needs fewer steps on smooth motion: see the config key list) and runs at most
``max_iterations_per_frame[stage]`` steps per stage, stopping a stage early once the largest step component
(rescaled to the configured damping) is below ``convergence_tol``. Targets are written into the tasks in place
(orientation targets through the numpy views placo exposes). Deterministic: same input and config -> identical arrays.

Self-collision avoidance, optional (``solver.self_collision`` of the config, off by default): every stage also holds
placo's ``AvoidSelfCollisionsConstraint``. At each QP step placo computes the distance of every checked pair of
collision geometries and, for the pairs closer than ``trigger_m``, bounds the step so that their closest points stay
``margin_m`` apart (linearised: d + n^T (J_a - J_b) dq >= margin). The geometry is the official collision meshes
(needs the official description directory: argument or ``$WBDATA_ROBOTS``), replaced by their convex hulls, which is
what MuJoCo collides (``collision.py``, the quality check) and what makes distances cheap and signed (GJK/EPA on
hulls: ~10 us a pair, against ~1.4 ms for coal's triangle-mesh distance, which is also 0 for any overlap). Checked
pairs: all pairs of rigid bodies minus a body and its nearest ancestor with geometry (as ``collision.py``) minus the
config's ``excluded_pairs``. Off, the solver is the one without the option, operation for operation.

Frames and units: Z-up world, metres, radians; quaternions wxyz (placo's free-flyer stores xyzw internally).
"""

from __future__ import annotations

import contextlib
import gc
import json
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import placo

from wbdata.errors import RetargetError
from wbdata.retarget.config import RetargetConfig, SelfCollisionConfig
from wbdata.retarget.targets import RetargetTargets
from wbdata.robot.description import RobotDescription, g1
from wbdata.robot.urdf import ROBOTS_ENV, resolve_mesh_dir, urdf_path
from wbdata.rotations import heading_rad, quat_wxyz_to_matrix, quat_wxyz_to_xyzw, quat_xyzw_to_wxyz

#: The velocity budget of the per-frame box is widened by this much (rad) on each side. Where a box face coincides
#: with placo's per-step velocity bound (the first step of a frame) the QP would hold two identical constraints,
#: which makes eiquadprog's active set singular ("infeasible QP"); widened, the box is inactive there and the step
#: bound rules. The output may so exceed a speed limit by at most this much per frame, a numerical margin that the
#: limit-respecting smoothing removes exactly. The position limits themselves are never widened.
_BOX_MARGIN_RAD = 1e-7

#: A step reverses the previous one when its component against it exceeds this fraction of the previous step
#: (step . previous < -this * |previous|^2): an alternation that shrinks faster (a plain Gauss-Newton iteration
#: converging by itself, as on most CMU BVH frames) is left alone.
_REVERSAL_SHRINK = 0.5


@dataclass(frozen=True)
class IkResult:
    """A solved trajectory (before smoothing).

    Attributes:
        root_pos_world_m: (T, 3) pelvis position, m.
        root_quat_world_wxyz: (T, 4) pelvis orientation.
        joint_pos_rad: (T, J) joint positions, rad, in ``description.actuated_joint_names`` (SDK) order.
        converged: (T,) bool, True where the last stage's final step was below ``convergence_tol``.
        iterations: (T,) QP solves spent on each frame (all stages).
        solve_seconds: wall time of the IK loop alone (first-frame convergence included), s.
    """

    root_pos_world_m: np.ndarray
    root_quat_world_wxyz: np.ndarray
    joint_pos_rad: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray
    solve_seconds: float

    @property
    def frames_per_second(self) -> float:
        return len(self.joint_pos_rad) / self.solve_seconds if self.solve_seconds > 0 else float("inf")


def _urdf(description: RobotDescription) -> str:
    """Path of the kinematics-only URDF of ``description`` (content-addressed, written once)."""
    return str(urdf_path(description, geometry=False))


def _collision_urdf(description: RobotDescription, official_dir: str | Path | None) -> str:
    """Path of the URDF with the official collision meshes.

    Raises:
        RetargetError: no official directory (argument or ``$WBDATA_ROBOTS``).
    """
    if resolve_mesh_dir(official_dir) is None:
        raise RetargetError(
            f"self-collision avoidance needs the official G1 collision meshes: set ${ROBOTS_ENV} "
            "(or pass --robots DIR) to the official robot description directory (holding meshes/)"
        )
    return str(urdf_path(description, official_dir=official_dir, geometry=True))


def self_collision_pairs(
    robot: placo.RobotWrapper, excluded_links: tuple[tuple[str, str], ...] = ()
) -> list[tuple[int, int]]:
    """(geometry index a, geometry index b) pairs of ``robot.collision_model`` to keep apart, a < b.

    A rigid body is a pinocchio joint (links on fixed joints are merged into it, as MuJoCo merges them). Never
    checked: two geometries of one body, a body and its nearest ancestor that has geometry (touching at their joint
    by design: the torso and the pelvis, whose waist links carry none), and pairs whose links (the geometries'
    parent frames, sorted) are in ``excluded_links``.
    """
    model, geoms = robot.model, robot.collision_model.geometryObjects
    body = [int(g.parentJoint) for g in geoms]
    link = [model.frames[int(g.parentFrame)].name for g in geoms]
    has_geometry = set(body)

    def geometric_parent(joint: int) -> int:
        parent = int(model.parents[joint])
        while parent > 0 and parent not in has_geometry:
            parent = int(model.parents[parent])
        return parent

    adjacent = {frozenset((j, geometric_parent(j))) for j in has_geometry}
    excluded = {tuple(sorted(p)) for p in excluded_links}
    pairs = []
    for a in range(len(geoms)):
        for b in range(a + 1, len(geoms)):
            if body[a] == body[b] or frozenset((body[a], body[b])) in adjacent:
                continue
            if tuple(sorted((link[a], link[b]))) in excluded:
                continue
            pairs.append((a, b))
    return pairs


@contextlib.contextmanager
def _quiet_stderr():
    """Silence the C++ stderr (fd 2) inside the block: when it loads collision geometry placo prints a warning listing
    the adjacent links that touch in the zero pose, which reads like an error (those pairs are never checked, see
    :func:`self_collision_pairs`). Errors still arrive as Python exceptions."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "wb") as devnull:
            os.dup2(devnull.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _convex_hull_geometry(robot: placo.RobotWrapper) -> None:
    """Replace every mesh collision geometry of ``robot`` by its convex hull (in place; see the module docstring)."""
    for geom_object in robot.collision_model.geometryObjects:
        geometry = geom_object.geometry
        if hasattr(geometry, "buildConvexRepresentation"):  # coal BVH (triangle mesh) models only
            geometry.buildConvexRepresentation(False)
            geom_object.geometry = geometry.convex


def _load_pairs(robot: placo.RobotWrapper, pairs: list[tuple[int, int]]) -> None:
    """Make ``pairs`` (geometry indices) the robot's only collision pairs (placo reads them from a JSON file)."""
    with tempfile.TemporaryDirectory(prefix="wbdata-collisions-") as tmp:
        path = Path(tmp) / "collisions.json"
        path.write_text(json.dumps([list(p) for p in pairs]))
        robot.load_collision_pairs(str(path))


def joint_limits(description: RobotDescription) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(J,) lower, upper position limits (rad) and (J,) speed limits (rad/s) of the actuated joints, SDK order."""
    joints = description.actuated_joints
    lower = np.array([j.position_limits_rad[0] for j in joints])
    upper = np.array([j.position_limits_rad[1] for j in joints])
    velocity = np.array([j.velocity_limit_rad_s for j in joints])
    return lower, upper, velocity


class _StageSolver:
    """One placo KinematicsSolver: the tasks of one IK stage plus limits (the per-frame box is the robot's)."""

    def __init__(
        self,
        robot: placo.RobotWrapper,
        config: RetargetConfig,
        stage: int,
        dt_s: float,
        q_index: np.ndarray,
        description: RobotDescription,
        self_collision: SelfCollisionConfig | None = None,
    ):
        self.solver = placo.KinematicsSolver(robot)
        self.solver.enable_joint_limits(True)
        self.solver.enable_velocity_limits(True)
        self.solver.dt = dt_s
        pos_cost, ori_cost = config.stage_costs(stage)
        self.weighted_tasks: list[tuple[float, placo.Task]] = []
        self.position_tasks: list[tuple[int, placo.PositionTask]] = []
        self.orientation_tasks: list[tuple[int, placo.OrientationTask]] = []
        for k, entry in enumerate(config.targets):
            if pos_cost[k] > 0:
                task = self.solver.add_position_task(entry.frame, np.zeros(3))
                task.configure(f"{entry.frame}_position", "soft", float(pos_cost[k]) ** 2)
                self.position_tasks.append((k, task))
                self.weighted_tasks.append((float(pos_cost[k]) ** 2, task))
            if ori_cost[k] > 0:
                task = self.solver.add_orientation_task(entry.frame, np.eye(3))
                task.configure(f"{entry.frame}_orientation", "soft", float(ori_cost[k]) ** 2)
                self.weighted_tasks.append((float(ori_cost[k]) ** 2, task))
                self.orientation_tasks.append((k, task))
        # Damping: placo's regularization task adds weight * ||step||^2. Its weight is GMR's (mink's) damping, plus
        # during the first frame a Levenberg-Marquardt term lm_damping * sum_k cost_k^2 ||e_k||^2 (mink FrameTask
        # lm_damping): large while the standing pose is far from the targets or they are unreachable (a straight
        # knee asked to stretch), so those Gauss-Newton steps do not oscillate. Warm-started frames begin within a
        # step of their optimum and use plain damping: an LM term there would only slow convergence, since
        # inconsistent targets leave a residual that never vanishes.
        self.damping = config.solver.damping
        self.lm_damping = 0.0
        self.regularization = self.solver.add_regularization_task(max(self.damping, 1e-12))
        self.lm_cost = 0.0
        self._weight: float | None = None  # the regularization weight last configured (None: not yet by step)
        if config.solver.posture_cost > 0:
            posture = self.solver.add_joints_task()
            posture.set_joints(
                dict(zip(description.actuated_joint_names, map(float, config.solver.initial_joint_pos_rad)))
            )
            posture.configure("posture", "soft", config.solver.posture_cost**2)
        if self_collision is not None and self_collision.enabled:
            avoid = self.solver.add_avoid_self_collisions_constraint()
            avoid.self_collisions_margin = self_collision.margin_m
            avoid.self_collisions_trigger = self_collision.trigger_m
            if self_collision.weight > 0:
                avoid.configure("self_collisions", "soft", self_collision.weight)
            else:
                avoid.configure("self_collisions", "hard", 1.0)

    def set_targets(self, pos_world_m: np.ndarray, rot_world: np.ndarray) -> None:
        """Write one frame's (K, 3) positions and (K, 3, 3) rotations into the tasks of this stage."""
        for k, task in self.position_tasks:
            task.target_world = pos_world_m[k]
        for k, task in self.orientation_tasks:
            task.R_world_frame = rot_world[k]  # (the setter costs half a write into the view placo also returns)

    def step(self) -> np.ndarray:
        """One damped QP step from the current configuration (applied to the robot); returns the step (nv,)."""
        weight = self.damping + self.lm_damping * self.lm_cost
        if weight != self._weight:  # (re-configuring every step cost as much as the rest of the Python per step)
            self.regularization.configure("regularization", "soft", weight)
            self._weight = weight
        step = self.solver.solve(True)
        if self.lm_damping > 0:
            # The tasks' errors at the configuration this step started from (placo updated them in solve): the LM
            # term of the next step, one step late, which spares a second evaluation of every task.
            self.lm_cost = sum(w * task.error_norm() ** 2 for w, task in self.weighted_tasks)
        return step


class PlacoRetargetSolver:
    """The IK of one retarget config at one frame rate, on the embedded G1 (reusable across clips of that rate)."""

    def __init__(
        self,
        config: RetargetConfig,
        fps: float,
        description: RobotDescription | None = None,
        *,
        official_dir: str | Path | None = None,
    ):
        """
        Args:
            official_dir: the official G1 description directory (collision meshes), used only when the config's
                self-collision avoidance is on; None reads ``$WBDATA_ROBOTS``.

        Raises:
            RetargetError: the config is for another robot, or self-collision avoidance is on without the meshes.
        """
        if not np.isfinite(fps) or fps <= 0:
            raise ValueError(f"fps: expected a positive number, got {fps}")
        self.config = config
        self.fps = float(fps)
        self.description = description or g1()
        if self.description.robot != config.robot:
            raise RetargetError(
                f"config '{config.name}' is for robot '{config.robot}', the model is '{self.description.robot}'"
            )
        self_collision = config.solver.self_collision
        if self_collision.enabled:
            urdf = _collision_urdf(self.description, official_dir)
            with _quiet_stderr():
                self.robot = placo.RobotWrapper(urdf)
            _convex_hull_geometry(self.robot)
            self.collision_pairs = self_collision_pairs(self.robot, self_collision.excluded_pairs)
            _load_pairs(self.robot, self.collision_pairs)
        else:
            self.robot = placo.RobotWrapper(_urdf(self.description), placo.Flags.ignore_collisions)
            self.collision_pairs = []
        names = self.description.actuated_joint_names
        self.q_index = np.array([self.robot.get_joint_offset(n) for n in names])
        self.lower_rad, self.upper_rad, velocity = joint_limits(self.description)
        self.velocity_limit_rad_s = velocity * config.solver.velocity_limit_scale
        for name, v in zip(names, self.velocity_limit_rad_s):
            self.robot.set_velocity_limit(name, float(v))
        # Views of the model's position limits (placo's joint-limit constraint reads them each step): the per-frame
        # box is written here (set_box). self.model keeps the wrapper that owns the views alive.
        self.model = self.robot.model
        n = len(self.q_index)
        contiguous = np.array_equal(self.q_index, self.q_index[0] + np.arange(n))
        self._contiguous = bool(contiguous)
        self._joints = slice(int(self.q_index[0]), int(self.q_index[0]) + n) if contiguous else self.q_index
        self._lower_view, self._upper_view = self.model.lowerPositionLimit, self.model.upperPositionLimit
        self.stages = [
            _StageSolver(self.robot, config, s, 1.0 / self.fps, self.q_index, self.description, self_collision)
            for s in range(config.num_stages)
        ]
        self.root_target = (
            config.frame_names.index(self.description.root_link)
            if self.description.root_link in config.frame_names
            else None
        )

    # ---- state ------------------------------------------------------------------------------------------------
    def set_box(self, lower_rad: np.ndarray, upper_rad: np.ndarray) -> None:
        """Bound every following step's end configuration to ``[lower_rad, upper_rad]`` ((J,) rad, SDK order,
        inside the position limits), for all stages: written into the model's position limits in place."""
        self._lower_view[self._joints] = lower_rad
        self._upper_view[self._joints] = upper_rad

    def _standing_start(self, pos_world_m: np.ndarray, rot_world: np.ndarray) -> None:
        """Standing pose under the first frame's pelvis target (position, heading only)."""
        q = self.robot.state.q
        q[:] = 0.0
        if self.root_target is not None:
            q[:3] = pos_world_m[self.root_target]
            yaw = float(heading_rad(rot_world[self.root_target]))
        else:
            q[:3] = pos_world_m.mean(axis=0)
            yaw = 0.0
        q[3:7] = quat_wxyz_to_xyzw(np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]))
        q[self.q_index] = self.config.solver.initial_joint_pos_rad
        self.robot.state.qd[:] = 0.0
        self.robot.update_kinematics()

    def _iterate(
        self, stage: _StageSolver, max_iterations: int, tol: float, adaptive: bool = False
    ) -> tuple[int, bool]:
        """Up to ``max_iterations`` QP steps of one stage; (steps taken, converged).

        Converged: the last step, rescaled to the configured damping (``max |step| * lambda / damping``), is below
        ``tol``. With ``adaptive`` (warm frames, ``solver.adaptive_damping`` on) the damping lambda of the next step
        adapts: a step that reverses the previous one (its component against it is over ``_REVERSAL_SHRINK`` of
        it: the iterate jumped across the minimum, the straight-knee case of the module docstring) is halved (the iterate moves to that step's midpoint) and
        lambda grows by ``reversal_factor`` (at most ``max_factor`` * damping); any other step shrinks lambda by
        ``recovery_factor`` (down to damping). Since every eigen-component of a damped step shrinks by at most
        lambda / damping when lambda grows, the rescaled step bounds the step the configured damping would take, so
        the criterion keeps its meaning: one more plain step would move nothing by more than ``tol``.
        """
        robot = self.robot
        damping = stage.damping
        ratio, previous, previous_sq = 1.0, None, 0.0  # lambda / damping (no effect when damping is 0)
        settings = self.config.solver.adaptive_damping
        try:
            for i in range(max_iterations):
                robot.update_kinematics()
                stage.damping = damping * ratio
                step = stage.step()
                if abs(step).max() * ratio < tol:
                    return i + 1, True
                if not adaptive:
                    continue
                if previous is not None and float(step.dot(previous)) < -_REVERSAL_SHRINK * previous_sq:
                    # back to the midpoint of this step: q_after (-) step / 2 (exact on the free-flyer's SE(3) too)
                    robot.state.q = pin.integrate(self.model, robot.state.q, -0.5 * step)
                    ratio = min(ratio * settings.reversal_factor, settings.max_factor)
                else:
                    ratio = max(1.0, ratio / settings.recovery_factor)
                previous = step  # (halved after a reversal: a next step back across the midpoint reverses again)
                previous_sq = float(step.dot(step))
            return max_iterations, False
        finally:
            stage.damping = damping

    # ---- solve ------------------------------------------------------------------------------------------------
    def solve(self, targets: RetargetTargets) -> IkResult:
        """Track ``targets`` (whose frame names must be the config's) over all its frames.

        Raises:
            RetargetError: the targets do not match the config, or a QP became infeasible (names the frame).
        """
        if targets.frame_names != self.config.frame_names:
            raise RetargetError(
                f"targets are for frames {targets.frame_names}, config '{self.config.name}' has "
                f"{self.config.frame_names}"
            )
        if not np.isclose(targets.fps, self.fps):
            raise RetargetError(f"targets at {targets.fps} fps, solver built for {self.fps} fps")
        num_frames = targets.num_frames
        pos = np.ascontiguousarray(targets.pos_world_m)
        rot = np.ascontiguousarray(quat_wxyz_to_matrix(targets.quat_world_wxyz))
        tol = self.config.solver.convergence_tol
        adaptive = self.config.solver.adaptive_damping.enabled
        extrapolate = self.config.solver.warm_start == "constant_velocity"
        per_frame = self.config.solver.max_iterations_per_frame
        max_step = self.velocity_limit_rad_s / self.fps + _BOX_MARGIN_RAD
        q_out = np.empty((num_frames, self.robot.model.nq))
        converged = np.zeros(num_frames, dtype=bool)
        iterations = np.zeros(num_frames, dtype=np.int64)
        robot = self.robot
        q_index, joints = self.q_index, self._joints
        lower, upper = self.lower_rad, self.upper_rad
        t = 0
        # No garbage collection inside the loop: it allocates only small arrays freed at once (no cycles), yet the
        # allocations kept triggering collections of the whole heap (~7 % of the loop's time, measured with perf).
        collecting = gc.isenabled()
        gc.disable()
        start = time.perf_counter()
        try:
            self._standing_start(pos[0], rot[0])
            self.set_box(lower, upper)
            # (views of the model's limits where the joints are contiguous, else the warm frames' box goes through
            # these arrays and set_box)
            box_lower, box_upper = self._lower_view[joints], self._upper_view[joints]
            for stage in self.stages:
                stage.lm_damping, stage.lm_cost = self.config.solver.first_frame_lm_damping, 0.0
                stage.set_targets(pos[0], rot[0])
                n, ok = self._iterate(stage, self.config.solver.first_frame_max_iterations, tol)
                iterations[0] += n
                stage.lm_damping = 0.0
            converged[0] = ok
            # robot.state.q is read afresh after every solve: placo moves a new vector into it, so an older numpy
            # view of it would point at freed memory.
            q_out[0] = robot.state.q
            for t in range(1, num_frames):
                # the box, computed straight into the model's limits: max(lower, q_prev - v dt) .. min(upper, ...)
                q_prev = q_out[t - 1, joints]
                np.maximum(np.subtract(q_prev, max_step, out=box_lower), lower, out=box_lower)
                np.minimum(np.add(q_prev, max_step, out=box_upper), upper, out=box_upper)
                if not self._contiguous:
                    self.set_box(box_lower, box_upper)
                if extrapolate and t >= 2:
                    robot.state.q = extrapolated_configuration(
                        self.model, q_out[t - 2], q_out[t - 1], joints, box_lower, box_upper
                    )
                ok = True
                for stage, max_iter in zip(self.stages, per_frame):
                    if max_iter == 0:
                        continue
                    stage.set_targets(pos[t], rot[t])
                    n, ok = self._iterate(stage, max_iter, tol, adaptive)
                    iterations[t] += n
                converged[t] = ok
                q_out[t] = robot.state.q
        except RuntimeError as exc:  # placo's QPError arrives as RuntimeError('QPError: ...')
            raise RetargetError(f"IK failed at frame {t}: {exc}") from None
        finally:
            self.set_box(lower, upper)  # the model's own limits again
            if collecting:
                gc.enable()
        solve_seconds = time.perf_counter() - start
        quat = quat_xyzw_to_wxyz(q_out[:, 3:7])
        quat /= np.linalg.norm(quat, axis=1, keepdims=True)
        return IkResult(
            root_pos_world_m=q_out[:, :3].copy(),
            root_quat_world_wxyz=quat,
            joint_pos_rad=q_out[:, q_index],
            converged=converged,
            iterations=iterations,
            solve_seconds=solve_seconds,
        )


def extrapolated_configuration(
    model: pin.Model,
    q_before: np.ndarray,
    q_last: np.ndarray,
    q_index: np.ndarray,
    lower_rad: np.ndarray,
    upper_rad: np.ndarray,
) -> np.ndarray:
    """(nq,) constant-velocity warm start: ``q_last`` moved on by the change from ``q_before`` to it.

    The base moves by the same SE(3) increment in its own frame (pinocchio difference / integrate, exact for the
    free-flyer), the joints by their last change; the joints (``q_index`` entries) are then clipped to
    ``[lower_rad, upper_rad]`` (the frame's box), so the start is a configuration the frame may end at.

    Args:
        model: the pinocchio model of the placo robot (free-flyer: [xyz, quat xyzw, joints]).
        q_before, q_last: (nq,) the two previous frames' solutions.
        q_index: (J,) configuration indices of the actuated joints (or the slice of them); lower_rad, upper_rad:
            (J,) bounds, rad.
    """
    q = pin.integrate(model, q_last, pin.difference(model, q_before, q_last))
    q[q_index] = np.clip(q[q_index], lower_rad, upper_rad)
    return q


def solve_targets(
    targets: RetargetTargets,
    config: RetargetConfig,
    description: RobotDescription | None = None,
    *,
    official_dir: str | Path | None = None,
) -> IkResult:
    """One-shot :class:`PlacoRetargetSolver` (built for ``targets.fps``) over ``targets``."""
    return PlacoRetargetSolver(config, targets.fps, description, official_dir=official_dir).solve(targets)
