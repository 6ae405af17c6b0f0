"""The benchmarks: the package installs nothing (the references that need packages of their own
live in benchmarks/, beside it), `fle bench` keeps what needs no reference, and the scripts of
benchmarks/ parse their flags as `fle` does."""

import ast
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from fle.cli import main
from fle.fields import ConfigError

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"
# Creating an environment or running an installer: the venv module, virtualenv, ensurepip, pip
# imported or run as a program (``-m pip`` or the string "pip"), uv.
INSTALLS = re.compile(r"\bvenv\b|virtualenv|ensurepip|\b(?:import|from) pip\b|-m\s*['\"]?\s*,?\s*['\"]?pip\b"
                      r"|['\"](?:pip|pip3|uv)['\"]")


def benchmark(name: str, monkeypatch):
    """``benchmarks/<name>.py`` imported as its sibling scripts see each other (benchmarks/ first
    on the path)."""
    import importlib

    monkeypatch.syspath_prepend(str(BENCHMARKS))
    return importlib.import_module(name)


def run_by_a_process(tree: ast.AST) -> list[ast.Constant]:
    """The string constants inside a call of ``subprocess.*``, ``os.system`` or ``os.exec*``: what
    the module runs as a program."""
    out = []
    for node in ast.walk(tree):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                and isinstance(node.func.value, ast.Name) and node.func.value.id in ("subprocess", "os")
                and (node.func.value.id == "subprocess" or node.func.attr == "system" or node.func.attr.startswith("exec"))):
            out += [n for n in ast.walk(node) if isinstance(n, ast.Constant) and isinstance(n.value, str)]
    return out


def installs_in(package: Path) -> list[str]:
    """Every line of ``package``'s modules that creates a virtual environment or runs an
    installer; "pip install" may appear only as advice in a message (``not installed: pip
    install 'fle[sweep]'``), which is not run."""
    found = []
    for path in sorted(package.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        name = path.relative_to(package.parent)
        found += [f"{name}:{i}: {line.strip()}" for i, line in enumerate(text.splitlines(), 1) if INSTALLS.search(line)]
        found += [f"{name}:{n.lineno}: runs {n.value!r}" for n in run_by_a_process(ast.parse(text))
                  if "pip" in n.value.split() or "install" in n.value.split()]
    return found


def test_the_package_installs_nothing():
    """No module under fle/ creates a virtual environment or installs a package (STYLE 14)."""
    found = installs_in(ROOT / "fle")
    assert not found, "\n".join(found)


@pytest.mark.parametrize("planted", [
    'subprocess.run([sys.executable, "-m", "venv", str(path)])',
    'subprocess.check_call([python, "-m", "pip", "install", "benchmarl"])',
    'subprocess.run("pip install benchmarl", shell=True)',
    'os.system("conda install -y benchmarl")',
    "import venv",
    "from pip._internal.cli.main import main",
    'subprocess.run(["uv", "pip", "install", "benchmarl"])',
])
def test_the_check_finds_an_install_planted_in_a_copy(tmp_path, planted):
    shutil.copytree(ROOT / "fle", tmp_path / "fle", ignore=shutil.ignore_patterns("__pycache__"))
    module = tmp_path / "fle" / "bench" / "common.py"
    module.write_text(module.read_text(encoding="utf-8") + f"\nimport os, subprocess, sys\n{planted}  # planted\n")
    found = installs_in(tmp_path / "fle")
    assert found and all("fle/bench/common.py" in f for f in found), found


def test_advice_to_install_is_not_an_install():
    tree = ast.parse('raise ImportError("not installed: pip install \'fle[sweep]\'")\n')
    assert run_by_a_process(tree) == [] and not INSTALLS.search("not installed: pip install 'fle[sweep]'")


def test_reference_environments_live_beside_the_work_not_the_package(tmp_path, monkeypatch):
    refenv = benchmark("refenv", monkeypatch)
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("FLE_BENCH_DIR", raising=False)
    assert refenv.bench_dir() == (tmp_path / ".bench").resolve()  # absolute: pip runs elsewhere
    monkeypatch.setenv("FLE_BENCH_DIR", "refs")
    assert refenv.bench_dir() == (tmp_path / "refs").resolve()


@pytest.mark.parametrize("argv, message", [
    (["--env", "multiwalker", "--agents", "2"], "no reference for 'multiwalker'"),
    (["--env", "waterworld", "--agents", "0"], "--agents: got 0, must be >= 1"),
    (["--env", "waterworld", "--agents", "2", "--seconds", "0"], "--seconds: got 0.0"),
])
def test_the_reference_env_benchmark_refuses_bad_flags_in_one_line(argv, message, capsys, monkeypatch):
    refenv, pz125 = benchmark("refenv", monkeypatch), benchmark("waterworld_pz125", monkeypatch)
    assert refenv.run(pz125.main, argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and err.startswith("error: ")


def test_the_benchmark_scripts_start_from_their_folder():
    """Run as the README says (``python benchmarks/<name>.py``), from anywhere: --help needs no
    reference environment."""
    for name in ("waterworld_pz125", "train_benchmarl", "learn_benchmarl"):
        r = subprocess.run([sys.executable, str(BENCHMARKS / f"{name}.py"), "--help"], capture_output=True,
                           text=True, timeout=120, cwd=ROOT / "tests")
        assert r.returncode == 0 and "usage:" in r.stdout, r.stderr


def test_bench_env_measures_our_env_alone(tmp_path, capsys):
    out = tmp_path / "env.json"
    assert main(["bench", "env", "--env", "waterworld", "--agents", "2", "--n-envs", "2", "--seconds", "0.05",
                 "--json", str(out)]) == 0
    assert re.search(r"waterworld N=2 +ours \(B=2\) +[\d,]+ agent-steps/s", capsys.readouterr().out)
    doc = json.loads(out.read_text())
    assert doc["results"][0]["n_agents"] == 2 and doc["results"][0]["ours_agent_steps_per_s"] > 0


def test_bench_train_points_item_2_to_the_benchmarks_folder(capsys):
    assert main(["bench", "train", "--items", "2"]) == 2
    err = capsys.readouterr().err
    assert "benchmarks/train_benchmarl.py" in err and err.count("\n") == 1


def test_learning_side_by_side_matches_benchmarls_schedule(monkeypatch):
    from fle.config import build_config

    learn = benchmark("learn_benchmarl", monkeypatch)
    task = {"max_steps": 100, "n_agents": 4, "random_package_pos_on_line": True, "package_mass": 5}
    cfg = build_config(learn.matched_config("balance", 4, 120_000, 60_000, task))
    # 6,000 frames collected, then 1,000 updates of 128: BenchMARL's off-policy iteration
    assert cfg.n_envs * cfg.update_every == 6000 and cfg.updates_per_round == 1000 and cfg.batch_size == 128
    assert (cfg.ou_theta, cfg.ou_sigma, cfg.ou_sigma_end, cfg.ou_anneal_steps) == (1.0, 0.8, 0.01, 40_000)
    assert cfg.env_settings == {"max_steps": 100, "random_package_pos_on_line": True, "package_mass": 5,
                                "device": "cpu"}
    assert (cfg.gamma, cfg.tau, cfg.actor_lr, cfg.critic_lr, cfg.reward_norm) == (0.99, 0.005, 5e-5, 5e-5, False)
    # our losses sum over the 4 agents where BenchMARL's average: the same clip is 4 x 5
    assert (cfg.grad_clip, cfg.grad_clip_scope) == (20.0, "global")
    # torchrl's DDPGLoss and VmasEnv, as BenchMARL runs them
    assert (cfg.actor_q, cfg.target_action, cfg.time_limit) == ("all", "online", "terminate")


def test_learning_side_by_side_refuses_actions_beyond_the_unit_box(monkeypatch):
    pytest.importorskip("vmas")
    learn = benchmark("learn_benchmarl", monkeypatch)
    learn.check_action_range("balance", 4, {"max_steps": 100, "package_mass": 5})
    with pytest.raises(ConfigError, match="give_way: agents agent_0, agent_1 have actions outside"):
        learn.check_action_range("give_way", 2, {"max_steps": 100})


def test_learning_side_by_side_refuses_a_budget_off_benchmarls_batches(capsys, monkeypatch):
    refenv, learn = benchmark("refenv", monkeypatch), benchmark("learn_benchmarl", monkeypatch)
    assert refenv.run(learn.main, ["run", "--task", "balance", "--frames", "10000", "--out", "x"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --frames (10000)") and err.count("\n") == 1
    # finals at the same frames on both sides: the budget is a whole number of evaluations
    assert refenv.run(learn.main, ["run", "--task", "balance", "--frames", "18000", "--eval-interval", "12000",
                                   "--out", "x"]) == 2
    assert "must be a multiple of --eval-interval (12000)" in capsys.readouterr().err


def test_learning_side_by_side_report_reads_both_sides(tmp_path, monkeypatch):
    learn = benchmark("learn_benchmarl", monkeypatch)
    (tmp_path / "plan.json").write_text(json.dumps({"task": "balance", "agents": 4, "seeds": [0, 1],
                                                    "not_matched": [["x", "a", "b"]]}))
    (tmp_path / "benchmarl").mkdir()
    for seed, final in ((0, -4.0), (1, 2.0)):
        evals = [{"frames": 6000, "return_mean": -9.0}, {"frames": 12000, "return_mean": final}]
        (tmp_path / "benchmarl" / f"s{seed}.json").write_text(json.dumps(
            {"complete": True, "evals": evals, "frames_per_s": 100.0 + seed}))
        run = tmp_path / "fle" / f"s{seed}"
        run.mkdir(parents=True)
        (run / "run.json").write_text(json.dumps({"status": "complete"}))
        (run / "config.yaml").write_text("env: vmas:balance\nagents: 4\nalgo: maddpg\n")
        (run / "metrics.csv").write_text("env_steps,wall_s,eval/return_mean\n6000,30,nan\n"
                                         f"12000,{40 + 20 * seed},{final + 3}\n")
    assert learn.main(["report", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["sides"]["BenchMARL"]["final_mean_se"] == [-1.0, 3.0]
    assert s["sides"]["fle"]["final_mean_se"] == [2.0, 3.0]
    assert s["sides"]["fle"]["frames_per_s"] == [300.0, 200.0]
    theirs = s["sides"]["BenchMARL"]
    # ours has no evaluation at 6,000 frames: the first both have is at 12,000, the finals
    assert theirs["first_frames"] == 12000 and theirs["first_mean_se"] == [-1.0, 3.0]
    assert theirs["last3_mean_se"][0] == -5.0  # each seed's two evaluations, (-9 + final) / 2
    assert theirs["above_first_p"] == 0.5  # final against itself: t = 0
    assert s["frames_per_s_ratio"] == pytest.approx(250.0 / 100.5)
    assert (tmp_path / "curves.png").stat().st_size > 0 and "Welch p" in (tmp_path / "report.md").read_text()


def test_learning_side_by_side_variants_are_named_by_what_they_change(tmp_path, monkeypatch):
    from fle.analysis.stats import mann_whitney, welch

    learn = benchmark("learn_benchmarl", monkeypatch)
    base = "env: vmas:balance\nagents: 4\nalgo: maddpg\nrecipe: text\ngamma: 0.99\n"
    (tmp_path / "plan.json").write_text(json.dumps({"task": "balance", "agents": 4, "frames": 12000,
                                                    "seeds": [0, 1, 2], "not_matched": []}))
    (tmp_path / "fle_config.yaml").write_text(base)
    (tmp_path / "benchmarl").mkdir()
    finals = {"benchmarl": (5.0, 7.0, 9.0), "fle": (1.0, 2.0, 4.0), "fle_x": (3.0, 8.0, 10.0)}
    for seed in range(3):
        evals = [{"frames": 6000, "return_mean": -9.0}, {"frames": 12000, "return_mean": finals["benchmarl"][seed]}]
        (tmp_path / "benchmarl" / f"s{seed}.json").write_text(json.dumps({"complete": True, "evals": evals,
                                                                          "frames_per_s": 100.0}))
        for folder, extra in (("fle", ""), ("fle_x", "time_limit: terminate\nactor_q: all\n")):
            run = tmp_path / folder / f"s{seed}"
            run.mkdir(parents=True)
            (run / "run.json").write_text(json.dumps({"status": "complete"}))
            (run / "config.yaml").write_text(base + extra + f"seed: {seed}\nout: runs/{folder}/s{seed}\n")
            (run / "metrics.csv").write_text("env_steps,wall_s,eval/return_mean,q/pred\n6000,30,-8,0.5\n"
                                             f"12000,60,{finals[folder][seed]},{seed + 0.25}\n")
    assert learn.main(["variants", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "variants.json").read_text())
    assert set(doc["arms"]) == {"BenchMARL", "fle (as matched)", "actor_q=all,time_limit=terminate"}
    arm = doc["arms"]["actor_q=all,time_limit=terminate"]
    assert arm["final"] == [3.0, 8.0, 10.0] and arm["first"] == [-8.0] * 3 and arm["q"]["2"] == 2.25
    t = doc["tests"]["BenchMARL"]["actor_q=all,time_limit=terminate"]
    assert t["welch_p"] == pytest.approx(welch([3.0, 8.0, 10.0], [5.0, 7.0, 9.0])[2])
    assert t["mann_whitney_p"] == pytest.approx(mann_whitney([3.0, 8.0, 10.0], [5.0, 7.0, 9.0])[1])
    assert t["holm_welch"] == t["welch_p"]  # one variant: a family of one
    assert "actor_q=all,time_limit=terminate | fle_x | 3" in (tmp_path / "variants.md").read_text()
    # one folder, two different changes: refused
    (tmp_path / "fle_x" / "s2" / "config.yaml").write_text(base + "time_limit: terminate\nseed: 2\n")
    with pytest.raises(ConfigError, match="fle_x: its runs change different settings"):
        learn.main(["variants", str(tmp_path)])


def test_learning_side_by_side_gives_benchmarls_worker_an_absolute_record_path(tmp_path, monkeypatch):
    """BenchMARL's worker runs in a temporary folder of its own, so a relative ``--out`` must
    reach it resolved (it wrote nowhere before: 'No such file or directory')."""
    learn = benchmark("learn_benchmarl", monkeypatch)
    seen = {}

    def fake_run(cmd, **kwargs):
        seen.update(json.loads(cmd[-1]))
        return subprocess.CompletedProcess(cmd, 0, "", "")

    monkeypatch.setattr(learn.benchmarl_ref, "ensure_benchmarl_venv", lambda: Path(sys.executable))
    monkeypatch.setattr(learn.subprocess, "run", fake_run)
    monkeypatch.chdir(tmp_path)
    learn._run_benchmarl(Path("study") / "benchmarl" / "s3.json", "balance", 4, 12000, 6000, 3, 1)
    assert seen["out"] == str(tmp_path / "study" / "benchmarl" / "s3.json") and Path(seen["out"]).is_absolute()


def test_learning_side_by_side_task_sets_change_the_yaml_on_both_sides(monkeypatch):
    learn = benchmark("learn_benchmarl", monkeypatch)
    yaml_config = {"max_steps": 100, "n_agents": 4, "package_mass": 50, "package_width": 0.15}
    changed = learn.with_task_sets("transport", yaml_config, ["package_mass=5", "package_width=0.3"])
    assert changed == {**yaml_config, "package_mass": 5, "package_width": 0.3} and yaml_config["package_mass"] == 50
    from fle.config import build_config

    cfg = build_config(learn.matched_config("transport", 4, 120_000, 60_000, changed))
    assert cfg.env_settings["package_mass"] == 5 and cfg.env_settings["package_width"] == 0.3
    for sets, message in ((["package_mas=5"], "no such setting; it has max_steps, package_mass"),
                          (["n_agents=2"], "is --agents"), (["package_mass"], "expected KEY=VALUE")):
        with pytest.raises(ConfigError, match=message):
            learn.with_task_sets("transport", yaml_config, sets)


def test_learning_side_by_side_refuses_to_mix_two_studies_in_one_folder(tmp_path, capsys, monkeypatch):
    refenv, learn = benchmark("refenv", monkeypatch), benchmark("learn_benchmarl", monkeypatch)
    monkeypatch.setattr(learn, "benchmarl_task_config", lambda task: {"max_steps": 100, "n_agents": 4, "package_mass": 50})
    monkeypatch.setattr(learn, "check_action_range", lambda *a: None)
    (tmp_path / "plan.json").write_text(json.dumps({"task": "transport", "agents": 4, "frames": 12000,
                                                    "eval_interval": 6000, "seeds": [0]}))
    argv = ["run", "--task", "transport", "--frames", "12000", "--eval-interval", "6000", "--seeds", "0",
            "--side", "fle", "--out", str(tmp_path), "--task-set", "package_mass=5"]
    assert refenv.run(learn.main, argv) == 2
    err = capsys.readouterr().err
    assert "holds a study with other task_overrides" in err and err.count("\n") == 1


def test_learning_side_by_side_keeps_the_seeds_of_every_invocation(tmp_path, monkeypatch):
    # a study run in parts (`--seeds 0`, then `--seeds 1 2` on the other side): the report reads
    # plan.json's seeds, so a later invocation must not drop an earlier one's
    refenv, learn = benchmark("refenv", monkeypatch), benchmark("learn_benchmarl", monkeypatch)
    monkeypatch.setattr(learn, "benchmarl_task_config", lambda task: {"max_steps": 100, "n_agents": 4})
    monkeypatch.setattr(learn, "check_action_range", lambda *a: None)
    monkeypatch.setattr(learn, "_run_benchmarl", lambda *a, **k: None)
    base = ["run", "--task", "balance", "--frames", "12000", "--eval-interval", "6000", "--side", "benchmarl",
            "--out", str(tmp_path)]
    assert refenv.run(learn.main, [*base, "--seeds", "0"]) == 0
    assert refenv.run(learn.main, [*base, "--seeds", "2", "1"]) == 0
    assert json.loads((tmp_path / "plan.json").read_text())["seeds"] == [0, 1, 2]
