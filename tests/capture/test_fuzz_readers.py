"""Byte-level fuzzing of every reader through the entry point ingest uses (``read_capture``).

Real seed inputs (the head of the bundled PICO sample, a synthetic LAFAN1 BVH, a synthetic AMASS npz, a
BeyondMimic npz, a robot CSV) are mutated at byte level (flips, deletions, insertions of tokens that break
parsers: huge numbers, denormals, odd digits, invalid UTF-8, duplicated lines). The promise: only our typed errors
(``WbdataError`` subclasses) escape, and the peak traced memory of one read stays under ``MEMORY_CEILING_BYTES``
(the seeds are < 60 KB; a reader that amplifies a declared size would blow far past it).

Budget: derandomized, ``DEFAULT_EXAMPLES`` per seed in the default run (about 20-40 s in all on 2 cores);
``-m slow`` runs ``SLOW_EXAMPLES`` per seed.
"""

from __future__ import annotations

import io
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.capture.bvh.helpers import lafan_tpose_text
from wbdata.capture.config import IngestConfig
from wbdata.capture.registry import read_capture
from wbdata.capture.robot_files.robot_csv import csv_column_names
from wbdata.errors import WbdataError
from wbdata.sample_data import __file__ as _sample_init

#: Peak traced memory (numpy buffers included) of one read of a mutated seed, bytes.
MEMORY_CEILING_BYTES = 64 * 2**20
DEFAULT_EXAMPLES = 200
SLOW_EXAMPLES = 1500
CONFIG = IngestConfig.defaults().with_overrides(min_segment_s=0.0, max_joint_speed_m_s=1e9)

#: Byte strings that broke parsers before (issue 9): overflowing numbers, denormals, non-ASCII digits, bad UTF-8.
TOKENS = [
    b"1e400",
    b"-1e400",
    b"1e300",
    b"5e-324",
    b"18446744073709551615",
    b"9" * 40,
    b"nan",
    b"inf",
    b"-0",
    "\u00b2".encode(),
    "\u0663".encode(),
    b"\xff\xfe",
    b"\x00",
    b"{",
    b"}",
    b"[",
    b"]",
    b",",
    b"\n",
    b'"',
    b"CHANNELS 3 Xrotation Yrotation Zrotation\n",
    b"JOINT x\n{\n",
    b"Frames: 99999999999\n",
    b"0" * 20,
]


def _pico_seed() -> bytes:
    lines = Path(_sample_init).with_name("pico_sample_pick.txt").read_bytes().splitlines(keepends=True)
    return b"".join(lines[:7])


def _bvh_seed() -> bytes:
    return lafan_tpose_text(4).encode()


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _amass_seed() -> bytes:
    rng = np.random.default_rng(0)
    return _npz_bytes(
        {
            "poses": rng.normal(0, 0.1, (6, 156)),
            "trans": rng.normal(0, 0.1, (6, 3)),
            "betas": np.zeros(16),
            "gender": np.array("neutral"),
            "mocap_framerate": np.array(120.0),
        }
    )


def _beyondmimic_seed() -> bytes:
    rng = np.random.default_rng(1)
    names = np.array(list(csv_column_names())[7:])  # the 29 SDK joint names, in SDK order
    return _npz_bytes(
        {
            "joint_pos": rng.normal(0, 0.2, (6, 29)),
            "fps": np.array([50.0]),
            "joint_names": names,
            "body_pos_w": rng.normal(0, 0.1, (6, 2, 3)) + [0, 0, 0.8],
            "body_quat_w": np.tile([1.0, 0, 0, 0], (6, 2, 1)),
        }
    )


def _csv_seed() -> bytes:
    rows = []
    for t in range(6):
        rows.append(",".join(["0.01", "0.0", "0.79", "0", "0", "0", "1"] + [f"{0.01 * t:.3f}"] * 29))
    return ("\n".join(rows) + "\n").encode()


SEEDS = {
    "pico.txt": _pico_seed,
    "clip.bvh": _bvh_seed,
    "amass.npz": _amass_seed,
    "bm.npz": _beyondmimic_seed,
    "robot.csv": _csv_seed,
}


@st.composite
def mutations(draw: st.DrawFn, seed: bytes) -> bytes:
    """1-4 byte-level edits of ``seed``: flip a byte, delete a range, insert a token, duplicate a line."""
    data = bytearray(seed)
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["flip", "delete", "insert", "dup_line", "truncate"]))
        pos = draw(st.integers(0, max(0, len(data) - 1)))
        if op == "flip" and data:
            data[pos] = draw(st.integers(0, 255))
        elif op == "delete":
            del data[pos : pos + draw(st.integers(1, 64))]
        elif op == "insert":
            data[pos:pos] = draw(st.sampled_from(TOKENS) | st.binary(min_size=1, max_size=8))
        elif op == "dup_line":
            start = data.rfind(b"\n", 0, pos) + 1
            end = data.find(b"\n", pos)
            line = bytes(data[start : (end + 1 if end >= 0 else len(data))])
            data[start:start] = line * draw(st.integers(1, 3))
        elif op == "truncate":
            del data[pos:]
    return bytes(data)


def _read_one(path: Path) -> int:
    """Read ``path`` through read_capture under tracemalloc; return the peak traced bytes. Raises only what
    read_capture raises (the caller checks the type)."""
    tracemalloc.start()
    try:
        try:
            read_capture(path, CONFIG)
        except WbdataError:
            pass
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def _fuzz(name: str, examples: int, tmp_path_factory: pytest.TempPathFactory) -> None:
    seed = SEEDS[name]()
    directory = tmp_path_factory.mktemp("fuzz")

    @settings(
        max_examples=examples,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(mutations(seed))
    def check(data: bytes) -> None:
        path = directory / name
        path.write_bytes(data)
        try:
            peak = _read_one(path)
        except Exception as exc:  # noqa: BLE001 - the assertion is exactly that nothing else escapes
            pytest.fail(f"{name}: {type(exc).__name__} escaped read_capture: {exc}")
        assert peak < MEMORY_CEILING_BYTES, f"{name}: peak {peak / 2**20:.1f} MiB for a {len(data)}-byte input"

    check()


def test_seeds_are_real_inputs_that_read(tmp_path):
    """The seeds themselves read (so mutations start from inputs that reach deep into each reader)."""
    for name in ("pico.txt", "clip.bvh", "bm.npz", "robot.csv"):
        path = tmp_path / name
        path.write_bytes(SEEDS[name]())
        assert read_capture(path, CONFIG).segments, name
    path = tmp_path / "amass.npz"
    path.write_bytes(SEEDS["amass.npz"]())
    with pytest.raises(WbdataError):  # no SMPL-H model files here: a typed error after the arrays were parsed
        read_capture(path, CONFIG.with_overrides(smpl_model_dir=str(tmp_path)))


@pytest.mark.parametrize("name", list(SEEDS))
def test_mutated_inputs_raise_only_typed_errors_within_the_memory_ceiling(name, tmp_path_factory):
    _fuzz(name, DEFAULT_EXAMPLES, tmp_path_factory)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SEEDS))
def test_mutated_inputs_long_run(name, tmp_path_factory):
    _fuzz(name, SLOW_EXAMPLES, tmp_path_factory)
