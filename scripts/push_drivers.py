"""Which term of the actor update turns the decoder path against the shared push (issue 28).

``scripts/latent_decorrelation.py`` measures that, over training, the team's mean perturbation
through FLE's decoder networks points against the one through the linear path W z_g
(``common_corr`` < 0). This script asks which loss term turns the decoder networks that way, at a
run's checkpoint, to first order. On states the run's own exploration visits (``--episodes``
episodes), in batches drawn as the update draws them (z_g afresh from the commander, Eq. 8), it
computes

- R, the alignment of the team's mean decoder-path and linear-path perturbations, E[D . S] /
  sqrt(E|D|^2 E|S|^2) with D = mean_i d_dec,i and S = mean_j d_skip,j (negative: the decoders
  undo the team's push), the paths as in ``latent_decorrelation.py`` (d_dec: only the networks'
  input z_g moves; d_skip: only W z_g moves). R is scale-free, so a term that only grows or shrinks
  a path does not move it;
- for each term of the actor loss that reaches the decoder networks (pi_theta1 and pi_theta2;
  not the linear map W, whose shrinking is another question), ``q`` (Eq. 8, -Q at the action),
  ``usage`` (the latent-usage term, ``mi_coef``) and ``preact`` (``preact_l2``), the first-order
  change of R under one optimiser step on that term alone: ``dR_sgd`` = -g_term . grad R (per unit
  learning rate) and ``dR_adam`` = -sum g_term grad R / (sqrt(v) + eps), Adam's step direction with
  the run's own second-moment estimate v (what the run's optimiser would do to R, ignoring its
  momentum); negative means the term turns the decoders against the push;
- ``cos``, the cosine of -g_term and grad R.

Mean and standard error over ``--batches`` batches. Reads a run folder; writes nothing unless
``--json``. A diagnosis at one checkpoint, not a comparison:

    python scripts/push_drivers.py RUN_DIR [RUN_DIR ...] [--episodes 4] [--batches 16] [--batch-size 1024] [--json OUT]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from latent_decorrelation import paths_at, read_skip_run, team_maps, write_rows  # noqa: E402  (the same split)

from fle.analysis.stats import mean_se  # noqa: E402
from fle.envs.spec import EnvError  # noqa: E402
from fle.fields import ConfigError  # noqa: E402
from fle.losses import actor_loss  # noqa: E402
from fle.runs import RunError  # noqa: E402
from fle.training import make_env, seed_everything  # noqa: E402

TERMS = ("q", "usage", "preact")


def visited_states(learner, env, episodes: int, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The observations ``[T * E, N, obs_dim]`` and the actions acted on them, under the run's own
    exploration, one episode per env copy."""
    obs_seen, act_seen = [], []
    finished = np.zeros(episodes, bool)
    obs = env.reset(seed=seed)
    with torch.no_grad():
        while not finished.all():
            o = torch.as_tensor(obs, dtype=torch.float32)
            act, _ = learner.explore(o)
            live = ~finished
            obs_seen.append(o[torch.as_tensor(live)])
            act_seen.append(torch.as_tensor(act)[torch.as_tensor(live)])
            res = env.step(np.ascontiguousarray(np.clip(act, -1, 1), np.float32))
            finished |= (res.terminated | res.truncated) & live
            obs = res.obs
    return torch.cat(obs_seen), torch.cat(act_seen)


def push_alignment(learner, obs: torch.Tensor) -> torch.Tensor:
    """R, the alignment of the team's mean decoder-path and linear-path perturbations at ``obs``,
    differentiable in the decoder's weights (z_g and mu from the commander, held fixed)."""
    dec = learner.actor.decoder
    with torch.no_grad():
        z, mu, _ = learner.sample_z(obs, target=False)
    m = mu.unsqueeze(1).expand_as(z)
    head, skip = paths_at(dec, obs)
    w = team_maps(dec, obs.shape[1])
    h_mu, s_mu = head(m), skip(m, w)
    base = torch.tanh(h_mu + s_mu)
    d_dec = (torch.tanh(head(z) + s_mu) - base).mean(1)   # [B, act_dim], the team's mean
    d_skip = (torch.tanh(h_mu + skip(z, w)) - base).mean(1)
    return (d_dec * d_skip).mean() / torch.sqrt(d_dec.pow(2).mean() * d_skip.pow(2).mean()).clamp_min(1e-12)


def decoder_networks(learner) -> list[torch.Tensor]:
    """pi_theta1's and pi_theta2's weights: the decoder without its linear path."""
    dec = learner.actor.decoder
    return [*dec.local.parameters(), *dec.head.parameters()]


def update_terms(learner, obs: torch.Tensor, acted: torch.Tensor) -> dict[str, torch.Tensor]:
    """The actor update's terms that reach the decoders, as ``MADDPG.update`` forms them (joint)."""
    cfg = learner.cfg
    out = learner.policy(obs, update=True)
    if cfg.actor_q == "all":
        q_pi = learner.q(learner.critic, obs, out.action)
    else:
        partners = acted if cfg.others_actions == "batch" else out.action.detach()
        q_pi = learner.q_own(obs, partners, out.action)
    usage, _ = learner.aux_loss(out, obs, None, None)
    return {"q": actor_loss(q_pi).loss, "usage": usage, "preact": learner.preact_loss(out)}


def adam_preconditioner(opt: torch.optim.Adam, params) -> list[torch.Tensor]:
    """1 / (sqrt(v_hat) + eps) per parameter, from the optimiser's bias-corrected second-moment
    estimate v_hat (ones for a parameter it has not stepped)."""
    out = []
    for p in params:
        group = next(g for g in opt.param_groups if any(q is p for q in g["params"]))
        st = opt.state.get(p, {})
        if "exp_avg_sq" not in st:
            out.append(torch.ones_like(p))
            continue
        v_hat = st["exp_avg_sq"] / (1 - group["betas"][1] ** float(st["step"]))
        out.append(1.0 / (v_hat.sqrt() + group["eps"]))
    return out


def first_order(learner, params, precond, obs, acted) -> tuple[float, dict[str, dict[str, float]]]:
    """R at ``obs``, and per update term that reaches ``params``
    (the decoder's), the first-order change of R under one step on that term alone: plain
    (``dR_sgd``, per unit learning rate) and preconditioned by ``precond`` (``dR_adam``), and the
    cosine of the step and grad R."""
    r = push_alignment(learner, obs)
    g_c = torch.autograd.grad(r, params, allow_unused=True)
    moves = {}
    for k, loss in update_terms(learner, obs, acted).items():
        if not torch.is_tensor(loss) or not loss.requires_grad:
            continue  # the term is off in this run
        g = torch.autograd.grad(loss, params, allow_unused=True, retain_graph=True)
        pairs = [(gi, ci, pi) for gi, ci, pi in zip(g, g_c, precond) if gi is not None and ci is not None]
        sgd = -sum(float((gi * ci).sum()) for gi, ci, _ in pairs)
        norm_g = math.sqrt(sum(float(gi.pow(2).sum()) for gi, _, _ in pairs))
        norm_c = math.sqrt(sum(float(ci.pow(2).sum()) for _, ci, _ in pairs))
        moves[k] = {"dR_sgd": sgd, "dR_adam": -sum(float((gi * pi * ci).sum()) for gi, ci, pi in pairs),
                    "cos": sgd / max(norm_g * norm_c, 1e-30)}
    return float(r.detach()), moves


def drivers(run_dir: str, episodes: int, seed: int, batches: int, batch_size: int) -> dict:
    trained = read_skip_run(run_dir)
    cfg = trained.cfg
    if cfg.agent_updates != "joint":
        raise RunError(f"'{run_dir}' updates its agents {cfg.agent_updates}ly: this reads the joint update only")
    rng = seed_everything(seed)
    env = make_env(cfg, episodes, seed)
    learner = trained.learner(env)
    learner.start_exploring(episodes, rng)
    states, acted = visited_states(learner, env, episodes, seed)
    env.close()
    params = decoder_networks(learner)
    precond = adam_preconditioner(learner.actor_opt, params)
    learner.critic.requires_grad_(False)
    gen = torch.Generator().manual_seed(seed)
    rows = {k: {"dR_sgd": [], "dR_adam": [], "cos": []} for k in TERMS}
    r_vals = []
    for _ in range(batches):
        idx = torch.randint(len(states), (batch_size,), generator=gen)
        r, moves = first_order(learner, params, precond, states[idx], acted[idx])
        r_vals.append(r)
        for k, cols in moves.items():
            for col, v in cols.items():
                rows[k][col].append(v)
    out = {"run": run_dir, "env_steps": trained.env_steps, "agents": env.n_agents, "states": len(states)}
    out["R"], out["R_se"] = mean_se(r_vals)
    for k, cols in rows.items():
        for col, vals in cols.items():
            if vals:
                out[f"{k}_{col}"], out[f"{k}_{col}_se"] = mean_se(vals)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", help="run folders of FLE or PS-FLE with latent_skip")
    p.add_argument("--episodes", type=int, default=4)
    p.add_argument("--batches", type=int, default=16)
    p.add_argument("--batch-size", type=int, default=1024)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", help="write the rows here")
    args = p.parse_args(argv)
    for name in ("episodes", "batches", "batch_size"):
        if getattr(args, name) < 1:
            print(f"push_drivers: --{name.replace('_', '-')} must be at least 1 (got {getattr(args, name)})",
                  file=sys.stderr)
            return 2
    torch.set_num_threads(1)
    try:
        rows = [drivers(r, args.episodes, args.seed, args.batches, args.batch_size) for r in args.runs]
    except (RunError, ConfigError, EnvError) as exc:
        print(f"push_drivers: {exc}", file=sys.stderr)
        return 2
    cols = ["env_steps", "R"] + [f"{k}_{c}" for k in TERMS for c in ("dR_sgd", "dR_adam", "cos")]

    def cell(r, c):
        v, se = r.get(c), r.get(f"{c}_se")
        if v is None:
            return ""
        if se is not None and math.isfinite(se):
            return f"{v:.3g} ± {se:.2g}"
        return f"{v:.3g}" if isinstance(v, float) else str(v)

    write_rows(rows, cols, cell, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
