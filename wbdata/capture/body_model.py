"""SMPL / SMPL+H / SMPL-X body models (the ``smplx`` package, torch on CPU) -> SMPL-24 joint positions.

The family layouts (pose vector widths, which model joints stand for the SMPL-24 hand joints, model file names)
are the data contract ``schemas/capture/smpl_families.yaml``.

Joint positions are what smplx's ``lbs()`` returns for the joints: rest joints ``J_regressor @ (v_template +
shapedirs . betas)`` posed by ``smplx.lbs.batch_rigid_transform`` (the same functions ``lbs()`` calls). The mesh
is not skinned, because joint positions do not depend on it (pose blend shapes and skinning only move vertices):
that keeps an SMPL-X sequence at a few microseconds per frame instead of skinning 10475 vertices per frame.

Model files are licensed (non-commercial, not redistributable): the user points ``--smpl-models`` /
``WBDATA_SMPL_MODELS`` at the directory holding them. No model file reaches a third-party loader: wbdata reads
it itself and hands smplx the arrays (``data_struct``; SMPL-X, whose class takes only a path, gets a pickle-free
temporary copy). ``.npz`` models are read pickle-free: an object member refuses the file, except the two
dictionaries of the official SMPL-X release that no code reads (``ignored_object_members`` in the schema), which
are skipped unread. ``.pkl`` models (the SMPL release is a pickle; choosing the directory is the user's trust in
it) go through the hardened unpickler of :mod:`wbdata.capture.trusted_unpickle` in a child process: numpy arrays,
scipy sparse matrices (made dense) and plain containers only; a crash there rejects the model, not the batch.
"""

from __future__ import annotations

import contextlib
import io
import pickle
import tempfile
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache, lru_cache
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import NonNegativeInt, PositiveInt

from wbdata.capture.safe_npz import npz_member_names, npz_object_members, read_npz_arrays
from wbdata.capture.trusted_unpickle import ForbiddenGlobalError, trusted_loads
from wbdata.errors import CaptureError, SchemaError, WbdataError
from wbdata.io import sha256_file
from wbdata.schema import Contract, load_contract
from wbdata.skeleton import smpl24

_REL = "capture/smpl_families.yaml"
HandJointName = Literal["Left_Hand", "Right_Hand"]
SMPL24_HANDS: tuple[HandJointName, ...] = ("Left_Hand", "Right_Hand")


class BodyModelError(WbdataError):
    """A body model file is missing, unreadable or not of the expected family (the message names the file)."""


@dataclass(frozen=True)
class FamilyLayout:
    """One SMPL family as AMASS-style files store it.

    Attributes:
        name: ``smpl``, ``smplh`` or ``smplx``.
        stem: model file stem (``SMPLH`` in ``SMPLH_MALE.npz``).
        extensions: model file extensions, in lookup order.
        num_joints: model joints; the pose vector has 3 values (axis-angle, rad) per joint.
        smpl24_index: (24,) model joint index of each SMPL-24 joint (0..21, then the two hand joints).
        separate_keys: (key, width) of SMPL-X style separate pose keys, in pose-vector order.
    """

    name: str
    stem: str
    extensions: tuple[str, ...]
    num_joints: int
    smpl24_index: np.ndarray
    separate_keys: tuple[tuple[str, int], ...]

    @property
    def pose_width(self) -> int:
        return 3 * self.num_joints


class _HandJoint(Contract):
    name: str
    index: NonNegativeInt


class _SeparateKey(Contract):
    key: str
    width: PositiveInt


class _Family(Contract):
    stem: str
    extensions: list[str]
    num_joints: PositiveInt
    hand_joints: dict[HandJointName, _HandJoint]
    separate_keys: list[_SeparateKey]


class SmplFamilies(Contract):
    """``schemas/capture/smpl_families.yaml`` (see the file for each key)."""

    model_files: list[str]
    genders: list[str]
    ignored_object_members: list[str]
    body_joints: PositiveInt
    families: dict[str, _Family]


@lru_cache(maxsize=1)
def _schema() -> SmplFamilies:
    data = load_contract(SmplFamilies, _REL, kind="wbdata.smpl_families")
    if data.body_joints != smpl24().num_joints - len(SMPL24_HANDS):
        raise SchemaError(_REL, "body_joints", f"expected {smpl24().num_joints - len(SMPL24_HANDS)}")
    return data


@cache
def family_layout(name: str) -> FamilyLayout:
    """The layout of family ``name`` (``smpl``, ``smplh``, ``smplx``); SchemaError names a bad key."""
    data = _schema()
    if name not in data.families:
        raise SchemaError(_REL, f"families.{name}", f"unknown family (known: {', '.join(data.families)})")
    entry = data.families[name]
    key = f"families.{name}"
    body = data.body_joints
    index = list(range(body))
    for hand in SMPL24_HANDS:
        spec = entry.hand_joints.get(hand)
        if spec is None or not body <= spec.index < entry.num_joints:
            raise SchemaError(
                _REL, f"{key}.hand_joints.{hand}.index", f"expected an integer in [{body}, {entry.num_joints})"
            )
        index.append(spec.index)
    separate = tuple((item.key, item.width) for item in entry.separate_keys)
    if sum(w for _, w in separate) != 3 * entry.num_joints:
        raise SchemaError(
            _REL, f"{key}.separate_keys", f"widths must add up to 3 * num_joints = {3 * entry.num_joints}"
        )
    smpl24_index = np.array(index, dtype=np.int64)
    smpl24_index.setflags(write=False)
    return FamilyLayout(
        name=name,
        stem=entry.stem,
        extensions=tuple(entry.extensions),
        num_joints=entry.num_joints,
        smpl24_index=smpl24_index,
        separate_keys=separate,
    )


def family_names() -> tuple[str, ...]:
    return tuple(_schema().families)


def family_for_pose_width(width: int) -> FamilyLayout | None:
    """The family whose pose vector has ``width`` values (72, 156, 165), or None."""
    for name in family_names():
        layout = family_layout(name)
        if layout.pose_width == width:
            return layout
    return None


def genders() -> tuple[str, ...]:
    return tuple(_schema().genders)


def model_file_candidates(model_dir: str | Path, family: str, gender: str) -> list[Path]:
    """Every path where the model file of (family, gender) is looked for, in lookup order."""
    layout = family_layout(family)
    out = []
    for pattern in _schema().model_files:
        for ext in layout.extensions:
            rel = pattern.format(family=family, STEM=layout.stem, GENDER=gender.upper(), gender=gender, ext=ext)
            out.append(Path(model_dir) / rel)
    return out


def find_model_file(model_dir: str | Path, family: str, gender: str) -> Path:
    """The first existing model file for (family, gender); BodyModelError lists the paths tried."""
    if gender not in genders():
        raise BodyModelError(f"unknown gender '{gender}' (known: {', '.join(genders())})")
    model_dir = Path(model_dir)
    if not model_dir.is_dir():
        raise BodyModelError(f"SMPL model directory {model_dir} does not exist")
    candidates = model_file_candidates(model_dir, family, gender)
    for path in candidates:
        if path.is_file():
            return path
    tried = ", ".join(str(p.relative_to(model_dir)) for p in candidates)
    raise BodyModelError(f"no {family} model file for gender '{gender}' under {model_dir} (looked for {tried})")


@dataclass(frozen=True)
class BodyModel:
    """A loaded body model: the smplx module plus the float64 torch tensors the joint computation uses.

    Attributes:
        family: family layout.
        gender: ``neutral`` | ``male`` | ``female``.
        path: the model file.
        sha256: content hash of the model file (provenance).
        module: the ``smplx`` module (SMPL / SMPLH / SMPLX), float32, CPU (``use_pca=False``,
            ``flat_hand_mean=True``), for callers that want the mesh.
        num_betas: shape coefficients used.
        v_template: (V, 3) float64 template vertices, m, model frame (Y up, facing +Z).
        shapedirs: (V, 3, num_betas) float64 shape blend shapes, m per unit beta.
        j_regressor: (J, V) float64.
        parents: (J,) long, -1 at the root.
    """

    family: FamilyLayout
    gender: str
    path: Path
    sha256: str
    module: Any
    num_betas: int
    v_template: Any
    shapedirs: Any
    j_regressor: Any
    parents: Any


def _ignored_object_members() -> frozenset[str]:
    return frozenset(_schema().ignored_object_members)


def _read_model_npz(path: Path) -> dict[str, Any]:
    """Every plain member of a model npz, read pickle-free; an object member refuses the file (bar the ignored)."""
    objects = npz_object_members(path)
    refused = sorted(objects - _ignored_object_members())
    if refused:
        raise BodyModelError(
            f"{path}: member '{refused[0]}' has dtype object, which needs unpickling (a pickle can run code); "
            "a body model npz may hold only plain numeric arrays"
        )
    members = npz_member_names(path, b"PK")
    keys = tuple(sorted(m[: -len(".npy")] for m in members if m.endswith(".npy") and m[: -len(".npy")] not in objects))
    return read_npz_arrays(path, keys, trust_pickle=False)


def _read_model_data(path: Path) -> dict[str, Any]:
    """The raw model dictionary of a .pkl or .npz model file, never unpickled freely.

    npz: plain members pickle-free (see :func:`_read_model_npz`). pkl (SMPL releases are pickles; choosing the
    model directory is the user's trust in them): the hardened unpickler of
    :mod:`wbdata.capture.trusted_unpickle` in a child process, which also admits scipy csc/csr matrices (SMPL's
    J_regressor, returned dense) and nothing that runs code or hands raw state to numpy.
    """
    try:
        if path.suffix == ".npz":
            data = _read_model_npz(path)
        else:
            data = trusted_loads(path, path.read_bytes(), sparse=True, encoding="latin1")
    except ForbiddenGlobalError as exc:
        hint = (
            " (original SMPL .pkl files hold chumpy objects: convert the model to plain numpy arrays, e.g. "
            "the SMPL npz from AMASS)"
            if exc.module.startswith("chumpy")
            else ""
        )
        raise BodyModelError(
            f"{path}: refused to unpickle {exc.module}.{exc.name}: a body model file may hold only "
            f"numpy arrays, scipy sparse matrices and plain containers{hint}"
        ) from None
    except CaptureError as exc:
        raise BodyModelError(f"{path}: cannot read the model file: {exc.located_reason()}") from None
    except OSError as exc:
        raise BodyModelError(f"{path}: cannot read the model file: {exc.strerror or exc}") from None
    if not isinstance(data, dict) or not all(isinstance(k, str) for k in data):
        raise BodyModelError(f"{path}: not a body model file (expected a dictionary of named arrays)")
    return data


@contextlib.contextmanager
def _pickle_free_copy(data: dict[str, Any]) -> Iterator[Path]:
    """A temporary npz holding ``data`` without any pickle, for loaders that only take a path (smplx.SMPLX).

    smplx.SMPLX reads its file with ``np.load(allow_pickle=True)``: it must never see the user's file, only this
    copy of members we read ourselves (written with ``allow_pickle=False``, so it cannot contain a pickle).
    """
    with tempfile.TemporaryDirectory(prefix="wbdata-model-") as tmp:
        copy = Path(tmp) / "model.npz"
        try:
            np.savez(copy, allow_pickle=False, **{k: np.asarray(v) for k, v in data.items()})
        except ValueError as exc:  # an object array (only possible from a .pkl): refuse rather than pickle it
            raise BodyModelError(f"a model member is not a plain array: {exc}") from None
        yield copy


def _build_module(layout: FamilyLayout, path: Path, gender: str, num_betas: int) -> tuple[Any, Any]:
    """(smplx module, full shapedirs array or None) for one model file."""
    import smplx
    import torch
    from smplx.utils import Struct

    # float32 as smplx's default (it rounds the model arrays to float32 on load anyway); the joint computation
    # below runs in float64 on copies of the few arrays it needs.
    common = dict(gender=gender, num_betas=num_betas, dtype=torch.float32, batch_size=1)
    hands = dict(use_pca=False, flat_hand_mean=True)  # AMASS poses are full axis-angle, relative to a flat hand
    # Every model file is read by us (pickle-free or hardened unpickler), never by smplx: see _read_model_data.
    data = _read_model_data(path)
    if "shapedirs" not in data:
        raise BodyModelError(f"{path}: not a {layout.name} model file (no 'shapedirs')")
    raw_shapedirs = None
    # smplx prints warnings (e.g. "only 10 shape coefficients") on stdout, which belongs to the CLI's output.
    with contextlib.redirect_stdout(io.StringIO()):
        if layout.name == "smplx":
            with _pickle_free_copy(data) as copy:  # SMPLX takes no data_struct: hand it our own copy
                module = smplx.SMPLX(str(copy), ext="npz", **common, **hands)
        else:
            raw_shapedirs = data["shapedirs"]
            struct = Struct(**data)
            if layout.name == "smplh":
                module = smplx.SMPLH(str(path), data_struct=struct, ext=path.suffix[1:], **common, **hands)
            else:
                module = smplx.SMPL(str(path), data_struct=struct, **common)
    return module, raw_shapedirs


def _check_kinematics(layout: FamilyLayout, path: Path, parents: np.ndarray, num_joints: int) -> None:
    if num_joints != layout.num_joints:
        raise BodyModelError(f"{path}: {num_joints} joints; a {layout.name} model has {layout.num_joints}")
    skel = smpl24()
    expected = np.asarray(skel.parents)
    got = parents[layout.smpl24_index]
    # Map model-joint parents to SMPL-24 indices (the hand joints' parents are the wrists).
    to24 = {int(m): i for i, m in enumerate(layout.smpl24_index)}
    mapped = np.array([-1 if p < 0 else to24.get(int(p), -99) for p in got])
    if not np.array_equal(mapped, expected):
        bad = int(np.argmax(mapped != expected))
        raise BodyModelError(
            f"{path}: kintree_table does not match the {layout.name} skeleton (joint {skel.joint_names[bad]})"
        )


@lru_cache(maxsize=4)
def _load_cached(path_str: str, mtime_ns: int, size: int, family: str, gender: str, num_betas: int) -> BodyModel:
    import torch

    path = Path(path_str)
    layout = family_layout(family)
    try:
        module, raw_shapedirs = _build_module(layout, path, gender, num_betas)
    except BodyModelError:
        raise
    except (
        AssertionError,
        AttributeError,
        KeyError,
        IndexError,
        TypeError,
        ValueError,
        RuntimeError,
        OSError,
        EOFError,
        ImportError,
        pickle.UnpicklingError,
        zipfile.BadZipFile,
    ) as exc:
        raise BodyModelError(f"{path}: not a usable {layout.name} model file: {type(exc).__name__}: {exc}") from None
    parents = module.parents.numpy().astype(np.int64)
    _check_kinematics(layout, path, parents, int(module.J_regressor.shape[0]))
    if raw_shapedirs is not None:
        # smplx keeps only 10 shape components of models with fewer than 300 (its rule for the 10-beta SMPL
        # release), but AMASS fits SMPL+H with 16: use the file's own components, up to num_betas.
        from smplx.utils import to_np

        full = to_np(raw_shapedirs, dtype=np.float64)
        used = min(num_betas, full.shape[-1])
        shapedirs = torch.as_tensor(np.ascontiguousarray(full[:, :, :used]))
    else:
        shapedirs = module.shapedirs.double()
        used = int(shapedirs.shape[-1])
    return BodyModel(
        family=layout,
        gender=gender,
        path=path,
        sha256=sha256_file(path),
        module=module,
        num_betas=used,
        v_template=module.v_template.double(),
        shapedirs=shapedirs,
        j_regressor=module.J_regressor.double(),
        parents=module.parents,
    )


def load_body_model(model_dir: str | Path, family: str, gender: str, num_betas: int) -> BodyModel:
    """Load the (family, gender) model from ``model_dir``, using up to ``num_betas`` shape components.

    Loaded models are cached per file (path, size, modification time): a batch loads each model once.

    Raises:
        BodyModelError: no model file (the message lists the paths tried), an unreadable file, or a file whose
            kinematic tree is not the family's.
    """
    path = find_model_file(model_dir, family, gender)
    stat = path.stat()
    return _load_cached(str(path.resolve()), stat.st_mtime_ns, stat.st_size, family, gender, max(int(num_betas), 1))


def _betas_tensor(model: BodyModel, betas: np.ndarray) -> Any:
    import torch

    b = np.zeros(model.num_betas)
    given = np.asarray(betas, dtype=np.float64).reshape(-1)[: model.num_betas]
    b[: given.size] = given
    return torch.as_tensor(b[None])


def rest_vertices_m(model: BodyModel, betas: np.ndarray) -> np.ndarray:
    """(V, 3) shaped rest-pose vertices, m, model frame (Y up), for ``betas`` (missing betas = 0)."""
    import torch
    from smplx.lbs import blend_shapes

    with torch.no_grad():
        v = model.v_template[None] + blend_shapes(_betas_tensor(model, betas), model.shapedirs)
    return v[0].numpy()


def rest_height_m(model: BodyModel, betas: np.ndarray) -> float:
    """Standing height, m: vertical (model Y) extent of the shaped rest mesh."""
    v = rest_vertices_m(model, betas)
    return float(v[:, 1].max() - v[:, 1].min())


def body_joints_m(
    model: BodyModel, full_pose_rad: np.ndarray, betas: np.ndarray, trans_m: np.ndarray, chunk_frames: int = 4096
) -> np.ndarray:
    """SMPL-24 joint positions, batched over frames.

    Args:
        model: a loaded body model.
        full_pose_rad: (N, 3 * num_joints) local axis-angle pose of every model joint, rad (AMASS ``poses``).
        betas: (B,) shape coefficients; only the first ``model.num_betas`` are used, missing ones are 0.
        trans_m: (N, 3) root translation, m: the root joint is at J_0(betas) + trans.
        chunk_frames: frames per torch batch (bounds memory).

    Returns:
        (N, 24, 3) joint positions, m, in the frame of ``trans_m`` (AMASS world); joints 22/23 are the family's
        SMPL-24 hand joints (``smpl_families.yaml``).
    """
    import torch
    from smplx.lbs import batch_rigid_transform, batch_rodrigues, vertices2joints

    layout = model.family
    pose = np.asarray(full_pose_rad, dtype=np.float64)
    num_frames = pose.shape[0]
    if pose.shape != (num_frames, layout.pose_width):
        raise ValueError(f"full_pose_rad: expected shape (N, {layout.pose_width}), got {pose.shape}")
    trans = np.asarray(trans_m, dtype=np.float64)
    if trans.shape != (num_frames, 3):
        raise ValueError(f"trans_m: expected shape ({num_frames}, 3), got {trans.shape}")
    out = np.empty((num_frames, 24, 3))
    index = torch.as_tensor(np.array(layout.smpl24_index))
    with torch.no_grad():
        rest = vertices2joints(model.j_regressor, torch.as_tensor(rest_vertices_m(model, betas))[None])
        for start in range(0, num_frames, chunk_frames):
            aa = torch.as_tensor(pose[start : start + chunk_frames]).reshape(-1, 3)
            n = aa.shape[0] // layout.num_joints
            rot = batch_rodrigues(aa).reshape(n, layout.num_joints, 3, 3)
            posed, _ = batch_rigid_transform(rot, rest.expand(n, -1, -1), model.parents, dtype=torch.float64)
            out[start : start + n] = posed[:, index].numpy()
    return out + trans[:, None, :]
