"""The hardened unpickler: plain containers, bounded numbers and numpy arrays rebuilt from validated state only.

A pickle is a program and numpy's own reconstruction trusts its state, so the few globals a GMR / model pickle
references (``numpy.dtype``, ``_reconstruct``, ``scalar``, ``_frombuffer``, ``_codecs.encode``, scipy's csc/csr
matrix) resolve to our own builders: a dtype is re-created from a small allow-list of simple dtypes and its pickled
state must equal that dtype's canonical state exactly (a crafted state such as an object dtype without its reference
flags segfaults numpy); an array is built with ``np.frombuffer`` on a buffer whose length must be
``prod(shape) * itemsize`` (object arrays: a list of exactly ``prod(shape)`` plain items); a sparse matrix is checked
(indptr monotone, indices in range) and turned dense. Every object of the result is validated (:func:`resolve`):
only dict / list / tuple / str / bytes / bounded int / float / bool / None / our arrays.

It runs in the unpickling child (:mod:`wbdata.capture.unpickle_child`), so it imports only the standard library and
numpy. The isolation around it is :mod:`wbdata.capture.trusted_unpickle`.
"""

from __future__ import annotations

import functools
import io
import math
import pickle
from typing import Any, BinaryIO

import numpy as np

#: Canonical names of the dtypes a trusted pickle may build (numpy's own dtype ``__reduce__`` names: 'f8', 'U5',
#: 'O8'...). 'U' (fixed-width unicode) takes any length; everything else is exact.
_SIMPLE_DTYPES = ("b1", "i1", "i2", "i4", "i8", "u1", "u2", "u4", "u8", "f4", "f8", "O8")

_NUMPY_CORE = ("numpy.core.multiarray", "numpy._core.multiarray")
_NUMPY_NUMERIC = ("numpy.core.numeric", "numpy._core.numeric")
_SPARSE_MODULES = ("scipy.sparse.csc", "scipy.sparse._csc", "scipy.sparse.csr", "scipy.sparse._csr")


class ForbiddenPickleGlobal(pickle.UnpicklingError):
    """A pickle referenced a global outside the allow-list (it was not imported)."""

    def __init__(self, module: str, name: str):
        self.module = module
        self.name = name
        super().__init__(f"{module}.{name}")


class InvalidPickleObject(pickle.UnpicklingError):
    """A reconstructed object is not what a data pickle holds (crafted dtype state, buffer length, type...)."""


class _NdarrayMarker:
    """What ``numpy.ndarray`` resolves to: only a token that ``_reconstruct`` checks for."""


_NDARRAY = _NdarrayMarker()


def _canonical_dtype(spec: Any, max_chars: int) -> np.dtype:
    if not isinstance(spec, str):
        raise InvalidPickleObject(f"dtype spec must be a string, found {type(spec).__name__}")
    if spec in _SIMPLE_DTYPES:
        return np.dtype(spec)
    if spec.startswith("U") and spec[1:].isdigit() and 0 < int(spec[1:]) <= max_chars:
        return np.dtype(spec)
    raise InvalidPickleObject(f"dtype '{spec[:20]}' is not allowed (only {', '.join(_SIMPLE_DTYPES)}, U<n>)")


class _DtypeStub:
    """``numpy.dtype(spec, align, copy)`` then BUILD(state): becomes a real dtype only if the state is canonical."""

    __slots__ = ("spec", "dtype", "base")

    def __init__(self, spec: str, base: np.dtype):
        self.spec = spec
        self.base = base
        self.dtype: np.dtype | None = None

    def __setstate__(self, state: Any) -> None:
        if self.dtype is not None:
            raise InvalidPickleObject("dtype state set twice")
        base = self.base
        if not isinstance(state, tuple) or len(state) < 2 or state[1] not in ("<", ">", "|", "="):
            raise InvalidPickleObject(f"dtype '{self.spec}': malformed state")
        order = state[1]
        candidate = base if order in ("|", "=") else base.newbyteorder(order)
        if state != candidate.__reduce__()[2]:
            raise InvalidPickleObject(f"dtype '{self.spec}': crafted state {state!r:.80} (not numpy's own)")
        self.dtype = candidate


def _dtype_of(value: Any) -> np.dtype:
    if isinstance(value, _DtypeStub) and value.dtype is not None:
        return value.dtype
    raise InvalidPickleObject("expected a validated dtype")


def _make_dtype(max_chars: int, spec: Any, align: Any = False, copy: Any = True) -> _DtypeStub:
    if align is not False or copy not in (True, False):
        raise InvalidPickleObject("dtype: unexpected arguments")
    return _DtypeStub(spec, _canonical_dtype(spec, max_chars))


def _check_shape(shape: Any, limits: dict[str, int]) -> tuple[int, ...]:
    if not isinstance(shape, tuple) or len(shape) > limits["max_ndim"]:
        raise InvalidPickleObject(f"array shape must be a tuple of at most {limits['max_ndim']} sizes")
    if not all(type(n) is int and n >= 0 for n in shape):
        raise InvalidPickleObject("array shape must hold non-negative integers")
    return shape


def _array_from(raw: Any, dtype: np.dtype, shape: tuple[int, ...], fortran: bool) -> np.ndarray:
    """A writable array of ``shape`` from a buffer of exactly the right length (object arrays: a list)."""
    count = math.prod(shape)  # Python ints: cannot overflow
    order = "F" if fortran else "C"
    if dtype.hasobject:
        if not isinstance(raw, list) or len(raw) != count:
            raise InvalidPickleObject(f"object array of {count} items needs a list of {count} items")
        out = np.empty(count, dtype=object)
        for i, item in enumerate(raw):
            out[i] = item  # plain items only: checked by resolve()
        return out.reshape(shape, order=order)
    if not isinstance(raw, (bytes, bytearray)):
        raise InvalidPickleObject(f"array data must be bytes, found {type(raw).__name__}")
    if len(raw) != count * dtype.itemsize:
        raise InvalidPickleObject(
            f"array of shape {shape} and dtype {dtype} needs {count * dtype.itemsize} bytes, the pickle has {len(raw)}"
        )
    return np.frombuffer(raw, dtype=dtype).reshape(shape, order=order).copy(order="K")


class _ArrayStub:
    """``_reconstruct(ndarray, (0,), b'b')`` then BUILD((1, shape, dtype, fortran, raw)): a validated array."""

    __slots__ = ("array", "limits")

    def __init__(self, limits: dict[str, int]):
        self.array: np.ndarray | None = None
        self.limits = limits

    def __setstate__(self, state: Any) -> None:
        if self.array is not None:
            raise InvalidPickleObject("array state set twice")
        if not (isinstance(state, tuple) and len(state) == 5 and state[0] == 1 and type(state[3]) is bool):
            raise InvalidPickleObject("array: malformed state")
        _, shape, dtype, fortran, raw = state
        self.array = _array_from(raw, _dtype_of(dtype), _check_shape(shape, self.limits), fortran)


class _SparseStub:
    """scipy csc/csr matrix (NEWOBJ then BUILD(__dict__)) -> a validated dense float64 array."""

    __slots__ = ("fmt", "array", "limits")

    def __init__(self, fmt: str, limits: dict[str, int]):
        self.fmt = fmt
        self.limits = limits
        self.array: np.ndarray | None = None

    def __setstate__(self, state: Any) -> None:
        if self.array is not None or not isinstance(state, dict):
            raise InvalidPickleObject("sparse matrix: malformed state")
        shape = state.get("_shape", state.get("shape"))
        parts = [resolve(state.get(k), self.limits) for k in ("data", "indices", "indptr")]
        if not (isinstance(shape, tuple) and len(shape) == 2 and all(type(n) is int and n >= 0 for n in shape)):
            raise InvalidPickleObject("sparse matrix: bad shape")
        if not all(isinstance(p, np.ndarray) and p.ndim == 1 for p in parts):
            raise InvalidPickleObject("sparse matrix: data, indices, indptr must be 1-D arrays")
        data, indices, indptr = parts
        rows, cols = shape if self.fmt == "csc" else shape[::-1]  # csc: indptr over columns, indices are rows
        if math.prod(shape) > 1 << 28:
            raise InvalidPickleObject(f"sparse matrix of shape {shape} is too large to densify")
        if data.dtype.kind not in "iuf" or indices.dtype.kind not in "iu" or indptr.dtype.kind not in "iu":
            raise InvalidPickleObject("sparse matrix: data must be numeric and indices integers")
        if len(indptr) != cols + 1 or indptr[0] != 0 or np.any(np.diff(indptr.astype(np.int64)) < 0):
            raise InvalidPickleObject("sparse matrix: indptr is not a monotone pointer array")
        if indptr[-1] != len(indices) or len(indices) != len(data):
            raise InvalidPickleObject("sparse matrix: indptr, indices and data lengths disagree")
        if len(indices) and (indices.min() < 0 or indices.max() >= rows):
            raise InvalidPickleObject("sparse matrix: an index is out of range")
        outer = np.repeat(np.arange(cols), np.diff(indptr.astype(np.int64)))
        dense = np.zeros((rows, cols))
        np.add.at(dense, (indices.astype(np.int64), outer), data.astype(np.float64))
        self.array = dense if self.fmt == "csc" else dense.T.copy()


def _make_sparse(fmt: str, limits: dict[str, int]) -> type:
    class Sparse(_SparseStub):
        __slots__ = ()

        def __new__(cls, *args: Any) -> _SparseStub:  # NEWOBJ calls only __new__
            if args:
                raise InvalidPickleObject("sparse matrix: unexpected arguments")
            self = object.__new__(cls)
            _SparseStub.__init__(self, fmt, limits)
            return self

        def __init__(self, *args: Any) -> None:
            pass

    return Sparse


class SafeUnpickler(pickle.Unpickler):
    """Unpickles only plain containers, bounded numbers and validated numpy arrays / scalars; never runs code.

    ``sparse=True`` also admits scipy's csc/csr matrices (SMPL model files), returned as dense float64 arrays.
    ``load()`` returns the validated object (see :func:`resolve`). Raises ForbiddenPickleGlobal for a global
    outside the allow-list and InvalidPickleObject for a reconstructed object that fails validation.
    """

    def __init__(self, fh: BinaryIO, *, limits: dict[str, int], sparse: bool = False, **kwargs: Any):
        super().__init__(fh, **kwargs)
        self._sparse = sparse
        self._limits = limits

    def find_class(self, module: str, name: str) -> Any:
        limits = self._limits
        if (module, name) == ("numpy", "ndarray"):
            return _NDARRAY
        if (module, name) == ("numpy", "dtype"):
            return functools.partial(_make_dtype, limits["max_unicode_chars"])
        if module in _NUMPY_CORE and name == "_reconstruct":

            def reconstruct(cls: Any, shape: Any, code: Any) -> _ArrayStub:
                if cls is not _NDARRAY or shape != (0,) or code not in (b"b", "b"):
                    raise InvalidPickleObject("_reconstruct: only plain ndarray reconstruction is allowed")
                return _ArrayStub(limits)

            return reconstruct
        if module in _NUMPY_CORE and name == "scalar":

            def scalar(dtype: Any, raw: Any = None) -> np.generic:
                dt = _dtype_of(dtype)
                if dt.hasobject:
                    raise InvalidPickleObject("object scalars are not allowed")
                return _array_from(raw, dt, (), False)[()]

            return scalar
        if module in _NUMPY_NUMERIC and name == "_frombuffer":

            def frombuffer(buf: Any, dtype: Any, shape: Any, order: Any) -> np.ndarray:
                dt = _dtype_of(dtype)
                if dt.hasobject or order not in ("C", "F"):
                    raise InvalidPickleObject("_frombuffer: bad dtype or order")
                return _array_from(buf, dt, _check_shape(shape, limits), order == "F")

            return frombuffer
        if (module, name) == ("_codecs", "encode"):

            def encode(text: Any, encoding: Any = "utf-8") -> bytes:
                if not isinstance(text, str) or encoding not in ("latin1", "latin-1"):
                    raise InvalidPickleObject("_codecs.encode: only str -> latin1 bytes is allowed")
                return text.encode("latin1")

            return encode
        if self._sparse and module in _SPARSE_MODULES and name in ("csc_matrix", "csr_matrix"):
            return _make_sparse(name[:3], limits)
        raise ForbiddenPickleGlobal(module, name)

    def load(self) -> Any:
        return resolve(super().load(), self._limits)


def resolve(obj: Any, limits: dict[str, int]) -> Any:
    """``obj`` with every stub replaced by its validated array; InvalidPickleObject on anything else.

    Shared references are resolved once (a pickle's memo can make a small file a large DAG); cycles are refused.
    """
    return _Resolver(limits).visit(obj, 0)


class _Resolver:
    def __init__(self, limits: dict[str, int]):
        self.limits = limits
        self.done: dict[int, Any] = {}
        self.active: set[int] = set()
        self.keep: list[Any] = []  # keeps visited objects alive so that their ids stay unique

    def visit(self, obj: Any, depth: int) -> Any:
        limits = self.limits
        if depth > limits["max_depth"]:
            raise InvalidPickleObject(f"nested deeper than {limits['max_depth']} levels")
        if obj is None or type(obj) in (bool, float, str, bytes):
            return obj
        if type(obj) is int:
            if obj.bit_length() > limits["max_int_bits"]:
                raise InvalidPickleObject(f"an integer of {obj.bit_length()} bits (at most {limits['max_int_bits']})")
            return obj
        if isinstance(obj, np.generic) and not isinstance(obj, np.object_):
            return obj  # only our scalar() builds numpy scalars
        key = id(obj)
        if key in self.done:
            return self.done[key]
        if key in self.active:
            raise InvalidPickleObject("a self-referential structure")
        self.active.add(key)
        self.keep.append(obj)
        out = self._visit_container(obj, depth)
        self.active.discard(key)
        self.done[key] = out
        return out

    def _visit_container(self, obj: Any, depth: int) -> Any:
        if isinstance(obj, (_ArrayStub, _SparseStub)):
            if obj.array is None:
                raise InvalidPickleObject("an array without its data")
            obj = obj.array
        if type(obj) is np.ndarray:
            if obj.dtype.hasobject:
                for index in np.ndindex(obj.shape):
                    obj[index] = self.visit(obj[index], depth + 1)
            return obj
        if type(obj) is dict:
            out = {}
            for k, v in obj.items():
                if type(k) not in (str, int, bytes):
                    raise InvalidPickleObject(f"a dict key of type {type(k).__name__}")
                out[self.visit(k, depth + 1)] = self.visit(v, depth + 1)
            return out
        if type(obj) in (list, tuple):
            items = [self.visit(v, depth + 1) for v in obj]
            return items if type(obj) is list else tuple(items)
        raise InvalidPickleObject(f"an object of type {type(obj).__name__} (a data pickle holds only plain data)")


def safe_loads(payload: bytes, *, limits: dict[str, int], sparse: bool = False, encoding: str = "ASCII") -> Any:
    """In-process :class:`SafeUnpickler` over ``payload`` (``wbdata.capture.trusted_unpickle.trusted_loads`` runs it
    isolated); ``limits``: the ``limits:`` of ``schemas/capture/trusted_unpickle.yaml``."""
    return SafeUnpickler(io.BytesIO(payload), sparse=sparse, encoding=encoding, limits=limits).load()
