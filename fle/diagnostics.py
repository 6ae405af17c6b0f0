"""Is the latent alive? Numbers logged at every evaluation of an FLE run (and read back by
``fle inspect latent``), computed on a fixed set of probe states so that they compare across
evaluations and runs:

- ``fle/z_spread``: the std of the action over ``PROBE_LATENTS`` samples of z_g at each probe
  state, averaged over states, agents and action dimensions: how much z_g moves the policy;
- ``fle/state_spread``: the std of the action at z_g = mu over the probe states: how much the
  state moves it;
- ``fle/saturation``: the share of sampled action components with abs(a) > ``SATURATED``;
- ``fle/mu_state_std``: the std of the commander's mu over the probe states: whether z_g depends
  on s at all.

``explore/action_std`` (every algorithm) is measured while collecting instead: see
``fle/algos/exploration.py: ExploreStats``.
"""

from __future__ import annotations

import numpy as np
import torch

PROBE_COPIES = 4          # env copies rolled out for the probe states ...
PROBE_TIMES = (0, 4, 8, 12)  # ... and the steps of each kept: 16 states
PROBE_LATENTS = 64        # z_g samples per probe state
SATURATED = 0.99
DIAGNOSTIC_SEED = 4242    # torch seed of the latent samples: the same draws at every evaluation
PROBE_SEED_OFFSET = 2_000_003  # run seed + this seeds the probe rollout (evaluations use + 1_000_003)
LATENT_COLUMNS = ("fle/z_spread", "fle/state_spread", "fle/saturation", "fle/mu_state_std")


def probe_states(env, seed: int) -> np.ndarray:
    """``[PROBE_COPIES * len(PROBE_TIMES), N, obs_dim]`` observations of ``env`` (``PROBE_COPIES``
    copies) at the steps ``PROBE_TIMES`` of a rollout with uniform random actions from ``seed``:
    states spread over the start of an episode, independent of any policy, the same for every
    evaluation of a run. A game with one fixed start still gives different states."""
    rng = np.random.default_rng(seed)
    obs = env.reset(seed=seed)
    states = []
    for t in range(max(PROBE_TIMES) + 1):
        if t in PROBE_TIMES:
            states.append(obs.copy())
        act = rng.uniform(-1.0, 1.0, (env.n_envs, env.n_agents, env.act_dim)).astype(np.float32)
        obs = env.step(act).obs
    return np.concatenate(states).astype(np.float32)


@torch.no_grad()
def latent_diagnostics(learner, states: np.ndarray, n_latents: int = PROBE_LATENTS,
                       seed: int = DIAGNOSTIC_SEED) -> dict[str, float]:
    """The four ``fle/*`` numbers above for an FLE ``learner`` at ``states`` ``[S, N, obs_dim]``.
    Its own torch RNG stream: computing them never changes training."""
    device = learner.device
    o = torch.as_tensor(states, dtype=torch.float32, device=device)
    s = o.shape[0]
    devices = [device] if device.type == "cuda" else []
    with torch.random.fork_rng(devices=devices):
        torch.manual_seed(seed)
        sampled = learner.policy(o.repeat_interleave(n_latents, 0)).action
    sampled = sampled.view(s, n_latents, *sampled.shape[1:])  # [S, K, N, A]
    mean = learner.policy(o, latent="mean")
    at_mean = mean.action  # [S, N, A]
    return {"fle/z_spread": sampled.std(1).mean().item(),
            "fle/state_spread": at_mean.std(0).mean().item(),
            "fle/saturation": (sampled.abs() > SATURATED).float().mean().item(),
            "fle/mu_state_std": mean.mu.std(0).mean().item()}
