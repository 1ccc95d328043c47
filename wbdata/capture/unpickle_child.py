"""The unpickling child process (``python -m wbdata.capture.unpickle_child OPTIONS``): limits itself, unpickles
stdin with :class:`~wbdata.capture.safe_unpickler.SafeUnpickler`, writes its answer as a pickle of validated objects.

Separate from the parent side (:mod:`wbdata.capture.trusted_unpickle`) so that its start imports only the standard
library, numpy and the unpickler: whatever goes wrong here (a numpy bug, memory exhaustion, a hang) ends this
process, never the batch.
"""

from __future__ import annotations

import json
import pickle
import sys

from wbdata.capture.safe_unpickler import ForbiddenPickleGlobal, InvalidPickleObject, safe_loads


def _limit_self(memory_bytes: int, parent_pid: int) -> None:
    """First thing the child does: address-space and core-dump limits, and die with the parent (Linux).

    Done by the child itself rather than a ``preexec_fn``, which is unsafe when the parent runs threads (an
    ingest worker has a watchdog thread).
    """
    import os
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        try:
            ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the parent is already gone
        os._exit(1)


def _child_main(argv: list[str]) -> int:
    """Child entry: argv[0] = JSON options; stdin = the pickle; stdout = a pickle of ("ok", obj) or ("error", ...)."""
    options = json.loads(argv[0])
    _limit_self(int(options["memory_bytes"]), int(options["parent_pid"]))
    payload = sys.stdin.buffer.read()
    try:
        result: tuple = (
            "ok",
            safe_loads(payload, sparse=options["sparse"], encoding=options["encoding"], limits=options["limits"]),
        )
    except ForbiddenPickleGlobal as exc:
        result = ("forbidden", exc.module, exc.name)
    except MemoryError:
        result = ("memory", "")
    except InvalidPickleObject as exc:
        result = ("invalid", str(exc)[:300])
    except Exception as exc:  # noqa: BLE001 - a corrupt pickle fails in many ways (EOF, bad opcode, bad args)
        result = ("unreadable", f"{type(exc).__name__}: {str(exc)[:300]}")
    try:
        out = pickle.dumps(result, protocol=5)
    except MemoryError:
        out = pickle.dumps(("memory", ""), protocol=5)
    sys.stdout.buffer.write(out)
    sys.stdout.buffer.flush()
    return 0


if __name__ == "__main__":
    sys.exit(_child_main(sys.argv[1:]))
