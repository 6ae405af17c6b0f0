"""The figures of a report (matplotlib, files only): learning curves per setting and in one
panel per setting, the diagnostics' curves, and the final metric against the number of agents."""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from fle.analysis.runs import DIAGNOSTICS, Group, Run, band, setting_label
from fle.config import Config

DPI = 100
PANEL_COLUMNS = 3
LINE_STYLES = ("-", "--", ":", "-.")


def pyplot():
    import matplotlib

    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt

    return plt


def arm_styles(groups: list[Group]) -> dict[str, dict]:
    """One colour and line style per arm, the same in every figure."""
    arms = sorted({g.arm for g in groups})
    return {a: {"color": f"C{i % 10}", "linestyle": LINE_STYLES[(i // 10) % len(LINE_STYLES)]}
            for i, a in enumerate(arms)}


def draw_band(ax, runs: list[Run], x_name: str, y_name: str, label: str, color: str, **style) -> None:
    """One arm's mean over its runs with a shaded ± s.e. band; nothing where no run logged y_name."""
    b = band(runs, x_name, y_name)
    if b is None:
        return
    x, mean, se = b
    ax.plot(x, mean, label=label, color=color, **style)
    ax.fill_between(x, mean - se, mean + se, color=color, alpha=0.2, linewidth=0)


def draw_bands(ax, groups: list[Group], x_name: str, y_name: str, styles: dict, seeds_in_label: bool) -> None:
    for g in groups:
        label = f"{g.arm} ({len(g.complete)} seeds)" if seeds_in_label else g.arm
        draw_band(ax, g.complete, x_name, y_name, label, **styles[g.arm])


def by_setting(groups: list[Group]) -> dict[tuple, list[Group]]:
    out: dict[tuple, list[Group]] = defaultdict(list)
    for g in groups:
        out[g.setting].append(g)
    return dict(sorted(out.items()))


def file_stem(env: str, agents: int, env_preset: str) -> str:
    preset = "" if env_preset == Config.env_preset else f"_{env_preset}"
    return f"{env.replace(':', '_').replace('/', '_')}{preset}_n{agents}"


def legend_room(names, panels_width: float) -> tuple[int, float, float]:
    """Legend columns, figure width and the height the legend needs below the panels (inches).
    Long arm names (the latent study's) get one column and a figure wide enough to show them whole."""
    longest = max(map(len, names), default=0)
    ncol = 1 if longest > 40 else max(min(len(names), 4), 1)
    width = max(panels_width, min(16.0, 0.065 * longest * ncol + 1.0))
    return ncol, width, 0.2 * math.ceil(len(names) / ncol)


def plot_settings(groups: list[Group], out: Path, x_name: str, y_name: str, styles: dict) -> list[Path]:
    """One figure per setting, as Figure 1's report wrote them."""
    plt = pyplot()
    written = []
    for (env, agents, env_preset), gs in by_setting(groups).items():
        names = [f"{g.arm} ({len(g.complete)} seeds)" for g in gs]
        ncol, width, legend_h = legend_room(names, 6.0)
        fig, ax = plt.subplots(figsize=(width, 4 + legend_h), layout="constrained")
        draw_bands(ax, gs, x_name, y_name, styles, seeds_in_label=True)
        ax.set_title(f"{setting_label(env, agents, env_preset)}: {y_name}\n(mean ± s.e. over seeds)", fontsize=10)
        ax.set_xlabel(x_name)
        ax.set_ylabel(y_name)
        ax.grid(alpha=0.3)
        if ax.lines:
            fig.legend(loc="outside lower center", ncol=ncol, fontsize=8)
        path = out / f"curves_{file_stem(env, agents, env_preset)}.png"
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
        written.append(path)
    return written


def plot_panels(groups: list[Group], path: Path, x_name: str, y_name: str, styles: dict) -> Path | None:
    """One panel per setting in one figure (the paper's Figure 4: Waterworld N = 5 left,
    Multi-Walker N = 2 right), one legend for all; None where no group logs ``y_name``."""
    settings = {k: gs for k, gs in by_setting(groups).items() if any(band(g.complete, x_name, y_name) for g in gs)}
    if not settings:
        return None
    plt = pyplot()
    cols = min(len(settings), PANEL_COLUMNS)
    rows = math.ceil(len(settings) / cols)
    ncol, width, legend_h = legend_room({g.arm for gs in settings.values() for g in gs}, 5.0 * cols)
    fig, axes = plt.subplots(rows, cols, figsize=(width, 3.6 * rows + 0.6 + legend_h), squeeze=False,
                             layout="constrained")
    for ax, ((env, agents, env_preset), gs) in zip(axes.flat, settings.items()):
        draw_bands(ax, gs, x_name, y_name, styles, seeds_in_label=False)
        ax.set_title(setting_label(env, agents, env_preset), fontsize=10)
        ax.set_xlabel(x_name)
        ax.set_ylabel(y_name)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(settings):]:
        ax.set_visible(False)
    labels = {}
    for ax in axes.flat:
        for line in ax.lines:
            labels.setdefault(line.get_label(), line)
    fig.suptitle(f"{y_name} against {x_name} (mean ± s.e. over seeds)", fontsize=11)
    fig.legend(list(labels.values()), list(labels), loc="outside lower center", ncol=ncol, fontsize=8)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_scaling(group_rows: list[dict], path: Path, metric: str, styles: dict) -> Path | None:
    """The final metric against N per arm, one panel per env (and env preset) run at several N."""
    envs: dict[tuple, list[dict]] = defaultdict(list)
    for r in group_rows:
        envs[r["env"], r["env_preset"]].append(r)
    envs = {k: rs for k, rs in envs.items() if len({r["agents"] for r in rs}) > 1}
    if not envs:
        return None
    plt = pyplot()
    ncol, width, legend_h = legend_room({r["arm"] for rs in envs.values() for r in rs}, 5.5 * len(envs))
    fig, axes = plt.subplots(1, len(envs), figsize=(width, 4.4 + legend_h), squeeze=False, layout="constrained")
    labels = {}
    for ax, ((env, env_preset), rs) in zip(axes.flat, sorted(envs.items())):
        for arm in sorted({r["arm"] for r in rs}):
            pts = sorted((r["agents"], r["mean"], r["se"]) for r in rs if r["arm"] == arm and r["seeds"])
            if not pts:
                continue
            n, mean, se = (np.array(v, float) for v in zip(*pts))
            line = ax.errorbar(n, mean, yerr=np.nan_to_num(se), marker="o", capsize=3, label=arm, **styles[arm])
            labels.setdefault(arm, line)
        ax.set_title(env if env_preset == Config.env_preset else f"{env} ({env_preset})", fontsize=10)
        ax.set_xlabel("N (agents)")
        ax.set_ylabel(f"final {metric}")
        ax.set_xticks(sorted({r["agents"] for r in rs}))
        ax.grid(alpha=0.3)
    fig.suptitle(f"Final {metric} against the number of agents\n(mean ± s.e. over seeds)", fontsize=11)
    fig.legend(list(labels.values()), list(labels), loc="outside lower center", ncol=ncol, fontsize=8)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_all(groups: list[Group], group_rows: list[dict], out: Path, x_name: str, metric: str) -> list[Path]:
    styles = arm_styles(groups)
    written = plot_settings(groups, out, x_name, metric, styles)
    written.append(plot_panels(groups, out / "curves.png", x_name, metric, styles))
    for name in DIAGNOSTICS:
        written.append(plot_panels(groups, out / f"curves_{name.replace('/', '_')}.png", x_name, name, styles))
    written.append(plot_scaling(group_rows, out / "scaling.png", metric, styles))
    return [p for p in written if p is not None]
