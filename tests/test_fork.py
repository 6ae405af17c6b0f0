"""``fle train --fork``: a new run that continues another run's checkpoint with a changed setting
(the causal tests of docs/exploration.md, "Why the shared push fades")."""

import csv
import json
from pathlib import Path

import pytest
import torch

from conftest import TINY
from fle.cli import main
from fle.config import build_config
from fle.training import make_env, make_learner

SMALL = [*TINY, "--set", "checkpoint_every=100", "--set", "eval_every=100", "--set", "log_every=50"]


def train(out, steps, *extra):
    return main(["train", "--env", "turnplate", "--agents", "2", "--algo", "fle", "--steps", str(steps),
                 "--out", str(out), *SMALL, *extra])


def table(out):
    with open(Path(out) / "metrics.csv") as fh:
        return [{k: v for k, v in r.items() if k not in ("wall_s", "steps_per_s")} for r in csv.DictReader(fh)]


@pytest.fixture(scope="module")
def parent(tmp_path_factory):
    """FLE with the latent-usage term to 300 steps, and the same run to 600 uninterrupted."""
    root = tmp_path_factory.mktemp("fork")
    assert train(root / "parent", 300, "--set", "mi_coef=1") == 0
    assert train(root / "whole", 600, "--set", "mi_coef=1") == 0
    return root


def test_a_fork_without_changes_is_the_uninterrupted_run(parent, tmp_path):
    out = tmp_path / "same"
    assert main(["train", "--fork", str(parent / "parent"), "--out", str(out), "--steps", "600", "--no-progress"]) == 0
    assert table(out) == table(parent / "whole")  # bitwise on CPU, the parent's rows included
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "complete"
    assert record["forked_from"]["env_steps"] == 300 and record["forked_from"]["changed"] == {}
    assert "resumes" not in record
    assert table(parent / "parent")[-1]["env_steps"] == "300"  # the parent is left as it was
    best = torch.load(out / "checkpoints" / "best.pt", weights_only=True)  # the fork's own best
    assert best["counters"]["env_steps"] > 300


@pytest.mark.parametrize("before,key,value,was,dropped,fresh", [
    (1, "mi_coef", 0.0, 1.0, ["latent_regressor"], []),
    (0, "mi_coef", 1.0, 0.0, [], ["latent_regressor"]),
    (1, "mi_reads", "team_mean", "joint", [], ["latent_regressor"]),  # the regressor reads another input
])
def test_a_fork_starts_stops_or_rereads_the_usage_term(parent, tmp_path, before, key, value, was, dropped, fresh):
    src = parent / "parent" if before else tmp_path / "plain"
    if not before:
        assert train(src, 300, "--set", "mi_coef=0") == 0
    out = tmp_path / "fork"
    assert main(["train", "--fork", str(src), "--out", str(out), "--steps", "600", "--set", f"{key}={value}",
                 "--no-progress"]) == 0
    record = json.loads((out / "run.json").read_text())["forked_from"]
    assert record["changed"] == {key: [was, value]}
    assert (record["dropped"], record["fresh"]) == (dropped, fresh)
    state = torch.load(out / "checkpoints" / "latest.pt", weights_only=True)
    regressor = {k: v for k, v in state["learner"]["modules"].items() if k.startswith("latent_regressor.")}
    assert bool(regressor) == (key == "mi_reads" or bool(value))
    rows, before_rows = table(out), table(src)
    # the parent's record, then the fork's own (a column the change adds is empty before the fork)
    assert [{k: r[k] for k in before_rows[0]} for r in rows[:len(before_rows)]] == before_rows
    assert rows[-1]["env_steps"] == "600"
    if before:  # the change acted: the run from the same checkpoint with the term goes elsewhere
        whole = table(parent / "whole")
        assert [r["loss/critic"] for r in rows[-2:]] != [r["loss/critic"] for r in whole[-2:]]


def test_a_forked_learning_rate_is_the_forks_not_the_checkpoints():
    settings = {"env": "turnplate", "agents": 2, "algo": "fle", "mi_coef": 1.0, "actor_hidden": [8],
                "critic_hidden": [8], "commander_hidden": [8], "local_latent_hidden": [4], "latent_dim": 2,
                "local_latent_dim": 2}
    env = make_env(build_config(settings), 1, 0)
    old = make_learner(build_config(settings), env, torch.device("cpu"))
    new = make_learner(build_config({**settings, "actor_lr": 3e-3, "critic_lr": 7e-3}), env, torch.device("cpu"))
    new.load_fork_state(old.full_state())
    assert [g["lr"] for g in new.actor_opt.param_groups] == [3e-3, 3e-3, 3e-3]  # decoder, commander, regressor
    assert [g["lr"] for g in new.critic_opt.param_groups] == [7e-3]
    for a, b in zip(old.state_dict().values(), new.state_dict().values()):
        assert torch.equal(a, b)


@pytest.mark.parametrize("args,message", [
    (["--set", "latent_dim=4"], "latent_dim cannot change in a fork"),
    (["--set", "seed=3"], "seed cannot change in a fork"),
    (["--seed", "3"], "only --out, --set"),
    (["--steps", "300"], "not above the checkpoint's 300 env steps"),
    (["--set", "mi_coef=-1"], "mi_coef"),
])
def test_a_bad_fork_is_one_line_exit_2_and_leaves_no_folder(parent, tmp_path, capsys, args, message):
    out = tmp_path / "bad"
    assert main(["train", "--fork", str(parent / "parent"), "--out", str(out), "--no-progress", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not out.exists()


def test_a_fork_may_start_a_latent_process_the_parent_did_not_have(parent, tmp_path):
    # the parent draws z_g's eps afresh at every step (no process state in its checkpoint)
    out = tmp_path / "held"
    assert main(["train", "--fork", str(parent / "parent"), "--out", str(out), "--steps", "400",
                 "--set", "latent_hold=0", "--no-progress"]) == 0
    record = json.loads((out / "run.json").read_text())["forked_from"]
    assert record["changed"] == {"latent_hold": [1, 0]}
    assert "noise" in torch.load(out / "checkpoints" / "latest.pt", weights_only=True)


def test_a_fork_refuses_what_would_do_nothing_or_harm(parent, tmp_path, capsys):
    assert main(["train", "--fork", str(parent / "parent"), "--out", str(tmp_path / "x"), "--steps", "600",
                 "--set", "ou_sigma=0.5"]) == 2  # FLE explores through z_g: it reads no OU noise
    assert "does not read ou_sigma" in capsys.readouterr().err
    assert main(["train", "--fork", str(parent / "parent"), "--out", str(parent), "--steps", "600",
                 "--overwrite"]) == 2  # would delete the parent with its folder
    assert "a folder holding it" in capsys.readouterr().err
    assert (parent / "parent" / "checkpoints" / "latest.pt").exists()
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    assert main(["train", "--fork", str(parent / "parent"), "--out", str(mine), "--steps", "600"]) == 2
    assert "files in it" in capsys.readouterr().err and (mine / "notes.txt").read_text() == "keep"


def test_a_fork_needs_its_own_folder_and_a_checkpoint(parent, tmp_path, capsys):
    assert main(["train", "--fork", str(parent / "parent"), "--steps", "600"]) == 2
    assert "--fork needs --out" in capsys.readouterr().err
    assert main(["train", "--fork", str(parent / "parent"), "--out", str(parent / "whole"), "--steps", "900"]) == 2
    assert "already holds a run" in capsys.readouterr().err
    assert main(["train", "--fork", str(tmp_path), "--out", str(tmp_path / "x"), "--steps", "900"]) == 2
    assert "config.yaml" in capsys.readouterr().err


def test_fork_study_runs_resumably_and_compares_what_it_read(tmp_path):
    # scripts/fork_study.py (configs/coordinated_fork.yaml): bases, forks, readings, comparisons
    import yaml
    from test_report import script

    base = tmp_path / "cfg"
    assert main(["train", "--env", "turnplate", "--agents", "3", "--algo", "ps_fle", "--steps", "100",
                 "--out", str(base), *TINY, "--set", "latent_skip=0.5", "--set", "latent_corr=0.85"]) == 0
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump({"base": {"config": str(base / "config.yaml"), "seeds": [0, 1], "steps": 100},
                                    "stages": [200], "readout": {"episodes": 1, "seed": 0},
                                    "arms": {"as_trained": {}, "no_usage": {"mi_coef": 0.0}},
                                    # Turnplate logs no joint captures: the built-in families' L1 cannot be read
                                    "families": {"primary": {"K1": ["no_usage", "as_trained", "common_corr"]},
                                                 "secondary": {"L3": ["no_usage", "as_trained", "final"]}}}))
    study = script("fork_study")
    runs, out = tmp_path / "runs", tmp_path / "res"
    assert study.main(["run", str(spec), "--out", str(runs), "--workers", "2"]) == 0
    readings = sorted(p.name for p in (runs / "readouts").iterdir())
    assert readings == [f"{a}_s{s}_{n}.json" for a, n in (("as_trained", 200), ("base", 100), ("no_usage", 200))
                        for s in (0, 1)]
    stamps = {p: p.stat().st_mtime_ns for p in (runs / "readouts").iterdir()}
    assert study.main(["run", str(spec), "--out", str(runs)]) == 0  # all done: nothing is redone
    assert {p: p.stat().st_mtime_ns for p in (runs / "readouts").iterdir()} == stamps
    base_rows = table(runs / "base" / "s0")
    assert [{k: r[k] for k in base_rows[0]} for r in table(runs / "no_usage" / "s0")[:len(base_rows)]] == base_rows
    assert study.main(["summary", str(spec), "--runs", str(runs), "--out", str(out), "--commit", "abc"]) == 0
    k1 = json.loads((out / "comparisons.json").read_text())["comparisons"]["K1"]

    def corr(arm, s):
        return json.loads((runs / "readouts" / f"{arm}_s{s}_200.json").read_text())[0]["common_corr"]
    assert k1["a"] == [corr("no_usage", s) for s in (0, 1)] and k1["b"] == [corr("as_trained", s) for s in (0, 1)]
    assert set(json.loads((out / "comparisons.json").read_text())["comparisons"]) == {"K1", "L3"}
    assert json.loads((out / "provenance.json").read_text())["commit"] == "abc"


def test_fork_study_summary_reads_a_specs_families_references_window_and_rule(tmp_path, capsys):
    # configs/coordinated_fork_500k.yaml: comparisons the spec names, committed runs as references,
    # the captures' windows, and the learning rule (final above first, seeds that catch)
    import yaml
    from test_report import script

    base = tmp_path / "cfg"
    assert main(["train", "--env", "turnplate", "--agents", "3", "--algo", "ps_fle", "--steps", "100",
                 "--out", str(base), *TINY, "--set", "latent_skip=0.5", "--set", "eval_every=50",
                 "--set", "log_every=10"]) == 0
    spec = {"base": {"config": str(base / "config.yaml"), "seeds": [0, 1], "steps": 100},
            "stages": [200], "readout": {"episodes": 1, "seed": 0},
            "arms": {"no_usage": {"mi_coef": 0.0}, "as_trained": {}}}
    study = script("fork_study")
    runs = tmp_path / "runs"
    (tmp_path / "spec.yaml").write_text(yaml.safe_dump(spec))
    assert study.main(["run", str(tmp_path / "spec.yaml"), "--out", str(runs), "--workers", "2"]) == 0

    def committed(name, captures, evaluation, caught):
        """The control's folders as "committed" Waterworld runs: captures and evaluations made up per row."""
        for s in (0, 1):
            dst = tmp_path / name / f"s{s}"
            dst.mkdir(parents=True)
            for f in ("config.yaml", "run.json"):
                (dst / f).write_bytes((runs / "as_trained" / f"s{s}" / f).read_bytes())
            with open(runs / "as_trained" / f"s{s}" / "metrics.csv") as fh:
                rows = list(csv.DictReader(fh))
            last = max(int(r["env_steps"]) for r in rows if r["eval/return_mean"])
            for r in rows:
                n = int(r["env_steps"])
                r["train/captures"] = str(captures(n, s))
                if r["eval/return_mean"]:
                    r["eval/return_mean"] = str(evaluation(n, s))
                    r["eval/captures"] = str(caught[s] if n == last else 0)
            with open(dst / "metrics.csv", "w", newline="") as fh:
                w = csv.DictWriter(fh, [*rows[0], "eval/captures"])
                w.writeheader()
                w.writerows(rows)
        return str(tmp_path / name / "s{seed}")

    up = committed("up", lambda n, s: n / 100 + s, lambda n, s: 10 * n + 7 * s, {0: 3, 1: 2})
    flat = committed("flat", lambda n, s: 1.0 + s, lambda n, s: 5.0 + s, {0: 0, 1: 0})
    spec.update(window=60, first_window=100, references={"up": up, "flat": flat},
                families={"primary": {"P1": ["up", "flat", "captures_last"],
                                      "P2": ["no_usage", "as_trained", "final"]}},
                learns={"arm": "up", "min_captures": 2, "seeds": 2, "p": 0.05})

    def summary(**change):
        (tmp_path / "spec.yaml").write_text(yaml.safe_dump({**spec, **change}))
        return study.main(["summary", str(tmp_path / "spec.yaml"), "--runs", str(runs), "--out", str(tmp_path / "res"),
                           "--commit", "abc", "--along", "100"])

    assert summary() == 0
    got = json.loads((tmp_path / "res" / "comparisons.json").read_text())
    assert set(got["comparisons"]) == {"P1", "P2"}
    steps = [int(r["env_steps"]) for r in table(runs / "as_trained" / "s0")]
    last, first = [n for n in steps if 140 <= n <= 200], [n for n in steps if n <= 100]
    assert last and any(100 < n < 140 for n in steps)  # the window 140-200 is not the stage's 100-200
    assert got["comparisons"]["P1"]["a"] == pytest.approx([sum(n / 100 + s for n in last) / len(last) for s in (0, 1)])
    assert got["comparisons"]["P1"]["b"] == [1.0, 2.0]
    assert [got["per_seed"]["up"][s]["captures_first"] for s in "01"] == pytest.approx(
        [sum(n / 100 + s for n in first) / len(first) for s in (0, 1)])
    # learns: final evaluation 2,000 + 7 s against the first 500 + 7 s; 3 and exactly 2 joint captures
    rule = got["learns"]
    from scipy import stats
    want = stats.ttest_ind([2000.0, 2007.0], [500.0, 507.0], equal_var=False, alternative="greater").pvalue
    assert rule["seeds_catching"] == [0, 1] and rule["learns"] is True and rule["p_final_above_first"] == pytest.approx(want)
    md = (tmp_path / "res" / "comparisons.md").read_text()
    assert "up (committed runs)" in md and "Along the run, per 100 steps" in md and "| up | 100-200 |" in md
    assert "joint captures per training episode, 140-200" in md and "By the rule: learns." in md
    assert summary(learns={**spec["learns"], "min_captures": 3}) == 0
    rule = json.loads((tmp_path / "res" / "comparisons.json").read_text())["learns"]
    assert rule["seeds_catching"] == [0] and rule["learns"] is False
    # what cannot be read is one line, exit 2: joint captures an arm does not log, a misspelt arm,
    # a reference with an arm's name, a window without rows
    for change, message in (({"learns": {**spec["learns"], "arm": "no_usage"}}, "logs no eval/captures"),
                            ({"families": {"f": {"P1": ["up", "flatt", "captures_last"]}}}, "families: P1"),
                            ({"references": {"as_trained": up}}, "has an arm's name"),
                            ({"families": {"f": {"P1": ["no_usage", "up", "captures_last"]}}}, "not a number")):
        with pytest.raises(SystemExit) as stop:
            summary(**change)
        assert stop.value.code == 2 and message in capsys.readouterr().err
