"""Benchmark of the IK's compiled shape distances (wbdata.retarget.convex_distance) against coal through pinocchio,
the queries placo's self-collision constraint makes: per pair, on the near pairs of the real CMU clip's retarget.

Run: python benchmarks/convex_distance.py [--clip PATH] [--frames N]

- The poses: the IK's (avoidance on, 50 Hz) solution of the clip, every frame; per frame its near pairs (within
  twice the config's trigger, the pairs the IK's steps evaluate), a few thousand (pair, pose) queries in all.
- coal: pinocchio's ``computeDistances`` over a geometry model holding that frame's near pairs (what placo's
  ``robot.distances()`` runs), plus reading the distance and the two points back into Python, per pair.
- ours: ``pair_distance`` inside one compiled loop over the same queries: cold (no search state) and warm (each
  pair's search started from the previous frame's, as the IK runs it), and the distances' largest difference.
- Pinned to one core.

Figures (08:54 UTC 2026-12-22, shared 2-core machine with nothing else running, pinned to core 1; CMU 01_01 at
50 Hz, 1147 frames, 11,285 (pair, pose) queries, every one solved to the end - inside the IK's steps the pairs past
the trigger stop early):

  coal through pinocchio, incl. reading back    6.46 us a pair
  ours, cold                                    3.29 us a pair
  ours, warm (the IK's use)                     2.60 us a pair
  largest distance difference                   9.7e-07 m (0 left to coal)

The near pairs are mostly hulls facing each other a few mm apart, where GJK takes ~8-14 iterations; caching each
pair's last simplex (its support vertices), not only its direction, would start most warm searches at the answer.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402
from timing import pin_to_one_core  # noqa: E402  (benchmarks/timing.py: this script's directory is on sys.path)

from wbdata.retarget.convex_distance import pair_distance  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
DEFAULT_CLIP = Path(os.environ.get("WBDATA_SHARED") or REPO.parent / "shared") / "data" / "mocap" / "cmu_01_01.bvh"


def _queries(clip: Path, frames: int | None):
    """The IK solver of the clip at 50 Hz, its solution's configurations (T, nq) and each frame's near pairs."""
    from wbdata.capture.config import IngestConfig
    from wbdata.capture.registry import read_capture
    from wbdata.retarget.ik import PlacoRetargetSolver
    from wbdata.retarget.retarget import retarget_targets
    from wbdata.rotations import quat_wxyz_to_xyzw

    human = read_capture(clip, IngestConfig.defaults().with_overrides(target_fps=50.0)).segments[0]
    targets, _, config, _ = retarget_targets(human, None)
    solver = PlacoRetargetSolver(config, targets.fps)
    result = solver.solve(targets)
    q = np.concatenate(
        [result.root_pos_world_m, quat_wxyz_to_xyzw(result.root_quat_world_wxyz), result.joint_pos_rad], axis=1
    )[:frames]
    avoidance = solver.avoidance
    near = []
    avoidance.reset()
    for configuration in q:
        solver.robot.state.q = configuration
        avoidance.select()
        near.append(avoidance.candidates[avoidance.separation.near])
    return solver, q, near


@numba.njit(cache=True)
def _ours(shapes, rotations, origins, pairs, frame_of_query, directions, hints):
    """The distances of every (pair, pose) query, in order, searches carried in ``directions``/``hints`` (per
    query: its pair's slot)."""
    out = np.empty(pairs.shape[0])
    point_a, point_b = np.empty(3), np.empty(3)
    for k in range(pairs.shape[0]):
        t = frame_of_query[k]
        out[k] = pair_distance(
            pairs[k, 0],
            pairs[k, 1],
            shapes,
            rotations[t],
            origins[t],
            directions[k],
            hints[k],
            np.inf,
            -np.inf,
            True,
            point_a,
            point_b,
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clip", type=Path, default=DEFAULT_CLIP)
    parser.add_argument("--frames", type=int, default=None, help="the first N frames only")
    args = parser.parse_args()
    print(pin_to_one_core())
    import pinocchio as pin

    from wbdata.retarget.convex_distance import shape_poses
    from wbdata.retarget.qp_step import KinematicTree, joint_poses

    solver, q, near = _queries(args.clip, args.frames)
    model, geometry_model = solver.model, solver.robot.collision_model
    shapes = solver.avoidance.shapes
    # coal through pinocchio: a geometry model holding each frame's near pairs, as placo's constraint sees it
    data = model.createData()
    coal_distances, seconds = [], 0.0
    for configuration, pairs in zip(q, near, strict=True):
        geometry_model.removeAllCollisionPairs()
        for i, j in pairs.tolist():
            geometry_model.addCollisionPair(pin.CollisionPair(i, j))
        geometry_data = pin.GeometryData(geometry_model)
        start = time.perf_counter()
        pin.computeDistances(model, data, geometry_model, geometry_data, configuration)
        results = geometry_data.distanceResults
        for k in range(len(pairs)):
            result = results[k]
            coal_distances.append((result.min_distance, result.getNearestPoint1(), result.getNearestPoint2()))
        seconds += time.perf_counter() - start
    count = len(coal_distances)
    coal_us = seconds / count * 1e6
    # ours: the same queries, in one compiled loop
    tree = KinematicTree.of_model(model, ())
    poses = [shape_poses(*joint_poses(tree, configuration), shapes.arrays()) for configuration in q]
    rotations, origins = np.array([p[0] for p in poses]), np.array([p[1] for p in poses])
    pairs = np.concatenate(near).astype(np.int64)
    frame_of_query = np.repeat(np.arange(len(q)), [len(p) for p in near])
    cold_directions, cold_hints = np.zeros((count, 3)), np.full((count, 2), -1, dtype=np.int64)
    _ours(shapes.arrays(), rotations, origins, pairs[:1], frame_of_query[:1], cold_directions, cold_hints)  # compile
    cold_directions[:], cold_hints[:] = 0.0, -1
    start = time.perf_counter()
    cold = _ours(shapes.arrays(), rotations, origins, pairs, frame_of_query, cold_directions, cold_hints)
    cold_us = (time.perf_counter() - start) / count * 1e6
    # warm: each query's search starts where its pair's previous query (the frame before) left it
    slot = {}
    warm_directions, warm_hints = np.zeros((count, 3)), np.full((count, 2), -1, dtype=np.int64)
    for k, pair in enumerate(map(tuple, pairs.tolist())):
        if pair in slot:
            warm_directions[k], warm_hints[k] = cold_directions[slot[pair]], cold_hints[slot[pair]]
        slot[pair] = k
    start = time.perf_counter()
    warm = _ours(shapes.arrays(), rotations, origins, pairs, frame_of_query, warm_directions, warm_hints)
    warm_us = (time.perf_counter() - start) / count * 1e6
    expected = np.array([d for d, _, _ in coal_distances])
    resolved = np.isfinite(cold) & np.isfinite(warm)
    print(f"queries                                       {count:,} ({len(q)} frames)")
    print(f"coal through pinocchio, incl. reading back    {coal_us:.2f} us a pair")
    print(f"ours, cold                                    {cold_us:.2f} us a pair")
    print(f"ours, warm (the IK's use)                     {warm_us:.2f} us a pair")
    worst = max(np.abs(cold - expected)[resolved].max(), np.abs(warm - expected)[resolved].max())
    print(f"largest distance difference                   {worst:.1e} m ({(~resolved).sum()} left to coal)")


if __name__ == "__main__":
    main()
