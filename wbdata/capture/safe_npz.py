"""Reading npz archives without letting a file run code.

npz members are read with ``allow_pickle=False``. A member of dtype object (which needs unpickling) raises
UntrustedFileError unless the caller passes ``trust_pickle``; even then it is unpickled in a child process by the
hardened unpickler (:mod:`wbdata.capture.trusted_unpickle`) (an exact allow-list; numpy arrays rebuilt only from
validated dtypes, shapes and buffers), so a trusted-but-malicious file can neither run code nor crash the batch.
(Hand-written because numpy offers only all-or-nothing ``allow_pickle``.)
"""

from __future__ import annotations

import zipfile
import zlib
from pathlib import Path
from typing import BinaryIO

import numpy as np

from wbdata.capture.trusted_unpickle import trusted_loads
from wbdata.errors import CaptureError, UntrustedFileError


def untrusted_error(path: Path, what: str, field: str | None = None) -> UntrustedFileError:
    """The refusal of a pickle-based input without ``--trust-pickle`` (``what`` says which part needs unpickling)."""
    return UntrustedFileError(
        path,
        f"{what} needs unpickling, which can run code; pass --trust-pickle if the file is trusted "
        "(even then only numpy arrays and plain containers are unpickled)",
        field=field,
    )


_NPY_READ_ERRORS = (ValueError, OSError, EOFError, zlib.error, zipfile.BadZipFile, SyntaxError, TypeError, KeyError)


def _npy_header_dtype(fp: BinaryIO) -> np.dtype:
    """Read the magic and header of one .npy stream and return its dtype (the stream is left at the data)."""
    version = np.lib.format.read_magic(fp)
    if version == (1, 0):
        _, _, dtype = np.lib.format.read_array_header_1_0(fp)
    elif version == (2, 0):
        _, _, dtype = np.lib.format.read_array_header_2_0(fp)
    else:
        raise ValueError(f"unsupported .npy format version {version}")
    return dtype


def _read_npy_member(path: Path, zf: zipfile.ZipFile, member: str, field: str, trust_pickle: bool) -> np.ndarray:
    """One array of an npz. Object arrays: UntrustedFileError, or with trust the restricted unpickler."""
    try:
        with zf.open(member) as fp:
            dtype = _npy_header_dtype(fp)
            if dtype.hasobject:
                if not trust_pickle:
                    raise untrusted_error(path, "this array has dtype object and", field=field)
                array = trusted_loads(path, fp.read(), field=field)
                if not isinstance(array, np.ndarray):
                    raise CaptureError(path, f"expected an array, found {type(array).__name__}", field=field)
                return array
        with zf.open(member) as fp:
            return np.lib.format.read_array(fp, allow_pickle=False)
    except _NPY_READ_ERRORS as exc:
        raise CaptureError(path, f"cannot read the array ({type(exc).__name__}: {exc})", field=field) from None


def read_npz_arrays(path: Path, keys: tuple[str, ...] | None, trust_pickle: bool) -> dict[str, np.ndarray]:
    """The arrays named ``keys`` (every ``.npy`` member when None) that the npz at ``path`` holds.

    Absent keys are left out. Other members are never read, so an object array the reader does not need is no
    risk. Object arrays among ``keys`` raise UntrustedFileError unless ``trust_pickle``; with it they go through the
    restricted unpickler.
    """
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise CaptureError(path, f"not a readable npz (zip) file: {exc}") from None
    with zf:
        members = set(zf.namelist())
        if keys is None:
            keys = tuple(sorted(m[: -len(".npy")] for m in members if m.endswith(".npy")))
        return {
            key: _read_npy_member(path, zf, f"{key}.npy", key, trust_pickle) for key in keys if f"{key}.npy" in members
        }


def npz_object_members(path: Path) -> set[str]:
    """Keys of the ``.npy`` members of the npz at ``path`` whose dtype holds objects (only headers are read)."""
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise CaptureError(path, f"not a readable npz (zip) file: {exc}") from None
    out = set()
    with zf:
        for member in zf.namelist():
            if not member.endswith(".npy"):
                continue
            try:
                with zf.open(member) as fp:
                    if _npy_header_dtype(fp).hasobject:
                        out.add(member[: -len(".npy")])
            except _NPY_READ_ERRORS as exc:
                raise CaptureError(
                    path, f"cannot read the array header ({type(exc).__name__}: {exc})", field=member[: -len(".npy")]
                ) from None
    return out


def npz_member_names(path: Path, head: bytes) -> set[str]:
    """Member names of a zip/npz (for cheap format sniffing: nothing is loaded); empty when not a readable zip."""
    if not head.startswith(b"PK"):
        return set()
    try:
        with zipfile.ZipFile(path) as zf:
            return set(zf.namelist())
    except (zipfile.BadZipFile, OSError):
        return set()
