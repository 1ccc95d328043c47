"""Samplers for the flow-matching model: the flow-sigma schedule, Euler, and second-order UniPC (bh2, predict-x0,
lower order at the first and last step) exactly as Wan's ``fm_solvers_unipc.py`` / DreamZero run it (paper: 16
steps, shift 5; WAM_NOTES section 2).

The state is one tensor or a mapping of named tensors (e.g. ``{"video": ..., "manipulation": ..., "uwbc": ...}``):
every stream of a block shares the flow time, so the solver's linear combinations act stream by stream.
``velocity(x, sigma)`` is the network: it returns the velocity eps - x0 at flow time ``sigma`` (a Python float in
(0, 1]; the model turns it into its time embedding; Wan/DZ feed it int(1000 sigma)). ``project(x)`` is applied to
the initial noise and to the state after every step (the UWBC mask: masked fields stay exactly 0), and to the
result.

Why our own UniPC rather than diffusers' ``UniPCMultistepScheduler(use_flow_sigmas=True, flow_shift=5,
prediction_type="flow_prediction")``: its default schedule is shift(linspace(1, 1/1000, N + 1)[:-1]), not Wan's
shift(linspace(0.999, 0, N + 1)[:-1]) that DreamZero samples with (for N = 16 its timesteps end 893 ... 537, 418,
252 instead of 892 ... 535, 416, 249). Given Wan's sigmas explicitly its update equals ours value for value
(tests/model/test_sampler.py checks it), but it is stateful, single-tensor and needs the flattened state; this
implementation is a pure function of the schedule, works on a dict of streams and applies the projection between
steps. diffusers stays the test oracle.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Literal

import torch
from torch import Tensor

from model.flow import shift_sigma

State = Tensor | Mapping[str, Tensor]
Velocity = Callable[[State, float], State]
Project = Callable[[State], State]
SamplerName = Literal["unipc", "euler"]

NUM_TRAIN_TIMESTEPS = 1000


def flow_sigmas(steps: int, shift: float = 5.0, num_train_timesteps: int = NUM_TRAIN_TIMESTEPS) -> Tensor:
    """The sampling schedule, (steps + 1,) float64, descending, ending with 0.

    sigma = shift(linspace(sigma_max, 0, steps + 1)[:-1]) followed by 0, with sigma_max = 1 - 1/1000 rounded to
    float32 as Wan computes it (its training table holds float32)."""
    if steps < 1:
        raise ValueError(f"steps must be >= 1, found {steps}")
    sigma_max = float(torch.tensor(1.0 - 1.0 / num_train_timesteps, dtype=torch.float32))
    base = torch.linspace(sigma_max, 0.0, steps + 1, dtype=torch.float64)[:-1]
    return torch.cat([shift_sigma(base, shift), torch.zeros(1, dtype=torch.float64)])


def model_timesteps(sigmas: Tensor, num_train_timesteps: int = NUM_TRAIN_TIMESTEPS) -> Tensor:
    """The integer timesteps Wan/DZ feed the network for a schedule: int(1000 sigma) of every step, (steps,)."""
    return (sigmas[:-1] * num_train_timesteps).to(torch.int64)


def _combine(terms: list[tuple[float, State]]) -> State:
    """sum_j c_j x_j over tensors or over mappings of tensors with the same keys."""
    first = terms[0][1]
    if isinstance(first, Tensor):
        out = terms[0][0] * first
        for c, x in terms[1:]:
            out = out + c * x
        return out
    return {key: _combine([(c, x[key]) for c, x in terms]) for key in first}


def _identity(x: State) -> State:
    return x


def _lambda(sigma: float) -> float:
    """Half log-SNR of the flow path, ln((1 - s) / s); +inf at s = 0."""
    return math.inf if sigma == 0.0 else math.log(1.0 - sigma) - math.log(sigma)


def sample_euler(velocity: Velocity, noise: State, sigmas: Tensor, project: Project | None = None) -> State:
    """First-order integration x_{i+1} = x_i + (s_{i+1} - s_i) v(x_i, s_i) over ``sigmas`` (descending, to 0)."""
    project = project or _identity
    s = [float(v) for v in sigmas]
    x = project(noise)
    for i in range(len(s) - 1):
        v = velocity(x, s[i])
        x = project(_combine([(1.0, x), (s[i + 1] - s[i], v)]))
    return x


def sample_unipc(velocity: Velocity, noise: State, sigmas: Tensor, project: Project | None = None) -> State:
    """Second-order UniPC (UniP predictor + UniC corrector, B(h) = expm1(-h), data prediction) on ``sigmas``.

    Step i: x0_i = x_i - s_i v_i; the corrector (i > 0) refines x_i with x0_i; the predictor moves to s_{i+1}.
    The order is min(2, i + 1, N - i): first order at the first and the last step; the last step (to s = 0)
    returns x0 of its input. Coefficients as in WAM_NOTES section 2 (alpha = 1 - s, lambda = ln(alpha / s))."""
    project = project or _identity
    s = [float(v) for v in sigmas]
    n = len(s) - 1
    if n < 1 or s[-1] != 0.0:
        raise ValueError("sigmas must hold at least two values and end with 0")
    lam = [_lambda(v) for v in s]
    x = project(noise)
    x0s: list[State] = []  # x0 of the last two steps
    x_prev: State | None = None  # the (corrected) state the previous predictor started from
    prev_order = 0
    for i in range(n):
        v = velocity(x, s[i])
        x0 = _combine([(1.0, x), (-s[i], v)])
        if i > 0:  # UniC: correct x_i with the new x0_i
            h = lam[i] - lam[i - 1]
            phi = math.expm1(-h)
            a = 1.0 - s[i]
            base = [(s[i] / s[i - 1], x_prev), (-a * phi, x0s[-1])]
            if prev_order == 1:
                x = _combine(base + [(-a * phi * 0.5, x0), (a * phi * 0.5, x0s[-1])])
            else:
                r = (lam[i - 2] - lam[i - 1]) / h
                k1 = phi / (-h) - 1.0
                k2 = k1 / (-h) - 0.5
                b1, b2 = k1 / phi, 2.0 * k2 / phi
                rho0 = (b1 - b2) / (1.0 - r)  # solve [[1, 1], [r, 1]] rho = [b1, b2]
                rho1 = b1 - rho0
                c0, c1 = -a * phi * rho0 / r, -a * phi * rho1  # D1 = (x0_{i-2} - x0_{i-1}) / r, D1t = x0_i - x0_{i-1}
                x = _combine(base + [(c0, x0s[-2]), (-c0, x0s[-1]), (c1, x0), (-c1, x0s[-1])])
        order = min(2, i + 1, n - i)
        x0s = (x0s + [x0])[-2:]
        x_prev = x
        if s[i + 1] == 0.0:
            x_next = x0
        else:  # UniP
            h = lam[i + 1] - lam[i]
            phi = math.expm1(-h)
            a = 1.0 - s[i + 1]
            terms = [(s[i + 1] / s[i], x), (-a * phi, x0)]
            if order == 2:
                r = (lam[i - 1] - lam[i]) / h
                c = -a * phi * 0.5 / r  # D1 = (x0_{i-1} - x0_i) / r
                terms += [(c, x0s[-2]), (-c, x0)]
            x_next = _combine(terms)
        prev_order = order
        x = project(x_next)
    return x


def sample(
    velocity: Velocity,
    noise: State,
    *,
    sampler: SamplerName = "unipc",
    steps: int = 16,
    shift: float = 5.0,
    project: Project | None = None,
) -> State:
    """Integrate the flow from ``noise`` (s = 1) to data (s = 0) with ``steps`` network evaluations."""
    sigmas = flow_sigmas(steps, shift)
    if sampler == "unipc":
        return sample_unipc(velocity, noise, sigmas, project)
    if sampler == "euler":
        return sample_euler(velocity, noise, sigmas, project)
    raise ValueError(f"sampler: unknown name {sampler!r} (known: unipc, euler)")
