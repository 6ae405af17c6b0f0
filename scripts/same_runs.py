"""Are two sets of runs the same runs? Compares the metrics.csv of every run folder found under
A with the run folder at the same relative path under B, every column but the wall-clock ones
(``wall_s``, ``steps_per_s``), value for value as written. The check behind "a rerun reproduces
the committed runs bit for bit" (CPU float results are exact on one CPU vendor at one commit).

    python scripts/same_runs.py A_DIR B_DIR [--points POINT ...] [--shared-columns]

``--shared-columns`` compares only the columns both files have (a rerun at a later commit that
logs more statistics) and names the ones left out.

Prints one line per run (identical, or the first row and column that differ) and exits 0 when
every run of A has an identical twin in B, 1 when one differs or has none, 2 on bad input.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

CLOCK = frozenset({"wall_s", "steps_per_s"})


def rows(path: Path) -> tuple[list[str], list[dict]]:
    with path.open(newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        return list(reader.fieldnames or []), list(reader)


def difference(a: Path, b: Path, shared: bool = False) -> str | None:
    """None where the two metrics.csv agree outside the clock columns; else where they first part.
    ``shared``: only the columns both have are compared."""
    cols_a, rows_a = rows(a)
    cols_b, rows_b = rows(b)
    if shared:
        cols_a = [c for c in cols_a if c in cols_b]
    elif cols_a != cols_b:
        return f"columns differ ({len(cols_a)} against {len(cols_b)})"
    for i, (ra, rb) in enumerate(zip(rows_a, rows_b)):
        for c in cols_a:
            if c not in CLOCK and ra[c] != rb[c]:
                return f"row {i + 1} (env_steps {ra.get('env_steps')}), {c}: {ra[c]} against {rb[c]}"
    if len(rows_a) != len(rows_b):
        return f"{len(rows_a)} rows against {len(rows_b)}"
    return None


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("a", help="a folder of run folders (a sweep or its committed copy)")
    p.add_argument("b", help="the folder to compare with, laid out alike")
    p.add_argument("--points", nargs="+", help="only the runs under these point folders of A")
    p.add_argument("--shared-columns", action="store_true",
                   help="compare only the columns both metrics.csv have, naming those left out")
    args = p.parse_args(argv)
    a, b = Path(args.a), Path(args.b)
    for d, flag in ((a, "A_DIR"), (b, "B_DIR")):
        if not d.is_dir():
            print(f"same_runs: {flag} '{d}' is not a folder", file=sys.stderr)
            return 2
    found = sorted(m.parent for m in a.rglob("metrics.csv"))
    if args.points:
        found = [r for r in found if r.relative_to(a).parts[0] in args.points]
    if not found:
        print(f"same_runs: no run folder (with a metrics.csv) under '{a}'"
              + (f" in the points {', '.join(args.points)}" if args.points else ""), file=sys.stderr)
        return 2
    same = True
    for run in found:
        rel = run.relative_to(a)
        twin = b / rel / "metrics.csv"
        if not twin.is_file():
            print(f"{rel}: no such run under B")
            same = False
            continue
        diff = difference(run / "metrics.csv", twin, args.shared_columns)
        verdict = "identical" if diff is None else diff
        if args.shared_columns:
            only = sorted(set(rows(run / "metrics.csv")[0]) ^ set(rows(twin)[0]))
            verdict += f" (left out, in one file only: {', '.join(only) or 'none'})"
        print(f"{rel}: {verdict}")
        same &= diff is None
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
