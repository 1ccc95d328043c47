"""model/sampler.py: the schedule, UniPC against diffusers and against the exact flow of a Gaussian, the projection."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from model.flow import apply_mask
from model.sampler import flow_sigmas, model_timesteps, sample, sample_euler, sample_unipc

# WAM_NOTES section 2: the timesteps Wan / DreamZero feed the network for 16 steps at shift 5.
WAN_TIMESTEPS_16 = [999, 986, 972, 955, 937, 916, 892, 865, 833, 795, 749, 694, 624, 535, 416, 249]

MU = torch.tensor([0.5, -1.0, 2.0, 0.0, 1.5], dtype=torch.float64)
SD = torch.tensor([0.3, 1.0, 0.1, 2.0, 0.05], dtype=torch.float64)


def gaussian_velocity(x: torch.Tensor, s: float) -> torch.Tensor:
    """Exact velocity E[eps - x0 | x_s] for x0 ~ N(MU, SD^2) per dim, eps ~ N(0, 1), x_s = (1 - s) x0 + s eps."""
    mu, sd = MU.to(x.dtype), SD.to(x.dtype)
    var = (1 - s) ** 2 * sd**2 + s**2
    d = x - (1 - s) * mu
    return s / var * d - (mu + (1 - s) * sd**2 / var * d)


def gaussian_exact(z: torch.Tensor, s0: float) -> torch.Tensor:
    """The ODE's exact end point from x(s0) = z: the flow keeps the standardised value of x_s."""
    std0 = torch.sqrt((1 - s0) ** 2 * SD**2 + s0**2)
    return MU + SD * (z - (1 - s0) * MU) / std0


def noise(n: int = 256, seed: int = 0) -> torch.Tensor:
    return torch.randn(n, MU.numel(), generator=torch.Generator().manual_seed(seed), dtype=torch.float64)


def test_schedule_timesteps_equal_wan_list():
    sigmas = flow_sigmas(16, 5.0)
    assert sigmas.shape == (17,)
    assert sigmas[-1].item() == 0.0
    assert bool((sigmas[1:] < sigmas[:-1]).all())
    assert model_timesteps(sigmas).tolist() == WAN_TIMESTEPS_16


def _diffusers_scheduler():
    from diffusers import UniPCMultistepScheduler

    return UniPCMultistepScheduler(
        use_flow_sigmas=True, flow_shift=5.0, prediction_type="flow_prediction", solver_order=2
    )


def test_diffusers_default_schedule_is_not_wans():
    # Why the sampler is our own: diffusers' flow sigmas start from linspace(1, 1/1000), not Wan's linspace(0.999, 0).
    scheduler = _diffusers_scheduler()
    scheduler.set_timesteps(16)
    assert scheduler.timesteps.tolist() != WAN_TIMESTEPS_16
    assert scheduler.timesteps.tolist()[-3:] == [537, 418, 252]


@pytest.mark.parametrize("steps", [4, 16])
def test_unipc_equals_diffusers_step_by_step(steps):
    """Given Wan's sigmas, diffusers' UniPCMultistepScheduler (bh2, order 2, lower_order_final) and ours agree at
    every step (float32 both)."""
    sigmas = flow_sigmas(steps, 5.0)
    z = noise().float()
    ours: list[torch.Tensor] = []
    result = sample_unipc(gaussian_velocity, z, sigmas, project=lambda x: ours.append(x) or x)

    scheduler = _diffusers_scheduler()
    sigma_max = float(torch.tensor(0.999, dtype=torch.float32))
    scheduler.set_timesteps(sigmas=np.linspace(sigma_max, 0.0, steps + 1)[:-1])
    assert scheduler.timesteps.tolist() == model_timesteps(sigmas).tolist()
    torch.testing.assert_close(scheduler.sigmas.double(), sigmas, atol=1e-7, rtol=0)
    x = z.clone()
    theirs = [x]
    for t, s in zip(scheduler.timesteps, scheduler.sigmas[:-1]):
        x = scheduler.step(gaussian_velocity(x, float(s)), t, x).prev_sample
        theirs.append(x)
    assert len(ours) == len(theirs) == steps + 1  # the initial noise and the state after every step
    for i, (a, b) in enumerate(zip(ours, theirs)):
        torch.testing.assert_close(a, b, atol=2e-5, rtol=1e-5, msg=f"step {i}")
    torch.testing.assert_close(result, theirs[-1], atol=2e-5, rtol=1e-5)


@pytest.mark.parametrize("steps", [4, 8, 16])
def test_unipc_beats_euler_on_an_analytic_gaussian_flow(steps):
    sigmas = flow_sigmas(steps, 5.0)
    z = noise(512, seed=1)
    exact = gaussian_exact(z, float(sigmas[0]))
    err_unipc = (sample_unipc(gaussian_velocity, z, sigmas) - exact).abs().mean().item()
    err_euler = (sample_euler(gaussian_velocity, z, sigmas) - exact).abs().mean().item()
    print(f"steps {steps}: mean |error| UniPC {err_unipc:.4f}  Euler {err_euler:.4f}")
    assert err_unipc < err_euler
    if steps == 16:
        assert err_unipc < 0.6 * err_euler


def test_solvers_converge_to_the_exact_end_point():
    """Both errors shrink with the step count; UniPC's faster (it is higher order): from 128 to 400 steps
    (measured: UniPC 0.0029 -> 0.0002, Euler 0.0139 -> 0.0045)."""
    z = noise(256, seed=2)
    errors = {}
    for steps in (32, 128, 400):
        sigmas = flow_sigmas(steps, 5.0)
        exact = gaussian_exact(z, float(sigmas[0]))
        errors[steps] = (
            (sample_unipc(gaussian_velocity, z, sigmas) - exact).abs().mean().item(),
            (sample_euler(gaussian_velocity, z, sigmas) - exact).abs().mean().item(),
        )
    for solver in (0, 1):
        assert errors[32][solver] > errors[128][solver] > errors[400][solver]
    assert errors[400][0] < 1e-3
    assert errors[128][0] / errors[400][0] > 2 * errors[128][1] / errors[400][1]


def test_projection_is_applied_to_the_noise_and_after_every_step():
    mask = torch.zeros(8, 5, dtype=torch.bool)
    mask[:, :2] = True
    seen_inputs: list[torch.Tensor] = []
    calls = 0

    def velocity(x, s):
        seen_inputs.append(x.clone())
        return gaussian_velocity(x, s) + 1.0  # nonzero velocity on the masked dims too

    def project(x):
        nonlocal calls
        calls += 1
        return apply_mask(x, mask)

    for name in ("unipc", "euler"):
        seen_inputs.clear()
        calls = 0
        out = sample(velocity, noise(8), sampler=name, steps=6, shift=5.0, project=project)
        assert calls == 7, name
        assert len(seen_inputs) == 6
        for x in seen_inputs + [out]:
            assert bool((x[~mask] == 0).all()), name
        assert bool((out[mask] != 0).all())


def test_dict_state_equals_the_concatenated_tensor():
    z = noise(16, seed=3)

    def velocity_dict(x, s):
        v = gaussian_velocity(torch.cat([x["m"], x["u"]], dim=1), s)
        return {"m": v[:, :2], "u": v[:, 2:]}

    out = sample(velocity_dict, {"m": z[:, :2], "u": z[:, 2:]}, steps=16)
    ref = sample(gaussian_velocity, z, steps=16)
    torch.testing.assert_close(torch.cat([out["m"], out["u"]], dim=1), ref)


def test_bad_arguments():
    with pytest.raises(ValueError, match="steps"):
        flow_sigmas(0)
    with pytest.raises(ValueError, match="unknown name"):
        sample(gaussian_velocity, noise(2), sampler="ddim")
    with pytest.raises(ValueError, match="end with 0"):
        sample_unipc(gaussian_velocity, noise(2), torch.tensor([1.0, 0.5], dtype=torch.float64))
