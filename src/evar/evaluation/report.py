"""Assemble the report directory from ``evar eval`` rows: tables, figures, filmstrips, HTML."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from evar.agents.base import make_agent
from evar.data import recorded_file
from evar.errors import DataFileError
from evar.evaluation.figures import policy_runs, write_figures
from evar.evaluation.filmstrip import replay, safe_name, write_filmstrip
from evar.evaluation.html import write_report
from evar.evaluation.rollout import row_records
from evar.evaluation.tables import (
    OPEN_SET_NOTE,
    SELECTIVE_NOTE,
    fusion_table_agent,
    method_name,
    open_set_recognizers,
    open_set_table,
    primary_rows,
    recognizer_title,
    report_markdown,
    selective_agents,
    selective_table,
    showcase_agent,
    table1,
    table2,
)
from evar.fileio import atomic_write_bytes
from evar.recognition.checkpoint import read_checkpoint
from evar.task import LEVELS, UNKNOWN_CLASS
from evar.world.episodes.records import Episode, load_episodes

FIGURE_CAPTIONS = {
    "success_by_step.png": "Top-1 success by step for each agent, ds fusion (paper Fig. 4).",
    "uncertainty_by_difficulty.png": "Final top-1 success and fused uncertainty by difficulty "
                                     "(paper Fig. 5 left).",
    "uncertainty_by_step.png": "Mean fused uncertainty (steps 1..t) against the uncertainty of "
                               "step t alone (paper Fig. 5 right).",
    "success_by_category.png": "Final top-1 success per category, episodes in brackets "
                               "(supplementary Fig. 3).",
    "distance_and_actions.png": "Mean distance to the target and the share of each action by "
                                "step (supplementary Figs. 4-5).",
    "learning_curves.png": "PPO learning curves of the learned agents' policies: training "
                           "return and val top-1 against env steps.",
}


def _unknown_note(episode: Episode) -> str:
    """A caption's note on a target of an open-set category (no class of it to show)."""
    if episode.target_category_index == UNKNOWN_CLASS:
        return " (open set: not a class of the recognizer)"
    return ""


def _filmstrips(rows: Sequence[dict[str, Any]], out: Path, per_level: int
                ) -> list[tuple[str, str, str]]:
    moving = [r for r in primary_rows(rows) if r["fusion"] == "ds"
              and not r["passive"]]
    if not moving or per_level < 1:
        return []
    shown = showcase_agent(moving)
    row = next(r for r in moving if r["agent"] == shown)
    try:
        episodes = {e.episode_id: e
                    for e in load_episodes(recorded_file(row["episodes_file"]))}
        meta = read_checkpoint(recorded_file(row["checkpoint"]))[1]
        records = row_records(row)
    except DataFileError as error:
        raise DataFileError(f"filmstrips need the evaluation's inputs and records: {error} "
                            "(--filmstrips 0 reports without them)") from None
    missing = [i for i in row["episode_ids"] if i not in episodes]
    if missing:
        raise DataFileError(f"{row['episodes_file']} lacks {len(missing)} of the evaluated "
                            f"episodes (e.g. {missing[0]!r})")
    height, width = meta["resolution"]
    policy = row.get("policy_checkpoint")
    agent = make_agent(row["agent"], checkpoint=recorded_file(policy) if policy else None)
    chosen = []
    for level in range(len(LEVELS)):
        ids = [i for i in row["episode_ids"] if episodes[i].difficulty == level][:per_level]
        chosen += ids
    strips = []
    for episode_id in chosen:
        episode = episodes[episode_id]
        replayed = replay(episode, agent, row["seed_values"][0], records, height, width)
        png, gif = write_filmstrip(replayed, episode.target_category_index,
                                   out / "episodes" / safe_name(episode_id))
        strips.append((str(png.relative_to(out)), str(gif.relative_to(out)),
                       f"{episode_id}: a {LEVELS[episode.difficulty]} "
                       f"{episode.target_category}{_unknown_note(episode)}, "
                       f"{episode.euclidean_distance:.1f} m away, {method_name(row)}"))
    return strips


def build_report(rows: Sequence[dict[str, Any]], out: Path, *, filmstrips_per_level: int = 2
                 ) -> list[Path]:
    """Write tables.md, the figures, filmstrips and index.html under ``out``.

    The filmstrips and the learned agents' policy checkpoints (their learning curves) come
    first: when an input (episodes, checkpoints, records) is missing the error is raised
    before anything in ``out`` is replaced.
    """
    strips = _filmstrips(rows, out, filmstrips_per_level)
    runs = policy_runs(rows)
    written = [atomic_write_bytes(out / "tables.md", report_markdown(rows).encode())]
    figures = write_figures(rows, out, runs)
    written += figures
    fusion_agent = fusion_table_agent(rows)
    tables = [
        ("Table 1: recognition by difficulty",
         "Top-1 and top-3 success (%) at t = 10 with ds fusion, and the change in top-1 from "
         "the first view to the last.", table1(rows)),
        ("Table 2: fusion rules",
         f"The same rollouts of {fusion_agent} fused by each rule.", table2(rows, fusion_agent)),
        *((f"Calibration and selective prediction: {agent}", SELECTIVE_NOTE,
           selective_table(rows, agent)) for agent in selective_agents(rows)),
        *((f"Open set: {recognizer_title(recognizer)}", OPEN_SET_NOTE,
           open_set_table(rows, recognizer)) for recognizer in open_set_recognizers(rows)),
    ]
    written.append(write_report(out, tables=tables,
                                figures=[(p.name, FIGURE_CAPTIONS.get(p.name, p.name))
                                         for p in figures], filmstrips=strips))
    return written
