"""The offscreen OpenGL platform the renderer draws with: EGL (a GPU's driver, or Mesa's llvmpipe in software) or
OSMesa (software), chosen once per process.

MuJoCo and PyOpenGL read their platform from the environment when first imported (``MUJOCO_GL``,
``PYOPENGL_PLATFORM``), and cannot switch afterwards. So:

- :func:`configure` picks the platform (``$MUJOCO_GL`` when the user set it, else EGL when a libEGL is installed,
  else OSMesa) and exports both variables, before anything imports mujoco's GL modules; call it first thing in a
  process that renders (the CLI command does). It is idempotent and returns the choice.
- :func:`gl_context` creates the context with that platform's class (``mujoco.egl`` / ``mujoco.osmesa``) directly,
  not through ``mujoco.gl_context``, so rendering works even when mujoco itself was imported before
  :func:`configure` ran (its module-level choice is then ignored).
- :func:`describe` says what will run without creating a context (``--help``); :class:`GLInfo` (from the live
  context) says what ran: the platform and the GL renderer string (``llvmpipe ...`` = software, ``NVIDIA ...`` =
  GPU).
"""

from __future__ import annotations

import ctypes.util
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wbdata.render.errors import RenderBackendError

#: Platforms the renderer supports (Linux offscreen), and how output names them.
PLATFORMS = ("egl", "osmesa")
PLATFORM_NAMES = {"egl": "EGL", "osmesa": "OSMesa"}
#: glvnd's EGL vendor files: which EGL drivers are installed (NVIDIA's means a GPU-backed EGL).
EGL_VENDOR_DIRS = (Path("/usr/share/glvnd/egl_vendor.d"), Path("/etc/glvnd/egl_vendor.d"))
#: What to install when no platform is available (Debian/Ubuntu package names).
INSTALL_HINT = "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri (EGL-Mesa) or libosmesa6 (OSMesa)"


@dataclass(frozen=True)
class GLInfo:
    """The GL implementation of a live context.

    Attributes:
        platform: ``egl`` or ``osmesa``.
        renderer: ``GL_RENDERER`` (e.g. ``llvmpipe (LLVM 15.0.6, 256 bits)``, ``NVIDIA H100 80GB HBM3/PCIe/SSE2``).
        version: ``GL_VERSION``.
    """

    platform: str
    renderer: str
    version: str

    @property
    def software(self) -> bool:
        """True for a CPU rasteriser (Mesa llvmpipe / softpipe / OSMesa)."""
        name = self.renderer.lower()
        return self.platform == "osmesa" or any(s in name for s in ("llvmpipe", "softpipe", "software"))

    def summary(self) -> str:
        kind = "software" if self.software else "GPU"
        return f"{PLATFORM_NAMES[self.platform]} ({kind}: {self.renderer})"


def _egl_vendors() -> list[str]:
    """Names of the installed glvnd EGL vendor files (``10_nvidia.json``, ``50_mesa.json``)."""
    return sorted(p.name for d in EGL_VENDOR_DIRS if d.is_dir() for p in d.glob("*.json"))


def _available(platform: str) -> bool:
    library = {"egl": "EGL", "osmesa": "OSMesa"}[platform]
    return ctypes.util.find_library(library) is not None


def choose_platform() -> str:
    """The platform this process renders with: ``$MUJOCO_GL`` if set, else ``egl`` when libEGL is installed, else
    ``osmesa`` when libOSMesa is.

    Raises:
        RenderBackendError: ``$MUJOCO_GL`` names a platform the renderer cannot use offscreen, or none is installed.
    """
    requested = os.environ.get("MUJOCO_GL", "").strip().lower()
    if requested:
        if requested not in PLATFORMS:
            raise RenderBackendError(
                f"MUJOCO_GL={requested!r}: offscreen rendering needs one of {', '.join(PLATFORMS)} "
                "(unset it to choose automatically)"
            )
        return requested
    for platform in PLATFORMS:
        if _available(platform):
            return platform
    raise RenderBackendError(
        f"no offscreen OpenGL platform (neither libEGL nor libOSMesa is installed): {INSTALL_HINT}"
    )


def configure() -> str:
    """Choose the platform and export ``MUJOCO_GL`` / ``PYOPENGL_PLATFORM`` for it; returns the platform.

    Raises:
        RenderBackendError: as :func:`choose_platform`, or ``$PYOPENGL_PLATFORM`` is set to another platform.
    """
    platform = choose_platform()
    pyopengl = os.environ.get("PYOPENGL_PLATFORM", "").strip().lower()
    if pyopengl and pyopengl != platform:
        raise RenderBackendError(
            f"PYOPENGL_PLATFORM={pyopengl!r} but the renderer uses {platform!r}: unset PYOPENGL_PLATFORM or set "
            f"MUJOCO_GL={pyopengl}"
        )
    os.environ["MUJOCO_GL"] = platform
    os.environ["PYOPENGL_PLATFORM"] = platform
    return platform


def describe() -> str:
    """One line: the platform this process would render with and why, without creating a context."""
    try:
        platform = choose_platform()
    except RenderBackendError as exc:
        return f"none available ({exc})"
    source = "MUJOCO_GL" if os.environ.get("MUJOCO_GL", "").strip() else "auto"
    if platform == "osmesa":
        return f"OSMesa (software; {source})"
    vendors = _egl_vendors()
    if any("nvidia" in v for v in vendors):
        kind = "GPU via the NVIDIA EGL driver"
    elif vendors:
        kind = "EGL-Mesa; software (llvmpipe) unless a Mesa GPU driver is present"
    else:
        kind = "no glvnd EGL vendor file found"
    return f"EGL ({kind}; {source})"


def gl_context(width: int, height: int) -> tuple[Any, GLInfo]:
    """A current offscreen GL context of at least ``width`` x ``height`` pixels, and what it runs on.

    Raises:
        RenderBackendError: the platform's libraries are missing or no context can be created.
    """
    platform = configure()
    try:
        if platform == "egl":
            from mujoco.egl import GLContext
        else:
            from mujoco.osmesa import GLContext
        context = GLContext(width, height)
        context.make_current()
        from OpenGL import GL

        info = GLInfo(
            platform,
            GL.glGetString(GL.GL_RENDERER).decode(errors="replace"),
            GL.glGetString(GL.GL_VERSION).decode(errors="replace"),
        )
    except RenderBackendError:
        raise
    except Exception as exc:  # ImportError, OSError (missing library), EGL/OSMesa errors: all mean "cannot render"
        raise RenderBackendError(f"cannot create an offscreen {platform} GL context: {exc} ({INSTALL_HINT})") from exc
    return context, info
