"""No code and no crash from data: body-model files never reach smplx's unpickling loader, and trusted pickles
(``--trust-pickle``) are rebuilt by a hardened unpickler in a child process (wbdata/capture/trusted_unpickle.py)."""

from __future__ import annotations

import io
import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.synthetic_smpl import write_model
from wbdata.capture.body_model import BodyModelError, load_body_model
from wbdata.capture.trusted_unpickle import (
    ForbiddenGlobalError,
    ForbiddenPickleGlobal,
    InvalidPickleObject,
    safe_loads,
    trusted_loads,
)
from wbdata.errors import CaptureError

REPO = Path(__file__).resolve().parents[2]


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "wbdata.cli", *map(str, args)], capture_output=True, text=True, cwd=REPO
    )


def json_lines(stdout: str) -> list[dict]:
    return [json.loads(line) for line in stdout.splitlines() if line.strip()]


def crafted_dtype_pickle() -> bytes:
    """88 bytes naming only allow-listed globals: ``scalar(dtype('O') with its reference flags cleared, 8 raw
    bytes)``: numpy takes the bytes for an object pointer and segfaults (the red-team example of issue 9)."""
    return (
        b"\x80\x04"
        + b"cnumpy.core.multiarray\nscalar\n"
        + b"cnumpy\ndtype\n"
        + b"\x8c\x01O\x89\x88\x87R"
        + b"(K\x03\x8c\x01|NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tb"
        + b"C\x08AAAAAAAA\x86R."
    )


def gmr_dict(num_frames: int = 40, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    root_pos = np.zeros((num_frames, 3))
    root_pos[:, 0] = np.linspace(0.0, 0.5, num_frames)
    root_pos[:, 2] = 0.78
    return {
        "fps": 30,
        "root_pos": root_pos,
        "root_rot": np.tile([0.0, 0.0, 0.0, 1.0], (num_frames, 1)),
        "dof_pos": rng.uniform(-0.3, 0.3, (num_frames, 29)),
        "local_body_pos": np.zeros((num_frames, 3, 3), np.float32),
        "link_body_list": ["pelvis", "left_hip_pitch_link", "torso_link"],
    }


class _Touch:
    """Unpickling this creates ``marker`` (the payload of a malicious file)."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch '{self.marker}'",))


# ---- the crafted pickle: refused, never crashes, through the CLI with -j 2 ------------------------------------


def test_plain_pickle_really_segfaults_on_the_crafted_payload():
    """The test payload is live: plain pickle.loads of it kills the process with SIGSEGV."""
    payload = crafted_dtype_pickle()
    assert len(payload) < 100
    proc = subprocess.run(
        [sys.executable, "-c", "import pickle, sys; pickle.loads(sys.stdin.buffer.read())"],
        input=payload,
        capture_output=True,
    )
    assert proc.returncode == -11


def test_crafted_dtype_pickle_is_rejected_and_the_rest_of_a_parallel_batch_is_accepted(tmp_path):
    crafted = tmp_path / "crafted.pkl"
    crafted.write_bytes(crafted_dtype_pickle())
    goods = []
    for i in range(3):
        good = tmp_path / f"clip{i}.pkl"
        good.write_bytes(pickle.dumps(gmr_dict(seed=i), protocol=(2, 4, 5)[i]))
        goods.append(good)
    result = run_cli("ingest", crafted, *goods, "--ws", tmp_path / "ws", "--trust-pickle", "-j", "2", "--json")
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr + result.stdout
    reports = {Path(r["path"]).name: r for r in json_lines(result.stdout)}
    assert {name: r["status"] for name, r in reports.items()} == {
        "crafted.pkl": "rejected",
        "clip0.pkl": "accepted",
        "clip1.pkl": "accepted",
        "clip2.pkl": "accepted",
    }
    reason = reports["crafted.pkl"]["reason"]
    assert "refused to unpickle" in reason and "dtype 'O' is not allowed" in reason and "\n" not in reason
    assert "worker process failed" not in result.stdout


def test_a_crashing_child_rejects_only_that_file_with_the_signal():
    """Whatever still crashes the unpickling process (here plain pickle on the crafted payload) is one line."""
    crash = [sys.executable, "-c", "import pickle, sys; pickle.loads(sys.stdin.buffer.read())"]
    with pytest.raises(CaptureError) as err:
        trusted_loads(Path("crafted.pkl"), crafted_dtype_pickle(), field="fps", command=crash)
    assert str(err.value) == (
        "crafted.pkl: field fps: trusted unpickling of crafted.pkl crashed (signal 11, SIGSEGV); the file is rejected"
    )


def test_a_child_out_of_memory_is_a_one_line_rejection():
    """The child limits its own address space (schemas/capture/trusted_unpickle.yaml): a hog fails, one line."""
    hog = [
        sys.executable,
        "-c",
        "import json, sys; from wbdata.capture.trusted_unpickle import _limit_self; "
        "o = json.loads(sys.argv[1]); _limit_self(o['memory_bytes'], o['parent_pid']); "
        "sys.stdin.buffer.read(); b = bytearray(64 << 30)",
    ]
    with pytest.raises(CaptureError, match=r"big.pkl: trusted unpickling of big.pkl failed .*needs more than \d+ MiB"):
        trusted_loads(Path("big.pkl"), b"x", command=hog)


# ---- the hardened unpickler: exact allow-list, validated reconstruction ----------------------------------------


@pytest.mark.parametrize("protocol", [2, 3, 4, 5])
def test_legit_gmr_content_round_trips_through_the_child(protocol):
    data = gmr_dict()
    data.update(
        fps=np.float64(30.0),
        n=np.int64(-3),
        names=np.array(["a", "bc"]),
        fortran=np.asfortranarray(np.arange(12.0).reshape(3, 4)),
        big_endian=np.arange(5, dtype=">i4"),
        flags=np.array([True, False]),
        objects=np.array([1, "x", None], dtype=object),
    )
    loaded = trusted_loads(Path("clip.pkl"), pickle.dumps(data, protocol=protocol))
    assert set(loaded) == set(data)
    for key, value in data.items():
        if isinstance(value, np.ndarray):
            assert loaded[key].dtype == value.dtype and loaded[key].shape == value.shape, key
            np.testing.assert_array_equal(loaded[key], value)
            assert loaded[key].flags.writeable
        else:
            assert loaded[key] == value and type(loaded[key]) is type(value), key
    assert loaded["fortran"].flags.f_contiguous


def test_every_allowed_dtype_with_its_own_state_loads_and_a_tweaked_state_is_refused():
    for spec in ("b1", "i1", "i2", "i4", "i8", "u1", "u2", "u4", "u8", "f4", "f8", "<U7", ">f8", ">i2"):
        array = np.arange(6).astype(spec).reshape(2, 3)
        np.testing.assert_array_equal(safe_loads(pickle.dumps(array, protocol=4)), array)
    good = pickle.dumps(np.array(["abc"]), protocol=4)  # '<U3' state: elsize 12, alignment 4
    bad = good.replace(b"K\x0cK\x04", b"K\x10K\x04")  # elsize 16: a crafted state
    assert bad != good
    with pytest.raises(InvalidPickleObject, match="crafted state"):
        safe_loads(bad)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (np.zeros(2, dtype=np.complex128), "dtype 'c16' is not allowed"),
        (np.zeros(2, dtype=[("a", "f8")]), "is not allowed"),
        (np.datetime64("2020-01-01"), "is not allowed"),
        (10**30, "an integer of 100 bits"),
    ],
)
def test_objects_outside_the_plain_data_set_are_refused(value, message):
    with pytest.raises(InvalidPickleObject, match=message):
        safe_loads(pickle.dumps({"x": value}, protocol=4))


@pytest.mark.parametrize("value", [{1, 2}, frozenset({1}), 1j, bytearray(b"ab"), os.system, Path("x")])
def test_globals_outside_the_allow_list_are_refused(value):
    with pytest.raises(ForbiddenPickleGlobal):
        safe_loads(pickle.dumps(value, protocol=2))


def test_buffer_length_shape_and_structure_are_checked():
    good = pickle.dumps(np.arange(4.0), protocol=2)
    short = good.replace(b"(K\x01K\x04\x85", b"(K\x01K\x05\x85")  # state (1, (5,), ...) for 32 bytes of data
    assert short != good
    with pytest.raises(InvalidPickleObject, match=r"needs 40 bytes, the pickle has 32"):
        safe_loads(short)
    loop = []
    loop.append(loop)
    with pytest.raises(InvalidPickleObject, match="self-referential"):
        safe_loads(pickle.dumps(loop))
    shared = [1.0]
    dag = [shared] * 2
    for _ in range(40):  # 2^40 paths, 40 levels: resolved once per object, refused by depth
        dag = [dag, dag]
    with pytest.raises(InvalidPickleObject, match="nested deeper"):
        safe_loads(pickle.dumps(dag))
    ok = safe_loads(pickle.dumps([[shared, shared]] * 3))
    assert ok == [[[1.0], [1.0]]] * 3


def test_a_refused_global_through_the_child_names_it_and_runs_nothing(tmp_path):
    marker = tmp_path / "pwned"
    with pytest.raises(ForbiddenGlobalError, match=r"refused to unpickle: the pickle references posix.system") as err:
        trusted_loads(tmp_path / "evil.pkl", pickle.dumps({"fps": _Touch(marker)}))
    assert err.value.module == "posix" and err.value.name == "system"
    assert not marker.exists()


def test_sparse_matrices_only_for_model_files_and_validated():
    scipy_sparse = pytest.importorskip("scipy.sparse")
    dense = np.array([[0.0, 2.0, 0.0], [1.0, 0.0, 3.0]])
    for make in (scipy_sparse.csc_matrix, scipy_sparse.csr_matrix):
        payload = pickle.dumps({"J_regressor": make(dense)}, protocol=2)
        np.testing.assert_array_equal(safe_loads(payload, sparse=True)["J_regressor"], dense)
        with pytest.raises(ForbiddenPickleGlobal):
            safe_loads(payload)  # a capture pickle may not hold one
    broken = scipy_sparse.csc_matrix(dense)
    broken.indices = broken.indices + 5  # row index out of range
    with pytest.raises(InvalidPickleObject, match="out of range"):
        safe_loads(pickle.dumps(broken, protocol=2), sparse=True)


# ---- body-model files: read by us, never handed to smplx's allow_pickle loader ---------------------------------


def _smplx_model_with_object_member(directory: Path, key: str, marker: Path) -> Path:
    model = write_model(directory, "smplx", "neutral")
    with np.load(model.path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays[key] = np.array([_Touch(marker)], dtype=object)
    np.savez(model.path, **arrays)
    return model.path


def test_the_test_payload_runs_code_under_allow_pickle(tmp_path):
    """Loading the malicious model the way smplx does (np.load allow_pickle=True) does run the payload."""
    marker = tmp_path / "pwned"
    path = _smplx_model_with_object_member(tmp_path / "models", "extra", marker)
    with np.load(path, allow_pickle=True) as npz:
        npz["extra"]
    assert marker.exists()


def test_smplx_model_with_an_object_member_is_refused_without_running_it(tmp_path):
    marker = tmp_path / "pwned"
    _smplx_model_with_object_member(tmp_path / "models", "extra", marker)
    with pytest.raises(BodyModelError) as err:
        load_body_model(tmp_path / "models", "smplx", "neutral", 10)
    message = str(err.value)
    assert "SMPLX_NEUTRAL.npz: member 'extra' has dtype object" in message and "\n" not in message
    assert not marker.exists()


def test_official_smplx_dictionaries_are_skipped_unread_and_the_model_loads(tmp_path):
    marker = tmp_path / "pwned"
    _smplx_model_with_object_member(tmp_path / "models", "joint2num", marker)
    model = load_body_model(tmp_path / "models", "smplx", "neutral", 10)
    assert model.family.name == "smplx" and model.j_regressor.shape[0] == 55
    assert not marker.exists()


def test_ingest_of_an_smplx_capture_with_a_malicious_model_is_one_line_and_runs_nothing(tmp_path):
    marker = tmp_path / "pwned"
    _smplx_model_with_object_member(tmp_path / "models", "extra", marker)
    capture = tmp_path / "walk_smplx.npz"
    np.savez(
        capture,
        poses=np.zeros((40, 165)),
        trans=np.zeros((40, 3)),
        betas=np.zeros(16),
        gender="neutral",
        mocap_frame_rate=np.array(30.0),
    )
    result = run_cli("ingest", capture, "--ws", tmp_path / "ws", "--smpl-models", tmp_path / "models", "--json")
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr + result.stdout
    (report,) = json_lines(result.stdout)
    assert report["status"] == "rejected" and "member 'extra' has dtype object" in report["reason"]
    assert not marker.exists()


def test_smpl_pickle_model_with_sparse_regressor_loads_through_the_child(tmp_path):
    written = write_model(tmp_path, "smpl", "neutral", sparse_regressor=True)
    model = load_body_model(tmp_path, "smpl", "neutral", 10)
    np.testing.assert_allclose(model.j_regressor.numpy(), written.j_regressor)


def test_in_process_unpickler_is_the_same_hardened_one():
    from wbdata.capture.safe_npz import RestrictedUnpickler

    with pytest.raises(InvalidPickleObject):
        RestrictedUnpickler(io.BytesIO(crafted_dtype_pickle())).load()
