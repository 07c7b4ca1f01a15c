"""The paper's figures from ``evar eval`` rows (matplotlib, PNG)."""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from evar.evaluation.tables import method_name, primary_rows, showcase_agent
from evar.fileio import atomic_write_bytes
from evar.task import LEVELS


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path) -> Path:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    _pyplot().close(fig)
    return atomic_write_bytes(path, buffer.getvalue())


def _by_step(series: Sequence[tuple[str, Sequence[float]]], ylabel: str, title: str,
             path: Path) -> Path:
    """Lines over steps 1..T, one per (label, values)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    for label, values in series:
        ax.plot(range(1, len(values) + 1), values, marker="o", label=label)
    ax.set_xlabel("step t")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8)  # never on a line
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def success_by_step(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Fig. 4: top-1 (all) by step for each (recognizer, agent) with ``ds`` fusion."""
    series = [(method_name(r), r["top1_by_step"]["all"]) for r in rows if r["fusion"] == "ds"]
    return _by_step(series, "top-1 success (%)", "Success rate by step (ds fusion)", path)


def uncertainty_by_difficulty(row: dict[str, Any], path: Path) -> Path:
    """Fig. 5 left: final fused uncertainty and success for each difficulty level."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5, 4))
    x = np.arange(len(LEVELS))
    ax.bar(x - 0.2, [row["top1"][lv] / 100 for lv in LEVELS], 0.4, label="top-1 success")
    unc = row.get("uncertainty_by_level")
    if unc:
        ax.bar(x + 0.2, [unc[lv] for lv in LEVELS], 0.4, label="fused uncertainty")
    ax.set_xticks(x, LEVELS)
    ax.set_ylim(0, 1)
    ax.set_title(f"{method_name(row)}: success and uncertainty by difficulty")
    ax.legend()
    fig.tight_layout()
    return _save(fig, path)


def uncertainty_by_step(row: dict[str, Any], path: Path) -> Path:
    """Fig. 5 right: mean fused vs per-step uncertainty by step."""
    series = [("fused (steps 1..t)", row["uncertainty_by_step"]["fused"]),
              ("step t alone", row["uncertainty_by_step"]["per_step"])]
    return _by_step(series, "mean uncertainty u", f"{method_name(row)}: uncertainty by step",
                    path)


def success_by_category(row: dict[str, Any], path: Path) -> Path:
    """Supplementary Fig. 3: final top-1 per category (with counts)."""
    plt = _pyplot()
    items = sorted(row["by_category"].items(), key=lambda kv: -kv[1]["count"])
    fig, ax = plt.subplots(figsize=(10, 4))
    ax.bar(range(len(items)), [v["top1"] for _, v in items], color="tab:green")
    ax.set_xticks(range(len(items)), [f"{k} ({v['count']})" for k, v in items], rotation=75,
                  fontsize=7)
    ax.set_ylabel("top-1 success (%)")
    ax.set_title(f"{method_name(row)}: success by category (episodes in brackets)")
    fig.tight_layout()
    return _save(fig, path)


def distance_and_actions(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Supplementary Figs. 4-5: mean distance to the target by step, and action shares."""
    plt = _pyplot()
    moving = [r for r in rows if r["fusion"] == "ds" and r["action_shares_by_step"]]
    fig, axes = plt.subplots(1, 1 + len(moving), figsize=(4 * (1 + len(moving)), 3.5))
    axes = np.atleast_1d(axes)
    for row in (r for r in rows if r["fusion"] == "ds"):
        values = row["distance_by_step"]
        axes[0].plot(range(1, len(values) + 1), values, marker="o", label=method_name(row))
    axes[0].set_xlabel("step t")
    axes[0].set_ylabel("distance to target (m)")
    axes[0].legend(fontsize=7)
    for ax, row in zip(axes[1:], moving, strict=True):
        shares = np.array(row["action_shares_by_step"])
        bottom = np.zeros(len(shares))
        for a, name in enumerate(row["action_names"]):
            ax.bar(range(1, len(shares) + 1), shares[:, a], bottom=bottom, label=name)
            bottom += shares[:, a]
        ax.set_title(method_name(row), fontsize=9)
        ax.set_xlabel("step t")
        ax.set_ylim(0, 1)
    if moving:
        axes[-1].legend(fontsize=6, loc="lower right")
    fig.tight_layout()
    return _save(fig, path)


def learning_curves(runs: Sequence[tuple[str, dict[str, Any]]], path: Path) -> Path:
    """PPO learning curves, one line per (label, policy-checkpoint metadata): the mean
    episode return of the training rollouts (a moving average over ~2 % of the updates)
    and val top-1 of the fused answer, against env steps."""
    plt = _pyplot()
    fig, (returns_ax, top1_ax) = plt.subplots(1, 2, figsize=(10, 3.8))
    for label, meta in runs:
        if meta["returns"]:
            steps, values = np.array(meta["returns"], dtype=float).T
            window = max(1, len(values) // 50)
            smooth = np.convolve(values, np.ones(window) / window, mode="valid")
            returns_ax.plot(steps[window - 1:], smooth, label=label)
        if meta["history"]:
            top1_ax.plot([h["env_steps"] for h in meta["history"]],
                         [h["top1"] for h in meta["history"]], marker="o", label=label)
    returns_ax.set_ylabel("training return (mean per episode)")
    top1_ax.set_ylabel("val top-1 (%), ds fusion at T")
    for ax in (returns_ax, top1_ax):
        ax.set_xlabel("env steps")
        ax.grid(alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=7)
        else:  # e.g. a best checkpoint written before returns were kept with it
            ax.text(0.5, 0.5, "not recorded", ha="center", va="center",
                    transform=ax.transAxes, color="grey")
    fig.tight_layout()
    return _save(fig, path)


def policy_runs(rows: Sequence[dict[str, Any]]) -> list[tuple[str, dict[str, Any]]]:
    """(agent, checkpoint metadata) of each learned agent's policy checkpoint in ``rows``,
    once per agent: the row's ``policy_checkpoint``, or where a row predates that record
    (None: the agent ran with its shipped policy) the shipped one."""
    from evar.agents.base import agent_names, shipped_checkpoint
    from evar.agents.ppo import read_policy
    from evar.data import recorded_file

    learned = set(agent_names(learned_only=True))
    checkpoints: dict[str, Any] = {}
    for row in rows:
        path = row.get("policy_checkpoint")
        if path is None and row["agent"] in learned:
            path = shipped_checkpoint(row["agent"])
        if path is not None:
            checkpoints[row["agent"]] = path
    return [(agent, read_policy(recorded_file(path))[1]) for agent, path in checkpoints.items()]


def write_figures(rows: Sequence[dict[str, Any]], out: Path,
                  runs: Sequence[tuple[str, dict[str, Any]]] = ()) -> list[Path]:
    """Every figure under ``out``; per-agent figures use the ``ds`` row of the
    :func:`~evar.evaluation.tables.showcase_agent` (else the last ``ds`` row) of the
    :func:`~evar.evaluation.tables.primary_rows` recognizer; ``runs`` (see
    :func:`policy_runs`) adds the learning curves."""
    primary = primary_rows(rows)
    ds_rows = [r for r in primary if r["fusion"] == "ds"]
    if not ds_rows:
        return []
    shown = showcase_agent(ds_rows)
    main_row = next((r for r in ds_rows if r["agent"] == shown), ds_rows[-1])
    curves = [learning_curves(runs, out / "learning_curves.png")] if runs else []
    return [success_by_step(rows, out / "success_by_step.png"),
            uncertainty_by_difficulty(main_row, out / "uncertainty_by_difficulty.png"),
            uncertainty_by_step(main_row, out / "uncertainty_by_step.png"),
            success_by_category(main_row, out / "success_by_category.png"),
            distance_and_actions(primary, out / "distance_and_actions.png"), *curves]
