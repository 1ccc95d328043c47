"""Retargeting benchmark on the real CMU clip: frames/s per core and every quality figure, with the IK's
self-collision avoidance on (the default) and off, beside a GMR-style baseline.

Run: python benchmarks/retarget.py [--clip PATH] [--repeat N] [--baseline-frames N] [--no-baseline] [--no-pico]
[--no-resampled] [--robots DIR]

- Three cases: the clip as given (CMU 01_01 BVH, 120 Hz); the same clip resampled to 50 Hz by the BVH reader
  (``target_fps``; ``--no-resampled`` skips it); the clip delivered as a PICO recording (``tools/human_to_pico.py``:
  60 Hz, written to a temporary file) read by the PICO reader at its default 50 Hz, which the smpl24_pico config
  retargets (``--no-pico`` skips it).
- Each case: ours with the config as packaged (self-collision avoidance on), ours with it off, the baseline.
- Pinned to one core (``os.sched_setaffinity``) with every BLAS/OpenMP pool at one thread (set before numpy loads),
  so "frames/s" is per core. The IK figure is the IK loop alone (``QualityReport.solve_seconds``, first-frame
  convergence included), best of ``--repeat`` runs; the pipeline figure is the whole ``retarget_motion`` call
  (targets, contacts, locking, IK, smoothing, quality report). "avoidance cost" is the IK time per frame on minus off.
- Speed ratios are paired: each reference (GMR-style, GMR itself) runs ``--repeat`` times, each run right after one of
  ours with the avoidance on, and the ratio printed is the median over these rounds (their range beside it), so that
  the machine's slow spells (up to 40 % on the shared VM) fall on both sides of a ratio; "off" ratios divide the best
  runs. Nothing else may run on the machine meanwhile: on the 2-core VM a test run on the other core slowed GMR itself
  on the pinned one from 139 to 83 frames/s.
- Self-penetration under the OFFICIAL MJCF (``--robots`` or ``$WBDATA_ROBOTS``, else ``../shared/robots/unitree_g1``):
  the official ``g1_29dof_rev_1_0.xml`` loaded by MuJoCo (its collision geoms: official mesh hulls, shoulder
  cylinders, foot spheres), every frame, contacts between two robot bodies that are neither parent and child nor a
  body and its nearest ancestor with collision geometry (the torso and the pelvis meet at the waist by design);
  depth = -dist. Printed: the fraction of frames deeper than 5 mm, the worst depth, the pairs most often deepest.
- The baseline is a RE-IMPLEMENTATION OF GMR's ALGORITHM from /work/shared/docs/GMR_NOTES.md, not GMR itself
  (GMR is not on PyPI): mink FrameTasks (lm_damping 1) on the same G1 model (MuJoCo, built from the embedded
  description), solved with daqp (``mink.solve_ik``, damping 0.5), ConfigurationLimit only (GMR's velocity limit is
  off by default), two stages every frame (the config's stage-1 costs, then stage-2), each iterated while its error
  improves by more than 0.001 (max 10), warm-started from the previous frame, starting from the model's default
  pose, no temporal smoothing, no contact handling, no self-collision avoidance. It tracks the same scaled, offset
  human targets as ours before our grounding, foot locking and filtering (GMR has none of those). Needs ``pip install
  mink daqp`` (the ``bench`` extra); skipped with a message otherwise.
- "IK steps per warm frame": QP solves per frame after the first (one more solve of the same targets, untimed).
- Keypoint errors are measured against the targets each method tracked; foot figures use the same human contacts.

Figures (08:21 UTC 2026-12-22, shared 2-core machine with nothing else running, pinned to core 1; the IK of
e1ea18f: two passes - the first without the constraint, then from the first of the frames the compiled clearance
check flags within margin_m + 1 mm, again with the constraint's rows on the pairs selected per frame; every warm
frame in the compiled loop of ``wbdata.retarget.frame_loop``, its steps the compiled QP of ``wbdata.retarget.qp_step``
with the compiled GJK / EPA distances of ``wbdata.retarget.convex_distance``; ratios: the median of 3 paired rounds,
their range in brackets - the references' runs were noisy in this one, e.g. the re-implementation's 417 / 305 / 335
frames/s at 50 Hz):

  case (IK frames/s per core)     avoidance on   off      GMR-style   GMR itself   on/GMR-style      on/GMR itself
  CMU 01_01 BVH 120 Hz            10,911         35,405   430         144          24.6x (24.5-27.0) 73.4x (58.7-86.3)
  same clip resampled to 50 Hz    7,857          25,384   417         160          18.8x (13.4-25.4) 52.0x (48.8-54.0)
  as a PICO recording, 50 Hz      7,618          24,303   400         140          20.3x (15.9-30.1) 60.7x (52.3-61.0)

  official MJCF, frames > 5 mm    0.00 / 0.00 / 0.00 %    off 10.03 / 10.03 / 10.03 %    GMR-style 4.87 / 4.80 / 4.80 %
  worst depth (mm)                4.2 / 3.6 / 3.7         off 29.9 / 29.8 / 29.7         GMR-style 16.5 / 16.1 / 15.7
  keypoint pos err mean (m)       0.0337 (all three)      off 0.0336 / 0.0335 / 0.0336   GMR-style 0.0380
  IK non-converged fraction       0 / 0 / 0               off 0 / 0 / 0
  whole pipeline (frames/s)       6,428 / 5,029 / 4,798   off 10,344 / 8,610 / 7,348
  avoidance cost per frame        63 / 88 / 90 us: the clearance check of every frame (~20 us) and the re-solve of 23 %
                                  (120 Hz: 621 frames) / 24 % (50 Hz: 279) of the frames
  GMR itself, IK only             248 / 240 / 238 frames/s (GMR's update_targets excluded, 29-41 % of its retarget()):
                                  on 42.7x / 34.6x / 44.9x (paired rounds 38.9-61.6x / 32.6-37.4x / 30.8-45.2x)

  Where the IK's time went before (982f110, 50 Hz, ~280 us a frame) and what changed: the unconstrained pass
  (~100 us) lost the Python around its ~20 us steps to the compiled frame loop (~40 us a frame now with the
  avoidance off); the re-solve (~170 us) was placo's constrained steps, ~150 us each of which ~100 us coal's
  distances through Python, and MuJoCo's pair selection, ~150 us a frame: now compiled GJK (~2.6 us a near pair,
  warm started from the pair's last search, far pairs skipped by a carried lower bound; benchmarks/convex_distance.py)
  inside the compiled step. Measured
  in turns with 982f110 (3 rounds, best of 4 solves each; before EPA, e4f8603): IK 4,865-4,928 -> 10,749-11,377
  frames/s at 120 Hz, 3,601-3,732 -> 7,416-7,535 at 50 Hz (x2.3 / x2.0). EPA then kept overlapping pairs (the
  bundled sample's pelvis | hip_roll hulls, 1-3 mm) out of placo: the sample's IK 3,400 -> 7,500 frames/s. Output:
  the same frames re-solved and every quality figure above unchanged; against placo's own steps within 1e-3 rad (the
  nearest points of parallel faces are not unique, and coal and GJK pick different ones).
  Without avoidance the deepest pairs are the right wrist in the right hip (hip_roll|wrist_yaw 162 frames at 120 Hz).
  IK >= 20x GMR's frames/s with the avoidance on: met against GMR itself (``--gmr``, a fetched checkout: its
  smplx_to_g1 config fed our SMPL-24 canonical joints, on which it sits on the joint limits and penetrates itself on
  14-20 % of frames, so it may iterate more than on its own input), both against its retarget() (52-73x) and like
  for like against its IK alone (35-45x; every paired round over 30x). Against the re-implementation: 24.6x at
  120 Hz, 18.8-20.3x at 50 Hz (paired rounds 13-30x on this noisy run; 16.4-18.1x on the quieter run of e4f8603),
  where the avoidance is two thirds of the IK's time.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from timing import pin_to_one_core  # noqa: E402  (benchmarks/timing.py: this script's directory is on sys.path)

REPO = Path(__file__).resolve().parents[1]
DEFAULT_CLIP = Path(os.environ.get("WBDATA_SHARED") or REPO.parent / "shared") / "data" / "mocap" / "cmu_01_01.bvh"


def gmr_style_baseline(targets, config, max_iterations: int = 10, improvement: float = 0.001):
    """GMR's per-frame IK (see the module docstring) on ``targets``: (root_pos, root_quat_wxyz, q, seconds)."""
    import mink

    from wbdata.robot import g1
    from wbdata.robot.mjcf import build_model

    model = build_model(g1())
    configuration = mink.Configuration(model)  # the model's default pose: root at the origin, standing height
    limits = [mink.ConfigurationLimit(model)]
    stages = []
    for stage in range(config.num_stages):
        pos_cost, ori_cost = config.stage_costs(stage)
        tasks = [
            (
                k,
                mink.FrameTask(
                    frame, "body", position_cost=float(pos_cost[k]), orientation_cost=float(ori_cost[k]), lm_damping=1.0
                ),
            )
            for k, frame in enumerate(config.frame_names)
            if pos_cost[k] > 0 or ori_cost[k] > 0
        ]
        stages.append(tasks)
    dt = model.opt.timestep
    num_frames = targets.num_frames
    qpos = np.empty((num_frames, model.nq))
    start = time.perf_counter()
    for t in range(num_frames):
        for tasks in stages:
            for k, task in tasks:
                task.set_target(
                    mink.SE3.from_rotation_and_translation(
                        mink.SO3(targets.quat_world_wxyz[t, k]), targets.pos_world_m[t, k]
                    )
                )

            def error() -> float:
                return float(np.linalg.norm(np.concatenate([task.compute_error(configuration) for _, task in tasks])))

            only_tasks = [task for _, task in tasks]
            current = error()
            configuration.integrate_inplace(
                mink.solve_ik(configuration, only_tasks, dt, "daqp", 0.5, limits=limits), dt
            )
            following = error()
            iterations = 0
            while current - following > improvement and iterations < max_iterations:
                current = following
                configuration.integrate_inplace(
                    mink.solve_ik(configuration, only_tasks, dt, "daqp", 0.5, limits=limits), dt
                )
                following = error()
                iterations += 1
        qpos[t] = configuration.q
    seconds = time.perf_counter() - start
    # MuJoCo qpos: [xyz, quat wxyz, joints in the description's actuated (SDK) order]
    quat = qpos[:, 3:7] / np.linalg.norm(qpos[:, 3:7], axis=1, keepdims=True)
    return qpos[:, :3], quat, qpos[:, 7:], seconds


def load_gmr(root: Path):
    """GMR's ``GeneralMotionRetargeting`` from a GMR source checkout (github.com/YanjieZe/GMR; its package
    ``__init__`` imports a viewer and torch models the retargeting does not use, so only ``params`` and
    ``motion_retarget`` are loaded)."""
    import sys
    import types

    package = types.ModuleType("general_motion_retargeting")
    package.__path__ = [str(root / "general_motion_retargeting")]
    sys.modules.setdefault("general_motion_retargeting", package)
    sys.path.insert(0, str(root))
    from general_motion_retargeting.motion_retarget import GeneralMotionRetargeting

    return GeneralMotionRetargeting


def gmr_itself(gmr_class, human, max_frames: int | None = None):
    """GMR itself (its smplx_to_g1 IK config, daqp, damping 0.5) on the human's SMPL-24 joints (our canonical frames
    are SMPL's, Z-up; names lower-cased to SMPL-X's): (root_pos, root_quat_wxyz, q, seconds of retarget(),
    seconds of update_targets() alone), each frame warm-started from the previous as GMR does."""
    from wbdata.skeleton import smpl24

    names = [n.lower() for n in smpl24().joint_names]
    retargeter = gmr_class("smplx", "unitree_g1", actual_human_height=float(human.subject_height_m))
    n = min(max_frames or human.num_frames, human.num_frames)
    pos, quat = human.joint_pos_world_m[:n], human.joint_quat_world_wxyz[:n]
    frames = [{name: (pos[t, j], quat[t, j]) for j, name in enumerate(names)} for t in range(n)]
    qpos = np.empty((n, retargeter.model.nq))
    start = time.perf_counter()
    for t in range(n):
        qpos[t] = retargeter.retarget(dict(frames[t]))
    seconds = time.perf_counter() - start
    start = time.perf_counter()
    for t in range(n):
        retargeter.update_targets(dict(frames[t]))
    targets_seconds = time.perf_counter() - start
    quat_root = qpos[:, 3:7] / np.linalg.norm(qpos[:, 3:7], axis=1, keepdims=True)
    return qpos[:, :3], quat_root, qpos[:, 7:], seconds, targets_seconds


def limit_violations(q: np.ndarray, fps: float) -> tuple[int, int]:
    """(samples outside the position limits, samples above the speed limits) of a (T, 29) trajectory."""
    from wbdata.retarget.ik import joint_limits
    from wbdata.robot import g1

    lower, upper, velocity = joint_limits(g1())
    outside = int(np.sum((q < lower) | (q > upper)))
    fast = int(np.sum(np.abs(np.diff(q, axis=0)) * fps > velocity))
    return outside, fast


def fmt(value, spec: str = ".4f") -> str:
    return "n/a" if value is None else format(value, spec)


class OfficialSelfPenetration:
    """Per-frame deepest robot-robot contact under the official G1 MJCF (see the module docstring)."""

    def __init__(self, official_dir: Path):
        import mujoco

        from wbdata.robot import g1

        self.mujoco = mujoco
        self.model = mujoco.MjModel.from_xml_path(str(official_dir / "g1_29dof_rev_1_0.xml"))
        self.data = mujoco.MjData(self.model)
        m = self.model
        names = [m.joint(j).name for j in range(1, m.njnt)]
        if names != list(g1().actuated_joint_names):
            raise SystemExit(f"official MJCF joints are not in SDK order: {names}")
        colliding = (m.geom_contype != 0) | (m.geom_conaffinity != 0)
        has_geometry = np.zeros(m.nbody, dtype=bool)
        has_geometry[m.geom_bodyid[colliding]] = True
        self.skip = np.zeros((m.nbody, m.nbody), dtype=bool)
        self.skip[0, :] = self.skip[:, 0] = True  # the floor (world body)
        for body in range(1, m.nbody):
            ancestor = int(m.body_parentid[body])
            self.skip[body, ancestor] = self.skip[ancestor, body] = True
            while ancestor > 0 and not has_geometry[ancestor]:
                ancestor = int(m.body_parentid[ancestor])
            self.skip[body, ancestor] = self.skip[ancestor, body] = True

    def depths(self, root_pos, root_quat_wxyz, q) -> tuple[np.ndarray, list]:
        """(T,) deepest counted penetration per frame, m (0: none), and that pair's body names (or None)."""
        m, d, mj = self.model, self.data, self.mujoco
        depth = np.zeros(len(q))
        pairs: list = [None] * len(q)
        for t in range(len(q)):
            d.qpos[:3], d.qpos[3:7], d.qpos[7:] = root_pos[t], root_quat_wxyz[t], q[t]
            mj.mj_kinematics(m, d)
            mj.mj_collision(m, d)
            for c in d.contact[: d.ncon]:
                b1, b2 = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
                if not self.skip[b1, b2] and -c.dist > depth[t]:
                    depth[t] = -c.dist
                    pairs[t] = "|".join(sorted((m.body(b1).name, m.body(b2).name)))
        return depth, pairs


def penetration_summary(depth: np.ndarray, pairs: list, threshold_m: float = 0.005) -> dict:
    deep = depth > threshold_m
    counts: dict[str, int] = {}
    for t in np.flatnonzero(deep):
        counts[pairs[t]] = counts.get(pairs[t], 0) + 1
    top = sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))[:3]
    return {"fraction": float(deep.mean()), "worst_m": float(depth.max()), "top": top}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clip", type=Path, default=DEFAULT_CLIP)
    parser.add_argument(
        "--repeat",
        type=int,
        default=3,
        help="runs of our pipeline and of each reference (best IK times; paired ratios)",
    )
    parser.add_argument("--baseline-frames", type=int, default=None, help="limit the baseline to the first N frames")
    parser.add_argument("--no-baseline", action="store_true")
    parser.add_argument(
        "--no-pico",
        action="store_true",
        help="skip the case of the clip delivered as a 60 Hz PICO recording, read at 50 Hz",
    )
    parser.add_argument(
        "--gmr",
        type=Path,
        default=Path(os.environ["GMR_ROOT"]) if os.environ.get("GMR_ROOT") else None,
        help="a GMR source checkout (github.com/YanjieZe/GMR, with assets/unitree_g1): also time GMR itself "
        "[default: $GMR_ROOT]",
    )
    parser.add_argument("--no-resampled", action="store_true", help="skip the case of the clip resampled to 50 Hz")
    parser.add_argument(
        "--robots",
        type=Path,
        default=Path(os.environ.get("WBDATA_ROBOTS") or DEFAULT_CLIP.parents[2] / "robots" / "unitree_g1"),
        help="official G1 directory (g1_29dof_rev_1_0.xml + meshes) for the self-penetration figures",
    )
    args = parser.parse_args()
    pinned = pin_to_one_core()

    from wbdata.capture.config import IngestConfig
    from wbdata.capture.registry import read_capture
    from wbdata.motion import RobotMotion
    from wbdata.retarget import retarget_motion
    from wbdata.retarget.config import resolve_config, with_self_collision
    from wbdata.retarget.contacts import detect_foot_contacts
    from wbdata.retarget.ik import PlacoRetargetSolver
    from wbdata.retarget.quality import quality_report
    from wbdata.retarget.retarget import retarget_targets
    from wbdata.retarget.scaling import human_targets

    if not args.clip.is_file():
        raise SystemExit(f"clip not found: {args.clip} (set WBDATA_SHARED or pass --clip)")
    official = OfficialSelfPenetration(args.robots) if (args.robots / "g1_29dof_rev_1_0.xml").is_file() else None
    humans = [("BVH", read_capture(args.clip).segments[0])]
    if not args.no_resampled:
        fifty = IngestConfig.defaults().with_overrides(target_fps=50.0)
        humans.append(("BVH", read_capture(args.clip, fifty).segments[0]))
    if not args.no_pico:
        import importlib.util
        import tempfile

        spec = importlib.util.spec_from_file_location("human_to_pico", REPO / "tools" / "human_to_pico.py")
        tool = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(tool)
        with tempfile.TemporaryDirectory(prefix="wbdata-bench-pico-") as tmp:
            recording = tool.write_pico(humans[0][1], Path(tmp) / f"trackingData_{args.clip.stem}.txt", decimate=2)
            humans.append(("PICO", read_capture(recording).segments[0]))
    print(f"{pinned}, 1 thread; self-penetration under {'the official MJCF' if official else 'NOT MEASURED'}")
    ratios = []
    for prefix, human in humans:
        label = f"{prefix} {human.fps:g}Hz"
        print(
            f"\n== {label}: {args.clip.name}, {human.num_frames} frames at {human.fps:g} fps "
            f"({human.duration_s:.1f} s, {human.source.get('format')})"
        )
        packaged = resolve_config(None, human.source)
        retarget_motion(human, packaged)  # untimed: loads (or first compiles) the IK's compiled step
        rows = {}
        for variant, config in (("on", packaged), ("off", with_self_collision(packaged, False))):
            ik_fps, pipeline_fps = [], []
            for _ in range(max(1, args.repeat)):
                start = time.perf_counter()
                robot, report = retarget_motion(human, config)
                pipeline_fps.append(human.num_frames / (time.perf_counter() - start))
                ik_fps.append(report.frames_per_second)
            final_targets, _, used_config, _ = retarget_targets(human, config)
            steps = PlacoRetargetSolver(used_config, human.fps).solve(final_targets).iterations[1:].mean()
            pen = None
            if official is not None:
                pen = penetration_summary(
                    *official.depths(robot.root_pos_world_m, robot.root_quat_world_wxyz, robot.joint_pos_rad)
                )
            name = f"ours, avoidance {variant}"
            print(
                f"  {name} (placo, config {config.name}): IK {max(ik_fps):,.0f} frames/s per core (best of "
                f"{len(ik_fps)}; runs {', '.join(f'{v:,.0f}' for v in ik_fps)}), whole pipeline "
                f"{max(pipeline_fps):,.0f} frames/s"
            )
            rows[name] = (report, limit_violations(robot.joint_pos_rad, robot.fps), max(ik_fps), steps, pen)
        # each reference is timed `--repeat` times, every run right after one of ours (avoidance on): the speed
        # ratio is the median of these paired rounds, so that the shared machine's slow spells (up to 40 % on
        # this VM) fall on both sides of a ratio rather than on one
        paired: dict[str, list[tuple[float, float]]] = {}

        def ours_on_fps() -> float:
            return retarget_motion(human, packaged)[1].frames_per_second

        if args.no_baseline:
            print("  baseline: skipped (--no-baseline)")
        else:
            try:
                import daqp  # noqa: F401
                import mink  # noqa: F401
            except ImportError as exc:
                print(f"  baseline: skipped ({exc.name} is not installed: pip install mink daqp)")
            else:
                _, contacts_ours, config, _ = retarget_targets(human, packaged)
                raw = human_targets(human, config)
                n = min(args.baseline_frames or raw.num_frames, raw.num_frames)
                if n < raw.num_frames:
                    raw = type(raw)(
                        raw.frame_names,
                        raw.pos_world_m[:n],
                        raw.quat_world_wxyz[:n],
                        raw.pos_weight,
                        raw.ori_weight,
                        raw.fps,
                        raw.human_frame_names,
                    )
                feet = [raw.index(config.feet.left_frame), raw.index(config.feet.right_frame)]
                contacts = detect_foot_contacts(raw.pos_world_m[:, feet], human.fps)
                rounds = []
                for _ in range(max(1, args.repeat)):
                    ours = ours_on_fps()
                    root_pos, root_quat, q, seconds = gmr_style_baseline(raw, config)
                    rounds.append((ours, n / seconds))
                paired["GMR-style"] = rounds
                base = RobotMotion(root_pos, root_quat, q, human.fps)
                base_report = quality_report(
                    raw, base, contacts, solve_seconds=seconds, ik_converged=np.ones(n, dtype=bool)
                )
                pen = penetration_summary(*official.depths(root_pos, root_quat, q)) if official else None
                best = max(fps for _, fps in rounds)
                rows["GMR-style"] = (base_report, limit_violations(q, human.fps), best, None, pen)
                print(
                    f"  baseline (re-implementation of GMR's algorithm: mink + daqp, 2 stages, <= 10 iterations, no "
                    f"smoothing): {best:,.1f} frames/s per core on {n} frames (best of {len(rounds)}; runs "
                    f"{', '.join(f'{fps:,.0f}' for _, fps in rounds)})"
                )
        if args.gmr is not None:
            gmr_class = load_gmr(args.gmr)
            rounds, rounds_ik = [], []
            for _ in range(max(1, args.repeat)):
                ours = ours_on_fps()
                root_pos, root_quat, q, seconds, targets_seconds = gmr_itself(gmr_class, human, args.baseline_frames)
                n = len(q)
                rounds.append((ours, n / seconds))
                rounds_ik.append((ours, n / (seconds - targets_seconds)))
            paired["GMR itself"], paired["GMR itself, IK only"] = rounds, rounds_ik
            pen = penetration_summary(*official.depths(root_pos, root_quat, q)) if official else None
            best, best_ik = max(fps for _, fps in rounds), max(fps for _, fps in rounds_ik)
            rows["GMR itself"] = (None, limit_violations(q, human.fps), best, None, pen)
            rows["GMR itself, IK only"] = (None, None, best_ik, None, None)
            print(
                f"  GMR itself ({args.gmr}, smplx_to_g1 on our SMPL-24 joints): retarget() {best:,.1f} frames/s per "
                f"core (best of {len(rounds)}; runs {', '.join(f'{fps:,.0f}' for _, fps in rounds)}), of which "
                f"update_targets() {targets_seconds / seconds:.0%}: IK alone {best_ik:,.1f} frames/s"
            )
        print_table(rows)
        on, off = rows["ours, avoidance on"], rows["ours, avoidance off"]
        cost_us = (1 / on[2] - 1 / off[2]) * 1e6
        print(f"{'avoidance cost (IK s/frame on - off)':<40}{cost_us:.1f} us per frame")
        for reference, rounds in paired.items():
            gmr = rows[reference][2]
            each = sorted(ours / theirs for ours, theirs in rounds)
            ratios.append((f"{label} / {reference}", float(np.median(each)), each, off[2] / gmr))
            print(
                f"{'IK speed / ' + reference:<40}avoidance on {np.median(each):.1f}x (median of {len(each)} paired "
                f"rounds: {', '.join(f'{r:.1f}' for r in each)}), off {off[2] / gmr:.1f}x (best of each)"
            )
        for name, row in rows.items():
            if row[4] is not None and row[4]["top"]:
                print(f"  {name}: deepest pairs (frames > 5 mm): " + ", ".join(f"{p} {c}" for p, c in row[4]["top"]))
        print("  flags (avoidance on): " + ("; ".join(on[0].reasons) or "none"))
    if ratios:
        print()
        for label, r_on, each, r_off in ratios:
            print(
                f"IK speed, {label}: avoidance on {r_on:.1f}x (paired rounds {each[0]:.1f}-{each[-1]:.1f}x), "
                f"off {r_off:.1f}x"
            )
        print(
            "baseline: IK convergence is not tracked (GMR stops on error improvement); keypoint errors are against "
            "the raw scaled targets it tracked, ours against the grounded, locked, filtered targets."
        )


def print_table(rows: dict) -> None:
    def pen(key: str, spec: str, scale: float = 1.0):
        return lambda r, v, f, s, p: "n/a" if p is None else format(p[key] * scale, spec)

    metrics = [
        ("IK frames/s per core", lambda r, v, f, s, p: fmt(f, ",.0f")),
        ("IK steps per warm frame", lambda r, v, f, s, p: fmt(s, ".2f")),
        ("self-pen. frames > 5 mm (official)", pen("fraction", ".2%")),
        ("self-pen. worst (mm, official)", pen("worst_m", ".1f", 1000.0)),
        ("keypoint pos err mean (m)", lambda r, v, f, s, p: fmt(r.keypoint_pos_err_m.mean)),
        ("keypoint pos err p95 (m)", lambda r, v, f, s, p: fmt(r.keypoint_pos_err_m.p95)),
        ("keypoint pos err max (m)", lambda r, v, f, s, p: fmt(r.keypoint_pos_err_m.max)),
        ("keypoint ori err mean (rad)", lambda r, v, f, s, p: fmt(r.keypoint_ori_err_rad.mean)),
        ("foot skating mean (m/s)", lambda r, v, f, s, p: fmt(r.foot_skating_m_s.mean)),
        ("foot skating p95 (m/s)", lambda r, v, f, s, p: fmt(r.foot_skating_m_s.p95)),
        ("planted penetration max (m)", lambda r, v, f, s, p: fmt(r.ground_penetration_m.max)),
        ("planted float p95 (m)", lambda r, v, f, s, p: fmt(r.ground_float_m.p95)),
        ("penetration any frame max (m)", lambda r, v, f, s, p: fmt(r.ground_penetration_any_frame_max_m)),
        ("jitter mean |jerk| (rad/s^3)", lambda r, v, f, s, p: fmt(r.jitter_mean_abs_jerk_rad_s3, ",.0f")),
        ("joint-limit hit fraction", lambda r, v, f, s, p: fmt(r.joint_limit_hit_fraction, ".3f")),
        ("position-limit violations", lambda r, v, f, s, p: str(v[0])),
        ("speed-limit violations", lambda r, v, f, s, p: str(v[1])),
        ("IK non-converged fraction", lambda r, v, f, s, p: fmt(r.ik_nonconverged_fraction, ".4f")),
        ("verdict", lambda r, v, f, s, p: r.verdict),
    ]
    names = list(rows)
    print(f"{'metric':<40}" + "".join(f"{n:>22}" for n in names))
    for label, get in metrics:
        cells = []
        for n in names:
            try:
                cells.append(get(*rows[n]))
            except (AttributeError, TypeError):  # GMR itself: no quality report (its targets are not ours)
                cells.append("n/a")
        print(f"{label:<40}" + "".join(f"{c:>22}" for c in cells))


if __name__ == "__main__":
    main()
