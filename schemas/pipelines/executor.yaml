# Where the pipeline stages run (pipelines/executor_config.py validates this file and a workspace's override).
#
# Precedence, highest first: the command's --executor / --ray-address, then $WBDATA_EXECUTOR / $WBDATA_RAY_ADDRESS,
# then the workspace's own `WS/executor.yaml` (same keys, any subset; `stages` entries merge per stage), then this
# file.
#
# Keys
#   executor          local (processes on this machine) | ray (Ray tasks: a local Ray instance, or the cluster at
#                     ray_address; every node must see the workspace path and have wbdata installed)
#   ray_address       host:port of a running cluster's head (`ray start --head`), or null for a local instance
#   in_flight_per_cpu tasks the driver keeps submitted per cluster CPU (back-pressure: memory does not grow with the
#                     number of captures)
#   max_retries       Ray re-runs of a task whose worker process or node died (then the task fails, naming the node)
#   gcs_lost_after_s  s without a connection to the cluster's head (GCS) after which a run stops with a one-line
#                     error, exit 3 (keep it below Ray's own 60 s reconnect timeout, after which Ray ends the driver)
#   default_stage     resources of a stage not listed under `stages`
#   stages            per stage name: num_cpus (CPUs one task reserves) and memory_mb (memory one task reserves in
#                     Ray's scheduler, MiB; null: none). Ray schedules with them; the local executor runs one task
#                     per worker process.
schema: wbdata.executor
version: 1
executor: local
ray_address: null
in_flight_per_cpu: 2
max_retries: 3
gcs_lost_after_s: 15
default_stage: {num_cpus: 1, memory_mb: null}
stages:
  ingest: {num_cpus: 1, memory_mb: 1024}
  retarget: {num_cpus: 1, memory_mb: 1024}
  label: {num_cpus: 1, memory_mb: 1024}
  render: {num_cpus: 1, memory_mb: 1536}  # one GL context (EGL/OSMesa), the compiled model, an encoder per camera
