"""The retargeting IK: placo (pinocchio) QP inverse kinematics over a trajectory of frame targets.

One ``placo.KinematicsSolver`` per IK stage, all on one ``placo.RobotWrapper`` of the embedded G1 (free-floating
base), so switching stage costs nothing. Each stage holds soft position and orientation tasks for the config
entries with a non-zero cost in that stage (QP weight = cost^2, GMR/mink-style costs), a regularization task
(``damping``, GMR's solve_ik damping) and optionally a posture task.

The warm frames' steps are placo's QP for these tasks, limits and self-collision rows solved by
:mod:`wbdata.retarget.qp_step`, compiled (the same step as placo's solve: to 1e-10 in its tests), inside a compiled
loop over the frames (:mod:`wbdata.retarget.frame_loop`: the box, the warm start, the adaptive damping and the
convergence rule of ``_solve_frames`` / ``_iterate``, which it hands a frame back to when a step needs placo). The
first frame (its LM term), a step with an overlap the compiled EPA does not resolve, and a hard self-collision
constraint go through placo. ``PlacoRetargetSolver(..., compiled_steps=False)`` sends every step through placo.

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

Self-collision avoidance (``solver.self_collision``, on in the packaged configs): the robot's embedded convex hulls
(within ~3 mm of the official collision meshes, enclosing them) and primitives over its list of link pairs that can
touch (``schemas/robots/unitree_g1_collision_pairs.yaml``), in two passes. The whole trajectory is solved without
the constraint first; a clearance check (``HullAvoidance.near_frames``: compiled GJK on the same shapes, equal to
MuJoCo's collision pipeline in a test) then flags the frames where some pair is closer than ``margin_m`` (+ 1 mm).
Only from the first frame of each run of flagged frames is the trajectory solved again with the rows of placo's
``AvoidSelfCollisionsConstraint``: per frame, at the warm start (every
step of the first frame), the shape pairs closer than twice ``trigger_m`` are selected, and each QP step keeps those
closer than ``trigger_m`` at least ``margin_m`` apart (linearised, soft rows of weight ``weight``; see
``wbdata.retarget.avoidance``). Past the run, the re-solve stops at the first frame that is back on the first pass
(within a tenth of ``convergence_tol``), whose later frames stand. This gives the single constrained pass's
solution (measured within 4e-4 rad on CMU 01_01) at a fraction of its cost: a frame whose unconstrained solution
keeps every pair ``margin_m`` apart satisfies the constraint's rows at its optimum, so the constraint would not move
it; on the CMU clip the check flags ~21 % of the frames.

Frames and units: Z-up world, metres, radians; quaternions wxyz (placo's free-flyer stores xyzw internally).
"""

from __future__ import annotations

import gc
import threading
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import placo

from wbdata.errors import RetargetError
from wbdata.retarget import frame_loop
from wbdata.retarget.avoidance import HullAvoidance
from wbdata.retarget.config import RetargetConfig, SelfCollisionConfig
from wbdata.retarget.convex_distance import PairSearch
from wbdata.retarget.qp_step import _NO_SHAPES, KinematicTree, qp_step
from wbdata.retarget.targets import RetargetTargets
from wbdata.robot.collision_geometry import g1_collision_hulls
from wbdata.robot.collision_pairs import g1_collision_pairs
from wbdata.robot.description import RobotDescription, g1
from wbdata.robot.urdf import urdf_path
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

#: A frame is solved again with the self-collision constraint when, solved without it, some listed pair is closer
#: than ``margin_m`` plus this, m. A frame whose unconstrained solution keeps every pair at least ``margin_m`` apart
#: satisfies the constraint's rows at its optimum, so the constrained solve has the same optimum there; the slack
#: covers the step-size convergence tolerance.
_CLEARANCE_SLACK_M = 0.001

#: Past a flagged run, a frame solved again within this fraction of ``convergence_tol`` of its first-pass solution
#: (every coordinate, rad or m) ends the re-solve: the first pass's later frames stand. Both passes converge only to
#: within the tolerance anyway (on CMU 01_01 the result is within 3.5e-4 rad of one constrained pass, p99 4e-6;
#: merging at 1e-6 instead re-solved 10-13 % more frames).
_MERGE_FRACTION = 0.1

#: The compiled loop's search state where it holds no avoidance.
_NO_SEARCH = PairSearch.of(_NO_SHAPES, 0)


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


def joint_limits(description: RobotDescription) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(J,) lower, upper position limits (rad) and (J,) speed limits (rad/s) of the actuated joints, SDK order."""
    joints = description.actuated_joints
    limits = []
    for joint in joints:
        if joint.position_limits_rad is None:
            raise RetargetError(f"robot '{description.robot}': actuated joint '{joint.name}' has no position limits")
        limits.append(joint.position_limits_rad)
    lower = np.array([low for low, _ in limits])
    upper = np.array([high for _, high in limits])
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
        collision: SelfCollisionConfig | None = None,
    ):
        self.solver = placo.KinematicsSolver(robot)
        self.solver.enable_joint_limits(True)
        self.solver.enable_velocity_limits(True)
        self.solver.dt = dt_s
        pos_cost, ori_cost = config.stage_costs(stage)
        self.pos_weight = np.asarray(pos_cost, dtype=np.float64) ** 2  # (K,) QP weights, for qp_step
        self.ori_weight = np.asarray(ori_cost, dtype=np.float64) ** 2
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
        # placo's regularization task weighs |dq_joints|^2 by its configured weight times the magnitude it was
        # created with (its rows are sqrt(magnitude) I): the joint regularization qp_step is given
        self.regularization_magnitude = max(self.damping, 1e-12)
        self.has_posture = config.solver.posture_cost > 0
        self.lm_cost = 0.0
        self._weight: float | None = None  # the regularization weight last configured (None: not yet by step)
        if config.solver.posture_cost > 0:
            posture = self.solver.add_joints_task()
            posture.set_joints(
                dict(zip(description.actuated_joint_names, map(float, config.solver.initial_joint_pos_rad)))
            )
            posture.configure("posture", "soft", config.solver.posture_cost**2)
        # Self-collision avoidance: placo's constraint, attached only while the robot's collision model holds pairs
        # (HullAvoidance.select).
        self.collision_settings = collision
        self.collision: placo.AvoidSelfCollisionsKinematicsConstraint | None = None

    def set_targets(self, pos_world_m: np.ndarray, rot_world: np.ndarray, tasks: bool = True) -> None:
        """Take one frame's (K, 3) positions and (K, 3, 3) rotations as this stage's targets (written into placo's
        tasks unless ``tasks`` is False: the compiled step reads them here)."""
        self.target_pos_world_m, self.target_rot_world = pos_world_m, rot_world
        if not tasks:
            return
        for k, task in self.position_tasks:
            task.target_world = pos_world_m[k]
        for k, task in self.orientation_tasks:
            task.R_world_frame = rot_world[k]  # (the setter costs half a write into the view placo also returns)

    def set_collision(self, active: bool) -> None:
        """Attach (``active``) or remove placo's self-collision constraint."""
        if not active:
            if self.collision is not None:
                self.solver.remove_constraint(self.collision)
                self.collision = None
            return
        if self.collision is None and self.collision_settings is not None:
            settings = self.collision_settings
            self.collision = self.solver.add_avoid_self_collisions_constraint()
            self.collision.self_collisions_margin = settings.margin_m
            self.collision.self_collisions_trigger = settings.trigger_m
            if settings.weight > 0:
                self.collision.configure("self_collisions", "soft", settings.weight)
            else:
                self.collision.configure("self_collisions", "hard", 1.0)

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
        compiled_steps: bool = True,
    ):
        """
        Args:
            compiled_steps: solve the steps without self-collision rows with the compiled step
                (:mod:`wbdata.retarget.qp_step`); False: every step through placo (the reference it is tested
                against).

        Raises:
            RetargetError: the config is for another robot, or self-collision avoidance is on for a robot without
                embedded collision geometry.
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
        self.robot = placo.RobotWrapper(_urdf(self.description), placo.Flags.ignore_collisions)
        names = self.description.actuated_joint_names
        self.q_index = np.array([self.robot.get_joint_offset(n) for n in names])
        self_collision = config.solver.self_collision
        self.avoidance: HullAvoidance | None = None
        self.resolved_frames = 0  # frames the last solve solved again with the self-collision constraint
        if self_collision.enabled:
            hulls = g1_collision_hulls()
            if hulls.robot != self.description.robot:
                raise RetargetError(
                    f"self-collision avoidance: no collision geometry for robot '{self.description.robot}' "
                    f"(the embedded hulls are for '{hulls.robot}')"
                )
            self.avoidance = HullAvoidance(self.robot, hulls, g1_collision_pairs(), self_collision, self.description)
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
        # the compiled step (wbdata.retarget.qp_step) of the steps without self-collision rows: the model's joints
        # after the free-flyer, the same limit views (the box), placo's per-step speed bound dt v
        self._tree = KinematicTree.of_model(self.model, config.frame_names) if compiled_steps else None
        self._lower_joints, self._upper_joints = self._lower_view[7:], self._upper_view[7:]
        self._step_bound_rad = np.array(self.model.velocityLimit[6:]) / self.fps
        self.stages = [
            _StageSolver(self.robot, config, s, 1.0 / self.fps, self.q_index, self.description, self_collision)
            for s in range(config.num_stages)
        ]
        # the compiled loop's per-stage arrays (wbdata.retarget.frame_loop)
        self._stage_pos_weight = np.array([stage.pos_weight for stage in self.stages])
        self._stage_ori_weight = np.array([stage.ori_weight for stage in self.stages])
        self._stage_regularization = np.array([stage.regularization_magnitude * stage.damping for stage in self.stages])
        self._stage_max_iterations = np.array(config.solver.max_iterations_per_frame, dtype=np.int64)
        if self._tree is not None:
            self._load_compiled_code()
        self.root_target = (
            config.frame_names.index(self.description.root_link)
            if self.description.root_link in config.frame_names
            else None
        )

    def _load_compiled_code(self) -> None:
        """Run the compiled code once on nothing (a step, the frame loop over no frame, the clearance check of no
        frame), so that numba's compile (~30 s, once per machine) or its cache load (~0.4 s, once per process) is not
        counted in a solve's time."""
        assert self._tree is not None
        k, nq = len(self.config.frame_names), self.model.nq
        pos, rot = np.zeros((1, k, 3)), np.tile(np.eye(3), (1, k, 1, 1))
        qp_step(
            self._tree,
            pin.neutral(self.model),
            pos[0],
            rot[0],
            np.zeros(k),
            np.zeros(k),
            1.0,
            self._lower_joints,
            self._upper_joints,
            self._step_bound_rad,
        )
        if self._compiled_loop(False):
            nothing = _Trajectory(np.zeros((1, nq)), np.zeros(1, dtype=bool), np.zeros(1, dtype=np.int64))
            self._solve_compiled(pos, rot, nothing, 1, False, None, 0)
        if self.avoidance is not None:
            self.avoidance.near_frames(np.zeros((0, nq)), 0.0)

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

    def _compiled_tree(self, stage: _StageSolver, avoid: bool) -> KinematicTree | None:
        """The tree of the compiled step where this stage's steps are the QP it solves (no self-collision rows, LM
        term or posture task), else None (placo's steps)."""
        hard_rows = avoid and self.avoidance is not None and self.avoidance.settings.weight <= 0
        if hard_rows or stage.lm_damping != 0.0 or stage.has_posture:
            return None
        return self._tree

    def _iterate(
        self,
        stage: _StageSolver,
        max_iterations: int,
        tol: float,
        adaptive: bool = False,
        reselect: bool = False,
        avoid: bool = False,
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

        With self-collision avoidance (``avoid``) the near pairs are selected at the first step (every step with
        ``reselect``: the first frame, which moves far) and each step holds the rows of those closer than the
        trigger. While it holds them, lambda never shrinks back within the frame, and the step is judged as it is
        (not rescaled): a distance between convex hulls is not smooth (its normal jumps where the closest features
        change), so against several binding rows the plain iteration can cycle through a few points without ever
        settling (measured on the bundled sample's bend: 3-cycles of 11, 4 and 1.5 mrad), and the rescaled bound no
        longer describes it. Each reversal of such a cycle raises lambda, so its steps shrink until they move
        nothing by more than ``tol``.
        """
        robot = self.robot
        damping = stage.damping
        ratio, previous, previous_sq = 1.0, None, 0.0  # lambda / damping (no effect when damping is 0)
        settings = self.config.solver.adaptive_damping
        avoidance = self.avoidance if avoid else None
        holding = False  # the steps hold the rows of the frame's near pairs
        tree = self._compiled_tree(stage, avoid)
        try:
            for i in range(max_iterations):
                if avoidance is not None and (i == 0 or reselect):
                    holding = avoidance.select() > 0
                step = None
                if tree is not None:
                    q = robot.state.q
                    step = qp_step(
                        tree,
                        q,
                        stage.target_pos_world_m,
                        stage.target_rot_world,
                        stage.pos_weight,
                        stage.ori_weight,
                        stage.regularization_magnitude * damping * ratio,
                        self._lower_joints,
                        self._upper_joints,
                        self._step_bound_rad,
                        avoidance.separation if avoidance is not None and holding else None,
                    )
                    if step is not None:
                        robot.state.q = pin.integrate(self.model, q, step)
                    else:  # (its separation rows' active set did not settle: placo's step, whose tasks need targets)
                        stage.set_targets(stage.target_pos_world_m, stage.target_rot_world)
                if step is None:
                    robot.update_kinematics()
                    if avoidance is not None and holding:
                        avoidance.use_in_placo()
                    stage.set_collision(holding)
                    stage.damping = damping * ratio
                    step = stage.step()
                if abs(step).max() * (1.0 if holding else ratio) < tol:
                    return i + 1, True
                if not adaptive:
                    continue
                if previous is not None and float(step.dot(previous)) < -_REVERSAL_SHRINK * previous_sq:
                    # back to the midpoint of this step: q_after (-) step / 2 (exact on the free-flyer's SE(3) too)
                    robot.state.q = pin.integrate(self.model, robot.state.q, -0.5 * step)
                    ratio = min(ratio * settings.reversal_factor, settings.max_factor)
                elif not holding:
                    ratio = max(1.0, ratio / settings.recovery_factor)
                previous = step  # (halved after a reversal: a next step back across the midpoint reverses again)
                previous_sq = float(step.dot(step))
            return max_iterations, False
        finally:
            stage.damping = damping

    def _first_frame(self, pos: np.ndarray, rot: np.ndarray, trajectory: _Trajectory, avoid: bool) -> None:
        """Frame 0: the standing start iterated to convergence in every stage (see the module docstring)."""
        tol = self.config.solver.convergence_tol
        self._standing_start(pos[0], rot[0])
        self.set_box(self.lower_rad, self.upper_rad)
        trajectory.iterations[0] = 0
        ok = True
        for stage in self.stages:
            stage.lm_damping, stage.lm_cost = self.config.solver.first_frame_lm_damping, 0.0
            stage.set_targets(pos[0], rot[0])
            n, ok = self._iterate(stage, self.config.solver.first_frame_max_iterations, tol, reselect=True, avoid=avoid)
            trajectory.iterations[0] += n
            stage.lm_damping = 0.0
        trajectory.converged[0] = ok
        # robot.state.q is read afresh after every solve: placo moves a new vector into it, so an older numpy
        # view of it would point at freed memory.
        trajectory.q[0] = self.robot.state.q

    def _solve_frames(
        self,
        pos: np.ndarray,
        rot: np.ndarray,
        trajectory: _Trajectory,
        start: int,
        avoid: bool,
        merge_with: np.ndarray | None = None,
        merge_from: int = 0,
    ) -> int:
        """Solve frames ``start`` .. T - 1 in order into ``trajectory`` (frame ``start`` > 0 warm-starts from the
        frames before it there); the frame after the last one solved.

        With ``merge_with`` ((T, nq) an earlier solution of the same targets), stop after a frame ``t >=
        merge_from`` whose solution is within ``_MERGE_FRACTION * convergence_tol`` of ``merge_with[t]`` in every
        coordinate: the frames after it are left as they are (that earlier solution), since from there both would
        continue alike.
        """
        num_frames = len(pos)
        if start == 0:
            self._first_frame(pos, rot, trajectory, avoid)
            start = 1
        tol = self.config.solver.convergence_tol
        merge_tol = _MERGE_FRACTION * tol
        adaptive = self.config.solver.adaptive_damping.enabled
        extrapolate = self.config.solver.warm_start == "constant_velocity"
        per_frame = self.config.solver.max_iterations_per_frame
        max_step = self.velocity_limit_rad_s / self.fps + _BOX_MARGIN_RAD
        q_out, converged, iterations = trajectory.q, trajectory.converged, trajectory.iterations
        robot = self.robot
        joints = self._joints
        lower, upper = self.lower_rad, self.upper_rad
        self.set_box(lower, upper)
        # (views of the model's limits where the joints are contiguous, else the warm frames' box goes through
        # these arrays and set_box)
        box_lower, box_upper = self._lower_view[joints], self._upper_view[joints]
        compiled = self._compiled_loop(avoid)
        t = start
        while t < num_frames:
            if compiled:
                t, outcome = self._solve_compiled(pos, rot, trajectory, t, avoid, merge_with, merge_from)
                if outcome == frame_loop.DONE:
                    return t
                # (frame t has a step that needs placo: this loop solves it)
            self._frame = t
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
            else:
                robot.state.q = q_out[t - 1]
            ok = True
            iterations[t] = 0
            for stage, max_iter in zip(self.stages, per_frame):
                if max_iter == 0:
                    continue
                stage.set_targets(pos[t], rot[t], tasks=self._compiled_tree(stage, avoid) is None)
                n, ok = self._iterate(stage, max_iter, tol, adaptive, avoid=avoid)
                iterations[t] += n
            converged[t] = ok
            q_out[t] = robot.state.q
            if merge_with is not None and t >= merge_from and abs(q_out[t] - merge_with[t]).max() < merge_tol:
                return t + 1
            t += 1
        return num_frames

    def _compiled_loop(self, avoid: bool) -> bool:
        """Whether the warm frames go through the compiled loop (``wbdata.retarget.frame_loop``): every stage's
        steps compiled, the joints contiguous after the free-flyer."""
        return (
            self._contiguous
            and int(self.q_index[0]) == 7
            and all(self._compiled_tree(stage, avoid) is not None for stage in self.stages)
        )

    def _solve_compiled(
        self,
        pos: np.ndarray,
        rot: np.ndarray,
        trajectory: _Trajectory,
        start: int,
        avoid: bool,
        merge_with: np.ndarray | None,
        merge_from: int,
    ) -> tuple[int, int]:
        """``frame_loop.solve_frames`` from frame ``start`` (see :meth:`_solve_frames`): (the frame after the last
        one solved, DONE or NEEDS_PLACO)."""
        solver = self.config.solver
        tree = self._tree
        assert tree is not None
        settings = solver.adaptive_damping
        return frame_loop.solve_frames(
            tree=tree.arrays(),
            pos=pos,
            rot=rot,
            pos_weight=self._stage_pos_weight,
            ori_weight=self._stage_ori_weight,
            regularization=self._stage_regularization,
            max_iterations=self._stage_max_iterations,
            q_out=trajectory.q,
            converged=trajectory.converged,
            iterations=trajectory.iterations,
            limits=(
                self.lower_rad,
                self.upper_rad,
                self.velocity_limit_rad_s / self.fps + _BOX_MARGIN_RAD,
                self._step_bound_rad,
            ),
            settings=(
                float(solver.convergence_tol),
                bool(settings.enabled),
                _REVERSAL_SHRINK,
                float(settings.reversal_factor),
                float(settings.recovery_factor),
                float(settings.max_factor),
                solver.warm_start == "constant_velocity",
                _MERGE_FRACTION * float(solver.convergence_tol),
            ),
            start=start,
            merge_with=np.zeros((0, trajectory.q.shape[1])) if merge_with is None else merge_with,
            merge_from=merge_from,
            avoidance=self._loop_avoidance(avoid),
        )

    def _loop_avoidance(self, avoid: bool) -> tuple[object, ...]:
        """The compiled loop's avoidance argument: the shapes, pairs and search state of the avoidance when ``avoid``
        (else none)."""
        avoidance = self.avoidance if avoid else None
        if avoidance is None:
            shapes, candidates, search = _NO_SHAPES, np.zeros((0, 2), dtype=np.int64), _NO_SEARCH
            select_m = margin = trigger = weight = 0.0
        else:
            shapes, candidates, search = avoidance.shapes, avoidance.candidates, avoidance.search
            settings = avoidance.settings
            select_m, margin, trigger, weight = (
                avoidance.select_m,
                settings.margin_m,
                settings.trigger_m,
                settings.weight,
            )
        return (
            avoidance is not None,
            shapes.arrays(),
            candidates,
            search.arrays(),
            float(select_m),
            float(margin),
            float(trigger),
            float(weight),
        )

    def _avoid_self_collisions(self, pos: np.ndarray, rot: np.ndarray, trajectory: _Trajectory) -> None:
        """Solve again, with the self-collision constraint, the frames of ``trajectory`` (solved without it) where
        a listed pair comes closer than ``margin_m + _CLEARANCE_SLACK_M``; see the module docstring."""
        assert self.avoidance is not None
        first_pass = trajectory.q.copy()
        flagged = self.avoidance.near_frames(first_pass, self.avoidance.settings.margin_m + _CLEARANCE_SLACK_M)
        self.resolved_frames = 0
        t = 0
        while True:
            ahead = np.flatnonzero(flagged[t:])
            if not len(ahead):
                return
            # (the frames before it are not flagged: the constraint would leave them where they are)
            first = t + int(ahead[0])
            # the run of flagged frames from `first`: past its end, merge back into the first pass
            run_end = first + int(np.argmin(flagged[first:])) if not flagged[first:].all() else len(flagged)
            t = self._solve_frames(pos, rot, trajectory, first, True, first_pass, run_end)
            self.resolved_frames += t - first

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
        pos = np.array(targets.pos_world_m, dtype=np.float64, order="C")  # (writable: the compiled step's type)
        rot = np.ascontiguousarray(quat_wxyz_to_matrix(targets.quat_world_wxyz))
        trajectory = _Trajectory(
            np.empty((num_frames, self.robot.model.nq)),
            np.zeros(num_frames, dtype=bool),
            np.zeros(num_frames, dtype=np.int64),
        )
        self._frame = 0
        # No garbage collection inside the loop: it allocates only small arrays freed at once (no cycles), yet the
        # allocations kept triggering collections of the whole heap (~7 % of the loop's time, measured with perf).
        collecting = gc.isenabled()
        gc.disable()
        start = time.perf_counter()
        if self.avoidance is not None:
            self.avoidance.reset()
        try:
            self._solve_frames(pos, rot, trajectory, 0, False)
            if self.avoidance is not None:
                self._avoid_self_collisions(pos, rot, trajectory)
        except RuntimeError as exc:  # placo's QPError arrives as RuntimeError('QPError: ...')
            raise RetargetError(f"IK failed at frame {self._frame}: {exc}") from None
        finally:
            self.set_box(self.lower_rad, self.upper_rad)  # the model's own limits again
            for stage in self.stages:
                stage.set_collision(False)
            if collecting:
                gc.enable()
        solve_seconds = time.perf_counter() - start
        q_out = trajectory.q
        quat = quat_xyzw_to_wxyz(q_out[:, 3:7])
        quat /= np.linalg.norm(quat, axis=1, keepdims=True)
        return IkResult(
            root_pos_world_m=q_out[:, :3].copy(),
            root_quat_world_wxyz=quat,
            joint_pos_rad=q_out[:, self.q_index],
            converged=trajectory.converged,
            iterations=trajectory.iterations,
            solve_seconds=solve_seconds,
        )


@dataclass(frozen=True)
class _Trajectory:
    """The solve's output arrays, written frame by frame: (T, nq) placo configurations, (T,) converged, (T,)
    QP solves."""

    q: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray


def extrapolated_configuration(
    model: pin.Model,
    q_before: np.ndarray,
    q_last: np.ndarray,
    q_index: np.ndarray | slice,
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


#: Solvers kept per thread, by (config hash, frame rate): building one costs ~0.07 s (the placo model, its collision
#: shapes and their hulls' edge graphs), as much as solving ~500 frames; a batch of clips reuses it.
_SOLVER_CACHE_SIZE = 4
_solvers = threading.local()


def reusable_solver(config: RetargetConfig, fps: float) -> PlacoRetargetSolver:
    """A :class:`PlacoRetargetSolver` of ``config`` at ``fps`` on the embedded G1, built once per thread and reused
    (a solve leaves nothing behind that changes the next one's output)."""
    cache: dict[tuple[str, float], PlacoRetargetSolver] = _solvers.__dict__.setdefault("cache", {})
    key = (config.sha256, float(fps))
    solver = cache.pop(key, None)
    if solver is None:
        solver = PlacoRetargetSolver(config, fps)
        while len(cache) >= _SOLVER_CACHE_SIZE:
            cache.pop(next(iter(cache)))  # the least recently used
    cache[key] = solver
    return solver


def solve_targets(
    targets: RetargetTargets,
    config: RetargetConfig,
    description: RobotDescription | None = None,
) -> IkResult:
    """One-shot :class:`PlacoRetargetSolver` (built for ``targets.fps``) over ``targets``."""
    return PlacoRetargetSolver(config, targets.fps, description).solve(targets)
