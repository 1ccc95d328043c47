"""model/flow.py: the shift, the training grid and its time distribution, w(s), noising, target and masked losses."""

from __future__ import annotations

import math

import pytest
import torch

from model.config import load_preset
from model.flow import (
    FlowSchedule,
    add_noise,
    apply_mask,
    grid_time_weights,
    joint_loss,
    lambdas_from_config,
    per_step,
    randn_like,
    sample_block_times,
    shift_sigma,
    stream_loss,
    training_grid,
    velocity_target,
)


def test_shift_is_a_log_snr_offset():
    s = torch.tensor([0.1, 0.3, 0.5, 0.9], dtype=torch.float64)
    shifted = shift_sigma(s, 5.0)
    lam = torch.log((1 - s) / s)
    lam_shifted = torch.log((1 - shifted) / shifted)
    torch.testing.assert_close(lam_shifted, lam - math.log(5.0))
    assert shift_sigma(0.5, 5.0) == pytest.approx(5 / 6)
    assert shift_sigma(0.0, 5.0) == 0.0 and shift_sigma(1.0, 5.0) == 1.0


def test_training_grid_matches_dreamzero_table():
    # DZ: FlowMatchScheduler(shift=5, sigma_min=0, extra_one_step=True).set_timesteps(1000, training=True)
    grid = training_grid(5.0, 1000)
    assert grid.shape == (1000,)
    assert grid[0].item() == 1.0
    assert grid[1].item() == pytest.approx(5 * 0.999 / (1 + 4 * 0.999))
    assert grid[-1].item() == pytest.approx(5 * 0.001 / (1 + 4 * 0.001))
    assert bool((grid[1:] < grid[:-1]).all())


def test_sampled_flow_times_have_median_0_83_with_shift_5():
    schedule = FlowSchedule.create(5.0, 1000, "dz_gaussian")
    times = sample_block_times(schedule, 4000, 4, generator=torch.Generator().manual_seed(0))
    assert times.sigma.shape == times.weight.shape == times.index.shape == (4000, 4)
    median = times.sigma.median().item()
    assert median == pytest.approx(shift_sigma(0.5, 5.0), abs=0.01)  # 0.833
    # Uniform over indices: the fraction below shift(u) is u (CDF of the shifted uniform).
    u = 0.25
    below = (times.sigma < shift_sigma(u, 5.0)).double().mean().item()
    assert below == pytest.approx(u, abs=0.01)
    # Without a shift the times are uniform: median 1/2.
    flat = sample_block_times(FlowSchedule.create(1.0), 4000, 1, generator=torch.Generator().manual_seed(1))
    assert flat.sigma.median().item() == pytest.approx(0.5, abs=0.02)


def test_block_times_are_seeded():
    schedule = FlowSchedule.create()
    a = sample_block_times(schedule, 3, 2, generator=torch.Generator().manual_seed(7))
    b = sample_block_times(schedule, 3, 2, generator=torch.Generator().manual_seed(7))
    assert torch.equal(a.sigma, b.sigma) and torch.equal(a.index, b.index)
    torch.testing.assert_close(a.sigma, schedule.grid[a.index].float())
    torch.testing.assert_close(a.weight, schedule.weights[a.index].float())


def test_time_weight_has_mean_one_and_dreamzero_shape():
    schedule = FlowSchedule.create(5.0, 1000, "dz_gaussian")
    w = schedule.weights
    assert w.mean().item() == pytest.approx(1.0, abs=1e-12)
    # Under the training distribution (uniform indices) E[w] = 1.
    times = sample_block_times(schedule, 20000, 1, generator=torch.Generator().manual_seed(3))
    assert times.weight.double().mean().item() == pytest.approx(1.0, abs=0.02)
    assert w[0].item() == pytest.approx(0.0, abs=1e-12)  # s = 1, the grid's minimum of exp(-2(s-1/2)^2)
    at_half = schedule.weight_at(torch.tensor([0.5])).item()
    assert at_half == pytest.approx(2.08, abs=0.01)
    # Known answer from the formula at one grid point.
    y = torch.exp(-2 * (schedule.grid - 0.5) ** 2)
    k = 600
    assert w[k].item() == pytest.approx(((y[k] - y.min()) / (y - y.min()).mean()).item())
    assert torch.equal(grid_time_weights(schedule.grid, "uniform"), torch.ones(1000, dtype=torch.float64))
    with pytest.raises(ValueError, match="time_weighting"):
        grid_time_weights(schedule.grid, "cosine")


def test_schedule_from_preset_config():
    cfg = load_preset("tiny-cpu")
    schedule = FlowSchedule.from_config(cfg.flow)
    assert schedule.grid.numel() == cfg.flow.num_train_timesteps
    assert schedule.grid[500].item() == pytest.approx(shift_sigma(0.5, cfg.flow.shift))
    assert set(lambdas_from_config(cfg.flow)) == {"video", "manipulation", "uwbc"}


def test_noising_target_and_per_block_times():
    x0 = torch.arange(2 * 6 * 3, dtype=torch.float32).reshape(2, 6, 3)
    eps = torch.ones_like(x0)
    sigma_blocks = torch.tensor([[0.0, 0.5, 1.0], [0.25, 0.75, 0.1]])
    sigma = per_step(sigma_blocks, 2)
    assert sigma.shape == (2, 6)
    assert sigma[0].tolist() == [0.0, 0.0, 0.5, 0.5, 1.0, 1.0]
    xs = add_noise(x0, eps, sigma)
    torch.testing.assert_close(xs[0, 0], x0[0, 0])  # s = 0: data
    torch.testing.assert_close(xs[0, 5], eps[0, 5])  # s = 1: noise
    torch.testing.assert_close(xs[1, 2], 0.25 * x0[1, 2] + 0.75 * eps[1, 2])
    # The target is the path's derivative in s.
    ds = 1e-3
    deriv = (add_noise(x0, eps, sigma + ds) - add_noise(x0, eps, sigma)) / ds
    torch.testing.assert_close(deriv, velocity_target(x0, eps), atol=2e-2, rtol=1e-3)
    with pytest.raises(ValueError, match="do not lead"):
        add_noise(x0, eps, sigma_blocks)


def test_randn_like_is_seeded():
    x = torch.zeros(3, 4)
    a = randn_like(x, torch.Generator().manual_seed(5))
    b = randn_like(x, torch.Generator().manual_seed(5))
    assert torch.equal(a, b) and a.shape == x.shape


def test_masked_loss_divides_by_active_count():
    # B=1, T=3 tokens, D=4 dims; error 1 on every dim of token 0, 2 on token 1, token 2 fully masked.
    pred = torch.tensor([[[1.0, 1.0, 1.0, 1.0], [2.0, 2.0, 2.0, 2.0], [9.0, 9.0, 9.0, 9.0]]])
    target = torch.zeros_like(pred)
    mask = torch.tensor([[[True, True, False, False], [True, False, False, False], [False] * 4]])
    weight = torch.tensor([[1.0, 0.5, 3.0]])
    loss = stream_loss(pred, target, weight, mask)
    # token 0: mean over its 2 active dims = 1; token 1: 4 over 1 dim = 4, times w 0.5 = 2; token 2 not counted.
    assert loss.item() == pytest.approx((1.0 + 2.0) / 2)
    # Unmasked: plain per-token mean over D, then over tokens.
    full = stream_loss(pred, target, weight)
    assert full.item() == pytest.approx((1.0 * 1 + 0.5 * 4 + 3.0 * 81) / 3)
    # A masked value may be anything (even NaN) without changing the loss.
    poisoned = pred.clone()
    poisoned[~mask] = float("nan")
    assert stream_loss(poisoned, target, weight, mask).item() == pytest.approx(loss.item())
    # No active token: 0, not NaN.
    none = stream_loss(pred, target, weight, torch.zeros_like(mask))
    assert none.item() == 0.0


def test_masked_fields_get_exactly_zero_gradient():
    g = torch.Generator().manual_seed(0)
    pred = torch.randn(2, 5, 56, generator=g, requires_grad=True)
    target = torch.randn(2, 5, 56, generator=g)
    mask = torch.rand(2, 5, 56, generator=g) > 0.6
    weight = torch.rand(2, 5, generator=g)
    stream_loss(pred, apply_mask(target, mask), weight, mask).backward()
    assert bool((pred.grad[~mask] == 0).all())
    assert bool((pred.grad[mask] != 0).all())


def test_apply_mask_and_joint_loss():
    x = torch.tensor([[1.0, -2.0], [3.0, 4.0]])
    mask = torch.tensor([[True, False], [False, True]])
    assert apply_mask(x, mask).tolist() == [[1.0, 0.0], [0.0, 4.0]]
    assert apply_mask(x, None) is x
    total = joint_loss(
        {"manipulation": torch.tensor(2.0), "uwbc": torch.tensor(3.0)}, {"manipulation": 0.5, "uwbc": 2.0, "video": 1}
    )
    assert total.item() == pytest.approx(7.0)
    with pytest.raises(KeyError, match="no lambda"):
        joint_loss({"audio": torch.tensor(1.0)}, {"uwbc": 1.0})
