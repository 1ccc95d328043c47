"""The Python 3.12 virtual environment with the real ``lerobot[dataset,training,diffusion]==0.6.1`` that the
conformance tests load our datasets with and ``lerobot-train`` trains stock policies on them (``training``: wandb and
accelerate, which lerobot-train imports; ``diffusion``: diffusers, for the Diffusion Policy). lerobot 0.6.1 needs
Python >= 3.12 and torch < 2.12; this project runs Python 3.11 / torch 2.13.

Location: ``$WBDATA_LEROBOT_VENV``, else ``~/.cache/wbdata/lerobot-venv-<requirement>`` (named after the requirement,
so a changed requirement builds a new venv beside the old; about 5.4 GB: torch 2.11 comes as a CUDA build; it runs
on the CPU). Reused when present and importable; otherwise built in a sibling temporary
directory (``pip install``, about 1.5 to 4 minutes) and renamed into place, so an interrupted install never leaves a
half venv at the final path. Python 3.12 is ``python3.12`` on PATH when it runs, else pyenv's
``$(pyenv root)/versions/3.12*/bin/python``.

``python -m tests.dataset.lerobot_venv`` builds it ahead of the tests (prints the venv path).
"""

from __future__ import annotations

import fcntl
import glob
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

LEROBOT_REQUIREMENT = "lerobot[dataset,training,diffusion]==0.6.1"
LEROBOT_VERSION = "0.6.1"
VENV_ENV = "WBDATA_LEROBOT_VENV"
CHECK = (
    "import lerobot, diffusers, accelerate, wandb, sys; "
    f"sys.exit(0 if lerobot.__version__ == '{LEROBOT_VERSION}' else 1)"
)


def venv_dir() -> Path:
    env = os.environ.get(VENV_ENV)
    name = "lerobot-venv-" + re.sub(r"[^A-Za-z0-9.]+", "-", LEROBOT_REQUIREMENT).strip("-")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "wbdata" / name


def venv_python(venv: Path | None = None) -> Path:
    return (venv or venv_dir()) / "bin" / "python"


def run_probe(venv: Path, script: Path, args: list[str], home: Path) -> subprocess.CompletedProcess[str]:
    """Run ``script args`` with the venv's Python, offline, with Hugging Face / LeRobot caches under ``home`` and
    none of our own PYTHONPATH (the probe sees lerobot only)."""
    env = {
        **os.environ,
        "HF_HUB_OFFLINE": "1",
        "HF_DATASETS_OFFLINE": "1",
        "HF_HOME": str(home / "hf"),
        "HF_LEROBOT_HOME": str(home / "lerobot"),
        "PYTHONPATH": "",
    }
    return subprocess.run(
        [str(venv_python(venv)), str(script), *args], capture_output=True, text=True, env=env, timeout=900
    )


def venv_ready(venv: Path | None = None) -> bool:
    """The venv exists and imports lerobot 0.6.1."""
    python = venv_python(venv)
    if not python.is_file():
        return False
    try:
        return subprocess.run([str(python), "-c", CHECK], capture_output=True, timeout=300).returncode == 0
    except (OSError, subprocess.SubprocessError):
        return False


def _works(python: str) -> bool:
    try:
        out = subprocess.run(
            [python, "-c", "import sys; print(sys.version_info[:2] >= (3, 12))"],
            capture_output=True,
            text=True,
            timeout=60,
        )
    except (OSError, subprocess.SubprocessError):
        return False
    return out.returncode == 0 and out.stdout.strip() == "True"


def find_python312() -> str | None:
    """A working Python >= 3.12 (a pyenv shim on PATH may exist and still fail when 3.12 is not selected)."""
    candidates = [p for p in (shutil.which("python3.12"),) if p]
    roots = []
    try:
        roots.append(subprocess.run(["pyenv", "root"], capture_output=True, text=True, timeout=30).stdout.strip())
    except (OSError, subprocess.SubprocessError):
        pass
    roots.append(str(Path.home() / ".pyenv"))
    for root in roots:
        if root:
            candidates += sorted(glob.glob(os.path.join(root, "versions", "3.12*", "bin", "python")), reverse=True)
    return next((c for c in candidates if _works(c)), None)


def ensure_venv() -> Path:
    """The venv's path, built first when missing or broken.

    Raises:
        RuntimeError: no Python 3.12, or pip failed (with its last output lines).
    """
    venv = venv_dir()
    if venv_ready(venv):
        return venv
    venv.parent.mkdir(parents=True, exist_ok=True)
    with open(venv.parent / f".{venv.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # one installer at a time; the others wait and reuse its venv
        if venv_ready(venv):
            return venv
        python = find_python312()
        if python is None:
            raise RuntimeError("no Python >= 3.12 found (python3.12 on PATH or $(pyenv root)/versions/3.12*)")
        partial = Path(tempfile.mkdtemp(prefix=f".{venv.name}.partial-", dir=venv.parent))
        try:
            for cmd in (
                [python, "-m", "venv", str(partial)],
                [str(partial / "bin" / "python"), "-m", "pip", "install", "--quiet", LEROBOT_REQUIREMENT],
            ):
                proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
                if proc.returncode != 0:
                    raise RuntimeError(f"{' '.join(cmd)} failed:\n{(proc.stdout + proc.stderr)[-3000:]}")
            if not venv_ready(partial):
                raise RuntimeError(f"{partial}: lerobot {LEROBOT_VERSION} does not import after installing")
            if venv.exists():  # a broken venv from before
                shutil.rmtree(venv)
            os.rename(partial, venv)  # scripts' shebangs keep the partial path: always run bin/python -m ...
        finally:
            if partial.exists():
                shutil.rmtree(partial, ignore_errors=True)
    return venv


if __name__ == "__main__":
    try:
        print(ensure_venv())
    except RuntimeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(1)
