"""The evaluation modes: how a learner acts when it is evaluated, and where each is logged.

Every learner declares its modes (``MADDPG.eval_modes``) and which one is its primary mode.
The primary mode is logged under ``eval/`` (the columns every committed run has); each other
mode under ``eval_<name>/``, with the same columns (``eval_mean/return_mean``,
``eval_noisy/captures``, ...). docs/design.md ("Evaluation") says why there are several.
No torch here: ``fle report`` and the CLI read these names without the trainer.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class EvalMode:
    name: str
    latent: str | None  # FLE: how z_g is drawn ('sample', 'mean', 'prior'); None: the policy has no latent
    noise: bool         # the baselines: act with their training exploration noise
    label: str          # what a table's heading calls it


EVAL_MODES: dict[str, EvalMode] = {m.name: m for m in (
    EvalMode("sample", "sample", False, "z_g ~ q(z|s)"),  # the commander's sample: FLE exploring
    EvalMode("mean", "mean", False, "z_g = mu"),          # the commander's mean: deterministic
    EvalMode("prior", "prior", False, "z_g ~ N(0, I)"),   # no commander, so no joint observation
    EvalMode("plain", None, False, "without noise"),      # the actor alone: deterministic
    EvalMode("noisy", None, True, "with training noise"),  # the actor and a fresh OU process
)}
LATENT_MODES = tuple(name for name, m in EVAL_MODES.items() if m.latent is not None)
# The mode a report shows beside the primary one: the other of "exploring" and "deterministic"
# (FLE's primary samples z_g, the baselines' acts without noise).
SECOND_MODES = ("mean", "noisy")
PRIMARY_PREFIX = "eval"
EVAL_MODE_CHOICES = ("all", "primary")  # the eval_modes setting: every mode the learner has, or the primary alone


def eval_prefix(mode: EvalMode, primary: EvalMode) -> str:
    """The metrics.csv prefix of ``mode``'s columns: ``eval`` for the primary mode, else ``eval_<name>``."""
    return PRIMARY_PREFIX if mode == primary else mode_prefix(mode.name)


def mode_prefix(name: str) -> str:
    """``eval_<name>``: the prefix of a mode that is not the run's primary one."""
    return f"{PRIMARY_PREFIX}_{name}"
