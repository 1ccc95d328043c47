"""Trusted unpickling in a child process (``--trust-pickle``): a crafted pickle is refused and never crashes the
batch; a crash, a memory hog and a refused global each reject only their file, in one line."""

from __future__ import annotations

import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.capture.pickle_payloads import _Touch, crafted_dtype_pickle, gmr_dict, json_lines, run_cli
from wbdata.capture.trusted_unpickle import ForbiddenGlobalError, trusted_loads
from wbdata.errors import CaptureError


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
        "import json, sys; from wbdata.capture.unpickle_child import _limit_self; "
        "o = json.loads(sys.argv[1]); _limit_self(o['memory_bytes'], o['parent_pid']); "
        "sys.stdin.buffer.read(); b = bytearray(64 << 30)",
    ]
    with pytest.raises(CaptureError, match=r"big.pkl: trusted unpickling of big.pkl failed .*needs more than \d+ MiB"):
        trusted_loads(Path("big.pkl"), b"x", command=hog)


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


def test_a_refused_global_through_the_child_names_it_and_runs_nothing(tmp_path):
    marker = tmp_path / "pwned"
    with pytest.raises(ForbiddenGlobalError, match=r"refused to unpickle: the pickle references posix.system") as err:
        trusted_loads(tmp_path / "evil.pkl", pickle.dumps({"fps": _Touch(marker)}))
    assert err.value.module == "posix" and err.value.name == "system"
    assert not marker.exists()
