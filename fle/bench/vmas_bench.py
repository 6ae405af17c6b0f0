"""``fle bench env --env vmas:<scenario>``: what the adapter (``fle/envs/vmas_adapter.py``) costs
over stepping VMAS directly, both in this process, timed in turn.

``fle bench env --env vmas:transport --agents 4 [N ...] [--n-envs B] [--seconds S] [--json PATH]``

For each N, two batches of ``B`` copies of the scenario with the adapter's default settings
(horizon ``max_steps``, the device ``env.device`` resolves to) are stepped with uniform random
actions drawn inside the timed loop:

- adapter: ``VmasVec.step`` with NumPy actions in ``[-1, 1]``, as the trainer calls it: the
  actions copied to the device and scaled to each agent's range, the results packed and copied
  to the host, finished copies reset inside the step;
- direct: ``vmas.make_env(...).step`` with torch actions drawn in each agent's action box on the
  device, the results left there, finished copies reset with ``reset`` (all at once) or
  ``reset_at`` (some), as VMAS's own examples do.

The two sides run in alternating short slices (``fle.bench.common.interleaved_rates``), on one
torch thread. On the CPU each slice is timed in the process's CPU time, so that the time other
processes hold the cores is left out of both sides; on CUDA in wall time (both sides wait for the
device every step: the adapter to copy the results to the host, the direct loop to read which
copies finished). The line printed gives each side's best slice in agent-steps per second (a
batched step counts ``B * N``) and adapter/direct as the median of the slice-by-slice ratios.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import torch

from fle.bench.common import interleaved_rates, slice_ratio
from fle.envs.registry import get_env_spec, resolve_settings

SLICES = 20
"""Slices per side; each lasts ``seconds / SLICES``."""
THREADS = 1
"""torch threads during the timing: both sides alike, and CPU time then counts one core."""


def agent_steps_per_s(name: str, n_agents: int, n_envs: int, seconds: float) -> dict:
    """Adapter and direct rates of ``name`` (``vmas:<scenario>``) at ``n_agents`` and ``n_envs``."""
    import vmas

    from fle.envs.vmas_adapter import VmasVec, make_env_kwargs

    scenario = name.removeprefix("vmas:")
    settings = resolve_settings(get_env_spec(name), n_agents, "default", {})
    ours = VmasVec(scenario, settings, n_agents, n_envs, seed=0)
    raw = vmas.make_env(scenario, num_envs=n_envs, seed=0, **make_env_kwargs(scenario, settings, n_agents))
    boxes = [raw.get_agent_action_space(a) for a in raw.agents]
    low = [torch.as_tensor(b.low, device=ours.device) for b in boxes]
    span = [torch.as_tensor(b.high - b.low, device=ours.device) for b in boxes]
    rng = np.random.default_rng(0)
    shape = (n_envs, n_agents, ours.act_dim)
    ours.reset(seed=0)
    raw.reset()

    def adapter_step():
        ours.step(rng.uniform(-1.0, 1.0, shape).astype(np.float32))

    def direct_step():
        actions = [lo + sp * torch.rand(n_envs, len(lo), device=ours.device) for lo, sp in zip(low, span)]
        _, _, terminated, truncated, _ = raw.step(actions)
        done = terminated | truncated
        if bool(done.all()):
            raw.reset()
        else:
            for i in done.nonzero().flatten().tolist():
                raw.reset_at(i)

    units = n_envs * n_agents
    clock = time.process_time if ours.device.type == "cpu" else time.perf_counter
    threads = torch.get_num_threads()
    torch.set_num_threads(THREADS)
    try:
        rates = interleaved_rates({"adapter": (adapter_step, units), "direct": (direct_step, units)},
                                  2 * seconds, slices=SLICES, clock=clock)
    finally:
        torch.set_num_threads(threads)
        ours.close()
    return {"n_agents": n_agents, "adapter_agent_steps_per_s": rates["adapter"]["best"],
            "direct_agent_steps_per_s": rates["direct"]["best"],
            "adapter_over_direct": slice_ratio(rates, "adapter", "direct")["ratio_median"],
            "slices": {k: v["slices"] for k, v in rates.items()}, "device": str(ours.device),
            "clock": clock.__name__, "torch_threads": THREADS,
            "settings": dataclasses.asdict(settings), "vmas": vmas.__version__}
