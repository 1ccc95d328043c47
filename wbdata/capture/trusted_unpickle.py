"""Trusted unpickling (``--trust-pickle`` captures, SMPL ``.pkl`` model files), isolated: the parent side.

:func:`trusted_loads` runs the hardened unpickler (:mod:`wbdata.capture.safe_unpickler`) in a child process
(:mod:`wbdata.capture.unpickle_child`) with a timeout and an address-space rlimit (``schemas/capture/
trusted_unpickle.yaml``), so that whatever still goes wrong (a numpy bug, memory exhaustion, a hang) rejects that one
file: "trusted unpickling of FILE crashed (signal 11)". The child's answer is a pickle our own code wrote from
validated objects, decoded here by the same unpickler again.
"""

from __future__ import annotations

import functools
import json
import os
import pickle
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

from pydantic import PositiveFloat, PositiveInt

from wbdata.capture.safe_unpickler import safe_loads
from wbdata.errors import CaptureError
from wbdata.schema import Contract, load_contract

_SCHEMA = "capture/trusted_unpickle.yaml"


class ChildBounds(Contract):
    """``child:`` of ``schemas/capture/trusted_unpickle.yaml``: wall clock (s) and address space (bytes)."""

    timeout_s: PositiveFloat
    memory_base_bytes: PositiveInt
    memory_per_input_byte: PositiveFloat


class UnpickleLimits(Contract):
    """``limits:`` of ``schemas/capture/trusted_unpickle.yaml``: what one trusted pickle may build."""

    max_ndim: PositiveInt
    max_depth: PositiveInt
    max_int_bits: PositiveInt
    max_unicode_chars: PositiveInt


class UnpickleSettings(Contract):
    """``schemas/capture/trusted_unpickle.yaml``."""

    child: ChildBounds
    limits: UnpickleLimits


@functools.lru_cache(maxsize=1)
def unpickle_settings() -> UnpickleSettings:
    """``schemas/capture/trusted_unpickle.yaml``, validated."""
    return load_contract(UnpickleSettings, _SCHEMA, kind="wbdata.trusted_unpickle")


def unpickle_limits() -> dict[str, int]:
    """The ``limits`` mapping :class:`~wbdata.capture.safe_unpickler.SafeUnpickler` takes."""
    return unpickle_settings().limits.model_dump()


class ForbiddenGlobalError(CaptureError):
    """The trusted pickle referenced a global outside the allow-list (``module``.``name``); it was not imported."""

    def __init__(self, path: Any, module: str, name: str, field: str | None = None):
        self.module = module
        self.name = name
        super().__init__(
            path,
            f"refused to unpickle: the pickle references {module}.{name}, and only numpy arrays "
            "and plain containers are allowed (a pickle can run code; this one is not a plain data "
            "file)",
            field=field,
        )


def child_command() -> list[str]:
    """The command line of the unpickling child (options are appended)."""
    return [sys.executable, "-m", "wbdata.capture.unpickle_child"]


def trusted_loads(
    path: Any,
    payload: bytes,
    *,
    field: str | None = None,
    sparse: bool = False,
    encoding: str = "ASCII",
    command: list[str] | None = None,
) -> Any:
    """Unpickle ``payload`` (the pickle of file ``path``) with :class:`SafeUnpickler` in a child process.

    Args:
        path: the file the pickle comes from (for messages).
        payload: the pickle bytes.
        field: the npz member / field for messages.
        sparse: admit scipy csc/csr matrices (model files), returned dense.
        encoding: str encoding of Python 2 pickles (model files: ``latin1``).
        command: the child's command line (default :func:`child_command`).

    Returns:
        The validated object (plain containers, bounded numbers, numpy arrays of simple dtypes).

    Raises:
        CaptureError: one line naming the file (and field): a refused global (the subclass carries ``module`` and
            ``name``), an invalid object, a crashed / timed-out / out-of-memory child.
    """
    settings = unpickle_settings()
    child = settings.child
    limits = unpickle_limits()
    memory = int(child.memory_base_bytes + child.memory_per_input_byte * len(payload))
    options = json.dumps(
        {
            "sparse": sparse,
            "encoding": encoding,
            "limits": limits,
            "memory_bytes": memory,
            "parent_pid": os.getpid(),
        }
    )
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    package_root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join(p for p in (package_root, env.get("PYTHONPATH")) if p)
    what = f"trusted unpickling of {path}"
    try:
        proc = subprocess.run(
            [*(command or child_command()), options],
            input=payload,
            capture_output=True,
            timeout=child.timeout_s,
            env=env,
            check=False,
        )
    except subprocess.TimeoutExpired:
        raise CaptureError(
            path, f"{what} timed out after {child.timeout_s:g} s; the file is rejected", field=field
        ) from None
    except OSError as exc:
        raise OSError(f"cannot start the unpickling child process: {exc}") from None
    if proc.returncode < 0:
        try:
            name = signal.Signals(-proc.returncode).name
        except ValueError:
            name = "unknown signal"
        raise CaptureError(
            path, f"{what} crashed (signal {-proc.returncode}, {name}); the file is rejected", field=field
        )
    try:
        answer = safe_loads(proc.stdout, limits=limits) if proc.returncode == 0 else None
    except pickle.UnpicklingError:
        answer = None
    kinds = ("ok", "forbidden", "memory", "invalid", "unreadable")
    if not (isinstance(answer, tuple) and answer and answer[0] in kinds):
        last = proc.stderr.decode("utf-8", "replace").strip().splitlines()[-1:] or ["no output"]
        if b"MemoryError" in proc.stderr:
            last = [f"needs more than {memory >> 20} MiB"]
        raise CaptureError(
            path, f"{what} failed (exit status {proc.returncode}: {last[0][:200]}); the file is rejected", field=field
        )
    kind = answer[0]
    if kind == "ok":
        return answer[1]
    if kind == "forbidden":
        raise ForbiddenGlobalError(path, str(answer[1]), str(answer[2]), field=field)
    if kind == "memory":
        raise CaptureError(
            path, f"{what} needs more than {memory >> 20} MiB of memory; the file is rejected", field=field
        )
    if kind == "invalid":
        raise CaptureError(path, f"refused to unpickle: {answer[1]} (not a plain data pickle)", field=field)
    raise CaptureError(path, f"not a readable pickle ({answer[1]})", field=field)
