"""The token sequence, its RoPE ids, the native blockwise-causal mask and the CASA selector (model/layout.py)."""

from __future__ import annotations

import torch

from model.layout import CTX, M, S, TokenLayout, U, V, VideoGrid

# K = 2 blocks, A = 2 steps per block, 1 latent frame per block, 1 x 2 video tokens per frame:
# [CTX f0 (2) | CTX b1 (2) | CTX b2 (2) | V b1 (2) | V b2 (2) | M b1 (2) | M b2 (2) | U b1 (2) | U b2 (2) | S b1 | S b2]
# Written out by hand from DreamZero's rules (clean context causal by block; noisy V/M/U of block i see the clean
# first frame, clean blocks < i and block i's V, M, U, S; state sees itself).
HAND_MASK = """
11..................
11..................
1111................
1111................
111111..............
111111..............
11....11..11..11..1.
11....11..11..11..1.
1111....11..11..11.1
1111....11..11..11.1
11....11..11..11..1.
11....11..11..11..1.
1111....11..11..11.1
1111....11..11..11.1
11....11..11..11..1.
11....11..11..11..1.
1111....11..11..11.1
1111....11..11..11.1
..................1.
...................1
"""


def _hand_mask() -> torch.Tensor:
    rows = [r for r in HAND_MASK.strip().splitlines()]
    return torch.tensor([[c == "1" for c in r] for r in rows])


def test_sequence_shapes_and_ids_against_a_hand_built_case():
    layout = TokenLayout(num_blocks=2, steps_per_block=2, video=VideoGrid(1, 2), frames_per_block=1)
    assert layout.length == 20
    assert [layout.slice(k) for k in (CTX, V, M, U, S)] == [
        slice(0, 6),
        slice(6, 10),
        slice(10, 14),
        slice(14, 18),
        slice(18, 20),
    ]
    assert layout.kind.tolist() == [0] * 6 + [1] * 4 + [2] * 4 + [3] * 4 + [4] * 2
    assert layout.block.tolist() == [0, 0, 1, 1, 2, 2, 1, 1, 2, 2, 1, 1, 2, 2, 1, 1, 2, 2, 1, 2]
    assert torch.equal(layout.native_mask, _hand_mask())
    # CASA selector: U rows (14..17), M columns of the same block only
    sel = torch.zeros(20, 20, dtype=torch.bool)
    sel[14:16, 10:12] = True
    sel[16:18, 12:14] = True
    assert torch.equal(layout.casa_selector, sel)
    # time slots: clean context and state read tau = 0 (slot 0); prediction block b reads slot b
    assert layout.time_slot.tolist() == [0] * 6 + [1, 1, 2, 2] * 3 + [0, 0]


def test_rope_positions_video_3d_and_u_shares_m_phase():
    layout = TokenLayout(num_blocks=2, steps_per_block=3, video=VideoGrid(2, 2), frames_per_block=1)
    pos, fam = layout.rope_pos, layout.rope_family
    ctx, vid, m, u, s = (layout.slice(k) for k in (CTX, V, M, U, S))
    # clean frames 0, 1, 2; each frame's tokens in row-major (row, col) order
    assert pos[ctx].tolist()[:4] == [[0, 0, 0], [0, 0, 1], [0, 1, 0], [0, 1, 1]]
    assert pos[ctx][:, 0].tolist() == [0] * 4 + [1] * 4 + [2] * 4
    # noisy frames take their clean counterparts' positions
    assert torch.equal(pos[vid], pos[ctx][4:])
    assert pos[m][:, 0].tolist() == [0, 1, 2, 3, 4, 5]
    assert torch.equal(pos[u], pos[m]) and torch.equal(fam[u], fam[m])
    assert pos[s][:, 0].tolist() == [0, 1]
    assert fam[ctx].unique().tolist() == [0] and fam[s].unique().tolist() == [2] and fam[m].unique().tolist() == [1]


def test_sequence_without_video_and_monolithic():
    layout = TokenLayout(num_blocks=3, steps_per_block=2)
    assert (layout.num_ctx, layout.num_video, layout.num_m, layout.num_u, layout.num_s) == (0, 0, 6, 6, 3)
    mask = layout.native_mask
    m, u, s = (layout.slice(k) for k in (M, U, S))
    # no cross-block action attention: M/U of block 1 see only block 1's M, U, S
    assert mask[m.start, m].tolist() == [True, True, False, False, False, False]
    assert mask[u.start, s].tolist() == [True, False, False]
    assert not mask[s, m].any() and not mask[s, u].any()
    mono = TokenLayout(num_blocks=3, steps_per_block=2, has_uwbc=False)
    assert mono.num_u == 0 and mono.length == 9 and not mono.casa_selector.any()


def test_every_row_attends_somewhere_and_its_diagonal():
    layout = TokenLayout(num_blocks=4, steps_per_block=3, video=VideoGrid(2, 3), frames_per_block=2)
    mask = layout.native_mask
    assert mask.diagonal().all()
    assert (layout.other_rows.numel() + layout.num_u) == layout.length
