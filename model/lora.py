"""LoRA post-training (paper: r = 4, alpha = 4) with peft, as DreamZero does it: adapters on the attention and FFN
projections of the DiT blocks (``q, k, v, o`` of self- and cross-attention, ``ffn.0``, ``ffn.2``: Wan's module
names), the base frozen, the new heads (action/state/UWBC encoders and decoders) trained in full.

The adapters are injected in place (``peft.inject_adapter_in_model``), so the model keeps its class and methods
(``loss``, ``sample``) and its parameter names gain ``.base_layer`` / ``.lora_A.default`` / ``.lora_B.default``.
B starts at zero, so the output is unchanged at injection. :func:`lora_state_dict` holds the adapters only,
:func:`trainable_state_dict` the adapters and the trained heads (what a LoRA checkpoint needs on top of the base
weights); :func:`merge_lora` folds the adapters into the base weights for inference and removes them.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import torch
from torch import Tensor, nn

LORA_TARGETS = ("q", "k", "v", "o", "ffn.0", "ffn.2")
# WholeBodyWAM's heads that do not exist in the pre-trained backbone (DZ trains its action/state heads fully; the
# UWBC encoder/decoder are new in the paper).
NEW_HEADS = ("action_encoder", "action_decoder", "state_encoder", "uwbc_encoder", "uwbc_decoder")
ADAPTER = "default"


def _matches(name: str, targets: Iterable[str]) -> bool:
    return any(name == t or name.endswith("." + t) for t in targets)


def lora_target_names(
    model: nn.Module, targets: Sequence[str] = LORA_TARGETS, under: str | None = "blocks"
) -> list[str]:
    """Full names of the ``nn.Linear`` modules LoRA adapts: names ending in one of ``targets`` (``q`` matches
    ``blocks.0.self_attn.q``), restricted to the subtree ``under`` (None: the whole model)."""
    names = []
    for name, module in model.named_modules():
        if not isinstance(module, nn.Linear) or not _matches(name, targets):
            continue
        if under is not None and not (name == under or name.startswith(under + ".")):
            continue
        names.append(name)
    return names


def _is_trainable_head(name: str, heads: Iterable[str]) -> bool:
    return any(name == h or name.startswith(h + ".") for h in heads)


def apply_lora(
    model: nn.Module,
    *,
    rank: int = 4,
    alpha: float = 4.0,
    dropout: float = 0.0,
    targets: Sequence[str] = LORA_TARGETS,
    under: str | None = "blocks",
    trainable: Sequence[str] = NEW_HEADS,
) -> nn.Module:
    """Inject LoRA adapters (A Kaiming-uniform, B zero) into ``model`` in place and set ``requires_grad``: True
    for the adapters and for parameters under the ``trainable`` prefixes, False for everything else (the base).
    Returns ``model``. Raises ValueError when no module matches."""
    names = lora_target_names(model, targets, under)
    if not names:
        raise ValueError(f"apply_lora: no nn.Linear named {list(targets)} under {under!r}")
    from peft import LoraConfig, inject_adapter_in_model  # imported on use: peft loads transformers (seconds)

    config = LoraConfig(r=rank, lora_alpha=alpha, lora_dropout=dropout, target_modules=names, bias="none")
    inject_adapter_in_model(config, model, adapter_name=ADAPTER)
    for name, param in model.named_parameters():
        param.requires_grad_(is_lora_name(name) or _is_trainable_head(name, trainable))
    return model


def is_lora_name(name: str) -> bool:
    """Whether a parameter name belongs to a LoRA adapter."""
    return ".lora_A." in name or ".lora_B." in name


def lora_state_dict(model: nn.Module) -> dict[str, Tensor]:
    """The adapters' weights only (``...lora_A.default.weight``, ``...lora_B.default.weight``), detached."""
    return {name: p.detach().clone() for name, p in model.named_parameters() if is_lora_name(name)}


def trainable_state_dict(model: nn.Module) -> dict[str, Tensor]:
    """Every parameter with ``requires_grad`` (after :func:`apply_lora`: the adapters and the new heads)."""
    return {name: p.detach().clone() for name, p in model.named_parameters() if p.requires_grad}


def load_partial_state_dict(model: nn.Module, state: Mapping[str, Tensor]) -> None:
    """Copy ``state`` (e.g. a :func:`trainable_state_dict`) into the matching parameters of ``model``; a name the
    model does not have, or a shape mismatch, raises KeyError / ValueError naming it."""
    params = dict(model.named_parameters())
    for name, value in state.items():
        if name not in params:
            raise KeyError(f"state dict entry {name!r} is not a parameter of the model")
        if params[name].shape != value.shape:
            raise ValueError(f"{name}: shape {tuple(value.shape)} != the model's {tuple(params[name].shape)}")
        with torch.no_grad():
            params[name].copy_(value)


def merge_lora(model: nn.Module) -> nn.Module:
    """Fold every adapter into its base weight (W + alpha / r * B A) and put the plain base layer back, in place.
    The merged model computes the same outputs and has the original parameter names. Returns ``model``."""
    from peft.tuners.lora import LoraLayer

    replacements = [(name, module) for name, module in model.named_modules() if isinstance(module, LoraLayer)]
    for name, module in replacements:
        module.merge(safe_merge=True)
        parent_name, _, child = name.rpartition(".")
        parent = model.get_submodule(parent_name) if parent_name else model
        setattr(parent, child, module.get_base_layer())
    return model
