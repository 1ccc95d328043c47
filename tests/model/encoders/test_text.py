"""model/encoders/text.py: HashTextEncoder (deterministic, padded, the same in another process)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
import torch

from model.encoders.text import HashTextEncoder, TextEncoder


def test_hash_text_encoder_is_deterministic_and_padded():
    enc = HashTextEncoder(dim=32, max_len=8)
    assert isinstance(enc, TextEncoder)
    feats, mask = enc(["Pick up the box", "walk to the table and pick up the box now please ok"])
    assert feats.shape == (2, 8, 32) and mask.shape == (2, 8) and mask.dtype == torch.bool
    assert mask[0].tolist() == [True] * 4 + [False] * 4
    assert bool(mask[1].all())  # truncated to max_len words
    assert bool((feats[0, 4:] == 0).all())
    # The same word gives the same vector wherever it appears (case-insensitive), another word another vector.
    torch.testing.assert_close(feats[0, 0], feats[1, 5])  # "pick"
    torch.testing.assert_close(feats[0, 2], feats[1, 2])  # "the"
    assert not torch.allclose(feats[0, 0], feats[0, 1])
    assert feats[0, 0].pow(2).mean().item() == pytest.approx(1.0, rel=1e-5)
    # A fresh encoder gives identical features; another seed different ones.
    again, _ = HashTextEncoder(dim=32, max_len=8)(["pick up the box"])
    torch.testing.assert_close(again[0], feats[0])
    other, _ = HashTextEncoder(dim=32, max_len=8, seed=1)(["pick up the box"])
    assert not torch.allclose(other[0, :4], feats[0, :4])
    empty, empty_mask = enc([""])
    assert not empty_mask.any() and bool((empty == 0).all())
    with pytest.raises(TypeError):
        enc("one string")


def test_hash_text_encoder_is_the_same_in_another_process():
    code = (
        "from model.encoders.text import HashTextEncoder; f, _ = HashTextEncoder(8, 4)(['grasp cup']);"
        "print(','.join(f'{v:.6f}' for v in f[0, :2].flatten().tolist()))"
    )
    env = {**os.environ, "PYTHONHASHSEED": "123"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True).stdout
    here, _ = HashTextEncoder(8, 4)(["grasp cup"])
    assert out.strip() == ",".join(f"{v:.6f}" for v in here[0, :2].flatten().tolist())
