"""Why a coordinated FLE's perturbations stop being shared (issue 28): split what the latent adds
to the actions of a run with ``latent_skip`` (FLE or PS-FLE) into its two paths, at the run's
checkpoint.

FLE's action is a_i = tanh(h_i(o_i, z_i(o_i, z_g)) + W_i z_g): z_g reaches it through the decoder
networks (h_i, z_i: agent-specific, nonlinear) and through the linear map W_i (all W_i equal at
initialisation). The probe's perturbation is d = a(z_g) - a(mu). On the same states and the same
draws of z_g (the run's own exploration process), this script measures, like ``fle probe``,
the spread and the cross-agent correlation of:

- ``full``: d itself (what ``fle probe --run`` reports);
- ``skip``: only the linear path moves, tanh(h(mu) + W_i z_g) - tanh(h(mu) + W_i mu);
- ``decoder``: only the networks move, tanh(h(z_g) + W_i mu) - tanh(h(mu) + W_i mu);
- ``skip_linear``: W_i (z_g - mu), before the tanh (no saturation);
- ``tied``: d with every W_i replaced by their mean (one map for the team);

plus the skip maps' mean pairwise cosine similarity and norm, the share of pre-activations
beyond |2| (tanh' < 0.07: saturated), and how the two paths combine: ``paths_corr``, the
correlation of one agent's ``skip`` and ``decoder`` perturbations (negative: the networks undo
the linear push), and ``common_corr``, the same for the team's mean perturbation (what the
agents share of each path), with the spreads of the team's mean perturbation, ``common_skip_std``,
``common_decoder_std`` and ``common_full_std`` (both paths at once, through the tanh). Reads a run
folder; writes nothing unless ``--json``.

    python scripts/latent_decorrelation.py RUN_DIR [RUN_DIR ...] [--episodes 8] [--seed 0] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np
import torch

from fle.probe import PerturbationStats
from fle.envs.spec import EnvError
from fle.fields import ConfigError
from fle.runs import RunError
from fle.training import make_env, read_trained, seed_everything

VARIANTS = ("full", "skip", "decoder", "skip_linear", "tied")
Q_COSTS = ("full", "skip", "decoder")  # the perturbations whose value cost is read in the critic


def read_skip_run(run_dir: str):
    """The run read back, checked to be FLE or PS-FLE with the linear path (``latent_skip``)."""
    trained = read_trained(run_dir)
    cfg = trained.cfg
    if cfg.algo not in ("fle", "ps_fle") or cfg.latent_skip == 0:
        raise RunError(f"'{run_dir}' needs to be an FLE or PS-FLE run with latent_skip > 0 (got {cfg.algo}, "
                       f"latent_skip {cfg.latent_skip})")
    return trained


def write_rows(rows: list[dict], cols: list[str], cell, json_path: str | None) -> None:
    """The rows as a markdown table on stdout (``cell(row, col)`` -> text), and as json."""
    print("| run | " + " | ".join(cols) + " |")
    print("| --- |" + " --- |" * len(cols))
    for r in rows:
        print(f"| {r['run']} | " + " | ".join(cell(r, c) for c in cols) + " |")
    if json_path:
        with open(json_path, "w", encoding="utf-8") as fh:
            json.dump(rows, fh, indent=1)
            fh.write("\n")


def team_maps(dec, n: int) -> torch.Tensor:
    """Each agent's linear map W_i, ``[N, latent_dim, act_dim]``; one decoder for the team (ps_fle,
    share_decoder) is one W for all."""
    return dec.skip.weights[0].expand(n, -1, -1) if dec.shared else dec.skip.weights[0]


def paths_at(dec, obs: torch.Tensor):
    """The two paths by which z_g reaches the pre-activation at ``obs``: ``head(z)``, the decoder
    networks' (their input z_g moves), and ``skip(z, W)``, the linear path's, W z + b."""
    o_in = dec.indexed(obs)  # what the decoder networks read (with each agent's index if shared)

    def head(zz):
        z_i = dec.local(torch.cat([o_in, zz], -1))
        return dec.head(torch.cat([o_in, z_i], -1), preact=True)[1]

    def skip(zz, weights):
        return torch.einsum("bnl,nla->bna", zz, weights) + dec.skip.biases[0].transpose(0, 1)

    return head, skip


def decompose(run_dir: str, episodes: int, seed: int) -> dict:
    trained = read_skip_run(run_dir)
    cfg = trained.cfg
    rng = seed_everything(seed)
    env = make_env(cfg, episodes, seed)
    learner = trained.learner(env)
    learner.start_exploring(episodes, rng)
    dec = learner.actor.decoder
    n, a = env.n_agents, env.act_dim
    w = team_maps(dec, n)
    flat = w.reshape(w.shape[0], -1)
    cos = torch.nn.functional.cosine_similarity(flat[:, None], flat[None], dim=-1)
    iu = torch.triu_indices(w.shape[0], w.shape[0], 1)
    tied_w = w.mean(0, keepdim=True).expand_as(w)
    stats = {v: PerturbationStats(episodes, n, a) for v in VARIANTS}
    paths = PerturbationStats(episodes, 2 * n, a)  # the skip and decoder parts as 2N "agents"
    saturated, counted = 0.0, 0
    q_cost = dict.fromkeys(Q_COSTS, 0.0)
    q_sum, q_sq = 0.0, 0.0
    finished = np.zeros(episodes, bool)
    obs = env.reset(seed=seed)
    with torch.no_grad():
        while not finished.all():
            o = torch.as_tensor(obs, dtype=torch.float32)
            eps = learner.noise.sample() if learner.noise is not None else None
            z, mu, _ = learner.sample_z(o, target=False, eps=eps)
            m = mu.unsqueeze(1).expand_as(z)
            head, skip = paths_at(dec, o)
            h_z, h_mu = head(z), head(m)
            s_z, s_mu = skip(z, w), skip(m, w)
            pre_full = h_z + s_z
            act = torch.tanh(pre_full)
            base = torch.tanh(h_mu + s_mu)
            if counted == 0:  # the split is the decoder's own forward pass
                assert torch.allclose(act, dec(o, z), atol=1e-6) and torch.allclose(base, dec(o, m), atol=1e-6)
            parts = {"full": act - base,
                     "skip": torch.tanh(h_mu + s_z) - base,
                     "decoder": torch.tanh(h_z + s_mu) - base,
                     "skip_linear": s_z - s_mu,
                     "tied": torch.tanh(h_z + skip(z, tied_w)) - torch.tanh(h_mu + skip(m, tied_w))}
            live = ~finished
            for k, d in parts.items():
                stats[k].add(d.numpy(), live)
            paths.add(torch.cat([parts["skip"], parts["decoder"]], 1).numpy(), live)
            q_base = learner.q_own(o, base, base)  # [B, N]
            for k in Q_COSTS:
                lost = (q_base - learner.q_own(o, base, base + parts[k])).mean(1)
                q_cost[k] += float(lost.numpy()[live].sum())
            q_live = q_base.numpy()[live]
            q_sum, q_sq = q_sum + float(q_live.mean(1).sum()), q_sq + float((q_live ** 2).mean(1).sum())
            saturated += float((pre_full.abs() > 2).float().mean((1, 2)).numpy()[live].sum())
            counted += int(live.sum())
            res = env.step(np.ascontiguousarray(np.clip(act.numpy(), -1, 1), np.float32))
            finished |= (res.terminated | res.truncated) & live
            obs = res.obs
    env.close()
    out = {"run": run_dir, "env_steps": trained.env_steps, "agents": n,
           "skip_cos": float(cos[iu[0], iu[1]].mean().detach()), "skip_norm": float(w.norm(dim=1).mean().detach()),
           "saturated": saturated / max(counted, 1), **path_correlations(paths, n),
           "common_full_std": team_mean_std(stats["full"]),
           **{f"q_cost_{k}": v / max(counted, 1) for k, v in q_cost.items()},
           "q_std": math.sqrt(max(q_sq / max(counted, 1) - (q_sum / max(counted, 1)) ** 2, 0.0))}
    for k, s in stats.items():
        out[f"{k}_std"], out[f"{k}_corr"] = float(np.nanmean(s.action_std())), float(np.nanmean(s.corr()))
    return out


def path_correlations(paths: PerturbationStats, n: int) -> dict:
    """From running sums over the skip (agents 0..N-1) and decoder (N..2N-1) parts: the mean over
    copies and action components of corr(skip_i, decoder_i), averaged over agents, and of
    corr(mean_i skip_i, mean_j decoder_j)."""
    cov = paths.cov()  # [E, 2N, 2N, A]
    s, d = slice(0, n), slice(n, 2 * n)

    def corr(c_sd, v_s, v_d):
        denom = np.sqrt(np.maximum(v_s * v_d, 0.0))
        ok = denom > 1e-12
        return float(np.where(ok, c_sd / np.where(ok, denom, 1.0), np.nan)[ok].mean()) if ok.any() else math.nan

    idx = np.arange(n)
    own = corr(cov[:, idx, n + idx], cov[:, idx, idx], cov[:, n + idx, n + idx])
    v_s, v_d = cov[:, s, s].mean((1, 2)), cov[:, d, d].mean((1, 2))  # [E, A]: variances of the team means
    common = corr(cov[:, s, d].mean((1, 2)), v_s, v_d)
    return {"paths_corr": own, "common_corr": common, "common_skip_std": float(np.sqrt(np.maximum(v_s, 0)).mean()),
            "common_decoder_std": float(np.sqrt(np.maximum(v_d, 0)).mean())}


def team_mean_std(stats: PerturbationStats) -> float:
    """The spread of the team's mean perturbation (mean over copies and action components)."""
    return float(np.sqrt(np.maximum(stats.cov().mean((1, 2)), 0)).mean())


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", help="run folders of FLE or PS-FLE with latent_skip")
    p.add_argument("--episodes", type=int, default=8)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", help="write the rows here")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    try:
        rows = [decompose(r, args.episodes, args.seed) for r in args.runs]
    except (RunError, ConfigError, EnvError) as exc:
        print(f"latent_decorrelation: {exc}", file=sys.stderr)
        return 2
    cols = ["env_steps", "skip_cos", "skip_norm", "saturated", "paths_corr", "common_corr", "common_skip_std",
            "common_decoder_std", "common_full_std", "q_cost_full", "q_cost_skip", "q_cost_decoder", "q_std"] + [f"{v}_{m}" for v in VARIANTS for m in ("std", "corr")]
    write_rows(rows, cols, lambda r, c: f"{r[c]:.3g}" if isinstance(r[c], float) else str(r[c]), args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
