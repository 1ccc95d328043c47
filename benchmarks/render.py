"""Robot-view rendering benchmark: frames/s per core per camera in software, its cost beside retarget + label, and
what a GPU would change. Prints figures; asserts nothing.

Run: python benchmarks/render.py [--frames 60] [--sizes 224x224 320x176] [--clip PATH] [--seconds 4] [--no-meshes]

- Pinned to one core (``os.sched_setaffinity``), BLAS pools at one thread and Mesa's llvmpipe at one rasteriser
  thread (``LP_NUM_THREADS=1`` unless set), all before anything loads. Rates are per CPU-second of this process
  (``time.process_time``, every thread counted), so they are per core even on a loaded machine; wall-clock rates
  (lower when other processes share the core) are printed beside them.
- Motion: the real CMU clip retargeted to the G1 (``api.retarget``) and labelled (``api.label``, 50 Hz: the rate a
  published version and its videos have); without the clip, a synthetic standing turn.
- Per camera (head, left_wrist, right_wrist) and size: render frames/s of ``RobotViewRenderer.render`` (posing +
  scene update + rasterisation + readback; encoding excluded), with the embedded geometry and, when the official
  G1 directory is found ($WBDATA_ROBOTS or ../shared), with the official meshes; then encode frames/s of the video
  writer alone (libx264 as the feature spec says) on those frames.
- Scene quality at one size: the default scene (4x MSAA, no shadows) against no MSAA, and with the sun's shadows.
- Pipeline: retarget and label cost in core-seconds per second of motion beside the 3-camera rig's (render +
  encode through ``api.render``), and the ratio.
- GPU: the CPU-side floor of a frame (posing, ``mjv_updateScene``, encoding: what is left when rasterisation moves to
  a GPU) measured here, and the frames/s per core it bounds. No GPU is used.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"
os.environ.setdefault("LP_NUM_THREADS", "1")

import argparse  # noqa: E402
import resource  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from timing import pin_to_one_core  # noqa: E402  (benchmarks/timing.py: this script's directory is on sys.path)

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("WBDATA_SHARED") or REPO.parent / "shared")
DEFAULT_CLIP = SHARED / "data" / "mocap" / "cmu_01_01.bvh"
CAMERAS = ("head", "left_wrist", "right_wrist")
LABEL_FPS = 50.0


def load_text() -> str:
    return "load average " + " ".join(f"{v:.2f}" for v in os.getloadavg())


def first_frames(motion, n: int):
    """The first ``n`` frames of a RobotMotion."""
    n = min(n, motion.num_frames)
    hand = None if motion.hand_joint_pos is None else motion.hand_joint_pos[:n]
    return motion.replace(
        root_pos_world_m=motion.root_pos_world_m[:n],
        root_quat_world_wxyz=motion.root_quat_world_wxyz[:n],
        joint_pos_rad=motion.joint_pos_rad[:n],
        frame_valid=motion.frame_valid[:n],
        hand_joint_pos=hand,
    )


def synthetic_motion(num_frames: int, fps: float = LABEL_FPS):
    from wbdata.motion import RobotMotion

    t = np.arange(num_frames) / fps
    yaw = 0.5 * t
    quat = np.stack([np.cos(yaw / 2), 0 * t, 0 * t, np.sin(yaw / 2)], axis=1)
    q = np.zeros((num_frames, 29))
    q[:, 15] = -0.4 + 0.3 * np.sin(2 * t)  # left shoulder pitch
    q[:, 22] = -0.4 + 0.3 * np.cos(2 * t)  # right shoulder pitch
    return RobotMotion(np.tile([0.0, 0.0, 0.793], (num_frames, 1)), quat, q, fps)


def pipeline_motion(clip: Path):
    """(labelled 50 Hz motion, {stage: (core-seconds, motion-seconds, frames)}) from the real clip, or synthetic."""
    from wbdata import api

    if not clip.is_file():
        print(f"clip {clip} not found: synthetic motion, no retarget/label figures")
        return synthetic_motion(500), {}
    with Timer() as read:
        human = api.read_capture(clip).segments[0]
    with Timer() as retarget:
        result = api.retarget(human)
    with Timer() as label:
        labelled = api.label(result.motion, fps=LABEL_FPS)
    duration = result.motion.num_frames / result.motion.fps
    stages = {
        "read": (read.cpu, duration, human.num_frames),
        "retarget": (retarget.cpu, duration, result.motion.num_frames),
        "label": (label.cpu, duration, labelled.motion.num_frames),
    }
    return labelled.motion, stages


class Timer:
    """CPU seconds (this process, all threads) and wall seconds of a ``with`` block."""

    def __enter__(self) -> Timer:
        self.cpu0, self.wall0 = time.process_time(), time.perf_counter()
        return self

    def __exit__(self, *exc: object) -> None:
        self.cpu = time.process_time() - self.cpu0
        self.wall = time.perf_counter() - self.wall0


def render_rate(renderer, motion, camera: str) -> tuple[float, float, list[np.ndarray]]:
    """(frames per CPU-second, frames per wall second of rendering ``camera`` along ``motion``, the frames), after
    one warm-up frame."""
    next(renderer.render(first_frames(motion, 2), [camera]))
    with Timer() as t:
        frames = [f[camera] for f in renderer.render(motion, [camera])]
    return len(frames) / t.cpu, len(frames) / t.wall, frames


def encode_rate(frames: list[np.ndarray], fps: float, tmp: Path) -> float:
    """Frames per CPU-second of the video writer alone."""
    from wbdata.render.video import encode_views

    with Timer() as t:
        encode_views(({"cam": f} for f in frames), {"cam": tmp / "enc.mp4"}, fps)
    return len(frames) / t.cpu


def cpu_floor_ms(renderer, motion) -> dict[str, float]:
    """Per frame and camera, ms: posing (mj_kinematics + mj_camlight) and mjv_updateScene (no GL involved)."""
    import mujoco

    from wbdata.render.poses import robot_for

    description, q = robot_for(motion)
    model = renderer.build_spec(description).compile()
    data = mujoco.MjData(model)
    scene, option, cam = mujoco.MjvScene(model, maxgeom=4000), mujoco.MjvOption(), mujoco.MjvCamera()
    cam.type, cam.fixedcamid = mujoco.mjtCamera.mjCAMERA_FIXED, 0
    qpos = np.concatenate([motion.root_pos_world_m, motion.root_quat_world_wxyz, q], axis=1)
    start = time.perf_counter()
    for row in qpos:
        data.qpos[:] = row
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)
    pose_ms = (time.perf_counter() - start) / len(qpos) * 1e3
    start = time.perf_counter()
    for _ in range(len(qpos)):
        mujoco.mjv_updateScene(model, data, option, None, cam, mujoco.mjtCatBit.mjCAT_ALL, scene)
    update_ms = (time.perf_counter() - start) / len(qpos) * 1e3
    return {"pose_ms": pose_ms, "scene_update_ms": update_ms}


def parse_size(text: str) -> tuple[int, int]:
    w, h = (int(v) for v in text.lower().split("x"))
    return w, h


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=60, help="frames rendered per camera and case")
    parser.add_argument("--sizes", nargs="+", default=["224x224", "320x176"])
    parser.add_argument("--clip", type=Path, default=DEFAULT_CLIP)
    parser.add_argument("--seconds", type=float, default=4.0, help="motion seconds of the 3-camera api.render run")
    parser.add_argument("--no-meshes", action="store_true", help="skip the official-mesh cases")
    args = parser.parse_args()

    pinned = pin_to_one_core()
    from wbdata.render import backend

    backend.configure()
    from wbdata import api
    from wbdata.render.renderer import RobotViewRenderer
    from wbdata.render.scene import load_scene

    official = os.environ.get("WBDATA_ROBOTS") or (SHARED / "robots" / "unitree_g1")
    geometries = [("embedded", None)]
    if not args.no_meshes and Path(official, "meshes").is_dir():
        geometries.append(("meshes", str(official)))
    os.environ.pop("WBDATA_ROBOTS", None)  # each case names its geometry

    print(f"{pinned}; LP_NUM_THREADS={os.environ['LP_NUM_THREADS']}; {load_text()}")
    motion, stages = pipeline_motion(args.clip)
    window = first_frames(motion, args.frames)
    sizes = [parse_size(s) for s in args.sizes]
    rates: dict[tuple[str, tuple[int, int], str], tuple[float, float]] = {}
    encode: dict[tuple[int, int], float] = {}
    floor: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for geometry, official_dir in geometries:
            for size in sizes:
                with RobotViewRenderer(width=size[0], height=size[1], official_dir=official_dir) as renderer:
                    if geometry == geometries[0][0] and size == sizes[0]:
                        print(f"backend: {renderer.info.gl.summary()}; {renderer.info.gl.version}")
                    for camera in CAMERAS:
                        cpu_rate, wall_rate, frames = render_rate(renderer, window, camera)
                        rates[geometry, size, camera] = cpu_rate, wall_rate
                        if camera == "head" and geometry == "embedded":
                            # 4 passes over the frames: x264's start-up (lookahead, threads) is then a small part
                            encode[size] = encode_rate(frames * 4, motion.fps, Path(tmp))
                    if size == sizes[-1]:
                        floor[geometry] = cpu_floor_ms(renderer, window)
        print(
            f"\nrender frames per CPU-second per camera (wall-clock rate in parentheses; "
            f"{window.num_frames} frames each; {load_text()}); encode: the video writer alone"
        )
        print(f"{'geometry':<9} {'size':>8} " + " ".join(f"{c:>15}" for c in CAMERAS) + f" {'encode':>8}")
        for geometry, _ in geometries:
            for size in sizes:
                cells = " ".join(
                    f"{rates[geometry, size, c][0]:7.1f} ({rates[geometry, size, c][1]:5.1f})" for c in CAMERAS
                )
                print(f"{geometry:<9} {size[0]:>4}x{size[1]:<3} {cells} {encode[size]:8.0f}")

        size = sizes[-1]
        default = load_scene()
        print(f"\nscene quality, head camera, {size[0]}x{size[1]}, embedded geometry (frames per CPU-second, wall)")
        sun_shadows = [light.model_copy(update={"castshadow": light.name == "sun"}) for light in default.lights]
        for label, quality, lights in (
            ("default (4x MSAA, no shadows)", {}, default.lights),
            ("no MSAA, no shadows", {"multisamples": 0}, default.lights),
            ("4x MSAA, sun shadows 1024 px", {}, sun_shadows),
            ("4x MSAA, sun shadows 2048 px", {"shadow_map_px": 2048}, sun_shadows),
        ):
            scene = default.model_copy(update={"quality": default.quality.model_copy(update=quality), "lights": lights})
            with RobotViewRenderer(scene=scene, width=size[0], height=size[1]) as renderer:
                cpu_rate, wall_rate, _ = render_rate(renderer, window, "head")
                print(f"  {label:<36} {cpu_rate:7.1f} ({wall_rate:5.1f})")

        rig_motion = first_frames(motion, int(args.seconds * motion.fps))
        rig_seconds = rig_motion.num_frames / motion.fps
        rig_rss = []
        for geometry, official_dir in geometries:
            rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
            api.render(first_frames(rig_motion, 2), Path(tmp) / "warm", size=size, robots_dir=official_dir)
            with Timer() as rig:
                result = api.render(rig_motion, Path(tmp) / geometry, size=size, robots_dir=official_dir)
            rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
            rig_rss.append((geometry, rig.cpu, result.frames, rss - rss0))

    print(f"\npipeline, core-seconds per second of motion ({load_text()})")
    for stage, (seconds, duration, frames) in stages.items():
        print(
            f"  {stage:<31} {seconds / duration:7.3f}   ({frames} frames in {seconds:.2f} CPU-s, {frames / seconds:,.0f}/s)"
        )
    base = sum(s for s, _, _ in stages.values()) / max(next(iter(stages.values()))[1], 1e-9) if stages else None
    for geometry, seconds, frames, rss_kb in rig_rss:
        per = seconds / rig_seconds
        ratio = f", {per / base:.0f}x read+retarget+label" if base else ""
        print(
            f"  3-camera rig {size[0]}x{size[1]} {geometry:<9} {per:7.3f}   ({frames} frames x 3 cameras at "
            f"{motion.fps:g} fps in {seconds:.2f} CPU-s, render + encode{ratio}; peak RSS +{rss_kb / 1024:.0f} MiB)"
        )

    print(f"\nGPU (not measured: no GPU here), {size[0]}x{size[1]}, per frame and camera")
    for geometry, _ in geometries:
        f = floor[geometry]
        software_ms = 1e3 / rates[geometry, size, "head"][0]
        encode_ms = 1e3 / encode[size]
        cpu_ms = f["pose_ms"] / 3 + f["scene_update_ms"] + encode_ms
        print(
            f"  {geometry:<9} software render {software_ms:6.1f} ms; CPU side that stays: pose "
            f"{f['pose_ms']:.3f} ms/frame (shared by the cameras), mjv_updateScene {f['scene_update_ms']:.3f} ms, "
            f"encode {encode_ms:.2f} ms -> at most {1e3 / cpu_ms:,.0f} camera frames/s per CPU core once "
            f"rasterisation is on a GPU (readback of {size[0] * size[1] * 3 / 1e3:.0f} kB/frame is negligible)"
        )
        rig_core_s = len(CAMERAS) * motion.fps * cpu_ms / 1e3
        versus = f" ({rig_core_s / base:.1f}x read+retarget+label)" if base else ""
        print(
            f"  {'':<9} the 3-camera rig at {motion.fps:g} fps would then cost {rig_core_s:.2f} core-seconds per "
            f"second of motion{versus}, encoding being most of it"
        )
    print(
        "  Estimate, not measured: EGL with the NVIDIA driver (MUJOCO_GL=egl; chosen when its glvnd vendor file is\n"
        "  present) draws the 0.4 M triangles of the official meshes in well under a millisecond (a GPU sustains\n"
        "  billions of triangles/s) plus a synchronous ~0.1-0.3 ms readback, so a rendering worker becomes CPU-bound\n"
        "  by the figures above, the encoder first: run one worker per CPU core against one GPU (each holds its own\n"
        "  EGL context), or move the encoder to NVENC (h264_nvenc in the feature spec's videos[].encoder)."
    )


if __name__ == "__main__":
    main()
