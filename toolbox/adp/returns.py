"""Forward-view lambda-returns, batched over runs, without eligibility traces (docs/adp.md 5).

``R_t = r_t + gamma [(1 - lambda) V_{t+1} + lambda R_{t+1}]``, where ``V_{t+1}`` is the critic's
value of the next state. A failure does not bootstrap (``R_t = r_t``); the last valid step of a
window bootstraps fully (``R_t = r_t + gamma V_{t+1}``): a truncated lambda-return.
"""

from __future__ import annotations

import torch


def lambda_returns(reward: torch.Tensor, v_next: torch.Tensor, terminal: torch.Tensor,
                   count: torch.Tensor, gamma: float, lam: float) -> torch.Tensor:
    """Truncated lambda-returns of the first ``count[i]`` steps of each run's window.

    Parameters
    ----------
    reward : ``(R, T)`` reinforcement of step ``t`` (the transition out of ``x_t``).
    v_next : ``(R, T)`` critic value of the state reached by step ``t``.
    terminal : ``(R, T)`` step ``t`` ended in failure.
    count : ``(R,)`` valid steps per run (the rest of the window is ignored).
    gamma, lam : discount and trace parameter.

    Returns
    -------
    ``(R, T)`` returns (0 beyond ``count``).

    Examples
    --------
    >>> r = torch.tensor([[0.0, 0.0, -1.0]], dtype=torch.float64)
    >>> v = torch.tensor([[0.5, 0.5, 0.5]], dtype=torch.float64)
    >>> term = torch.tensor([[False, False, True]])
    >>> lambda_returns(r, v, term, torch.tensor([3]), 0.9, 1.0)  # Monte Carlo: -0.9^(2-t)
    tensor([[-0.8100, -0.9000, -1.0000]], dtype=torch.float64)
    >>> lambda_returns(r, v, term, torch.tensor([3]), 0.9, 0.0)[0, 0].item()  # TD(0) target
    0.45
    """
    runs, steps = reward.shape
    out = torch.zeros_like(reward)
    ahead = torch.zeros(runs, dtype=reward.dtype)
    for t in range(steps - 1, -1, -1):
        last = count == t + 1
        valid = count > t
        live = (~terminal[:, t]).to(reward.dtype)
        mix = torch.where(last, v_next[:, t], (1 - lam) * v_next[:, t] + lam * ahead)
        ret = reward[:, t] + gamma * live * mix
        ahead = torch.where(valid, ret, 0.0)
        out[:, t] = ahead
    return out
