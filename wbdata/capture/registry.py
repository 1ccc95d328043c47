"""Format auto-detection and dispatch to the readers."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from wbdata.capture.base import CaptureResult, Reader
from wbdata.capture.config import IngestConfig
from wbdata.errors import CaptureError, UnknownFormatError, WbdataError

SNIFF_BYTES = 4096


@lru_cache(maxsize=1)
def readers() -> tuple[Reader, ...]:
    """Every reader, in detection order (most specific first)."""
    from wbdata.capture.amass.reader import AmassReader
    from wbdata.capture.bvh.reader import BvhReader
    from wbdata.capture.pico.reader import PicoReader
    from wbdata.capture.robot_files.beyondmimic import BeyondMimicReader
    from wbdata.capture.robot_files.gmr_pkl import GmrPickleReader
    from wbdata.capture.robot_files.robot_csv import RobotCsvReader
    from wbdata.capture.robot_files.wbdata_npz import WbdataRobotNpzReader

    return (
        WbdataRobotNpzReader(),
        PicoReader(),
        BvhReader(),
        BeyondMimicReader(),
        AmassReader(),
        GmrPickleReader(),
        RobotCsvReader(),
    )


def format_names() -> list[str]:
    return [r.name for r in readers()]


def reader_for(format_name: str) -> Reader:
    for reader in readers():
        if reader.name == format_name:
            return reader
    raise UnknownFormatError("<--format>", f"unknown format '{format_name}' (known: {', '.join(format_names())})")


def detect_format(path: Path) -> Reader:
    """The reader whose sniff accepts the file; raises UnknownFormatError naming the file otherwise."""
    path = Path(path)
    if not path.is_file():
        raise CaptureError(path, "not a file")
    with open(path, "rb") as fh:
        head = fh.read(SNIFF_BYTES)
    if not head:
        raise CaptureError(path, "empty file")
    candidates = [r for r in readers() if r.sniff(path, head)]
    if not candidates:
        raise UnknownFormatError(
            path, f"unknown format: no reader recognises this file (known formats: {', '.join(format_names())})"
        )
    return candidates[0]


def read_capture(path: str | Path, config: IngestConfig | None = None, format_name: str | None = None) -> CaptureResult:
    """Read one capture file with the named reader or the auto-detected one."""
    path = Path(path)
    config = config or IngestConfig.defaults()
    reader = reader_for(format_name) if format_name else detect_format(path)
    if format_name and not path.is_file():
        raise CaptureError(path, "not a file")
    result = _read_typed(reader, path, config)
    if not result.segments:
        raise CaptureError(path, "no usable segment (every segment was shorter than min_segment_s or invalid)")
    return result


def _read_typed(reader: Reader, path: Path, config: IngestConfig) -> CaptureResult:
    """``reader.read`` with every failure typed: our own errors pass through; an OSError with an errno (the disk,
    the machine, permissions) passes through as the environment's fault; anything else a file can provoke in a
    reader or the libraries under it (overflow, recursion, out of memory, a decoder's own exception) becomes one
    CaptureError line naming the file, so no input ever surfaces as a traceback."""
    try:
        return reader.read(path, config)
    except WbdataError:
        raise
    except OSError as exc:
        if exc.errno is not None:
            raise
        raise CaptureError(path, f"cannot be decoded ({_one_line(exc)})") from None
    except MemoryError:
        raise CaptureError(path, "the file declares more data than can be decoded in memory") from None
    except Exception as exc:  # noqa: BLE001 - the promise is: bad input is a one-line error, never a traceback
        raise CaptureError(path, f"cannot be read ({_one_line(exc)}; please report this input)") from None


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text[:300]}"
