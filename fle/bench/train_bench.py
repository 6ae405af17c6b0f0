"""``fle bench train``: the trainer's speed against references measured in the same run.

1. against a plain per-agent PyTorch loop (update rounds per second, same sizes);
2. against BenchMARL's MADDPG on 2-walker Multi-Walker (env frames and updates per second,
   identical settings on both sides), at BenchMARL's defaults and at the paper's sizes: BenchMARL
   needs an environment of its own, so this item is ``benchmarks/train_benchmarl.py``
   (benchmarks/README.md), which times our side with ``trainer_rates`` here;
3. against the hardware: matmul FLOP per second of a whole update step at the paper's sizes
   over this machine's measured matmul peak;
4. memory: replay bytes per stored transition over one copy of (obs, action, reward, done);
5. scaling: seconds per training step (one env step and one update) for N = 2, 5, 10, 20;
6. collection: Multi-Walker frames per second in this process and in worker processes;
7. agents updated in turn (``agent_updates: sequential``, FLE with partners from their policies
   and the latent-usage term): time per update against the joint update, and against the
   sequential step as first written (every agent's network differentiated at each agent's step,
   Adam stepped whole and all but one group restored), for N = 2, 5, 10;
8. the ``paper`` preset as run (``--device`` picks where): updates per second of each
   algorithm's paper-preset learner on the 2-agent settings of ``configs/sweeps/table1_paper.yaml``
   (FLE's commander and sequential updates included), against item 3's joint MADDPG update at
   the paper's sizes measured in the same run, and the hours of updates in one paper-budget run
   (a lower bound: env steps and evaluations come on top).

``--items 1 7`` runs only those items (item 8 is not in the default set: ``--items 8``).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import torch
from torch.utils.flop_counter import FlopCounterMode

from fle.algos import ALGOS
from fle.bench import plain_loop
from fle.bench.common import interleaved_rates, machine_info, slice_ratio
from fle.buffer import Batch, ReplayBuffer
from fle.config import build_config
from fle.fields import ArgParser, ConfigError, bounded
from fle.system import tune_allocator
from fle.training import make_env, make_loop

CPU_SIZES = {"actor_hidden": [64, 64], "critic_hidden": [128, 128], "batch_size": 256}
PAPER_SIZES = {"actor_hidden": [512, 128], "critic_hidden": [1024, 512, 256], "batch_size": 1000}
OBS_DIM, ACT_DIM = 31, 4  # Multi-Walker's walker: 31 observations, 4 torques


def learner_for(algo: str, n_agents: int, sizes: dict, activation: str = "relu"):
    # No gradient clipping: the plain loop has none, and both sides must do the same work.
    cfg = build_config({"env": "turnplate", "agents": n_agents, "algo": algo, "commander_hidden": sizes["critic_hidden"],
                        "activation": activation, "grad_clip": None, **sizes})
    torch.manual_seed(0)
    return ALGOS[algo].cls(cfg, n_agents, OBS_DIM, ACT_DIM, torch.device("cpu"))


def random_batch(n_agents: int, batch: int, obs_dim: int = OBS_DIM, act_dim: int = ACT_DIM,
                 device: torch.device | None = None) -> Batch:
    g = torch.Generator().manual_seed(0)
    b = Batch(torch.randn(batch, n_agents, obs_dim, generator=g), torch.rand(batch, n_agents, act_dim, generator=g) * 2 - 1,
              torch.randn(batch, n_agents, generator=g), torch.randn(batch, n_agents, obs_dim, generator=g),
              torch.zeros(batch))
    return b if device is None else Batch(*(t.to(device) for t in b))


def update_flops(learner, batch: Batch) -> int:
    with FlopCounterMode(display=False) as counter:
        learner.update(batch)
    return int(counter.get_total_flops())


def plain_model(n: int, sizes: dict) -> plain_loop.PlainMaddpg:
    return plain_loop.PlainMaddpg(n, OBS_DIM, ACT_DIM, tuple(sizes["actor_hidden"]), tuple(sizes["critic_hidden"]),
                                  sizes["batch_size"])


def vs_plain_loop(seconds: float) -> dict:
    out = {}
    for n in (2, 5):
        b = random_batch(n, CPU_SIZES["batch_size"])
        ours, fle, plain = learner_for("maddpg", n, CPU_SIZES), learner_for("fle", n, CPU_SIZES), plain_model(n, CPU_SIZES)
        rates = interleaved_rates({"ours": (lambda: ours.update(b), 1), "plain": (plain.update_round, 1),
                                   "fle": (lambda: fle.update(b), 1)}, 3 * seconds)
        out[n] = {"ours_rounds_per_s": rates["ours"]["best"], "plain_rounds_per_s": rates["plain"]["best"],
                  "fle_rounds_per_s": rates["fle"]["best"], **slice_ratio(rates, "ours", "plain")}
        print(f"[1] cpu sizes, {n} agents: ours {rates['ours']['best']:.1f} rounds/s (fle {rates['fle']['best']:.1f}), "
              f"plain loop {rates['plain']['best']:.1f}: {out[n]['ratio']:.2f}x (slice median {out[n]['ratio_median']:.2f}x)")
    return out


def flops_efficiency(seconds: float) -> dict:
    n = 2
    learner, batch = learner_for("maddpg", n, PAPER_SIZES), random_batch(n, PAPER_SIZES["batch_size"])
    plain = plain_model(n, PAPER_SIZES)
    flops = update_flops(learner, batch)
    plain_flops = plain_loop.count_update_flops(n, OBS_DIM, ACT_DIM, PAPER_SIZES["actor_hidden"],
                                                PAPER_SIZES["critic_hidden"], PAPER_SIZES["batch_size"])
    rates = interleaved_rates({"ours": (lambda: learner.update(batch), flops), "plain": (plain.update_round, plain_flops),
                               "matmul": plain_loop.matmul_step()}, 3 * seconds)
    peak = rates["matmul"]["best"]
    eff, plain_eff = slice_ratio(rates, "ours", "matmul"), slice_ratio(rates, "plain", "matmul")
    print(f"[3] paper sizes, 2 agents: {flops / 1e9:.2f} GFLOP per update x {rates['ours']['best'] / flops:.2f}/s = "
          f"{rates['ours']['best'] / 1e9:.1f} GFLOP/s; matmul peak {peak / 1e9:.1f} GFLOP/s: {100 * eff['ratio']:.0f}% "
          f"(slice median {100 * eff['ratio_median']:.0f}%); plain loop: {plain_flops / 1e9:.2f} GFLOP per round, "
          f"{100 * plain_eff['ratio']:.0f}%")
    return {"update_flops": flops, "updates_per_s": rates["ours"]["best"] / flops, "matmul_peak_flops": peak,
            "efficiency": eff["ratio"], "efficiency_median": eff["ratio_median"],
            "plain_rounds_per_s": rates["plain"]["best"] / plain_flops, "plain_update_flops": plain_flops,
            "plain_efficiency": plain_eff["ratio"]}


def replay_bytes_ratio() -> dict:
    n, obs, act, cap = 2, OBS_DIM + 2, ACT_DIM, 100_000
    buf = ReplayBuffer(cap, 8, n, obs, act)
    one_copy = n * obs * 4 + n * act * 4 + n * 4 + 1
    ratio = buf.nbytes() / (cap * one_copy)
    print(f"[4] replay: {buf.nbytes() / cap:.1f} bytes per transition, one copy {one_copy}: {ratio:.3f}x "
          f"(truncation side table grows with episodes: +{(n * obs * 4) / 300 / one_copy:.4f}x at 300-step episodes)")
    return {"bytes_per_transition": buf.nbytes() / cap, "one_copy_bytes": one_copy, "ratio": ratio}


def trainer_rates(settings: dict, iterations: int, env_preset: str = "default") -> dict:
    """Our trainer on 2-walker Multi-Walker with BenchMARL-style iterations: collect
    ``frames_per_batch`` frames over ``n_envs`` copies, then ``n_optimizer_steps`` updates."""
    n_envs = settings["n_envs"]
    per_iter = settings["frames_per_batch"] // n_envs
    cfg = build_config({
        "env": "multiwalker", "agents": 2, "algo": "maddpg", "env_preset": env_preset, "n_envs": n_envs,
        "actor_hidden": settings["actor_hidden"], "critic_hidden": settings["critic_hidden"],
        "activation": settings["activation"], "batch_size": settings["batch_size"],
        "buffer_size": settings["buffer_size"], "update_every": per_iter,
        "updates_per_round": settings["n_optimizer_steps"], "learning_starts": 0, "grad_clip": None,
        "env_workers": settings.get("env_workers", 0), "torch_threads": settings.get("torch_threads", 0),
        "steps": 10**9,
    })
    if cfg.torch_threads:
        torch.set_num_threads(cfg.torch_threads)
    loop = make_loop(cfg, torch.device("cpu"))
    env, c = loop.env, loop.c
    obs = env.reset(seed=cfg.seed)
    try:
        for _ in range(per_iter):  # warm-up iteration (BenchMARL's first iteration is not timed either)
            obs = loop.iterate(obs)
        t, frames0, updates0 = time.perf_counter(), c.env_steps, c.updates
        for _ in range(iterations * per_iter):
            obs = loop.iterate(obs)
        wall = time.perf_counter() - t
    finally:
        env.close()
    return {"frames_per_s": (c.env_steps - frames0) / wall, "updates_per_s": (c.updates - updates0) / wall,
            "wall_s": wall, "iterations": iterations}


def step_time_by_n(seconds: float) -> dict:
    """Seconds per training step (one env step and one update, FLE at the ``cpu`` sizes) for
    N = 2, 5, 10, 20, with the matmul FLOP of one update: MADDPG's N centralised critics each
    read all N observations and actions, so that work grows as N^2 whatever the implementation;
    the time per FLOP says how well the fixed costs are amortised. The four trainers run in
    turn (:func:`interleaved_rates`), so that the machine's noise reaches every N alike."""
    from fle.envs.registry import env_names

    env_name = "waterworld" if "waterworld" in env_names() else "turnplate"
    loops, flops, work = {}, {}, {}
    for n in (2, 5, 10, 20):
        cfg = build_config({"env": env_name, "agents": n, "algo": "fle", "n_envs": 1, "update_every": 1,
                            "updates_per_round": 1, "learning_starts": 0, "steps": 10**9, **CPU_SIZES,
                            "commander_hidden": CPU_SIZES["critic_hidden"]})
        loop = make_loop(cfg, torch.device("cpu"))
        state = {"obs": loop.env.reset(seed=cfg.seed)}
        for _ in range(cfg.batch_size):  # fill the buffer to one batch
            state["obs"] = loop.iterate(state["obs"])
        flops[n] = update_flops(loop.learner, loop.buffer.sample(cfg.batch_size, loop.rng, torch.device("cpu")))

        def step(loop=loop, state=state):
            state["obs"] = loop.iterate(state["obs"])

        loops[n], work[n] = loop, (step, 1)
    try:
        rates = interleaved_rates(work, 4 * seconds)
    finally:
        for loop in loops.values():
            loop.env.close()
    out = {n: 1.0 / r["best"] for n, r in rates.items()}
    for n in out:
        print(f"[5] {env_name}, {n} agents (fle, cpu sizes): {1000 * out[n]:.2f} ms per training step, "
              f"{flops[n] / 1e6:.0f} MFLOP per update ({flops[n] / out[n] / 1e9:.1f} GFLOP/s)")
    return {"seconds": out, "update_flops": flops}


def collection_rates(seconds: float) -> dict:
    """Multi-Walker (2 walkers, 8 copies) stepped with random actions in this process and in
    worker processes: what ``env_workers`` buys on this machine."""
    cfg = build_config({"env": "multiwalker", "agents": 2, "env_preset": "default"})
    out = {}
    for workers in (0, 1, 2):
        env = make_env(cfg, 8, 0, workers)
        rng = np.random.default_rng(0)
        env.reset(seed=0)
        t, frames = time.perf_counter(), 0
        while time.perf_counter() - t < seconds:
            env.step(rng.uniform(-1, 1, (8, 2, env.act_dim)).astype(np.float32))
            frames += 8
        out[workers] = frames / (time.perf_counter() - t)
        env.close()
        print(f"[6] Multi-Walker x8, env_workers={workers}: {out[workers]:.0f} frames/s")
    return out


def full_pass_reference(learner):
    """Item 7's reference: ``learner`` stepping agent i in turn through the full joint pass (every
    agent's network in the graph; the gradient still reaches agent i's alone)."""
    def own_policy(obs, agent):
        out = learner.policy(obs, update=True)
        preact = out.preact[:, agent:agent + 1] if out.preact is not None else None
        return out._replace(action=out.action[:, agent], preact=preact), out.action.detach()
    learner.own_policy = own_policy
    return learner


def sequential_cost(seconds: float) -> dict:
    from fle.algos import sequential

    sizes = {"actor_hidden": [64, 64], "critic_hidden": [64, 64], "batch_size": 128}  # configs/latent_study.yaml
    over = {"others_actions": "policy", "mi_coef": 1.0}
    out = {}
    for n in (2, 5, 10):
        def make(**kw):
            cfg = build_config({"env": "turnplate", "agents": n, "algo": "fle", "commander_hidden": [64, 64],
                                "grad_clip": None, **sizes, **over, **kw})
            torch.manual_seed(0)
            return ALGOS["fle"].cls(cfg, n, OBS_DIM, ACT_DIM, torch.device("cpu"))
        joint, seq = make(), make(agent_updates="sequential")
        ref = full_pass_reference(make(agent_updates="sequential"))
        one, per_agent = random_batch(n, sizes["batch_size"]), random_batch(n, n * sizes["batch_size"])

        def reference_step():
            fast = sequential.step_one_group
            sequential.step_one_group = sequential.first_step_one_group  # whole step, then restore
            try:
                ref.update(per_agent)
            finally:
                sequential.step_one_group = fast

        rates = interleaved_rates({"joint": (lambda: joint.update(one), 1),
                                   "sequential": (lambda: seq.update(per_agent), 1),
                                   "reference": (reference_step, 1)}, 3 * seconds)
        ms = {k: 1e3 / v["best"] for k, v in rates.items()}
        out[n] = {"ms_per_update": ms, "sequential_over_joint": ms["sequential"] / ms["joint"],
                  "reference_over_sequential": slice_ratio(rates, "sequential", "reference")}
        print(f"[7] {n} agents, ms per update: joint {ms['joint']:.1f}, sequential {ms['sequential']:.1f} "
              f"({ms['sequential'] / ms['joint']:.2f}x the joint), first-written sequential {ms['reference']:.1f}: "
              f"{out[n]['reference_over_sequential']['ratio']:.2f}x faster now (slice median "
              f"{out[n]['reference_over_sequential']['ratio_median']:.2f}x)")
    return out


# The paper-budget specs' steps per run (configs/sweeps/table1_paper.yaml; a test keeps them equal).
PAPER_BUDGET_STEPS = {"waterworld": 20_000_000, "multiwalker": 3_000_000}


def paper_config(env_name: str, algo: str):
    """A 2-agent point of the paper-budget specs: the paper preset and budget, PS-DDPG's updates
    joint (one shared actor; the specs say why)."""
    from fle.training import make_config

    return make_config({"env": env_name, "agents": 2, "algo": algo, "preset": "paper", "recipe": "paper",
                        "steps": PAPER_BUDGET_STEPS[env_name],
                        **({"agent_updates": "joint"} if algo == "ps_ddpg" else {})})


def synced(step, device: torch.device):
    """``step``, then a wait for the device: a CUDA update is timed when it has finished."""
    def run():
        step()
        if device.type == "cuda":
            torch.cuda.synchronize(device)
    return run


def paper_preset_rates(seconds: float, device: torch.device) -> dict:
    out = {}
    for env_name in PAPER_BUDGET_STEPS:
        work, runs = {}, {}
        for algo in ALGOS:
            cfg = paper_config(env_name, algo)
            env = make_env(cfg, 1, 0)
            obs_dim, act_dim = env.obs_dim, env.act_dim
            env.close()
            torch.manual_seed(0)
            learner = ALGOS[algo].cls(cfg, 2, obs_dim, act_dim, device)
            b = random_batch(2, learner.batch_rows, obs_dim, act_dim, device)
            moments = (torch.zeros(2, device=device), torch.ones(2, device=device))  # reward_norm_mode buffer
            work[algo] = ((lambda l=learner, b=b: l.update(b, moments)), 1)
            runs[algo] = (cfg.steps - cfg.learning_starts) * cfg.updates_per_round / cfg.update_every
        reference = learner_for("maddpg", 2, PAPER_SIZES)  # item 3's update, on the CPU
        rb = random_batch(2, PAPER_SIZES["batch_size"])
        work["item3_joint_maddpg_cpu"] = (lambda: reference.update(rb), 1)
        rates = interleaved_rates({k: (synced(f, device), u) for k, (f, u) in work.items()}, len(work) * seconds)
        ref = rates["item3_joint_maddpg_cpu"]["best"]
        out[env_name] = {}
        for algo in ALGOS:
            r = rates[algo]["best"]
            hours = runs[algo] / r / 3600
            out[env_name][algo] = {"updates_per_s": r, "over_item3": slice_ratio(rates, algo, "item3_joint_maddpg_cpu"),
                                   "updates_per_run": runs[algo], "update_hours_per_run": hours}
            print(f"[8] paper preset on {device.type}, {env_name} N = 2, {algo}: {r:.2f} updates/s "
                  f"({r / ref:.2f}x item 3's joint MADDPG update on the CPU); one paper-budget run "
                  f"({PAPER_BUDGET_STEPS[env_name]:,} steps, {runs[algo]:.2e} updates): {hours:,.0f} h of updates")
    return out


def main(argv: list[str]) -> int:
    p = ArgParser(prog="fle bench train", description=__doc__)
    p.add_argument("--json", help="write the results here")
    positive = bounded(float, min=0.0, min_exclusive=True)
    p.add_argument("--seconds", type=positive, default=4.0,
                   help="timing per measurement (items 1, 3, 5; items 1 and 3 share 3x this over their sides)")
    p.add_argument("--threads", type=bounded(int, min=1), default=1, help="torch threads on both sides (default 1)")
    p.add_argument("--items", type=bounded(int, min=1, max=8), nargs="+", default=[1, 3, 4, 5, 6, 7],
                   help="the items to run (default: 1 and 3-7; 8, the paper preset as run, only when named; "
                        "2 is benchmarks/train_benchmarl.py)")
    p.add_argument("--device", choices=("auto", "cpu", "cuda"), default="cpu",
                   help="where item 8's paper-preset learners run (default cpu; auto: cuda when there is one)")
    args = p.parse_args(argv)
    items = set(args.items)
    if 2 in items:
        raise ConfigError("--items: item 2 (against BenchMARL) needs BenchMARL in an environment of its own: "
                          "python benchmarks/train_benchmarl.py (benchmarks/README.md)")
    torch.set_num_threads(args.threads)
    tune_allocator()  # for both sides alike: they run in this process
    result = {"machine": machine_info(), "settings": {"threads": args.threads, "seconds": args.seconds}}
    if 1 in items:
        plain = vs_plain_loop(args.seconds)
        result["vs_plain_loop"] = plain
        result["vs_plain_loop_ratio"] = min(v["ratio"] for v in plain.values())
    if 3 in items:
        flops = flops_efficiency(args.seconds)
        result["flops"] = flops
        result["flops_efficiency"] = flops["efficiency"]
    if 4 in items:
        mem = replay_bytes_ratio()
        result["replay"] = mem
        result["replay_bytes_ratio"] = mem["ratio"]
    if 5 in items:
        scaling = step_time_by_n(args.seconds)
        result["step_time_by_n"] = scaling["seconds"]
        result["update_flops_by_n"] = scaling["update_flops"]
    if 6 in items:
        result["collection_frames_per_s_by_workers"] = collection_rates(args.seconds)
    if 7 in items:
        result["sequential"] = sequential_cost(args.seconds)
    if 8 in items:
        from fle.training import resolve_device

        result["paper_preset"] = paper_preset_rates(args.seconds, resolve_device(args.device))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2, default=float) + "\n")
    return 0
