"""The offscreen GL platform choice: the user's MUJOCO_GL wins, bad or conflicting settings are one clear error."""

from __future__ import annotations

import pytest

from wbdata.render import backend
from wbdata.render.errors import RenderBackendError


def test_mujoco_gl_chooses_the_platform(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    assert backend.choose_platform() == "osmesa"
    assert backend.describe().startswith("OSMesa (software; MUJOCO_GL)")
    monkeypatch.setenv("MUJOCO_GL", " EGL ")
    assert backend.choose_platform() == "egl"


def test_unset_mujoco_gl_picks_an_installed_platform(monkeypatch):
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    assert backend.choose_platform() in backend.PLATFORMS
    assert "auto" in backend.describe()


def test_an_onscreen_or_unknown_platform_is_refused(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "glfw")
    with pytest.raises(RenderBackendError, match="MUJOCO_GL='glfw': offscreen rendering needs one of egl, osmesa"):
        backend.choose_platform()


def test_configure_exports_the_choice_and_refuses_a_conflicting_pyopengl_platform(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "egl")
    monkeypatch.setenv("PYOPENGL_PLATFORM", "osmesa")
    with pytest.raises(RenderBackendError, match="PYOPENGL_PLATFORM='osmesa' but the renderer uses 'egl'"):
        backend.configure()
    monkeypatch.setenv("PYOPENGL_PLATFORM", "egl")
    assert backend.configure() == "egl"


def test_gl_info_says_software_for_llvmpipe_and_gpu_for_nvidia():
    assert backend.GLInfo("egl", "llvmpipe (LLVM 15.0.6, 256 bits)", "4.5").software
    assert not backend.GLInfo("egl", "NVIDIA H100 80GB HBM3/PCIe/SSE2", "4.6").software
    assert backend.GLInfo("egl", "NVIDIA H100", "4.6").summary() == "EGL (GPU: NVIDIA H100)"
