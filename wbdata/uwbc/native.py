"""UWBC <-> a controller's native command vector, as its profile's ``native`` section defines it (data, no
per-controller code).

``uwbc_to_native`` applies each native component's ``from_uwbc`` op; ``native_to_uwbc`` applies the ``to_uwbc``
ops and says which slots it wrote. The ops (``schemas/controllers/amo.yaml`` documents them): copy, affine,
angle_of_sin_cos / sin_cos (an angle <-> its (sin, cos) slot pair), code_map (categorical codes), and the two
composing pairs that bring in the pelvis tilt (slots 11-12, T = Ry(pitch) Rx(roll) = R_H^T R_pelvis):

- heading_to_body / body_to_heading: a heading-frame vector v_H (e.g. base_lin_vel) <-> the same vector in the
  pelvis body frame, v_body = T^T v_H;
- rpy_compose_tilt / rpy_remove_tilt: an orientation relative to the pelvis (torso_orient) <-> the same
  orientation relative to the heading frame H(t) (the yaw-only pelvis frame), R_H_torso = T R_pelvis_torso.

Their inverses need slots no native component carries (the tilt, the other components of the vector): those come
from a UWBC context, the robot's measured state (``native_to_uwbc(..., context_uwbc=...)``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wbdata.rotations import matrix_to_rpy, rpy_to_matrix
from wbdata.uwbc.errors import LabelError
from wbdata.uwbc.profiles import NativeComponent, NativeOp, Profile


def _codes(values: np.ndarray, code_map, what: str) -> np.ndarray:
    """Map integer codes through ``code_map``; LabelError naming the first frame with a code it lacks."""
    out = np.full(values.shape, np.nan)
    rounded = np.rint(values)
    matched = np.zeros(values.shape, bool)
    for src, dst in code_map.items():
        hit = rounded == src
        out[hit] = dst
        matched |= hit
    bad = ~matched | (np.abs(values - rounded) > 1e-6)
    if bad.any():
        frame = int(np.flatnonzero(bad)[0])
        raise LabelError(f"{what}: frame {frame}: value {values[frame]!r} is not one of the codes {sorted(code_map)}")
    return out


def tilt_rotation(uwbc: np.ndarray, tilt_slots: Sequence[int]) -> np.ndarray:
    """(T, dim) UWBC values -> (T, 3, 3) pelvis tilt T = R_H^T R_pelvis = Ry(pitch) Rx(roll) from slots (roll, pitch)."""
    roll, pitch = uwbc[:, tilt_slots[0]], uwbc[:, tilt_slots[1]]
    return rpy_to_matrix(np.stack([roll, pitch, np.zeros_like(roll)], axis=1))


def _forward(op: NativeOp, uwbc: np.ndarray, what: str) -> np.ndarray:
    if op.op == "copy":
        return uwbc[:, op.slots[0]]
    if op.op == "affine":
        return op.scale * uwbc[:, op.slots[0]] + op.offset
    if op.op == "angle_of_sin_cos":
        return np.arctan2(uwbc[:, op.slots[0]], uwbc[:, op.slots[1]])
    if op.op == "code_map":
        return _codes(uwbc[:, op.slots[0]], op.code_map, what)
    if op.op == "heading_to_body":
        body = np.einsum("tji,tj->ti", tilt_rotation(uwbc, op.tilt), uwbc[:, list(op.slots)])
        return body[:, op.component]
    if op.op == "rpy_compose_tilt":
        in_heading = tilt_rotation(uwbc, op.tilt) @ rpy_to_matrix(uwbc[:, list(op.slots)])
        return matrix_to_rpy(in_heading)[:, op.component]
    raise ValueError(f"{what}: op '{op.op}' cannot map UWBC to native")


def components_from_uwbc(
    components: Sequence[NativeComponent], uwbc: np.ndarray, what: str, valid: np.ndarray | None = None
) -> np.ndarray:
    """(T, dim) UWBC -> (T, N) native values of ``components`` (see :func:`uwbc_to_native`)."""
    u = np.asarray(uwbc, dtype=np.float64)
    out = np.empty((u.shape[0], len(components)))
    for k, comp in enumerate(components):
        where = f"{what} native component '{comp.name}'"
        if comp.from_uwbc.op == "code_map" and valid is not None:
            rows = np.asarray(valid, bool)[:, comp.from_uwbc.slots[0]]
            out[:, k] = np.nan
            if rows.any():
                out[rows, k] = _forward(comp.from_uwbc, u[rows], where)
        else:
            out[:, k] = _forward(comp.from_uwbc, u, where)
    return out


def _body_to_heading(
    group: list[tuple[int, NativeOp]], native: np.ndarray, out: np.ndarray, context: np.ndarray
) -> None:
    """Solve the heading-frame components C of v_H from the body-frame components v_body[C] (native) and the other
    heading components v_H[~C] (context): v_body[C] = T^T[C, C] v_H[C] + T^T[C, ~C] v_H[~C]."""
    op = group[0][1]
    comps = [o.component for _, o in group]
    rest = [i for i in range(3) if i not in comps]
    tt = np.swapaxes(tilt_rotation(context, op.tilt), 1, 2)  # T^T: heading -> body
    rhs = native[:, [k for k, _ in group]]
    if rest:
        rhs = rhs - np.einsum("tij,tj->ti", tt[:, comps][:, :, rest], context[:, [op.slots[i] for i in rest]])
    solved = np.linalg.solve(tt[:, comps][:, :, comps], rhs[:, :, None])[:, :, 0]
    for j, i in enumerate(comps):
        out[:, op.slots[i]] = solved[:, j]


def _rpy_remove_tilt(
    group: list[tuple[int, NativeOp]], native: np.ndarray, out: np.ndarray, context: np.ndarray
) -> None:
    """R_pelvis_torso = T^T R_H_torso, from the (roll, pitch, yaw) native components of the group."""
    op = group[0][1]
    rpy = np.empty((native.shape[0], 3))
    for k, o in group:
        rpy[:, o.component] = native[:, k]
    relative = np.swapaxes(tilt_rotation(context, op.tilt), 1, 2) @ rpy_to_matrix(rpy)
    out[:, list(op.slots)] = matrix_to_rpy(relative)


_GROUP_INVERSES = {"body_to_heading": _body_to_heading, "rpy_remove_tilt": _rpy_remove_tilt}


def components_to_uwbc(
    components: Sequence[NativeComponent],
    native: np.ndarray,
    dim: int,
    context_uwbc: np.ndarray | None,
    context_slots: Sequence[int],
    what: str,
) -> tuple[np.ndarray, np.ndarray]:
    """(T, N) native values of ``components`` -> ((T, dim) UWBC, NaN where not written; (dim,) written slots)."""
    n = np.asarray(native, dtype=np.float64)
    out = np.full((n.shape[0], dim), np.nan)
    written = np.zeros(dim, bool)
    context = None
    if context_slots:
        if context_uwbc is None:
            names = ", ".join(str(s) for s in context_slots)
            raise LabelError(
                f"{what}: mapping native commands back to UWBC needs the robot's measured UWBC slots "
                f"{names} (pelvis tilt etc.): pass context_uwbc"
            )
        context = np.asarray(context_uwbc, dtype=np.float64)
        if context.shape != (n.shape[0], dim):
            raise LabelError(f"{what}: context_uwbc must have shape ({n.shape[0]}, {dim}), got {context.shape}")
        bad = ~np.isfinite(context[:, list(context_slots)])
        if bad.any():
            frame, col = (int(i) for i in np.argwhere(bad)[0])
            raise LabelError(f"{what}: context_uwbc: frame {frame}: slot {context_slots[col]} is not finite")
    groups: dict[tuple, list[tuple[int, NativeOp]]] = {}
    for k, comp in enumerate(components):
        op, x = comp.to_uwbc, n[:, k]
        if op.op in _GROUP_INVERSES:
            groups.setdefault((op.op, op.slots), []).append((k, op))
        elif op.op == "copy":
            out[:, op.slots[0]] = x
        elif op.op == "affine":
            out[:, op.slots[0]] = op.scale * x + op.offset
        elif op.op == "sin_cos":
            out[:, op.slots[0]], out[:, op.slots[1]] = np.sin(x), np.cos(x)
        elif op.op == "code_map":
            out[:, op.slots[0]] = _codes(x, op.code_map, f"{what} native component '{comp.name}'")
        else:
            raise ValueError(f"op '{op.op}' cannot map native to UWBC")
        written[list(op.writes)] = True
    for (name, _), group in groups.items():
        _GROUP_INVERSES[name](group, n, out, context)
    return out, written


def uwbc_to_native(uwbc: np.ndarray, profile: Profile, valid: np.ndarray | None = None) -> np.ndarray:
    """(T, 56) UWBC labels -> (T, N) the profile's native command vectors (float64, native units, order and frames).

    Args:
        uwbc: UWBC values (float32 or float64).
        profile: the controller profile.
        valid: optional (T, 56) validity; categorical codes are checked only on valid frames (invalid frames of
            a categorical component come out NaN).

    Raises:
        LabelError: a categorical slot holds a value that is not one of its codes (naming component and frame).
    """
    return components_from_uwbc(profile.native, uwbc, f"profile '{profile.name}'", valid)


def native_valid(uwbc_valid: np.ndarray, profile: Profile) -> np.ndarray:
    """(T, 56) UWBC validity -> (T, N): a native component is valid where every slot it reads is valid (the pelvis
    tilt included for the composing ops)."""
    v = np.asarray(uwbc_valid, bool)
    return np.stack([v[:, list(c.from_uwbc.reads)].all(axis=1) for c in profile.native], axis=1)


def native_to_uwbc(
    native: np.ndarray, profile: Profile, dim: int = 56, context_uwbc: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(T, N) native commands -> ((T, dim) UWBC values, NaN in slots not written; (dim,) bool written slots).

    Args:
        native: native commands in the profile's order.
        profile: the controller profile.
        dim: UWBC width.
        context_uwbc: (T, dim) UWBC values giving at least ``profile.context_slots`` (the robot's measured pelvis
            tilt, the other components of a rotated vector); needed when the profile has context slots.

    Raises:
        LabelError: wrong width, a categorical component holds a native code the profile does not map, or the
            profile needs a context that was not given (or is not finite).
    """
    n = np.asarray(native, dtype=np.float64)
    if n.ndim != 2 or n.shape[1] != profile.native_dim:
        raise LabelError(
            f"profile '{profile.name}': expected native commands of shape (T, {profile.native_dim}), got {n.shape}"
        )
    return components_to_uwbc(profile.native, n, dim, context_uwbc, profile.context_slots, f"profile '{profile.name}'")
