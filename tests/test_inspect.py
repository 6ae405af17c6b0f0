"""``fle inspect`` on tiny runs: the heatmap, trajectories and t-SNE files hold the numbers of
samples asked for, deterministic policies give one answer while FLE's sampled latent gives many,
and every bad input is one line and exit code 2."""

import csv
import json
import shutil
import sys

import numpy as np
import pytest

from conftest import TINY
from fle.cli import main
from fle.inspection import cos_to_chosen_target, heading_shares, toward_target_1
from fle.runs import RunFolder, load_checkpoint


def train(root, name, algo, env="waterworld", agents=2, extra=()):
    out = root / name
    rc = main(["train", "--env", env, "--agents", str(agents), "--algo", algo, "--steps", "200", "--out", str(out),
               *TINY, "--set", "env.max_steps=50", *extra])
    assert rc == 0
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("inspect")
    didactic = ["--set", "env_preset=didactic"]
    return {"fle": train(root, "fle", "fle", extra=didactic), "maddpg": train(root, "maddpg", "maddpg", extra=didactic)}


def last_row(run) -> dict:
    with open(run / "metrics.csv") as fh:
        return list(csv.DictReader(fh))[-1]


def bad_input(capsys, argv, message):
    rc = main(["inspect", *argv])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and message in err, err


# -- heatmap ------------------------------------------------------------------------------------
def test_heading_shares_by_hand():
    # toward target 1 for (agent 1, agent 2): both, both, neither, apart, crossed
    to_1 = np.array([[True, True], [True, True], [False, False], [True, False], [False, True]])
    s = heading_shares(to_1)
    assert s["both_target_1"] == pytest.approx(0.4) and s["both_target_2"] == pytest.approx(0.2)
    assert s["split_agent1_t1_agent2_t2"] == pytest.approx(0.2)
    assert s["split_agent1_t2_agent2_t1"] == pytest.approx(0.2)
    assert s["same_target"] == pytest.approx(0.6) and s["split"] == pytest.approx(0.4)


def test_toward_target_by_the_line_to_the_midpoint():
    start = np.array([[0.4, 0.3], [0.6, 0.3]])
    food = np.array([[0.3, 0.7], [0.7, 0.7]])  # midpoint (0.5, 0.7)
    # agent 1 straight up: left of its line to the midpoint, (0.1, 0.4), so target 1 although
    # it does not move left; (0.3, 1) is right of that line (0.3 > 0.1 / 0.4): target 2.
    # Agent 2 straight up: right of its line (-0.1, 0.4): target 2; (-0.3, 1) is left: target 1.
    move = np.array([[[0.0, 0.01], [0.0, 0.01]], [[0.003, 0.01], [-0.003, 0.01]]])
    assert toward_target_1(move, start, food).tolist() == [[True, False], [False, True]]


def test_cos_to_chosen_target_by_hand():
    start = np.array([[0.4, 0.3], [0.6, 0.3]])
    food = np.array([[0.3, 0.7], [0.9, 0.7]])
    # agent 1 straight at target 1, (-0.1, 0.4) away; agent 2 counted for target 1, (-0.3, 0.4)
    # away, but moving down: cos = (0.0009 - 0.0016) / (0.005 * 0.5) = -0.28
    move = np.array([[[-0.0025, 0.01], [-0.003, -0.004]]])
    a1, a2 = cos_to_chosen_target(move, start, food, np.array([[True, True]]))
    assert a1 == pytest.approx(1.0) and a2 == pytest.approx(-0.28)


@pytest.mark.parametrize("algo", ["fle", "maddpg"])
def test_heatmap_writes_every_sample(runs, tmp_path, algo):
    out = tmp_path / "out"
    assert main(["inspect", "heatmap", str(runs[algo]), "--samples", "300", "--seed", "3", "--out", str(out)]) == 0
    assert (out / "heatmap.png").stat().st_size > 0
    h = json.loads((out / "heatmap.json").read_text())
    assert h["samples"] == 300
    assert np.shape(h["actions"]) == (300, 2, 2) and np.shape(h["next_positions"]) == (300, 2, 2)
    shares = h["shares"]
    parts = ("both_target_1", "both_target_2", "split_agent1_t1_agent2_t2", "split_agent1_t2_agent2_t1")
    assert sum(shares[k] for k in parts) == pytest.approx(1.0)
    # the scene starts at rest, so one step moves each agent by action_scale * a (Waterworld step 1)
    expected = np.asarray(h["pursuers"])[None] + h["action_scale"] * np.asarray(h["actions"])
    assert np.allclose(h["next_positions"], expected, atol=1e-6)
    if algo == "maddpg":  # deterministic: 300 copies of one action, all in one class
        assert h["distinct_actions"] == 1 and max(shares[k] for k in parts) == 1.0
    else:
        assert h["distinct_actions"] == 300


def test_heatmap_default_out_and_same_seed_same_samples(runs):
    actions = []
    for _ in range(2):
        assert main(["inspect", "heatmap", str(runs["fle"]), "--samples", "50"]) == 0
        actions.append(json.loads((runs["fle"] / "inspect" / "heatmap.json").read_text())["actions"])
    assert actions[0] == actions[1]


# -- trajectories -------------------------------------------------------------------------------
def test_trajectories_coincide_for_maddpg_and_differ_for_fle(runs, tmp_path):
    assert float(last_row(runs["fle"])["fle/latent_std"]) > 0.5  # the latent has not collapsed
    paths = {}
    for algo in ("fle", "maddpg"):
        out = tmp_path / algo
        assert main(["inspect", "trajectories", str(runs[algo]), "--samples", "4", "--steps", "30",
                     "--seed", "7", "--out", str(out)]) == 0
        assert (out / "trajectories.png").stat().st_size > 0
        data = np.load(out / "trajectories.npz")
        assert data["agents"].shape == (4, 31, 2, 2) and data["rewards"].shape == (4, 30, 2)
        assert data["food"].shape == (4, 31, 2, 2) and data["captures"].shape == (4, 30)
        paths[algo] = data["agents"]
    m = paths["maddpg"]
    assert all(np.array_equal(m[0], m[b]) for b in range(1, 4))
    f = paths["fle"]
    assert all(not np.allclose(f[0], f[b]) for b in range(1, 4))
    assert np.array_equal(f[:, 0], m[:, 0])  # one fixed scene: the rollouts start alike


# -- t-SNE --------------------------------------------------------------------------------------
def checkpoint_count(run) -> int:
    """latest, and best where it is another model (another env step)."""
    folder = RunFolder(run)
    latest = load_checkpoint(folder.latest)["counters"]["env_steps"]
    return 1 + (folder.best.exists() and load_checkpoint(folder.best)["counters"]["env_steps"] != latest)


def test_tsne_has_one_row_per_kept_step(runs, tmp_path):
    pytest.importorskip("sklearn")
    out = tmp_path / "tsne"
    assert main(["inspect", "tsne", str(runs["fle"]), str(runs["maddpg"]), "--steps", "6", "--episodes", "3",
                 "--out", str(out)]) == 0
    with open(out / "tsne.csv") as fh:
        rows = list(csv.DictReader(fh))
    expected = sum(checkpoint_count(runs[a]) for a in ("fle", "maddpg")) * 3 * 6  # no episode ends by step 6
    assert len(rows) == expected
    assert {r["algo"] for r in rows} == {"fle", "maddpg"}
    assert all(np.isfinite(float(r["tsne_x"])) and np.isfinite(float(r["tsne_y"])) for r in rows)
    assert (out / "tsne.png").stat().st_size > 0


def test_tsne_without_scikit_learn_is_one_line(runs, capsys, monkeypatch):
    for name in ("sklearn", "sklearn.manifold"):  # a None entry makes the import fail
        monkeypatch.setitem(sys.modules, name, None)
    bad_input(capsys, ["tsne", str(runs["fle"])], "scikit-learn is not installed: pip install 'fle[inspect]'")


# -- bad input ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def other_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("other")
    return {"turnplate": train(root, "turnplate", "maddpg", env="turnplate"),
            "three": train(root, "three", "maddpg", agents=3)}


def test_missing_run_folder(tmp_path, capsys):
    for what in ("heatmap", "trajectories", "tsne"):
        bad_input(capsys, [what, str(tmp_path / "nowhere")], "is not a folder")
    assert not (tmp_path / "nowhere").exists()  # no output folder made for a bad input


def test_damaged_checkpoint(runs, tmp_path, capsys):
    broken = tmp_path / "broken"
    shutil.copytree(runs["maddpg"], broken)
    (broken / "checkpoints" / "latest.pt").write_bytes(b"not a checkpoint")
    bad_input(capsys, ["heatmap", str(broken)], "is damaged or not an fle checkpoint")
    (broken / "checkpoints" / "latest.pt").unlink()
    bad_input(capsys, ["trajectories", str(broken)], "has no latest checkpoint (latest.pt)")


def test_wrong_env_and_agents(runs, other_runs, capsys):
    tp = str(other_runs["turnplate"])
    bad_input(capsys, ["heatmap", tp], "is a turnplate run; heatmap needs a waterworld run")
    bad_input(capsys, ["trajectories", tp], "is a turnplate run; trajectories needs a waterworld run")
    bad_input(capsys, ["heatmap", str(other_runs["three"])], "the didactic scene has 2 agents")


def test_tsne_of_two_games(runs, other_runs, capsys):
    pytest.importorskip("sklearn")
    bad_input(capsys, ["tsne", str(runs["fle"]), str(other_runs["turnplate"])], "one embedding needs one game")


def test_bad_arguments(runs, capsys):
    bad_input(capsys, ["trajectories", str(runs["fle"]), "--steps", "50"], "must be below the run's episode length")
    bad_input(capsys, ["heatmap", str(runs["fle"]), "--samples", "0"], "--samples")
    bad_input(capsys, ["heatmap", str(runs["fle"]), "--checkpoint", "middle"], "--checkpoint")
    bad_input(capsys, ["histogram", str(runs["fle"])], "invalid choice")


# -- modes --------------------------------------------------------------------------------------
def test_modes_gives_each_pair_its_shares(tmp_path, capsys):
    """`fle inspect modes` on a Two Cars run with two pairs: one set of shares per pair, each
    summing to 1, at the run's final step (tests/test_games.py checks that the pairs' mean is the
    pooled share); a run on another env is one line, exit 2."""
    run = train(tmp_path, "cars", "fle", env="two_cars", agents=4, extra=["--set", "mode_samples=16"])
    assert main(["inspect", "modes", str(run), "--samples", "16"]) == 0
    result = json.loads((run / "inspect" / "modes.json").read_text())
    assert result["env_steps"] == 200 and result["samples"] == 16 and len(result["pairs"]) == 2
    for pair in result["pairs"]:
        assert set(pair) == {"left_left", "right_right", "collided"} and sum(pair.values()) == pytest.approx(1.0)
    capsys.readouterr()
    bad_input(capsys, ["modes", str(train(tmp_path, "ww", "maddpg"))], "modes needs a two_cars run")
