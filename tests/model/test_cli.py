"""The `wbdata train | predict | eval` contract end to end on the small published version of conftest.py: JSON
records of a run, resume continuing the step count, predictions with masked fields exactly 0 and shapes H x 56,
per-field errors, and the one-line refusals (unpinned name, a file changed after publishing)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from tests.model.conftest import TINY_NAME, copy_registry
from wbdata.cli import cli

PROFILE = "amo"
FAST = ["--sampling-steps", "2"]


def _run(*args: str):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def _json_lines(output: str) -> list[dict]:
    return [json.loads(line) for line in output.splitlines() if line.startswith("{")]


def _error_line(result) -> str:
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ")
    return lines[0]


@pytest.fixture(scope="module")
def run_dir(published, tmp_path_factory) -> Path:
    """A 2-step tiny-cpu run on episodes 0-2 (3 and 4 held out)."""
    out = tmp_path_factory.mktemp("cli_run") / "run"
    result = _run("train", "--dataset", published.ref, "--root", published.root, "--profile", PROFILE,
                  "--steps", 2, "--out", out, "--episodes", "0-2", "--json")  # fmt: skip
    assert result.exit_code == 0, result.output + result.stderr
    records = _json_lines(result.stdout)
    assert [r["step"] for r in records[:-1]] == [1, 2]
    assert all(np.isfinite(r["loss"]) for r in records[:-1])
    final = records[-1]
    assert set(final) >= {"checkpoint", "steps", "loss_first", "loss_last", "dataset_content_hash"}
    assert (
        final["steps"] == 2 and final["loss_first"] == records[0]["loss"] and final["loss_last"] == records[1]["loss"]
    )
    assert Path(final["checkpoint"]).name == "step-00000002"
    return out


def test_train_records_the_content_hash_and_resume_continues(run_dir, published):
    from model.data.source import open_pinned

    metrics = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    assert [r["step"] for r in metrics] == [1, 2]
    content = open_pinned(published.ref, published.root, verify=False).content_hash
    trainer = json.loads((run_dir / "checkpoints" / "step-00000002" / "trainer.json").read_text())
    assert trainer["dataset_content_hash"] == content and trainer["data_record"]["episodes"] == [0, 1, 2]

    resumed = run_dir.parent / "resumed"
    import shutil

    shutil.copytree(run_dir, resumed)
    result = _run("train", "--dataset", published.ref, "--root", published.root, "--profile", PROFILE,
                  "--steps", 3, "--out", resumed, "--episodes", "0-2", "--json")  # fmt: skip
    assert result.exit_code == 0, result.stderr
    records = _json_lines(result.stdout)
    assert [r["step"] for r in records[:-1]] == [3]  # continues at step 3, not 1
    final = records[-1]
    assert final["steps"] == 3 and final["dataset_content_hash"] == content
    assert final["loss_first"] == metrics[0]["loss"]  # the run's whole history
    assert "%" in result.stderr  # the progress bar goes to stderr

    other = _run("train", "--dataset", published.ref, "--root", published.root, "--profile", "sonic",
                 "--steps", 4, "--out", resumed, "--episodes", "0-2")  # fmt: skip
    assert other.exit_code == 1 and "profile" in _error_line(other)


def test_predict_prints_physical_uwbc_with_masked_fields_zero(run_dir, published):
    from model.data.source import open_pinned

    result = _run("predict", "--checkpoint", run_dir, "--dataset", published.ref, "--root", published.root,
                  "--episode", 1, "--frame", 5, "--json", *FAST)  # fmt: skip
    assert result.exit_code == 0, result.stderr
    pred = json.loads(result.stdout)
    uwbc, mask = np.asarray(pred["uwbc"]), np.asarray(pred["mask"], bool)
    source = open_pinned(published.ref, published.root, verify=False)
    assert pred["profile"] == PROFILE
    np.testing.assert_array_equal(mask, source.profile_mask(PROFILE))
    assert uwbc.shape == (8, 56)  # tiny-cpu horizon K * A = 2 * 4
    assert (uwbc[:, ~mask] == 0).all() and np.isfinite(uwbc).all()
    assert np.abs(uwbc[:, mask]).sum() > 0
    manip = np.asarray(pred["manipulation"])
    assert manip.shape == (8, len(pred["manipulation_names"]))
    # The same seed gives the same prediction; the text form prints too.
    again = _run("predict", "--checkpoint", run_dir / "checkpoints" / "step-00000002", "--dataset", published.ref,
                 "--root", published.root, "--episode", 1, "--frame", 5, "--json", *FAST)  # fmt: skip
    assert json.loads(again.stdout)["uwbc"] == pred["uwbc"]
    text = _run("predict", "--checkpoint", run_dir, "--dataset", published.ref, "--root", published.root,
                "--episode", 1, "--frame", 5, *FAST)  # fmt: skip
    assert text.exit_code == 0 and "profile    amo" in text.stdout
    outside = _run("predict", "--checkpoint", run_dir, "--dataset", published.ref, "--root", published.root,
                   "--episode", 3, "--frame", 9, *FAST)  # fmt: skip
    assert outside.exit_code == 1 and "episode 3: frame 9" in _error_line(outside)


def test_eval_prints_per_field_errors_on_held_out_episodes(run_dir, published):
    result = _run("eval", "--checkpoint", run_dir, "--dataset", published.ref, "--root", published.root,
                  "--frame-stride", 10, "--json", *FAST)  # fmt: skip
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["episodes"] == [3, 4] and report["held_out"] is True
    assert report["frames"] == 1 + 4  # frames 0 of episode 3 (9 frames); 0, 10, 20, 30 of episode 4
    fields = report["profiles"][PROFILE]["fields"]
    assert fields and all(f["count"] > 0 and f["rmse"] >= f["mae"] >= 0 for f in fields.values())
    assert {"base_ang_vel.z", "heading.sin"} & set(fields)
    assert fields.get("heading.sin", {"unit": "1"})["unit"] == "1"
    text = _run("eval", "--checkpoint", run_dir, "--dataset", published.ref, "--root", published.root,
                "--episodes", "4", "--frame-stride", 20, *FAST)  # fmt: skip
    assert text.exit_code == 0 and "MAE" in text.stdout and "held out" in text.stdout


def test_unpinned_name_is_one_line_exit_1(published, tmp_path):
    result = _run("train", "--dataset", TINY_NAME, "--root", published.root, "--profile", PROFILE,
                  "--steps", 1, "--out", tmp_path / "run")  # fmt: skip
    assert result.exit_code == 1
    assert "not pinned" in _error_line(result)
    bad = _run("train", "--dataset", published.ref, "--root", published.root, "--profile", PROFILE,
               "--steps", 0, "--out", tmp_path / "run")  # fmt: skip
    assert bad.exit_code == 2 and _error_line(bad)


def test_a_file_changed_after_publishing_refuses_the_run_naming_it(published, tmp_path):
    root = copy_registry(published, tmp_path / "reg")
    version = root / published.path.relative_to(published.root)
    target = sorted((version / "data").rglob("*.parquet"))[0]
    data = bytearray(target.read_bytes())
    data[len(data) // 2] ^= 0xFF  # same size: only the hash notices
    import os

    stat = target.stat()
    target.write_bytes(bytes(data))
    os.utime(target, ns=(stat.st_atime_ns, stat.st_mtime_ns))
    result = _run("train", "--dataset", published.ref, "--root", root, "--profile", PROFILE,
                  "--steps", 1, "--out", tmp_path / "run")  # fmt: skip
    assert result.exit_code == 1
    line = _error_line(result)
    assert target.name in line
    assert not (tmp_path / "run" / "checkpoints").exists()


def test_missing_checkpoint_is_one_line(published, tmp_path):
    result = _run("predict", "--checkpoint", tmp_path, "--dataset", published.ref, "--root", published.root,
                  "--episode", 0, "--frame", 0)  # fmt: skip
    assert result.exit_code == 1 and "holds no checkpoint" in _error_line(result)


def test_api_train_is_the_command_and_imports_the_model_lazily(published, tmp_path):
    import subprocess
    import sys

    from wbdata import api

    result = api.train(published.ref, published.root, profile=PROFILE, steps=1, out=tmp_path / "run")
    assert result.steps == 1 and result.checkpoint.name == "step-00000001"
    assert result.dataset_content_hash and result.loss_first == result.loss_last
    with pytest.raises(Exception, match="not pinned"):
        api.train(TINY_NAME, published.root, profile=PROFILE, steps=1, out=tmp_path / "other")
    code = "import sys, wbdata.api, wbdata.cli; print('torch' in sys.modules, 'model' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]
