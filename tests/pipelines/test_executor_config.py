"""Which executor runs the stages: packaged file < workspace executor.yaml < environment < command options."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from pipelines.executor import LocalExecutor
from pipelines.executor_config import executor_settings, make_executor
from wbdata.errors import SchemaError


def test_packaged_defaults_run_locally_with_resources_per_stage():
    settings = executor_settings(environ={})
    assert settings.executor == "local" and settings.ray_address is None
    assert settings.resources("retarget").ray_options() == {"num_cpus": 1, "memory": 1024 * 1024 * 1024}
    assert settings.resources("a-stage-not-listed") == settings.default_stage
    assert isinstance(make_executor(settings, jobs=2), LocalExecutor)


def test_workspace_file_then_environment_then_arguments(tmp_path):
    (tmp_path / "executor.yaml").write_text(
        "executor: ray\nray_address: head:6379\nstages:\n  retarget: {num_cpus: 2, memory_mb: 4096}\n"
    )
    from_ws = executor_settings(tmp_path, environ={})
    assert (from_ws.executor, from_ws.ray_address) == ("ray", "head:6379")
    assert from_ws.resources("retarget").num_cpus == 2
    assert from_ws.resources("ingest").memory_mb == 1024, "other stages keep the packaged entry"
    env = {"WBDATA_EXECUTOR": "local", "WBDATA_RAY_ADDRESS": "other:1"}
    assert executor_settings(tmp_path, environ=env).executor == "local"
    chosen = executor_settings(tmp_path, executor="ray", ray_address="cli:2", environ=env)
    assert (chosen.executor, chosen.ray_address) == ("ray", "cli:2")


def test_bad_settings_name_the_file_or_variable_and_key(tmp_path):
    (tmp_path / "executor.yaml").write_text("stages:\n  label: {num_cpus: 0, memory_mb: null}\n")
    with pytest.raises(SchemaError) as err:
        executor_settings(tmp_path, environ={})
    assert "executor.yaml" in str(err.value) and "stages.label.num_cpus" in str(err.value)
    with pytest.raises(SchemaError) as err:
        executor_settings(environ={"WBDATA_EXECUTOR": "dask"})
    assert "WBDATA_EXECUTOR" in str(err.value) and "dask" in str(err.value)


@pytest.mark.parametrize("command", [["ingest", "x.txt"], ["retarget"], ["label-uwbc"], ["export-native"]])
def test_batch_commands_have_the_executor_option(command):
    from wbdata.cli import cli

    out = CliRunner().invoke(cli, [*command, "--help"]).output
    assert "--executor [local|ray]" in out and "--ray-address HOST:PORT" in out and "WBDATA_EXECUTOR" in out
