"""Mutation check: plant one semantic bug at a time in a copy of the package and make sure the
tests meant for it fail.

Each mutant is a small named edit of the algorithm, the loop, the replay buffer, checkpoints or
an environment (one or two exact text replacements). For each, the script copies the package
and the tests into a temporary folder, applies the edit, and runs the tests listed for it there
(``PYTHONPATH`` points at the copy, so the tests' own subprocesses import the mutant too). A
mutant is *caught* when those tests fail. It prints a table and a score, and exits 1 if any
mutant survives, or if an edit no longer applies (its text is gone from the code: update the
mutant with the code).

    python scripts/mutants.py                 # all mutants
    python scripts/mutants.py --only fle.     # those whose name starts with 'fle.'
    python scripts/mutants.py --list          # names and what each plants

Equivalent mutants (edits that cannot change behaviour, so no test can catch them) are listed
in EQUIVALENT with the reason, and are not run.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutant:
    name: str
    what: str
    file: str
    edits: tuple[tuple[str, str], ...]  # (old, new): old must occur exactly once
    tests: tuple[str, ...]              # pytest arguments: files, node ids, -k expressions


def m(name, what, file, old, new, *tests, more=()):
    return Mutant(name, what, file, ((old, new), *more), tests)


UPDATE = "tests/test_update.py"
LOOP = "tests/test_loop.py"
BUFFER = "tests/test_buffer.py"
LOSSES = "tests/test_losses.py"
ALGOS = "tests/test_algos.py"
RESUME = ("tests/test_reliability.py", "-k", "sigkill")

MUTANTS = [
    # -- the update (Eq. 7-10) --------------------------------------------------------------
    m("update.critic_step_removed", "the critic's optimiser never steps", "fle/algos/maddpg.py",
      "        self.clip_critic()\n        self.critic_opt.step()\n", "        self.clip_critic()\n", UPDATE),
    m("update.td_target_online_actor", "the TD target's next action from the online actor",
      "fle/algos/maddpg.py",
      'target=cfg.target_action == "target").action\n            q_next = self.q(self.critic_target, batch.next_obs, next_act)\n',
      'target=False).action\n            q_next = self.q(self.critic_target, batch.next_obs, next_act)\n',
      UPDATE),
    m("update.td_target_online_critic", "the TD target from the online critic", "fle/algos/maddpg.py",
      "q_next = self.q(self.critic_target, batch.next_obs, next_act)\n        q =",
      "q_next = self.q(self.critic, batch.next_obs, next_act)\n        q =", UPDATE),
    m("update.critic_reads_next_obs", "Q(s', a) fitted instead of Q(s, a)", "fle/algos/maddpg.py",
      "q = self.q(self.critic, batch.obs, batch.act)\n        c = self.critic_step(",
      "q = self.q(self.critic, batch.next_obs, batch.act)\n        c = self.critic_step(", UPDATE),
    m("update.gamma_ignored", "the critic loss gets gamma = 1", "fle/algos/maddpg.py",
      "c = critic_loss(q, q_next, reward, done, self.cfg.gamma)",
      "c = critic_loss(q, q_next, reward, done, 1.0)", UPDATE),
    m("update.actor_grad_steps_critic", "the actor loss's gradient reaches the critic and steps it",
      "fle/algos/maddpg.py", "critic weight gradients.\n        self.critic.requires_grad_(False)\n",
      "critic weight gradients.\n", UPDATE,
      more=(("        self.clip_actor()\n        self.actor_opt.step()\n",
             "        self.clip_actor()\n        self.actor_opt.step()\n        self.critic_opt.step()\n"),)),
    m("update.reward_norm_ignored", "rewards never divided by their running std", "fle/algos/maddpg.py",
      "return rew / (self.reward_std.std + 1e-8)", "return rew", UPDATE),
    m("update.critic_clip_skipped", "the critics' gradients never clipped", "fle/algos/maddpg.py",
      "        c.loss.backward()\n        self.clip_critic()\n", "        c.loss.backward()\n", UPDATE),
    m("update.actor_clip_skipped", "the actors' (and commander's) gradients never clipped", "fle/algos/maddpg.py",
      "        self.clip(self.per_agent_nets(), self.shared_modules())", "        pass", UPDATE),
    m("update.actor_target_frozen", "the actor target never soft-updated", "fle/algos/maddpg.py",
      "soft_update(self.actor_target, self.actor, self.cfg.tau)", "pass", UPDATE),
    m("update.critic_target_reversed", "the soft update of the critic copies target into online",
      "fle/algos/maddpg.py", "soft_update(self.critic_target, self.critic, self.cfg.tau)",
      "soft_update(self.critic, self.critic_target, self.cfg.tau)", UPDATE),
    m("update.soft_update_one_minus_tau", "Eq. 10 with 1 - tau", "fle/nets.py",
      "torch._foreach_lerp_(t, s, tau)", "torch._foreach_lerp_(t, s, 1 - tau)", UPDATE),
    # -- FLE (Eq. 4-6, 9) --------------------------------------------------------------------
    m("fle.target_from_online_commander", "z' for the TD target from the online commander", "fle/algos/fle.py",
      "commander = (self.actor_target if target else self.actor).commander", "commander = self.actor.commander",
      UPDATE),
    m("fle.commander_target_frozen", "the commander's target never soft-updated (hidden from the actor's "
      "parameters, so that Eq. 10 skips it)", "fle/algos/fle.py",
      "        self.commander = Commander(cfg, n_agents * obs_dim)\n",
      '        object.__setattr__(self, "commander", Commander(cfg, n_agents * obs_dim))\n', UPDATE),
    m("fle.kl_not_backpropagated", "the KL term of Eq. 9 logged but dropped from the backward pass",
      "fle/algos/fle.py", "return cmd.kl_term, logs", "return 0.0 * cmd.kl_term, logs", UPDATE),
    m("fle.one_eps_per_batch", "one eps for the whole batch instead of one per sampled state", "fle/algos/fle.py",
      "eps_shape = (b, 1 if self.shared_latent else n, self.cfg.latent_dim)",
      "eps_shape = (1, 1 if self.shared_latent else n, self.cfg.latent_dim)",
      UPDATE, "-k", "identical_states or two_updates"),
    m("fle.latent_not_shared", "every agent draws its own eps in FLE", "fle/algos/fle.py",
      "eps_shape = (b, 1 if self.shared_latent else n,", "eps_shape = (b, n,", ALGOS, "-k", "latent_shared"),
    m("fle.path_term_not_averaged", "z_g's gradient not scaled by 1/N (a sum over agents, not Eq. 9's mean)",
      "fle/algos/fle.py", 'else 1.0 / self.n_agents', "else 1.0", UPDATE),
    m("fle.commander_lr_ignored", "the commander always at actor_lr", "fle/algos/fle.py",
      "return self.cfg.commander_lr if self.cfg.commander_lr is not None else self.cfg.actor_lr",
      "return self.cfg.actor_lr", UPDATE, "-k", "learning_rate"),
    m("fle.sigma_is_variance", "z_g = mu + exp(log_var) * eps instead of sigma = exp(log_var / 2)",
      "fle/algos/fle.py", "z_g = mu.unsqueeze(1) + torch.exp(0.5 * log_var)",
      "z_g = mu.unsqueeze(1) + torch.exp(log_var)", UPDATE),
    m("fle.target_latent_is_mean", "z' = mu' in the TD target instead of a sample", "fle/algos/fle.py",
      'mean=(latent == "mean"))', 'mean=(latent == "mean" or target))', UPDATE),
    m("fle.eval_mean_samples", "--latent mean still samples z_g", "fle/algos/fle.py",
      'mean=(latent == "mean"))', "mean=False)", ALGOS, "-k", "eval_mean"),
    # -- the losses ------------------------------------------------------------------------
    m("losses.no_termination", "the TD target bootstraps through terminations", "fle/losses.py",
      "not_done = 1.0 - (done if", "not_done = 1.0 + 0 * (done if", LOSSES),
    m("losses.target_not_detached", "the TD target keeps its graph (y not a constant)", "fle/losses.py",
      "y = td_target(reward, q_next, done, gamma).detach()", "y = td_target(reward, q_next, done, gamma)", LOSSES),
    m("losses.kl_sign", "KL with + log_var", "fle/losses.py",
      "mu.pow(2) + log_var.exp() - 1.0 - log_var", "mu.pow(2) + log_var.exp() - 1.0 + log_var", LOSSES),
    m("losses.actor_ascends_minus_q", "the actor loss is +Q", "fle/losses.py",
      "return ActorLoss(-q_pi.mean(0).sum(), q_pi)", "return ActorLoss(q_pi.mean(0).sum(), q_pi)", LOSSES),
    m("losses.commander_sums_agents", "Eq. 9's path term summed, not averaged, over agents", "fle/losses.py",
      "-q_pi.mean(1).mean() + beta * kl", "-q_pi.sum(1).mean() + beta * kl", LOSSES, ALGOS, "-k", "commander"),
    m("losses.running_std_no_cross_term", "Chan's update without the between-chunk term", "fle/algos/maddpg.py",
      "self.m2 += var * n + delta * delta * self.count * n / total", "self.m2 += var * n", LOSSES, "-k", "running_std"),
    # -- exploration noise -----------------------------------------------------------------
    m("noise.ou_never_reset", "OUNoise.reset does nothing", "fle/algos/exploration.py",
      "self.x[mask] = 0.0", "pass", LOOP, "-k", "ou_noise"),
    m("noise.ou_random_walk", "OU noise without mean reversion", "fle/algos/exploration.py",
      "self.x += -self.theta * self.x + sigma", "self.x += sigma", LOOP, "-k", "ou_noise"),
    m("noise.anneal_frozen", "the annealed noise scale never moves", "fle/algos/exploration.py",
      "self.steps += self.x.shape[0]", "pass", LOOP, "-k", "ou_noise"),
    # -- the loop --------------------------------------------------------------------------
    m("loop.term_trunc_merged", "terminations and truncations merged before the buffer", "fle/training.py",
      "self.buffer.add(obs, act, res.reward, terminal, res.truncated, res.final_obs)",
      "self.buffer.add(obs, act, res.reward, res.terminated | res.truncated, res.truncated, res.final_obs)", LOOP),
    m("loop.noise_for_every_algorithm", "action noise added to FLE's actions too", "fle/algos/fle.py",
      "return a[:len(obs)], a[len(obs):]",
      "return np.clip(a[:len(obs)] + np.random.default_rng().normal(0, 0.2, a[len(obs):].shape), -1, 1), "
      "a[len(obs):]", LOOP),
    m("loop.noise_for_none", "no algorithm gets OU noise", "fle/algos/maddpg.py",
      "return with_noise(act, self.noise), act", "return act, act", LOOP),
    m("loop.noise_never_reset", "the noise never reset at an episode end", "fle/algos/maddpg.py",
      "self.noise.reset(done)", "pass", LOOP),
    m("loop.obs_not_advanced", "obs = next_obs forgotten", "fle/training.py",
      "return res.obs  # obs = next_obs", "return obs  # obs = next_obs", LOOP),
    m("loop.episode_return_not_reset", "an episode's return carries into the next", "fle/training.py",
      "self.ep_return[done] = 0.0", "pass", LOOP),
    m("loop.reward_std_not_fed", "the reward normaliser never sees a reward", "fle/algos/maddpg.py",
      "self.reward_std.update(reward)", "pass", LOOP),
    m("loop.learning_starts_ignored", "updates from the first iteration", "fle/training.py",
      "if c.env_steps >= cfg.learning_starts and", "if True and", LOOP, "-k", "schedule"),
    m("loop.one_update_per_round", "updates_per_round ignored", "fle/training.py",
      "for _ in range(cfg.updates_per_round):", "for _ in range(1):", LOOP, "-k", "schedule"),
    # -- the replay buffer -----------------------------------------------------------------
    m("buffer.side_table_stuck", "the truncation side table never grows past its first size", "fle/buffer.py",
      "and len(self.side_obs) < self.side_max:", "and len(self.side_obs) < 16:", BUFFER),
    m("buffer.newest_row_sampled", "the newest row (no successor yet) can be sampled", "fle/buffer.py",
      "k = rng.integers(1, self.size, size=batch_size)", "k = rng.integers(0, self.size, size=batch_size)", BUFFER),
    m("buffer.truncation_final_obs_ignored", "after a truncation the next episode's first obs is used",
      "fle/buffer.py", "if tr.any():", "if False:", BUFFER),
    m("buffer.side_next_not_restored", "a restored buffer restarts its side table at 0", "fle/buffer.py",
      'size, int(state["side_next"])', 'size, 0', BUFFER),
    # -- checkpoints and resume ------------------------------------------------------------
    m("ckpt.unpickles_code", "load_checkpoint without weights_only", "fle/runs.py",
      'torch.load(path, map_location="cpu", weights_only=True)',
      'torch.load(path, map_location="cpu", weights_only=False)', "tests/test_reliability.py", "-k", "pickled"),
    m("ckpt.resume_skips_torch_rng", "a resume that does not restore torch's RNG", "fle/training.py",
      'torch.set_rng_state(state["rng"]["torch"])', "pass", *RESUME),
    m("ckpt.resume_skips_numpy_rng", "a resume that does not restore the NumPy generator", "fle/training.py",
      'loop.rng.bit_generator.state = state["rng"]["numpy"]', "pass", *RESUME),
    m("ckpt.resume_skips_noise", "a resume that restarts the OU processes at 0", "fle/training.py",
      'loop.learner.noise.load_state_dict(state["noise"])', "pass", *RESUME),
    m("ckpt.resume_skips_buffer", "a resume with an empty replay buffer", "fle/training.py",
      'loop.buffer.load_state_dict(state["buffer"])', "pass", *RESUME),
    m("ckpt.resume_keeps_later_rows", "rows logged after the checkpoint kept, then logged again",
      "fle/training.py", "truncate_metrics(run.metrics, loop.c.env_steps)", "pass", *RESUME),
    m("ckpt.replay_limit_ignored", "the replay buffer saved whatever replay_max_mb says", "fle/training.py",
      "loop.buffer.filled_nbytes() <= cfg.replay_max_mb * 2**20", "True", "tests/test_reliability.py", "-k", "replay_max_mb"),
    # -- environments ----------------------------------------------------------------------
    m("env.multiwalker_time_limit_terminates", "Multi-Walker's time limit reported as a termination",
      "fle/envs/multiwalker.py", "        return obs, rew, False, truncated\n",
      "        return obs, rew, truncated, False\n", "tests/test_multiwalker.py"),
    m("env.multiwalker_v9_limit_unfixed", "PettingZoo v9's time limit left as a termination",
      "fle/envs/multiwalker.py", "term = {a: bool(base.last_dones[index[a]]) for a in term}", "pass",
      "tests/test_multiwalker.py"),
    m("env.turnplate_signed_reward", "Turnplate rewards one direction only", "fle/envs/turnplate.py",
      "speed = np.abs(self.omega) / s.max_speed", "speed = self.omega / s.max_speed", "tests/test_games.py"),
    m("env.turnplate_episode_one_longer", "Turnplate's time limit one step late", "fle/envs/turnplate.py",
      "truncated = self.t >= s.max_steps", "truncated = self.t > s.max_steps", "tests/test_games.py"),
    m("env.two_cars_collision_free", "a collision costs nothing", "fle/envs/two_cars.py",
      "np.where(passes, s.pass_reward, s.collision_reward)", "np.where(passes, s.pass_reward, 0.0)",
      "tests/test_games.py"),
    m("env.waterworld_exact_is_at_least", "the 'exact' capture rule accepts more pursuers", "fle/envs/waterworld.py",
      "else food_n == self.n_coop", "else food_n >= self.n_coop", "tests/test_waterworld.py"),
    m("env.waterworld_poison_free", "poison costs nothing", "fle/envs/waterworld.py",
      "value[self._poison] = s.poison_reward * hit", "value[self._poison] = 0.0 * hit", "tests/test_waterworld.py"),
    # -- the latent's diagnostics and exploration (issue 12) ------------------------------------
    m("latent.z_spread_over_states", "fle/z_spread measured over states at the mean, not over z_g",
      "fle/diagnostics.py", 'return {"fle/z_spread": sampled.std(1).mean().item(),',
      'return {"fle/z_spread": at_mean.std(0).mean().item(),', "tests/test_latent.py", "-k", "recover_known"),
    m("latent.saturation_threshold", "saturation counted from 0.98", "fle/diagnostics.py",
      "(sampled.abs() > SATURATED)", "(sampled.abs() >= 0.98)", "tests/test_latent.py", "-k", "recover_known"),
    m("latent.explore_against_zero", "FLE's exploration measured against the action at z_g = 0",
      "fle/algos/fle.py", "torch.cat([z_g, mu.unsqueeze(1).expand_as(z_g)])", "torch.cat([z_g, torch.zeros_like(z_g)])",
      "tests/test_latent.py", "-k", "explores_by_what"),
    m("update.partners_not_detached", "partners from their policies carry Q_i's gradient to their actors",
      "fle/algos/maddpg.py", "else out.action.detach()", "else out.action", "tests/test_latent.py", "-k",
      "moves_only_the_actor"),
    # -- the agent-by-agent update (issue 26) ---------------------------------------------------
    m("sequential.step_count_frozen", "an agent's Adam step count never advances after its round",
      "fle/algos/sequential.py", 'opt.state[net.flat]["step"] += 1', 'opt.state[net.flat]["step"] += 0',
      "tests/test_latent.py", "-k", "equals_the_one_it_replaced"),
    m("sequential.first_step_not_restored", "Adam's first step moves every agent's weights, not agent i's alone",
      "fle/algos/sequential.py", "            now.copy_(before)\n", "", "tests/test_latent.py", "-k",
      "equals_the_one_it_replaced or one_groups_step"),
    # -- config layers -------------------------------------------------------------------------
    m("config.recipe_over_the_file", "the recipe overrides the file, the flags and --set", "fle/config.py",
      "{**PRESETS[preset], **RECIPES[recipe], **merged,", "{**PRESETS[preset], **merged, **RECIPES[recipe],",
      "tests/test_latent.py", "-k", "recipe"),
    m("config.named_recipe_ignored", "a named recipe yields to the preset's own", "fle/config.py",
      'recipe = merged.get("recipe") or PRESETS[preset]["recipe"]', 'recipe = PRESETS[preset]["recipe"]',
      "tests/test_latent.py", "-k", "recipe"),
    m("config.identity_reads_unread", "a setting the algorithm does not read splits a run's identity",
      "fle/config.py", "if k not in NOT_IDENTITY and k not in unread}", "if k not in NOT_IDENTITY}",
      "tests/test_latent.py", "-k", "identity"),
    m("config.legacy_true_read_as_text", "a run made with algo_defaults: true reads as the paper's text",
      "fle/runs.py", 'return "fle" if settings.get(LEGACY_KEY) in (True, "true") else "text"', 'return "text"',
      "tests/test_latent.py", "-k", "before_recipes"),
    # -- report --------------------------------------------------------------------------------
    m("report.band_biased_std", "the curves' standard error from the biased std", "fle/analysis/runs.py",
      "ys.std(0, ddof=1) / math.sqrt(len(ys))", "ys.std(0) / math.sqrt(len(ys))",
      # a node id: the copy holds no configs/ or results/, which other report tests read
      "tests/test_report.py::test_curve_bands_are_the_mean_and_standard_error_over_seeds_by_hand"),
    m("report.defaults_row_against_paper_fle_indep", "Table 1's row with fle's defaults tests FLE against "
      "FLE w/o sharing as the paper states it", "fle/analysis/tables.py",
      "defaults[FLE], {a: defaults.get(a, a) for a in others})", "defaults[FLE], {a: a for a in others})",
      "tests/test_report.py::test_paper_table_adds_the_arms_with_fles_defaults_where_they_ran"),
    # -- sweep ---------------------------------------------------------------------------------
    m("sweep.algos_added_to_every_grid", "--algos adds its algorithms to grids that list others",
      "fle/sweep.py", "return [a for a in algos if a in listed] if args.algos is not None and listed else algos",
      "return algos", "tests/test_sweep.py::test_algos_picks_among_the_algorithms_each_grid_lists"),
]

# Edits that cannot change what the code computes, so no test can catch them: each with the
# reason. ``--equivalent`` runs them too, to show that they survive.
EQUIVALENT = [
    (m("buffer.truncation_flag_unmasked", "a row both terminated and truncated also keeps a final obs",
       "fle/buffer.py", "self.trunc[t] = truncated & ~terminated", "self.trunc[t] = truncated", BUFFER, LOOP),
     "where both flags are set the row is terminated (done = 1), so its next observation is never "
     "used; the side table only gains an unused entry"),
    (m("update.critic_not_frozen", "the critic not frozen during the actor's backward pass", "fle/algos/maddpg.py",
       "critic weight gradients.\n        self.critic.requires_grad_(False)\n", "critic weight gradients.\n", UPDATE),
     "the critic then accumulates the actor loss's gradient after its own optimiser step, and the "
     "next update's zero_grad(set_to_none=True) discards it before any step reads it: only compute is lost"),
]


def apply(copy_root: Path, mutant: Mutant) -> str | None:
    path = copy_root / mutant.file
    text = path.read_text()
    for old, new in mutant.edits:
        count = text.count(old)
        if count != 1:
            return f"edit text found {count} times in {mutant.file}: {old.strip()[:60]!r}"
        text = text.replace(old, new)
    path.write_text(text)
    return None


def run_tests(copy_root: Path, tests: tuple[str, ...], timeout: float) -> tuple[int | None, float]:
    env = {**os.environ, "PYTHONPATH": str(copy_root), "PYTHONDONTWRITEBYTECODE": "1"}
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-p", "no:randomly", *tests]
    t0 = time.perf_counter()
    try:
        rc = subprocess.run(cmd, cwd=copy_root, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            timeout=timeout).returncode
    except subprocess.TimeoutExpired:
        rc = None
    return rc, time.perf_counter() - t0


def snapshot(tmp: Path) -> Path:
    """The package and tests as they are when the run starts (later edits do not leak in)."""
    dst = tmp / "pristine"
    dst.mkdir()
    # what tests read besides the package: docs/design.md's list of FLE's hooks (tests/test_algos.py),
    # the sweep specs under configs/
    for name in ("fle", "tests", "docs", "configs"):
        shutil.copytree(ROOT / name, dst / name, ignore=shutil.ignore_patterns("__pycache__"))
    # the committed runs' configs and records, which tests/test_reliability.py resolves again
    shutil.copytree(ROOT / "results", dst / "results", ignore=lambda d, names: [
        n for n in names if not (Path(d, n).is_dir() or n in ("config.yaml", "run.json"))])
    shutil.copy(ROOT / "pyproject.toml", dst / "pyproject.toml")
    return dst


def fresh_copy(pristine: Path) -> Path:
    dst = pristine.parent / "tree"
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(pristine, dst)
    return dst


def check_isolation(copy_root: Path) -> None:
    """The tests must import the copy, not the installed package."""
    env = {**os.environ, "PYTHONPATH": str(copy_root)}
    out = subprocess.run([sys.executable, "-c", "import fle; print(fle.__file__)"], cwd=copy_root, env=env,
                         capture_output=True, text=True, check=True).stdout.strip()
    if not Path(out).resolve().is_relative_to(copy_root.resolve()):
        sys.exit(f"mutants: the tests would import {out}, not the copy; cannot run")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="run the mutants whose name starts with this prefix")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--check", action="store_true", help="only check that every edit still applies (no tests)")
    ap.add_argument("--equivalent", action="store_true", help="also run the equivalent mutants (they must survive)")
    ap.add_argument("--timeout", type=float, default=600.0,
                    help="seconds per mutant before it is given up as a timeout (not counted as caught)")
    args = ap.parse_args(argv)
    chosen = [mu for mu in MUTANTS if mu.name.startswith(args.only)]
    if args.list:
        for mu in chosen:
            print(f"{mu.name:42s} {mu.what}")
        return 0
    if not chosen:
        print(f"mutants: no mutant name starts with '{args.only}'", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="fle-mutants-") as tmp:
        pristine = snapshot(Path(tmp))
        if args.check:
            stale = [(mu.name, p) for mu in chosen + [e for e, _ in EQUIVALENT] if (p := apply(fresh_copy(pristine), mu))]
            for name, problem in stale:
                print(f"{name}: STALE: {problem}")
            print(f"{len(chosen) + len(EQUIVALENT) - len(stale)} edits apply, {len(stale)} stale")
            return 1 if stale else 0
        root = fresh_copy(pristine)
        check_isolation(root)
        # The unmutated code must pass every test a mutant will be judged by.
        baseline = sorted({t for mu in chosen for t in mu.tests if t.startswith("tests/")})
        rc, secs = run_tests(root, tuple(baseline), args.timeout * 2)
        if rc != 0:
            print(f"mutants: the unmutated tests fail ({' '.join(baseline)}); fix them first", file=sys.stderr)
            return 1
        print(f"baseline: {len(baseline)} test files pass on the unmutated copy ({secs:.0f} s)\n")
        print(f"{'mutant':42s} {'result':9s} {'s':>5s}  what it plants")
        results = []
        for mu in chosen:
            root = fresh_copy(pristine)
            problem = apply(root, mu)
            if problem:
                result, secs = "STALE", 0.0
            else:
                rc, secs = run_tests(root, mu.tests, args.timeout)
                # 1: a test failed; 2: collection failed (e.g. the mutant does not import);
                # 0: all passed; 5: no test selected (a mistake in the mutant's test list).
                result = {1: "caught", 2: "no-import", None: "timeout", 0: "SURVIVED", 5: "SURVIVED"}.get(rc, "ERROR")
            results.append((mu, result))
            print(f"{mu.name:42s} {result:9s} {secs:5.0f}  {mu.what}" + (f"  [{problem}]" if problem else ""),
                  flush=True)
        equivalent_results = {}
        for mu, _ in EQUIVALENT if args.equivalent else ():
            root = fresh_copy(pristine)
            problem = apply(root, mu)
            rc = None if problem else run_tests(root, mu.tests, args.timeout)[0]
            equivalent_results[mu.name] = problem or ("survived, as expected" if rc == 0 else f"CAUGHT (exit {rc})")
    # A timeout is not counted as caught: on a busy machine a slow test is not a failing one.
    caught = sum(r in ("caught", "no-import") for _, r in results)
    stale = sum(r == "STALE" for _, r in results)
    print(f"\nscore: {caught}/{len(results)} mutants caught" + (f" ({stale} stale)" if stale else ""))
    print(f"equivalent mutants (no test can tell them apart, see EQUIVALENT): {len(EQUIVALENT)}")
    for mu, why in EQUIVALENT:
        print(f"  {mu.name}: {why}" + (f" [{equivalent_results[mu.name]}]" if mu.name in equivalent_results else ""))
    return 0 if caught == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
