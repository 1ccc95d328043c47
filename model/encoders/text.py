"""Text encoders: the :class:`TextEncoder` interface and its CPU stand-in :class:`HashTextEncoder`.

``encoder(texts) -> (features (B, L, dim) float32, mask (B, L) bool)``; positions past a text's tokens are zero
with mask False (as Wan pads umT5 features to ``text_len``). :class:`HashTextEncoder` (tests, tiny-cpu) gives hashed
word embeddings, deterministic across processes. The real umT5 loads from a user path in model/encoders/pretrained.py.
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import torch
from torch import Tensor


@runtime_checkable
class TextEncoder(Protocol):
    """Instructions -> padded token features and their mask."""

    dim: int
    max_len: int

    def __call__(self, texts: Sequence[str]) -> tuple[Tensor, Tensor]: ...


_WORD = re.compile(r"[a-z0-9]+")


def _digest_seed(text: str, salt: int) -> int:
    return int.from_bytes(hashlib.blake2b(f"{salt}:{text}".encode(), digest_size=8).digest(), "little") & (2**63 - 1)


class HashTextEncoder:
    """Deterministic text features without weights: every lower-cased word becomes a unit-RMS Gaussian vector seeded
    by a BLAKE2b hash of the word (and ``seed``), so equal words give equal vectors in every process. Texts longer
    than ``max_len`` words are truncated. A stand-in for umT5 in tests and on CPU (no learned semantics)."""

    def __init__(self, dim: int, max_len: int, seed: int = 0):
        if dim < 1 or max_len < 1:
            raise ValueError(f"HashTextEncoder: dim and max_len must be >= 1, found {dim}, {max_len}")
        self.dim, self.max_len, self.seed = dim, max_len, seed
        self._cache: dict[str, Tensor] = {}

    def tokens(self, text: str) -> list[str]:
        return _WORD.findall(text.lower())[: self.max_len]

    def _word(self, word: str) -> Tensor:
        vec = self._cache.get(word)
        if vec is None:
            g = torch.Generator().manual_seed(_digest_seed(word, self.seed))
            vec = torch.randn(self.dim, generator=g)
            vec = vec / vec.pow(2).mean().sqrt()
            if len(self._cache) < 65536:
                self._cache[word] = vec
        return vec

    def __call__(self, texts: Sequence[str]) -> tuple[Tensor, Tensor]:
        if isinstance(texts, str):
            raise TypeError("HashTextEncoder takes a sequence of strings, not one string")
        feats = torch.zeros(len(texts), self.max_len, self.dim)
        mask = torch.zeros(len(texts), self.max_len, dtype=torch.bool)
        for i, text in enumerate(texts):
            for j, word in enumerate(self.tokens(text)):
                feats[i, j] = self._word(word)
                mask[i, j] = True
        return feats, mask

    encode = __call__
