"""The wall before the cure (issue 28): what each exploration scheme finds with a zero or an
untrained policy, on Waterworld (exact joint capture), Turnplate and Two Cars, through `fle probe`'s
own function; `--suite vmas` does the same on VMAS's coordination tasks (issue 29). Writes a
Markdown table and the probes' summaries as JSON.

    python scripts/exploration_wall.py --out results/coordinated
    python scripts/exploration_wall.py --suite vmas --out results/vmas
    python scripts/exploration_wall.py --suite offsets --out results/coordinated/offsets

`--suite offsets` asks how alike the agents' mean actions must be for a shared push to find the
joint capture: broadcast OU on top of a zero policy biased by a constant action per agent
(`fle probe --offset G`, N(0, G^2) per component), Waterworld N = 5 and 10.

Every row is one `fle probe ENV --agents N --episodes E --seed 0 ...` (its arguments in the
table), so any row can be rerun alone from the command line.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from fle.probe import probe
from fle.system import cpu_model
from fle.training import make_config

# (env, agents, episodes, the task statistic that says the reward was found)
SETTINGS = [("waterworld", 2, 16, "captures"), ("waterworld", 5, 16, "captures"),
            ("waterworld", 10, 16, "captures"), ("turnplate", 5, 512, "turned"),
            ("turnplate", 10, 512, "turned"), ("two_cars", 2, 512, "passed")]
# VMAS's tasks shape their reward densely, so the return is the statistic; Balance's episode ends
# when the package touches the ground (its length says how long the team kept it up), Give Way's
# final_rew is paid when both agents reach their goals. The scenarios' defaults, horizon 100.
VMAS_SETTINGS = [("vmas:transport", 2, 16, "return"), ("vmas:transport", 4, 16, "return"),
                 ("vmas:transport", 8, 16, "return"), ("vmas:wheel", 4, 16, "return"),
                 ("vmas:balance", 4, 16, "steps"), ("vmas:give_way", 2, 16, "final_rew")]
COORDINATED = {"mi_coef": 1.0, "latent_skip": 0.5, "latent_corr": 0.85, "out_init": 0.003}
# (label, scheme, algo, settings)
SCHEMES = [
    ("zero policy + independent OU", "ou", "maddpg", {"ou_corr": 0.0}),
    ("zero policy + OU, rho 0.5", "ou", "maddpg", {"ou_corr": 0.5}),
    ("zero policy + broadcast OU", "ou", "maddpg", {"ou_corr": 1.0}),
    ("MADDPG, independent OU", "algo", "maddpg", {}),
    ("MADDPG, broadcast OU", "algo", "maddpg", {"ou_corr": 1.0}),
    ("MADDPG, broadcast OU, out_init 0.003", "algo", "maddpg", {"ou_corr": 1.0, "out_init": 0.003}),
    ("FLE (paper's text)", "algo", "fle", {}),
    ("FLE, latent_corr 0.85", "algo", "fle", {"latent_corr": 0.85}),
    ("FLE, latent_skip 0.5 + out_init 0.003 (eps white)", "algo", "fle", {"latent_skip": 0.5, "out_init": 0.003}),
    ("FLE, latent_skip 0.5 + latent_corr 0.85 (no out_init)", "algo", "fle", {"latent_skip": 0.5, "latent_corr": 0.85}),
    ("FLE coordinated (skip + corr + out_init)", "algo", "fle", COORDINATED),
]
VMAS_SCHEMES = [SCHEMES[i] for i in (0, 2, 3, 6, 10)]  # independent and broadcast OU, MADDPG, both FLEs
# (label, scheme, algo, settings, the zero policy's per-agent offset): an offset of G gives agents'
# mean actions an act_gap of 1.1-1.2 G (two components, N = 5-10)
OFFSETS = (0.0, 0.001, 0.003, 0.01, 0.03, 0.1, 0.3)
OFFSET_SCHEMES = [(f"zero policy offset {g:g} + broadcast OU", "ou", "maddpg", {"ou_corr": 1.0}, g) for g in OFFSETS]
OFFSET_SETTINGS = [("waterworld", 5, 16, "captures"), ("waterworld", 10, 16, "captures")]
SUITES = {"coordinated": (SETTINGS, SCHEMES), "vmas": (VMAS_SETTINGS, VMAS_SCHEMES),
          "offsets": (OFFSET_SETTINGS, OFFSET_SCHEMES)}


def command(env, n, episodes, scheme, algo, sets, offset=0.0) -> str:
    parts = [f"fle probe {env} --agents {n} --episodes {episodes} --explore {scheme}"]
    if scheme == "algo":
        parts.append(f"--algo {algo}")
    parts += [f"--set {k}={v}" for k, v in sets.items()]
    if offset:
        parts.append(f"--offset {offset:g}")
    return " ".join(parts)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="folder for wall.md and wall.json")
    ap.add_argument("--suite", choices=tuple(SUITES), default="coordinated", help="which settings (default coordinated)")
    args = ap.parse_args()
    settings, schemes = SUITES[args.suite]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows, t0 = [], time.time()
    for env, n, episodes, stat in settings:
        for label, scheme, algo, sets, *offset in schemes:
            cfg = make_config({"env": env, "agents": n, "algo": algo, "seed": 0, "recipe": "text"}, sets)
            summary = probe(cfg, scheme, episodes, seed=0, offset=offset[0] if offset else 0.0)["summary"]
            rows.append({"env": env, "agents": n, "episodes": episodes, "stat": stat, "label": label,
                         "command": command(env, n, episodes, scheme, algo, sets, *offset), "summary": summary})
            s = summary
            print(f"{env} N={n} {label}: {stat} {s[stat][0]:.3g}, std {s['action_std'][0]:.3f}, "
                  f"corr {s['corr'][0]:.3f}", flush=True)
    machine = cpu_model()
    (out / "wall.json").write_text(json.dumps({"machine": machine, "seconds": round(time.time() - t0), "rows": rows},
                                              indent=1) + "\n")
    lines = ["# The wall: what each exploration scheme finds before any training", "",
             f"`python scripts/exploration_wall.py{'' if args.suite == 'coordinated' else ' --suite ' + args.suite} "
             f"--out {out}` "
             "(`fle probe`, seed 0, the paper env "
             "preset; every FLE and MADDPG row an untrained learner at the `cpu` preset, `recipe: text`). "
             "Mean ± s.e. over the episodes; `found` is the task's own success statistic per episode (Waterworld: "
             "joint captures; Turnplate: share of episodes that turned the plate; Two Cars: share of pairs that "
             "passed; VMAS: the statistic the section names); `std` and `corr` are what exploration adds to the "
             "action (docs/exploration.md); `act_gap` the agents' distance of their episode-mean action from the "
             "team's. "
             f"Measured on {machine}, {time.time() - t0:.0f} s for all rows.", ""]
    for env, n, episodes, stat in settings:
        lines += [f"## {env}, N = {n} ({episodes} episodes; found = {stat})", "",
                  "| exploration | found | return | std | corr | act_gap |", "| --- | --- | --- | --- | --- | --- |"]
        for r in rows:
            if (r["env"], r["agents"]) != (env, n):
                continue
            s = r["summary"]
            lines.append(f"| {r['label']} | {s[stat][0]:.3g} ± {s[stat][1]:.2g} | {s['return'][0]:.4g} ± "
                         f"{s['return'][1]:.2g} | {s['action_std'][0]:.3f} | {s['corr'][0]:.3f} | "
                         f"{s['act_gap'][0]:.3f} |")
        lines.append("")
    (out / "wall.md").write_text("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
