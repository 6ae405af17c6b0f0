"""The latent study's rule for the `fle` defaults (docs/latent.md, "How the `fle` defaults are
chosen", fixed before any result was looked at), applied to a report made against FLE as the
paper states it:

    fle report runs/latent --out results/latent/vs_fle --baseline fle
    python scripts/latent_defaults.py results/latent/vs_fle/summary.csv [--out FILE.md]

An FLE arm is *better* than the baseline arm on a setting when its final return is higher with
Welch's p < 0.05, *worse* when lower with p < 0.05. The pick is the arm better on the most
settings and worse on none; ties go to the higher mean `fle/z_spread` (the mean over the
settings of the arm's per-setting mean). If no arm is better anywhere, the defaults stay the
baseline's. Only FLE arms are candidates (MADDPG arms are not a setting of `fle`). A setting in
which the arms have unequal seeds (one still running, say) is left out and named: counted, it
would compare arms over different sets of settings.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

ALPHA = 0.05


def number(text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def read_summary(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    need = {"env", "agents", "env_preset", "arm", "algo", "seeds", "mean", "fle/z_spread mean", "baseline", "p"}
    missing = sorted(need - set(rows[0] if rows else ()))
    if missing:
        raise ValueError(f"'{path}' is not an `fle report` summary.csv (no column '{missing[0]}')")
    return rows


def setting_of(row: dict) -> str:
    preset = f" {row['env_preset']}" if row["env_preset"] not in ("", "paper") else ""
    return f"{row['env']}{preset} N={row['agents']}"


def verdicts(rows: list[dict]) -> tuple[str, dict[str, dict], list[str], list[str]]:
    """(the baseline arm, per FLE arm its better/worse settings and z spreads, the settings
    counted, the settings left out for unequal seeds)."""
    baselines = {r["baseline"] for r in rows}
    if len(baselines) != 1:
        raise ValueError(f"the summary compares against {sorted(baselines)}; make it with one --baseline")
    base = baselines.pop()
    every = sorted({setting_of(r) for r in rows})
    uneven = [s for s in every if len({r["seeds"] for r in rows if setting_of(r) == s}) > 1]
    settings = [s for s in every if s not in uneven]
    rows = [r for r in rows if setting_of(r) in settings]
    means = {(setting_of(r), r["arm"]): number(r["mean"]) for r in rows}
    arms: dict[str, dict] = {}
    for r in rows:
        if r["algo"] != "fle" or r["arm"] == base:
            continue
        a = arms.setdefault(r["arm"], {"better": [], "worse": [], "z_spread": []})
        s, p = setting_of(r), number(r["p"])
        a["z_spread"].append(number(r["fle/z_spread mean"]))
        if p < ALPHA:
            a["better" if number(r["mean"]) > means.get((s, base), math.nan) else "worse"].append(s)
    return base, arms, settings, uneven


def mean_z(arm: dict) -> float:
    z = [v for v in arm["z_spread"] if not math.isnan(v)]
    return sum(z) / len(z) if z else -math.inf


def pick(base: str, arms: dict[str, dict]) -> str:
    """The rule: most settings better, none worse, ties to the higher mean z spread."""
    eligible = [a for a, v in arms.items() if v["better"] and not v["worse"]]
    if not eligible:
        return base
    return max(eligible, key=lambda a: (len(arms[a]["better"]), mean_z(arms[a])))


def markdown(base: str, arms: dict[str, dict], settings: list[str], uneven: list[str]) -> str:
    chosen = pick(base, arms)
    lines = [f"Against `{base}` on {len(settings)} settings ({', '.join(settings)}); better / worse: "
             f"Welch's p < {ALPHA} with a higher / lower mean final return.", ""]
    if uneven:
        lines += [f"Left out, the arms having unequal seeds there: {', '.join(uneven)}.", ""]
    lines += ["| arm | better on | worse on | mean z_spread |", "| --- | --- | --- | --- |"]
    order = sorted(arms, key=lambda a: (-len(arms[a]["better"]), len(arms[a]["worse"]), -mean_z(arms[a]), a))
    for a in order:
        v = arms[a]
        lines.append(f"| `{a}`{' (pick)' if a == chosen else ''} | {', '.join(v['better']) or '-'} | "
                     f"{', '.join(v['worse']) or '-'} | {mean_z(v):.3f} |")
    lines += ["", f"The rule picks **`{chosen}`**" + (" (no arm is better anywhere: the defaults stay)."
                                                      if chosen == base else ".")]
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("summary", type=Path, help="summary.csv of `fle report ... --baseline fle`")
    p.add_argument("--out", type=Path, help="also write the table here (Markdown)")
    args = p.parse_args(argv)
    try:
        text = markdown(*verdicts(read_summary(args.summary)))
    except (OSError, ValueError) as exc:
        print(f"latent_defaults: {exc}", file=sys.stderr)
        return 2
    print(text, end="")
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
