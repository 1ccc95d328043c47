"""A stock LeRobot policy trains on a published version unchanged: the bundled sample capture, retargeted, labelled
and published with rendered robot views (``--render-cameras head,left_wrist,right_wrist``), trained by lerobot
0.6.1's own ``lerobot-train`` (in the conformance venv, tests/dataset/lerobot_venv.py) with ACT and with Diffusion
Policy for a few CPU steps. The command is the one the version's data card shows (its "How to train" section), with
the registry path filled in and only size/run-length flags added (tiny models, no pretrained backbone weights, no
downloads, no wandb, no Hub push). Asserts: a finite loss at every step that falls over the run, and a checkpoint
that ``from_pretrained`` loads back and that predicts a finite action of the version's ``action`` width.

Slow (rendering the sample's views and training two policies on 2 cores take minutes): ``.ci/run`` runs it in its
own step. Runs when ``$WBDATA_LEROBOT_CONFORMANCE=1`` (installing the venv if needed) or the venv exists.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
from pathlib import Path

import pytest

from tests.dataset.lerobot_venv import ensure_venv, venv_python, venv_ready
from wbdata.dataset.cards import REGISTRY_ROOT

CONFORMANCE_ENV = "WBDATA_LEROBOT_CONFORMANCE"
PROBE = Path(__file__).with_name("lerobot_train_probe.py")
CAMERAS = ("head", "left_wrist", "right_wrist")
RENDER_SIZE = (64, 48)  # (width, height) px: small, so rendering and the CNN stay cheap on a CPU
NAME, VERSION = "sample_train", "1.0.0"
STEPS = 12

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not (os.environ.get(CONFORMANCE_ENV) == "1" or venv_python().is_file()),
        reason=f"set {CONFORMANCE_ENV}=1 to install lerobot 0.6.1 into a Python 3.12 venv and run lerobot-train",
    ),
]

#: Run-length and size flags added to the card's command: a handful of CPU steps on tiny models, ImageNet backbone
#: weights off (they would download), a constant learning rate high enough to see the loss fall in a few steps.
RUN_FLAGS = {
    "--steps": str(STEPS),
    "--batch_size": "8",
    "--log_freq": "1",
    "--save_freq": str(STEPS),
    "--num_workers": "0",
    "--policy.device": "cpu",
    "--policy.pretrained_backbone_weights": "null",
    "--wandb.enable": "false",
}
POLICY_FLAGS = {
    "act": {
        "--policy.dim_model": "32",
        "--policy.n_heads": "2",
        "--policy.dim_feedforward": "64",
        "--policy.n_encoder_layers": "1",
        "--policy.n_decoder_layers": "1",
        "--policy.n_vae_encoder_layers": "1",
        "--policy.latent_dim": "8",
        "--policy.chunk_size": "10",
        "--policy.n_action_steps": "10",
        "--policy.optimizer_lr": "1e-3",
    },
    "diffusion": {
        "--policy.crop_shape": "null",
        "--policy.use_separate_rgb_encoder_per_camera": "false",
        "--policy.down_dims": "[32,64]",
        "--policy.diffusion_step_embed_dim": "32",
        "--policy.spatial_softmax_num_keypoints": "8",
        "--policy.horizon": "8",
        "--policy.n_action_steps": "4",
        "--policy.n_obs_steps": "2",
        "--policy.num_train_timesteps": "20",
        "--policy.optimizer_lr": "1e-3",
        "--policy.scheduler_name": "constant",
        "--policy.scheduler_warmup_steps": "0",
    },
}
LOSS = re.compile(r"step:(\d+) .*?\bloss:([-+0-9.eE]+|nan|inf)")


def lerobot_env(home: Path) -> dict[str, str]:
    """Offline, caches under ``home``, none of our PYTHONPATH: lerobot sees only the version's files."""
    return {
        **os.environ,
        "HF_HUB_OFFLINE": "1",
        "HF_DATASETS_OFFLINE": "1",
        "HF_HOME": str(home / "hf"),
        "HF_LEROBOT_HOME": str(home / "lerobot"),
        "WANDB_MODE": "disabled",
        "PYTHONPATH": "",
    }


def card_command(card: str) -> list[str]:
    """The lerobot-train command of the card's "How to train" section (its bash block), as argv."""
    section = card.split("## How to train", 1)[1]
    block = re.search(r"```bash\n(.*?)\n```", section, re.S)
    assert block, "the card's How to train section has no bash block"
    argv = block[1].replace("\\\n", " ").split()
    assert argv[0] == "lerobot-train"
    return argv


def with_flags(argv: list[str], flags: dict[str, str]) -> list[str]:
    """``argv`` with each ``--key=value`` of ``flags`` replacing the same key or appended."""
    out = [a for a in argv if a.split("=", 1)[0] not in flags]
    return out + [f"{k}={v}" for k, v in flags.items()]


@pytest.fixture(scope="module")
def venv():
    if os.environ.get(CONFORMANCE_ENV) != "1" and not venv_ready():
        pytest.skip(f"the lerobot venv at {venv_python().parent.parent} is not ready; set {CONFORMANCE_ENV}=1")
    try:
        return ensure_venv()
    except RuntimeError as exc:
        pytest.fail(f"cannot prepare the lerobot venv: {exc}")


@pytest.fixture(scope="module")
def sample_version(tmp_path_factory):
    """The bundled sample capture -> retarget -> UWBC labels -> a version with rendered head and wrist views."""
    from wbdata import api
    from wbdata.sample_data import sample_capture_path

    root = tmp_path_factory.mktemp("train_registry")
    capture = api.read_capture(sample_capture_path())
    labelled = api.label(api.retarget(capture.segments[0]).motion)
    version = api.publish(
        [labelled], name=NAME, version=VERSION, root=root, render_cameras=list(CAMERAS), render_size=RENDER_SIZE
    )
    return root, version


@pytest.mark.parametrize("policy", ["act", "diffusion"])
def test_lerobot_train_runs_the_cards_command(venv, sample_version, policy, tmp_path):
    root, version = sample_version
    features = version.reader().features
    assert {f"observation.images.{c}" for c in CAMERAS} <= set(features)
    argv = card_command((version.path / "README.md").read_text())
    argv = [a.replace(REGISTRY_ROOT, str(root)) for a in argv]
    argv = with_flags(argv, {"--policy.type": policy, **RUN_FLAGS, **POLICY_FLAGS[policy]})
    # the console script's shebang names the venv's build directory (it is renamed into place): run it with the
    # venv's python
    proc = subprocess.run(
        [str(venv_python(venv)), str(venv / "bin" / argv[0]), *argv[1:]],
        capture_output=True,
        text=True,
        env=lerobot_env(tmp_path),
        cwd=tmp_path,
        timeout=1500,
    )
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-6000:]
    losses = {int(s): float(v) for s, v in LOSS.findall(log)}
    assert sorted(losses) == list(range(1, STEPS + 1)), log[-3000:]
    values = [losses[s] for s in sorted(losses)]
    print(f"{policy}: loss per step {values}")  # shown with pytest -s (CI's log of this step)
    assert all(math.isfinite(v) for v in values), values
    third = STEPS // 3
    first, last = sum(values[:third]) / third, sum(values[-third:]) / third
    assert last < first, f"{policy}: the loss did not fall: {values}"

    output_dir = next(a.split("=", 1)[1] for a in argv if a.startswith("--output_dir="))
    checkpoint = tmp_path / output_dir / "checkpoints" / "last" / "pretrained_model"
    assert (checkpoint / "model.safetensors").is_file(), sorted(p.name for p in checkpoint.parent.iterdir())
    repo_id = next(a.split("=", 1)[1] for a in argv if a.startswith("--dataset.repo_id="))
    probe = subprocess.run(
        [str(venv_python(venv)), str(PROBE), str(checkpoint), repo_id, str(version.path), str(tmp_path / "out.json")],
        capture_output=True,
        text=True,
        env=lerobot_env(tmp_path),
        timeout=600,
    )
    assert probe.returncode == 0, probe.stderr[-4000:]
    out = json.loads((tmp_path / "out.json").read_text())
    width = len(features["action"]["names"])
    assert out["type"] == policy
    assert out["output_features"]["action"] == ["FeatureType.ACTION", [width]]
    assert {f"observation.images.{c}" for c in CAMERAS} <= set(out["input_features"])
    assert not any(k.startswith(("label.", "reference.")) for k in out["input_features"])  # labels are no inputs
    assert out["action_shape"] == [1, width] and out["action_finite"]
    assert out["action_names"] == features["action"]["names"]
