"""The hardened unpickler in process: exact allow-list of globals, validated reconstruction, plain data only."""

from __future__ import annotations

import functools
import io
import os
import pickle
from pathlib import Path

import numpy as np
import pytest

from tests.capture.pickle_payloads import crafted_dtype_pickle
from wbdata.capture.safe_unpickler import ForbiddenPickleGlobal, InvalidPickleObject, SafeUnpickler, safe_loads
from wbdata.capture.trusted_unpickle import unpickle_limits

LIMITS = unpickle_limits()
loads = functools.partial(safe_loads, limits=LIMITS)


def test_every_allowed_dtype_with_its_own_state_loads_and_a_tweaked_state_is_refused():
    for spec in ("b1", "i1", "i2", "i4", "i8", "u1", "u2", "u4", "u8", "f4", "f8", "<U7", ">f8", ">i2"):
        array = np.arange(6).astype(spec).reshape(2, 3)
        np.testing.assert_array_equal(loads(pickle.dumps(array, protocol=4)), array)
    good = pickle.dumps(np.array(["abc"]), protocol=4)  # '<U3' state: elsize 12, alignment 4
    bad = good.replace(b"K\x0cK\x04", b"K\x10K\x04")  # elsize 16: a crafted state
    assert bad != good
    with pytest.raises(InvalidPickleObject, match="crafted state"):
        loads(bad)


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
        loads(pickle.dumps({"x": value}, protocol=4))


@pytest.mark.parametrize("value", [{1, 2}, frozenset({1}), 1j, bytearray(b"ab"), os.system, Path("x")])
def test_globals_outside_the_allow_list_are_refused(value):
    with pytest.raises(ForbiddenPickleGlobal):
        loads(pickle.dumps(value, protocol=2))


def test_buffer_length_shape_and_structure_are_checked():
    good = pickle.dumps(np.arange(4.0), protocol=2)
    short = good.replace(b"(K\x01K\x04\x85", b"(K\x01K\x05\x85")  # state (1, (5,), ...) for 32 bytes of data
    assert short != good
    with pytest.raises(InvalidPickleObject, match=r"needs 40 bytes, the pickle has 32"):
        loads(short)
    loop = []
    loop.append(loop)
    with pytest.raises(InvalidPickleObject, match="self-referential"):
        loads(pickle.dumps(loop))
    shared = [1.0]
    dag = [shared] * 2
    for _ in range(40):  # 2^40 paths, 40 levels: resolved once per object, refused by depth
        dag = [dag, dag]
    with pytest.raises(InvalidPickleObject, match="nested deeper"):
        loads(pickle.dumps(dag))
    ok = loads(pickle.dumps([[shared, shared]] * 3))
    assert ok == [[[1.0], [1.0]]] * 3


def test_sparse_matrices_only_for_model_files_and_validated():
    scipy_sparse = pytest.importorskip("scipy.sparse")
    dense = np.array([[0.0, 2.0, 0.0], [1.0, 0.0, 3.0]])
    for make in (scipy_sparse.csc_matrix, scipy_sparse.csr_matrix):
        payload = pickle.dumps({"J_regressor": make(dense)}, protocol=2)
        np.testing.assert_array_equal(loads(payload, sparse=True)["J_regressor"], dense)
        with pytest.raises(ForbiddenPickleGlobal):
            loads(payload)  # a capture pickle may not hold one
    broken = scipy_sparse.csc_matrix(dense)
    broken.indices = broken.indices + 5  # row index out of range
    with pytest.raises(InvalidPickleObject, match="out of range"):
        loads(pickle.dumps(broken, protocol=2), sparse=True)


def test_the_unpickler_refuses_the_crafted_dtype_pickle_in_process():
    with pytest.raises(InvalidPickleObject):
        SafeUnpickler(io.BytesIO(crafted_dtype_pickle()), limits=LIMITS).load()
