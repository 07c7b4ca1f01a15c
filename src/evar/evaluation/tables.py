"""The paper's Tables 1 and 2 in its layout, our rows beside the paper's (Markdown).

The paper's numbers were measured on Matterport3D with a policy trained for a day on GPUs;
they are shown for orientation, not as comparable absolute values.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from evar.agents.base import agent_title

LEVEL_COLUMNS = ("easy", "moderate", "hard", "all")

PAPER_TABLE1: dict[str, tuple[float, ...]] = {
    # method: easy top1, top3, moderate top1, top3, hard top1, top3, all top1, top3,
    #         then change easy, moderate, hard, all (nan: not applicable)
    "Amodal-Rec + Single-View": (65.1, 84.3, 55.3, 77.1, 43.3, 66.5, 57.4, 78.0,
                                 float("nan"), float("nan"), float("nan"), float("nan")),
    "Amodal-Rec + Random": (64.7, 83.2, 55.2, 76.8, 42.4, 66.3, 57.0, 77.6,
                            -0.4, -0.1, -0.9, -0.4),
    "Amodal-Rec + Fixation": (64.8, 83.3, 55.1, 76.7, 44.4, 67.4, 57.1, 77.6,
                              -0.3, -0.2, 1.1, -0.3),
    "Amodal-Rec": (65.0, 83.5, 55.1, 76.6, 42.9, 66.5, 57.2, 77.7, -0.1, -0.2, -0.4, -0.2),
    "Ours + Single-View": (67.9, 86.2, 57.1, 77.8, 49.7, 70.8, 60.9, 80.7,
                           float("nan"), float("nan"), float("nan"), float("nan")),
    "Ours + Random": (62.0, 86.0, 49.0, 74.9, 39.2, 67.6, 53.4, 78.8, -5.9, -8.1, -10.5, -7.5),
    "Ours + Fixation": (66.2, 88.0, 58.0, 79.0, 56.1, 78.3, 61.8, 83.7, -1.7, 0.9, 6.4, 0.9),
    "Ours": (69.9, 88.3, 59.7, 80.4, 58.0, 80.2, 64.4, 84.3, 2.0, 2.6, 8.3, 3.5),
}
"""Paper Table 1 (success rates, %, on its MP3D test set)."""

PAPER_TABLE2: dict[str, tuple[float, ...]] = {
    # fusion or ablation: easy, moderate, hard top-1, all top-1, all top-3
    "ds": (69.9, 59.7, 58.0, 64.4, 84.3),
    "max": (69.3, 56.8, 56.4, 62.9, 80.3),
    "last": (66.2, 55.2, 55.7, 60.7, 79.5),
    "average": (68.5, 57.8, 57.5, 63.0, 82.6),
    "vote": (68.6, 57.8, 56.3, 62.8, 83.1),
    "w/o u-aware reward": (67.5, 57.8, 53.4, 61.6, 81.3),
}
"""Paper Table 2 (fusion rules with its trained policy, and the binary-reward ablation)."""

RECOGNIZER_TITLES = {"evidential": "Ours", "softmax": "Softmax", "amodal-rec": "Amodal-Rec"}


def _fmt(value: float, signed: bool = False) -> str:
    if value != value:  # nan
        return "-"
    return f"{value:+.1f}" if signed else f"{value:.1f}"


def _episodes_label(row: dict[str, Any]) -> str:
    """How many episodes a row's closed-set measures count: all, or the known-target ones."""
    open_set = row.get("open_set")
    if open_set:
        return f"{open_set['known_episodes']} known-target of {row['episodes']} episodes"
    return f"{row['episodes']} episodes"


def _seeds_label(row: dict[str, Any]) -> str:
    if row["seeds"] > 1 and row.get("seeds_share_rollout"):
        return "deterministic: 1 rollout"
    return f"{row['seeds']} seed{'s' if row['seeds'] > 1 else ''}"


def method_name(row: dict[str, Any]) -> str:
    """Paper-style method name: recognizer (+ policy)."""
    recognizer = recognizer_title(row["recognizer"])
    policy = agent_title(row["agent"])
    return f"{recognizer} + {policy}" if policy else recognizer


def table1(rows: Sequence[dict[str, Any]]) -> str:
    """Table 1: one line per (recognizer, agent) with ``ds`` fusion, then the paper's. With
    several seeds, All top-1 carries its standard error over seeds."""
    header = ("| Method | Easy top-1 | top-3 | Moderate top-1 | top-3 | Hard top-1 | top-3 | "
              "All top-1 | top-3 | Δ Easy | Δ Moderate | Δ Hard | Δ All |")
    lines = [header, "|" + "---|" * 13]
    for row in rows:
        if row["fusion"] != "ds":
            continue
        cells = [f"{_fmt(row['top1'][g])} | {_fmt(row['top3'][g])}" for g in LEVEL_COLUMNS]
        if row["seeds"] > 1 and not row.get("seeds_share_rollout"):
            cells[-1] = (f"{_fmt(row['top1']['all'])} ± {row['stderr_top1_all']:.1f} | "
                         f"{_fmt(row['top3']['all'])}")
        change = ["-"] * 4 if row["passive"] else [
            _fmt(row["change"][g], signed=True) for g in LEVEL_COLUMNS]
        lines.append(f"| {method_name(row)} (ours, {_episodes_label(row)}, "
                     f"{_seeds_label(row)}) | "
                     + " | ".join(cells) + " | " + " | ".join(change) + " |")
    for name, values in PAPER_TABLE1.items():
        cells = [_fmt(v) for v in values[:8]] + [_fmt(v, signed=True) for v in values[8:]]
        lines.append(f"| {name} (paper, MP3D) | " + " | ".join(cells) + " |")
    return "\n".join(lines)


BINARY_REWARD_AGENT = {"ours": "ours-binary"}
"""The binary-reward ablation of a learned agent: Table 2's "w/o u-aware reward" line."""


def table2(rows: Sequence[dict[str, Any]], agent: str) -> str:
    """Table 2: the fusion rules for one agent's rollouts, its binary-reward ablation's ds
    line where evaluated, then the paper's."""
    lines = ["| Fusion | Easy top-1 | Moderate top-1 | Hard top-1 | All top-1 | All top-3 |",
             "|" + "---|" * 6]
    ablation = BINARY_REWARD_AGENT.get(agent)
    chosen = [(row["fusion"], row) for row in rows if row["agent"] == agent]
    chosen += [("w/o u-aware reward", row) for row in rows
               if row["agent"] == ablation and row["fusion"] == "ds"]
    for label, row in chosen:
        t1, t3 = row["top1"], row["top3"]
        lines.append(f"| {label} ({method_name(row)}, ours) | {_fmt(t1['easy'])} | "
                     f"{_fmt(t1['moderate'])} | {_fmt(t1['hard'])} | {_fmt(t1['all'])} | "
                     f"{_fmt(t3['all'])} |")
    for name, values in PAPER_TABLE2.items():
        lines.append(f"| {name} (paper, MP3D, its PPO policy) | "
                     + " | ".join(_fmt(v) for v in values) + " |")
    return "\n".join(lines)


def _fusion_label(row: dict[str, Any]) -> str:
    params = row.get("fusion_params") or {}
    values = ", ".join(f"{k} = {v:.3g}" for k, v in params.items())
    return f"{row['fusion']} ({values})" if values else row["fusion"]


def three_decimals(value: float) -> str:
    """A fraction to three decimals, or ``-`` for NaN (not measured)."""
    return "-" if value != value else f"{value:.3f}"


def selective_table(rows: Sequence[dict[str, Any]], agent: str) -> str:
    """Calibration and selective prediction of the fused opinion at t = T for one agent's
    rollouts, one line per (recognizer, fusion), beside top-1. Rows without ``selective``
    (written by an older evar) are left out."""
    lines = ["| Method | Fusion | All top-1 | ECE | ECE (belief) | AUROC u→error | AURC | AUGRC |",
             "|" + "---|" * 8]
    for row in rows:
        sel = row.get("selective")
        if row["agent"] != agent or not sel:
            continue
        lines.append(f"| {method_name(row)} | {_fusion_label(row)} | {_fmt(row['top1']['all'])} | "
                     + " | ".join(three_decimals(sel[k]) for k in (
                         "ece", "ece_belief", "auroc_u_error", "aurc", "augrc")) + " |")
    return "\n".join(lines)


def selective_agents(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The agents with calibration and selective measures in ``rows``, in row order."""
    return list(dict.fromkeys(r["agent"] for r in rows if r.get("selective")))


SELECTIVE_NOTE = (
    "Calibration and selective prediction of the fused opinion at t = 10: ECE (15 equal-width "
    "bins) of the top projected probability b + u/K and of the top belief; AUROC of the fused "
    "u for the answer's errors; AURC and AUGRC (Traub et al. 2024) when rejecting the most "
    "uncertain first (lower is better). For the softmax recognizer 1 - max probability stands "
    "in for u.")


def open_set_table(rows: Sequence[dict[str, Any]], recognizer: str) -> str:
    """Rejection of unknown targets by one recognizer, one line per (agent, fusion) of the
    rows with ``open_set``: known-target top-1 (%), then fractions."""
    lines = ["| Agent | Fusion | Known top-1 | AUROC (u) | AUROC (entropy) | FPR@95 | "
             "Single-view AUROC |", "|" + "---|" * 7]
    for row in rows:
        measures = row.get("open_set")
        if row["recognizer"] != recognizer or not measures:
            continue
        lines.append(f"| {row['agent']} | {_fusion_label(row)} | "
                     f"{_fmt(measures['known_top1'])} | "
                     + " | ".join(three_decimals(measures[k]) for k in (
                         "auroc", "auroc_entropy", "fpr95", "auroc_single_view")) + " |")
    return "\n".join(lines)


def open_set_recognizers(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The recognizers with open-set measures in ``rows``, in row order."""
    return list(dict.fromkeys(r["recognizer"] for r in rows if r.get("open_set")))


def recognizer_title(recognizer: str) -> str:
    """A recognizer's name in tables (``Ours`` for the evidential one)."""
    return RECOGNIZER_TITLES.get(recognizer, recognizer)


OPEN_SET_NOTE = (
    "Rejecting targets of categories outside the task (piano, bicycle, guitar, ladder, "
    "suitcase, globe) by the fused opinion at t = 10: AUROC of the fused u (softmax: 1 - max "
    "probability) and of the entropy of the projected probability b + u/K for telling unknown "
    "targets from known ones (ties count half; 0.5 is chance); FPR@95: the share of known "
    "targets rejected at the threshold that rejects 95 % of unknown ones (lower is better); "
    "single-view AUROC: the same AUROC at t = 1. Known top-1 (%) is measured on the "
    "known-target episodes, as every top-1 of this split.")


def primary_rows(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of the recognizer that per-agent figures and filmstrips show: the evidential
    one when present (its uncertainty is what they are about), else the last row's."""
    names = [r["recognizer"] for r in rows]
    chosen = "evidential" if "evidential" in names else (names[-1] if names else "")
    return [r for r in rows if r["recognizer"] == chosen]


def showcase_agent(rows: Sequence[dict[str, Any]]) -> str | None:
    """The agent whose rollouts Table 2, the per-agent figures and the filmstrips show:
    ``ours`` where evaluated, else the last moving agent (None without one)."""
    moving = [r["agent"] for r in rows if not r["passive"]]
    return "ours" if "ours" in moving else (moving[-1] if moving else None)


def fusion_table_agent(rows: Sequence[dict[str, Any]]) -> str:
    """The agent whose rollouts Table 2 shows (:func:`showcase_agent`; ``fixation`` names
    the empty table of an evaluation without a moving agent)."""
    return showcase_agent(rows) or "fixation"


def report_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Both tables with a note on comparability."""
    fusion_agent = fusion_table_agent(rows)
    return "\n\n".join([
        "# Results", "Success rates (%) at t = T = 10. Rows marked *paper* were measured on "
        "Matterport3D by the paper's authors; they are shown for orientation and are not "
        "comparable in absolute terms with ours (a procedural MuJoCo world, our recognizer).",
        "## Table 1: recognition by difficulty, and the change from t = 1 to t = 10",
        table1(rows),
        f"## Table 2: fusion rules (rollouts of `{fusion_agent}`)",
        table2(rows, fusion_agent),
        *([f"## Calibration and selective prediction\n\n{SELECTIVE_NOTE}"]
          if selective_agents(rows) else []),
        *(part for agent in selective_agents(rows)
          for part in (f"### `{agent}`", selective_table(rows, agent))),
        *([f"## Open set\n\n{OPEN_SET_NOTE}"] if open_set_recognizers(rows) else []),
        *(part for recognizer in open_set_recognizers(rows)
          for part in (f"### {recognizer_title(recognizer)}", open_set_table(rows, recognizer))),
    ]) + "\n"
