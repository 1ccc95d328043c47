"""Retargeting benchmark on the real CMU clip: frames/s per core and every quality figure, beside a GMR-style baseline.

Run: python benchmarks/retarget.py [--clip PATH] [--repeat N] [--baseline-frames N] [--no-baseline] [--no-pico]
[--self-collision]

- Two cases side by side: the clip as given (CMU 01_01 BVH, 120 Hz) and the same clip delivered as a PICO recording
  (``tools/human_to_pico.py``: 60 Hz, written to a temporary file) read by the PICO reader at its default 50 Hz,
  which the smpl24_pico config retargets (``--no-pico`` skips it).

- Pinned to one core (``os.sched_setaffinity``) with every BLAS/OpenMP pool at one thread (set before numpy loads),
  so "frames/s" is per core. The IK figure is the IK loop alone (``QualityReport.solve_seconds``, first-frame
  convergence included), best of ``--repeat`` runs; the pipeline figure is the whole ``retarget_motion`` call
  (targets, contacts, locking, IK, smoothing, quality report).
- The baseline is a RE-IMPLEMENTATION OF GMR's ALGORITHM from /work/shared/docs/GMR_NOTES.md, not GMR itself:
  mink FrameTasks (lm_damping 1) on the same G1 model (MuJoCo, built from the embedded description), solved with
  daqp (``mink.solve_ik``, damping 0.5), ConfigurationLimit only (GMR's velocity limit is off by default), two
  stages every frame (the config's stage-1 costs, then stage-2), each iterated while its error improves by more
  than 0.001 (max 10), warm-started from the previous frame, starting from the model's default pose, no temporal
  smoothing, no contact handling. It tracks the same scaled, offset human targets as ours before our grounding,
  foot locking and filtering (GMR has none of those). Needs ``pip install mink daqp`` (the ``bench`` extra);
  skipped with a message otherwise.
- "IK steps per warm frame": QP solves per frame after the first (one more solve of the same targets, untimed).
- Keypoint errors are measured against the targets each method tracked; foot figures use the same human contacts.
- ``--self-collision`` (off by default: ~30 s more on the CMU clip) adds one line: IK frames/s and the quality
  report's self-penetration figures without and with the config's self-collision avoidance (needs $WBDATA_ROBOTS).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
DEFAULT_CLIP = Path(os.environ.get("WBDATA_SHARED") or REPO.parent / "shared") / "data" / "mocap" / "cmu_01_01.bvh"


def pin_to_one_core() -> str:
    try:
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        return f"pinned to CPU {cpu}"
    except (AttributeError, OSError) as exc:  # pragma: no cover - non-Linux
        return f"not pinned ({exc})"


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clip", type=Path, default=DEFAULT_CLIP)
    parser.add_argument("--repeat", type=int, default=3, help="runs of our pipeline (best IK time is reported)")
    parser.add_argument("--baseline-frames", type=int, default=None, help="limit the baseline to the first N frames")
    parser.add_argument("--no-baseline", action="store_true")
    parser.add_argument(
        "--no-pico",
        action="store_true",
        help="skip the second case: the clip delivered as a 60 Hz PICO recording, read at 50 Hz",
    )
    parser.add_argument(
        "--self-collision",
        action="store_true",
        help="also run with the self-collision avoidance on (one extra line; needs $WBDATA_ROBOTS)",
    )
    args = parser.parse_args()
    pinned = pin_to_one_core()

    from wbdata.capture.registry import read_capture
    from wbdata.motion import RobotMotion
    from wbdata.retarget import retarget_motion
    from wbdata.retarget.contacts import detect_foot_contacts
    from wbdata.retarget.quality import quality_report
    from wbdata.retarget.retarget import retarget_targets
    from wbdata.retarget.scaling import human_targets

    if not args.clip.is_file():
        raise SystemExit(f"clip not found: {args.clip} (set WBDATA_SHARED or pass --clip)")
    humans = [("", read_capture(args.clip).segments[0])]
    if not args.no_pico:
        import importlib.util
        import tempfile

        spec = importlib.util.spec_from_file_location("human_to_pico", REPO / "tools" / "human_to_pico.py")
        tool = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(tool)
        with tempfile.TemporaryDirectory(prefix="wbdata-bench-pico-") as tmp:
            recording = tool.write_pico(humans[0][1], Path(tmp) / f"trackingData_{args.clip.stem}.txt", decimate=2)
            humans.append(("PICO ", read_capture(recording).segments[0]))
    rows = {}
    reports = {}
    for prefix, human in humans:
        print(
            f"{prefix or 'clip '}{args.clip.name}: {human.num_frames} frames at {human.fps:g} fps "
            f"({human.duration_s:.1f} s, {human.source.get('format')}); {pinned}, 1 thread"
        )
        ik_fps, pipeline_fps = [], []
        for _ in range(max(1, args.repeat)):
            start = time.perf_counter()
            robot, report = retarget_motion(human)
            pipeline_fps.append(human.num_frames / (time.perf_counter() - start))
            ik_fps.append(report.frames_per_second)
        config_name = robot.source["retarget"]["config"]
        from wbdata.retarget.ik import PlacoRetargetSolver

        final_targets, _, used_config, _ = retarget_targets(human)
        steps = PlacoRetargetSolver(used_config, human.fps).solve(final_targets).iterations[1:].mean()
        print(
            f"  ours (placo, config {config_name}): IK {max(ik_fps):,.0f} frames/s per core (best of {len(ik_fps)}; "
            f"runs {', '.join(f'{v:,.0f}' for v in ik_fps)}), whole pipeline {max(pipeline_fps):,.0f} frames/s"
        )
        label = f"{prefix}{human.fps:g}Hz"
        rows[f"ours {label}"] = (report, limit_violations(robot.joint_pos_rad, robot.fps), max(ik_fps), steps)
        reports[label] = report
        if args.no_baseline:
            print("  baseline: skipped (--no-baseline)")
            continue
        try:
            import daqp  # noqa: F401
            import mink  # noqa: F401
        except ImportError as exc:
            print(f"  baseline: skipped ({exc.name} is not installed: pip install mink daqp)")
            continue
        _, contacts_ours, config, _ = retarget_targets(human)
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
        root_pos, root_quat, q, seconds = gmr_style_baseline(raw, config)
        base = RobotMotion(root_pos, root_quat, q, human.fps)
        base_report = quality_report(raw, base, contacts, solve_seconds=seconds, ik_converged=np.ones(n, dtype=bool))
        rows[f"GMR-style {label}"] = (base_report, limit_violations(q, human.fps), n / seconds, None)
        print(
            f"  baseline (re-implementation of GMR's algorithm: mink + daqp, 2 stages, <= 10 iterations, no "
            f"smoothing): {n / seconds:,.1f} frames/s per core on {n} frames"
        )

    metrics = [
        ("IK frames/s per core", lambda r, v, f, s: fmt(f, ",.0f")),
        ("IK steps per warm frame", lambda r, v, f, s: fmt(s, ".2f")),
        ("keypoint pos err mean (m)", lambda r, v, f, s: fmt(r.keypoint_pos_err_m.mean)),
        ("keypoint pos err p95 (m)", lambda r, v, f, s: fmt(r.keypoint_pos_err_m.p95)),
        ("keypoint pos err max (m)", lambda r, v, f, s: fmt(r.keypoint_pos_err_m.max)),
        ("keypoint ori err mean (rad)", lambda r, v, f, s: fmt(r.keypoint_ori_err_rad.mean)),
        ("foot skating mean (m/s)", lambda r, v, f, s: fmt(r.foot_skating_m_s.mean)),
        ("foot skating p95 (m/s)", lambda r, v, f, s: fmt(r.foot_skating_m_s.p95)),
        ("planted penetration max (m)", lambda r, v, f, s: fmt(r.ground_penetration_m.max)),
        ("planted float p95 (m)", lambda r, v, f, s: fmt(r.ground_float_m.p95)),
        ("planted float max (m)", lambda r, v, f, s: fmt(r.ground_float_m.max)),
        ("penetration any frame max (m)", lambda r, v, f, s: fmt(r.ground_penetration_any_frame_max_m)),
        ("jitter mean |jerk| (rad/s^3)", lambda r, v, f, s: fmt(r.jitter_mean_abs_jerk_rad_s3, ",.0f")),
        ("joint-limit hit fraction", lambda r, v, f, s: fmt(r.joint_limit_hit_fraction, ".3f")),
        ("position-limit violations", lambda r, v, f, s: str(v[0])),
        ("speed-limit violations", lambda r, v, f, s: str(v[1])),
        ("IK non-converged fraction", lambda r, v, f, s: fmt(r.ik_nonconverged_fraction, ".4f")),
        ("contact fraction", lambda r, v, f, s: fmt(r.contact_fraction, ".3f")),
        ("verdict", lambda r, v, f, s: r.verdict),
    ]
    names = list(rows)
    print()
    print(f"{'metric':<32}" + "".join(f"{n:>20}" for n in names))
    for label, get in metrics:
        print(f"{label:<32}" + "".join(f"{get(*rows[n]):>20}" for n in names))
    for label in reports:
        if f"GMR-style {label}" in rows:
            ratio = rows[f"ours {label}"][2] / rows[f"GMR-style {label}"][2]
            print(f"{'IK speed / GMR-style':<32}" + f"{label}: {ratio:.1f}x")
    print()
    for label, r in reports.items():
        print(f"ours {label}, flags: " + ("; ".join(r.reasons) or "none"))
    if args.self_collision:
        from wbdata.retarget.config import resolve_config, with_self_collision

        human, report = humans[0][1], next(iter(reports.values()))  # the clip as given
        _, on = retarget_motion(human, with_self_collision(resolve_config(None, human.source)))

        def penetration(r) -> str:
            if r.self_penetration_frames is None:
                return "not checked (set $WBDATA_ROBOTS)"
            return (
                f"self-penetrating (quality threshold) {r.self_penetration_fraction:.2%} of checked frames, max "
                f"{r.self_penetration_max_depth_m * 1000:.1f} mm"
            )

        print(
            f"self-collision avoidance off: IK {report.frames_per_second:,.0f} frames/s, {penetration(report)}; "
            f"on: IK {on.frames_per_second:,.0f} frames/s, {penetration(on)}, IK non-converged "
            f"{on.ik_nonconverged_fraction:.1%}"
        )
    if any(n.startswith("GMR-style") for n in rows):
        print(
            "baseline: IK convergence is not tracked (GMR stops on error improvement); keypoint errors are against "
            "the raw scaled targets it tracked, ours against the grounded, locked, filtered targets."
        )


if __name__ == "__main__":
    main()
