"""File-system operations that never follow a symbolic link out of their root.

wbdata creates, cleans and renames into directories below a root it owns (a workspace ``WS``, a registry ``ROOT``).
If any directory between the root and the target is a symbolic link (``WS/artifacts/.staging -> /home/me``), a plain
``rmtree`` / ``mkdir`` / ``rename`` would act on the link's target, outside the root. These functions walk from the
root one component at a time with ``O_NOFOLLOW`` directory descriptors and refuse (:class:`UnsafePathError`, one
line naming the link) as soon as a component is a link or not a directory; the deletion itself runs on descriptors
(``shutil.rmtree(dir_fd=...)``, which never follows links inside the tree), so a link *inside* a tree being removed
is unlinked, never followed. The root itself may be a link (the user chose it).
"""

from __future__ import annotations

import errno
import os
import shutil
import stat
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from wbdata.errors import WbdataError

_DIR_FLAGS = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0)


class UnsafePathError(WbdataError):
    """A path below a root that wbdata writes is a symbolic link, not a directory, or outside the root."""


def _parts_below(path: Path, root: Path) -> tuple[str, ...]:
    """The components of ``path`` below ``root`` (both made absolute, not resolved); refuses '..' and outsiders."""
    path, root = Path(os.path.abspath(path)), Path(os.path.abspath(root))
    if path != root and not path.is_relative_to(root):
        raise UnsafePathError(f"{path} is outside {root}; wbdata only writes below it")
    return path.relative_to(root).parts


def _describe(root: Path, parts: tuple[str, ...], st: os.stat_result) -> str:
    where = Path(root, *parts)
    if stat.S_ISLNK(st.st_mode):
        return (
            f"{where} is a symbolic link (to {os.readlink(where)}); wbdata never follows a link out of {root}: "
            "replace it with a real directory"
        )
    return f"{where} is not a directory"


def _open_child(name: str, dir_fd: int, *, create: bool) -> int:
    try:
        return os.open(name, _DIR_FLAGS, dir_fd=dir_fd)
    except FileNotFoundError:
        if not create:
            raise
    try:
        os.mkdir(name, 0o755, dir_fd=dir_fd)
    except FileExistsError:
        pass
    return os.open(name, _DIR_FLAGS, dir_fd=dir_fd)


@contextmanager
def _open_dir(path: Path, root: Path, *, create: bool) -> Iterator[int]:
    """A descriptor of directory ``path`` reached from ``root`` without following links (``create``: mkdir missing
    components). Yields the fd; closes it after."""
    parts = _parts_below(path, root)
    fd = os.open(os.path.abspath(root), os.O_RDONLY | os.O_DIRECTORY | getattr(os, "O_CLOEXEC", 0))
    try:
        for i, name in enumerate(parts):
            try:
                child = _open_child(name, fd, create=create)
            except OSError as exc:
                if exc.errno not in (errno.ELOOP, errno.ENOTDIR):  # ELOOP: a link (O_NOFOLLOW)
                    raise
                raise UnsafePathError(
                    _describe(root, parts[: i + 1], os.stat(name, dir_fd=fd, follow_symlinks=False))
                ) from None
            os.close(fd)
            fd = child
        yield fd
    finally:
        os.close(fd)


def ensure_dir(path: str | Path, root: str | Path) -> Path:
    """``mkdir -p path`` below ``root``, refusing (UnsafePathError) a component that is a link or not a directory.

    Returns ``path`` (absolute). Use before creating anything in, or renaming anything into, ``path``.
    """
    Path(root).mkdir(parents=True, exist_ok=True)
    with _open_dir(Path(path), Path(root), create=True):
        pass
    return Path(os.path.abspath(path))


def check_dir(path: str | Path, root: str | Path) -> bool:
    """True when ``path`` is a real directory reached from ``root`` without links; False when it does not exist;
    UnsafePathError when a component is a link or not a directory."""
    try:
        with _open_dir(Path(path), Path(root), create=False):
            return True
    except FileNotFoundError:
        return False


def _remove_entry(name: str, dir_fd: int) -> None:
    st = os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
    if stat.S_ISDIR(st.st_mode):
        _make_tree_writable(name, dir_fd)
        shutil.rmtree(name, dir_fd=dir_fd)
    else:
        os.unlink(name, dir_fd=dir_fd)  # a link is removed itself, never its target


def _make_tree_writable(name: str, dir_fd: int) -> None:
    """Give the owner write access to every directory of the tree ``name`` (links never followed) so it can be
    removed; files need no permission change to be unlinked."""
    try:
        fd = os.open(name, _DIR_FLAGS, dir_fd=dir_fd)
    except OSError:
        return
    try:
        st = os.fstat(fd)
        if not st.st_mode & stat.S_IWUSR:
            os.chmod(fd, st.st_mode | stat.S_IRWXU)
        for entry in os.scandir(fd):
            if entry.is_dir(follow_symlinks=False):
                _make_tree_writable(entry.name, fd)
    finally:
        os.close(fd)


def safe_rmtree(path: str | Path, root: str | Path, *, missing_ok: bool = True) -> bool:
    """Remove ``path`` (a directory tree or a file) below ``root`` without following any link.

    Refuses (UnsafePathError) when a directory between ``root`` and ``path`` is a link or not a directory, or when
    ``path`` is ``root`` itself. A link at ``path`` is removed itself. Returns False when ``path`` did not exist.
    """
    parts = _parts_below(Path(path), Path(root))
    if not parts:
        raise UnsafePathError(f"refusing to remove the root {root} itself")
    parent = Path(os.path.abspath(root), *parts[:-1])
    try:
        with _open_dir(parent, Path(root), create=False) as fd:
            _remove_entry(parts[-1], fd)
    except FileNotFoundError:
        if not missing_ok:
            raise
        return False
    return True


def clean_dir(path: str | Path, root: str | Path) -> int:
    """Empty directory ``path`` below ``root`` (it stays), never following a link; returns the entries removed.

    Refuses (UnsafePathError) when ``path`` or a directory above it (below ``root``) is a link: its target's files
    are left alone. A missing ``path`` is empty (0).
    """
    try:
        with _open_dir(Path(path), Path(root), create=False) as fd:
            names = os.listdir(fd)
            for name in names:
                try:
                    _remove_entry(name, fd)
                except FileNotFoundError:
                    pass
            return len(names)
    except FileNotFoundError:
        return 0


def check_inside(path: str | Path, root: str | Path) -> Path:
    """``path`` resolved (links followed), refused (UnsafePathError) unless it lies inside ``root`` resolved."""
    real = Path(os.path.realpath(path))
    real_root = Path(os.path.realpath(root))
    if real != real_root and not real.is_relative_to(real_root):
        raise UnsafePathError(f"{path} resolves to {real}, outside {real_root}")
    return real
