"""Which link pairs of a robot can touch: the pair list the IK's self-collision avoidance checks (on the hulls).

Derived from the kinematic tree, the joint ranges and the capsules (``wbdata.robot.collision_geometry``) by
:func:`derive_pairs` (``tools/collision_pairs.py`` writes its result to ``schemas/robots/unitree_g1_collision_pairs
.yaml``; a test checks the file is what the tool produces). Of all link pairs with capsules, never listed:

- two links of one rigid body (fused by fixed joints) and a body with its nearest ancestor that has capsules (they
  meet at their joint by design), as the MuJoCo check counts them (``wbdata.retarget.collision``);
- pairs near by design, on the exact shapes (the embedded hulls and the description's primitives,
  :func:`wbdata.robot.collision_geometry.body_collision_shapes`): touching in the zero pose, or, for a link and
  one of its descendants (links on one chain, e.g. the elbow and the wrist pitch link across the wrist roll joint),
  a gap that varies by less than ``near_spread_m`` over the samples (the joints between them do not move them
  towards each other);
- pairs that never come within ``reach_m`` over ``samples`` configurations drawn uniformly within the joint ranges
  (seeded): their relative motion cannot close the gap.

Units: metres.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import Field, NonNegativeInt, PositiveFloat, PositiveInt

from wbdata.errors import SchemaError
from wbdata.robot.collision_geometry import (
    G1_COLLISION,
    G1_COLLISION_HULLS,
    CollisionCapsules,
    capsule_distances_m,
    capsules_world_m,
    g1_collision_capsules,
)
from wbdata.schema import Contract, load_contract, schemas_root

G1_COLLISION_PAIRS = "robots/unitree_g1_collision_pairs.yaml"
PAIRS_KIND = "wbdata.robot_collision_pairs"

Name = Annotated[str, Field(min_length=1)]


class SamplingFile(Contract):
    samples: PositiveInt
    seed: int
    reach_m: PositiveFloat
    near_spread_m: PositiveFloat


class PairFile(Contract):
    links: Annotated[list[Name], Field(min_length=2, max_length=2)]
    sampled_min_distance_m: float


class PairsFile(Contract):
    robot: Name
    tool: Name
    geometry_sha256: Annotated[str, Field(pattern=r"^[0-9a-f]{64}$")]
    sampling: SamplingFile
    excluded_adjacent: NonNegativeInt
    excluded_near_by_design: list[Annotated[list[Name], Field(min_length=2, max_length=2)]]
    excluded_out_of_reach: NonNegativeInt
    pairs: Annotated[list[PairFile], Field(min_length=1)]


@dataclass(frozen=True)
class CollisionPairs:
    """Link pairs whose capsules can touch.

    Attributes:
        link_pairs: ((link_a, link_b), ...) link pairs (each sorted), in file order.
        sampled_min_distance_m: (N,) the closest approach of each pair's capsules over the samples, m.
        path: the file loaded.
    """

    link_pairs: tuple[tuple[str, str], ...]
    sampled_min_distance_m: np.ndarray
    path: str

    def capsule_pairs(self, capsules: CollisionCapsules) -> tuple[np.ndarray, np.ndarray]:
        """(P,) capsule indices a, b: every capsule of one link of a pair against every capsule of the other."""
        a, b = [], []
        for link_a, link_b in self.link_pairs:
            for i in capsules.capsules_of(link_a):
                for j in capsules.capsules_of(link_b):
                    a.append(int(i))
                    b.append(int(j))
        return np.array(a, dtype=np.int64), np.array(b, dtype=np.int64)


def geometry_sha256(*paths: str | Path) -> str:
    """sha256 of the geometry a pair list was derived from: of the files' own sha256s, in order (each absolute, or
    relative to ``schemas/``; default: the G1's capsules and embedded hulls). The pair list records it."""
    files = [Path(p) for p in (paths or (G1_COLLISION, G1_COLLISION_HULLS))]
    digests = [hashlib.sha256((p if p.is_absolute() else schemas_root() / p).read_bytes()).hexdigest() for p in files]
    return hashlib.sha256("\n".join(digests).encode()).hexdigest()


def load_collision_pairs(path: str | Path) -> CollisionPairs:
    """Load and validate a ``wbdata.robot_collision_pairs`` file (absolute, or relative to ``schemas/``).

    Raises:
        SchemaError: naming the file and the bad key (a pair listed twice, or of one link with itself).
    """
    path = Path(path)
    if not path.is_absolute():
        path = schemas_root() / path
    data = load_contract(PairsFile, path, kind=PAIRS_KIND)
    seen: set[tuple[str, str]] = set()
    for i, entry in enumerate(data.pairs):
        pair = (entry.links[0], entry.links[1])
        if pair[0] >= pair[1]:
            raise SchemaError(path, f"pairs[{i}].links", f"expected two different links in sorted order, found {pair}")
        if pair in seen:
            raise SchemaError(path, f"pairs[{i}].links", f"pair {pair} is listed twice")
        seen.add(pair)
    return CollisionPairs(
        link_pairs=tuple((p.links[0], p.links[1]) for p in data.pairs),
        sampled_min_distance_m=np.array([p.sampled_min_distance_m for p in data.pairs]),
        path=str(path),
    )


@lru_cache(maxsize=1)
def g1_collision_pairs() -> CollisionPairs:
    """The packaged G1 pair list (``schemas/robots/unitree_g1_collision_pairs.yaml``; cached).

    Raises:
        SchemaError: a pair names a link that has no capsules.
    """
    pairs = load_collision_pairs(G1_COLLISION_PAIRS)
    links = set(g1_collision_capsules().links)
    for i, pair in enumerate(pairs.link_pairs):
        for link in pair:
            if link not in links:
                raise SchemaError(pairs.path, f"pairs[{i}].links", f"link {link!r} has no collision capsules")
    return pairs


@dataclass(frozen=True)
class DerivedPairs:
    """What :func:`derive_pairs` found (the content of the pair file).

    Attributes:
        pairs: ((link_a, link_b), sampled min distance m) per kept pair, sorted by link names.
        adjacent: how many pairs were skipped as one body or a body and its geometric parent.
        near_by_design: the (sorted) link pairs skipped as near by design (see the module docstring).
        out_of_reach: how many pairs never came within ``reach_m``.
    """

    pairs: tuple[tuple[tuple[str, str], float], ...]
    adjacent: int
    near_by_design: tuple[tuple[str, str], ...]
    out_of_reach: int


def derive_pairs(
    capsules: CollisionCapsules,
    urdf: str | Path,
    *,
    samples: int,
    seed: int,
    reach_m: float,
    near_spread_m: float,
    shapes: dict,
    chunk: int = 256,
) -> DerivedPairs:
    """The pair list of the module docstring (deterministic for given inputs).

    Args:
        capsules: the robot's capsules (link frames are the URDF's links, fused fixed links included).
        urdf: a kinematics URDF of the robot (fixed base: only relative poses matter).
        samples: configurations drawn uniformly within the joint position limits (``numpy.random.default_rng``
            with ``seed``), besides the zero pose.
        reach_m: a pair is kept when its capsules come closer than this in some sample, m.
        near_spread_m: a link and a descendant whose exact gap varies by less than this are near by design, m.
        shapes: each link's exact shapes, (coal shape, (4, 4) pose in the link frame) (``body_collision_shapes``).
    """
    import coal
    import pinocchio as pin

    request, result = coal.DistanceRequest(), coal.DistanceResult()

    def exact_distance_m(pair, poses) -> float:
        best = np.inf
        for shape_a, pose_a in shapes[pair[0]]:
            world_a = poses[pair[0]] @ pose_a
            at_a = coal.Transform3s(world_a[:3, :3], world_a[:3, 3])
            for shape_b, pose_b in shapes[pair[1]]:
                world_b = poses[pair[1]] @ pose_b
                result.clear()
                d = coal.distance(
                    shape_a, at_a, shape_b, coal.Transform3s(world_b[:3, :3], world_b[:3, 3]), request, result
                )
                best = min(best, d)
        return best

    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    links = capsules.links
    frame_ids = [model.getFrameId(link) for link in links]
    body = [int(model.frames[f].parentJoint) for f in frame_ids]
    has_capsules = set(body)

    def geometric_parent(joint: int) -> int:
        parent = int(model.parents[joint])
        while parent > 0 and parent not in has_capsules:
            parent = int(model.parents[parent])
        return parent

    adjacent_bodies = {frozenset((j, geometric_parent(j))) for j in has_capsules}
    candidates: list[tuple[str, str]] = []
    adjacent, one_chain = 0, set()
    for i in range(len(links)):
        for j in range(i + 1, len(links)):
            if body[i] == body[j] or frozenset((body[i], body[j])) in adjacent_bodies:
                adjacent += 1
                continue
            pair = (min(links[i], links[j]), max(links[i], links[j]))
            candidates.append(pair)
            if body[i] in model.supports[body[j]] or body[j] in model.supports[body[i]]:
                one_chain.add(pair)
    candidates.sort()
    link_index = {link: k for k, link in enumerate(links)}
    cap_link = np.array([link_index[name] for name in capsules.link_names])
    cap_a, cap_b, owner = [], [], []
    for p, (la, lb) in enumerate(candidates):
        for i in capsules.capsules_of(la):
            for j in capsules.capsules_of(lb):
                cap_a.append(int(i))
                cap_b.append(int(j))
                owner.append(p)
    cap_a_arr, cap_b_arr, owner_arr = np.array(cap_a), np.array(cap_b), np.array(owner)

    rng = np.random.default_rng(seed)
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    configurations = np.vstack([pin.neutral(model)[None], rng.uniform(lower, upper, size=(samples, model.nq))])
    min_distance = np.full(len(candidates), np.inf)
    chain = [p for p, pair in enumerate(candidates) if pair in one_chain]
    exact_at_zero = np.zeros(len(candidates))
    exact_low, exact_high = np.full(len(candidates), np.inf), np.full(len(candidates), -np.inf)
    for start in range(0, len(configurations), chunk):
        block = configurations[start : start + chunk]
        pos = np.empty((len(block), len(links), 3))
        rot = np.empty((len(block), len(links), 3, 3))
        for s, q in enumerate(block):
            pin.framesForwardKinematics(model, data, q)
            for k, f in enumerate(frame_ids):
                placement = data.oMf[f]
                pos[s, k], rot[s, k] = placement.translation, placement.rotation
            poses = {link: data.oMf[f].homogeneous for link, f in zip(links, frame_ids)}
            for p in range(len(candidates)) if start + s == 0 else chain:
                d_exact = exact_distance_m(candidates[p], poses)
                if start + s == 0:
                    exact_at_zero[p] = d_exact
                exact_low[p], exact_high[p] = min(exact_low[p], d_exact), max(exact_high[p], d_exact)
        a_w, b_w = capsules_world_m(capsules, pos[:, cap_link], rot[:, cap_link])
        n = len(block)
        d, _, _ = capsule_distances_m(
            a_w[:, cap_a_arr].reshape(-1, 3),
            b_w[:, cap_a_arr].reshape(-1, 3),
            np.tile(capsules.radius_m[cap_a_arr], n),
            a_w[:, cap_b_arr].reshape(-1, 3),
            b_w[:, cap_b_arr].reshape(-1, 3),
            np.tile(capsules.radius_m[cap_b_arr], n),
        )
        d = d.reshape(n, -1)
        pair_d = np.full((n, len(candidates)), np.inf)
        np.minimum.at(pair_d.T, owner_arr, d.T)  # (per candidate: the least over its capsule pairs)
        min_distance = np.minimum(min_distance, pair_d.min(axis=0))
    kept: list[tuple[tuple[str, str], float]] = []
    by_design: list[tuple[str, str]] = []
    out = 0
    for p, pair in enumerate(candidates):
        if exact_at_zero[p] <= 0 or (pair in one_chain and exact_high[p] - exact_low[p] < near_spread_m):
            by_design.append(pair)
        elif min_distance[p] >= reach_m:
            out += 1
        else:
            kept.append((pair, float(min_distance[p])))
    return DerivedPairs(tuple(kept), adjacent, tuple(by_design), out)
