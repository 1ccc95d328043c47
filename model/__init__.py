"""The WholeBodyWAM world-action model and its trainer, on pinned published wbdata dataset versions.

- ``model/data/``: a published version (``NAME@X.Y.Z``, hashes verified before training) as samples at a
  conditioning frame: state, instruction, camera frames, future manipulation and UWBC chunks, gate, masks.
- ``model/config.py`` + ``schemas/model/presets.yaml``: presets tiny-cpu, small-gpu, dreamzero-14b.
- The network (``layout``, ``rope``, ``attention`` with CASA, ``dit``, ``streams``, ``wam``), flow matching
  (``flow``), samplers (``sampler``: UniPC-2, Euler), stand-in and real encoders (``encoders``), LoRA (``lora``).
- ``model/trainer/``: AdamW, checkpoints, exact resume, torchrun DDP/FSDP; ``run``, ``predict``, ``evaluate``: what
  ``wbdata train | predict | eval`` run.

It reads published versions through the dataset API only (``model/data/source.py``), never capture or retarget code.
"""
