"""Which executor runs the stages, and the resources each stage's tasks reserve: ``schemas/pipelines/executor.yaml``.

The values live in the YAML (packaged defaults, overridden by a workspace's ``WS/executor.yaml``, then by
``$WBDATA_EXECUTOR`` / ``$WBDATA_RAY_ADDRESS``, then by the command's options); :func:`executor_settings` resolves
them in that order and :func:`make_executor` builds the executor.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Literal

import pydantic

from wbdata.errors import SchemaError
from wbdata.schema import Contract, load_yaml, parse_contract, schemas_root

EXECUTOR_SCHEMA = "pipelines/executor.yaml"
EXECUTOR_KIND = "wbdata.executor"
#: A workspace's override of the packaged file (same keys, any subset).
WORKSPACE_FILE = "executor.yaml"
ENV_EXECUTOR = "WBDATA_EXECUTOR"
ENV_RAY_ADDRESS = "WBDATA_RAY_ADDRESS"
EXECUTORS = ("local", "ray")


class StageResources(Contract):
    """What one task of a stage reserves on a node: CPUs, and memory in MiB (None: no reservation)."""

    num_cpus: float = pydantic.Field(gt=0)
    memory_mb: int | None = pydantic.Field(gt=0)

    def ray_options(self) -> dict[str, Any]:
        """The ``ray.remote(...).options`` keywords (``memory`` in bytes)."""
        options: dict[str, Any] = {"num_cpus": self.num_cpus}
        if self.memory_mb is not None:
            options["memory"] = self.memory_mb * 1024 * 1024
        return options


class ExecutorSettings(Contract):
    """The resolved executor settings (see the YAML for what each key means)."""

    executor: Literal["local", "ray"]
    ray_address: str | None
    in_flight_per_cpu: int = pydantic.Field(ge=1)
    max_retries: int = pydantic.Field(ge=0)
    gcs_lost_after_s: float = pydantic.Field(gt=0)
    default_stage: StageResources
    stages: dict[str, StageResources]

    def resources(self, stage_name: str) -> StageResources:
        """The resources of ``stage_name`` (``default_stage`` when it has no entry)."""
        return self.stages.get(stage_name, self.default_stage)


def _packaged() -> dict[str, Any]:
    path = schemas_root() / EXECUTOR_SCHEMA
    data = load_yaml(path)
    if data.get("schema") != EXECUTOR_KIND or data.get("version") != 1:
        raise SchemaError(path, "schema", f"expected '{EXECUTOR_KIND}' version 1")
    return {k: v for k, v in data.items() if k not in ("schema", "version")}


def executor_settings(
    ws_root: str | Path | None = None,
    *,
    executor: str | None = None,
    ray_address: str | None = None,
    environ: Any = None,
) -> ExecutorSettings:
    """The settings in force: packaged file < ``ws_root/executor.yaml`` < environment < the arguments (non-None).

    Raises:
        SchemaError: a bad key or value, naming the file (or the environment variable) and the key.
    """
    env = os.environ if environ is None else environ
    values = _packaged()
    source: str | Path = schemas_root() / EXECUTOR_SCHEMA
    override = Path(ws_root) / WORKSPACE_FILE if ws_root is not None else None
    if override is not None and override.is_file():
        own = load_yaml(override)
        own.pop("schema", None)
        own.pop("version", None)
        stages = {**values["stages"], **(own.pop("stages", None) or {})}
        values = {**values, **own, "stages": stages}
        source = override
    settings = parse_contract(ExecutorSettings, values, source)
    chosen = {}
    for key, arg, var in (("executor", executor, ENV_EXECUTOR), ("ray_address", ray_address, ENV_RAY_ADDRESS)):
        if arg is not None:
            chosen[key] = arg
        elif env.get(var):
            chosen[key] = env[var]
            source = f"${var}"
    if chosen.get("executor") not in (None, *EXECUTORS):
        raise SchemaError(source, "executor", f"expected one of {', '.join(EXECUTORS)}, found {chosen['executor']!r}")
    return settings.model_copy(update=chosen)


def make_executor(settings: ExecutorSettings, jobs: int | None = None) -> Any:
    """The executor ``settings`` choose: a LocalExecutor of ``jobs`` processes, or a RayExecutor (on a local Ray
    instance of ``jobs`` CPUs without an address, else joining the cluster at ``ray_address``)."""
    if settings.executor == "ray":
        from pipelines.ray_executor import RayExecutor

        return RayExecutor(settings, num_cpus=jobs)
    from pipelines.executor import LocalExecutor

    return LocalExecutor(jobs)
