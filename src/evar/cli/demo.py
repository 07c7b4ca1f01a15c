"""``evar demo``: the main job on the embedded default.

A worked fusion example; the procedural world (preview PNGs, the shipped test split's
statistics); the heuristic agents and the shipped PPO policy with both shipped recognizers
on the shipped test episodes, Tables 1 and 2; one worked episode acted by the policy and by
fixation (their saved per-step and fused opinions and filmstrips replayed through the
episode loop); and the HTML report.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch

from evar.cli.parsing import add_compile_argument, compile_mode, positive_int, seed_list
from evar.evidence import DEFAULT_FUSIONS, fuse, fusion_rule, opinion

if TYPE_CHECKING:
    from evar.world.episodes.records import Episode

CLASSES = ("chair", "stool", "seating")


SHIPPED_RECOGNIZERS = ("evidential", "softmax")
DEMO_AGENTS = ("single-view", "random", "fixation", "ours")
"""The heuristics and the paper's agent (its shipped policy, checkpoints/policy-uncertainty)."""
DEMO_EPISODES = 600  # the first test episodes in file order; --full runs the whole split
LIGHT_DEMO_EPISODES = 120
"""The demo's evaluation on a CPU without native bf16, where the recognizer runs in fp32 at
about a seventh of the bf16 rate (docs/RESULTS.md): 4 apartments' episodes, which keep the
demo within minutes of the bf16 one."""


def demo_episodes() -> tuple[int, str]:
    """How many test episodes the demo evaluates here, and why (empty: the default)."""
    from evar.recognition.precision import default_bf16

    if default_bf16():
        return DEMO_EPISODES, ""
    return LIGHT_DEMO_EPISODES, ("; this CPU has no native bf16, so the recognizer runs in "
                                 "fp32; --full evaluates the whole split")


def apartments_in(episodes: int) -> int:
    """How many apartments the first ``episodes`` shipped test episodes come from."""
    from evar.data import split_file
    from evar.world.episodes.records import load_episodes

    return len({e.scene_id for e in load_episodes(split_file("test"))[:episodes]})


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``evar demo``."""
    demo = subparsers.add_parser(
        "demo", help="run the main job on the embedded default world",
        description=(
            "The main job: a worked fusion example; previews of the procedural world; every "
            f"agent ({', '.join(DEMO_AGENTS)}: the heuristics and the shipped PPO policy) "
            f"evaluated on the first {DEMO_EPISODES} "
            "shipped test episodes (on a CPU without native bf16 the first "
            f"{LIGHT_DEMO_EPISODES}; --full: the whole test split) with the shipped "
            "evidential and softmax recognizers, Tables 1 and 2 printed; one hard episode "
            "acted by ours and by fixation, with the recognizer's per-step and fused "
            "opinions and each one's filmstrip; and the "
            "HTML report written to OUT/report/index.html. About 5-8 minutes on 2 cores "
            "(README)."),
    )
    demo.add_argument("--out", type=Path, default=Path("out/demo"),
                      help="output directory (default out/demo)")
    demo.add_argument("--full", action="store_true", help="evaluate on the whole test split")
    demo.add_argument("--seeds", type=seed_list, default=[0],
                      help="comma-separated seeds, e.g. 0,1,2,3,4 (default 0)")
    demo.add_argument("--workers", type=positive_int, default=2, help="processes (default 2)")
    add_compile_argument(demo)
    demo.set_defaults(func=run_demo)


def _row(name: str, belief: torch.Tensor, uncertainty: torch.Tensor) -> str:
    masses = "  ".join(f"{value:6.3f}" for value in belief.tolist())
    return f"{name:<18}{masses}  {float(uncertainty):6.3f}  -> {CLASSES[int(belief.argmax())]}"


def fusion_example() -> None:
    """Three views of one object, their opinions, and every fusion rule's answer."""
    views = {
        "t=1 far, occluded": [0.8, 1.2, 0.4],
        "t=2 closer": [6.0, 2.0, 0.5],
        "t=3 side view": [14.0, 1.0, 3.0],
    }
    evidence = torch.tensor(list(views.values()), dtype=torch.float64)
    beliefs, uncertainties = opinion(evidence)
    header = "".join(f"{name:>8}" for name in CLASSES)
    print("== Evidential fusion: three views of one chair ==")
    print("evidence -> opinion (b = e/S, u = K/S, S = sum(e + 1))\n")
    print(f"{'':<18}{header}  {'u':>6}")
    for (name, _), belief, unc in zip(views.items(), beliefs, uncertainties, strict=True):
        print(_row(name, belief, unc))
    print("\nFused over the three views:")
    for rule in DEFAULT_FUSIONS:
        fused = fuse(beliefs.unsqueeze(1), uncertainties.unsqueeze(1), rule)
        params = ", ".join(f"{k}={v:g}" for k, v in fusion_rule(rule).defaults.items())
        label = f"{rule}({params})" if params else rule  # at the defaults: uncalibrated
        print(_row(f"  {label}", fused.belief[0], fused.uncertainty[0]))
    print("\nThe first view alone would say 'stool' with u = "
          f"{float(uncertainties[0]):.2f}; ds fusion lets the confident later views decide.\n")


def world_tour(out: Path) -> None:
    """Preview PNGs and the test split's statistics."""
    from evar.data import split_file
    from evar.world.episodes.records import load_episodes
    from evar.world.episodes.stats import episode_stats, format_stats
    from evar.world.preview import write_preview

    print("== The embedded world ==")
    for path in write_preview(out, variants=2, progress=False):
        print(f"wrote {path}")
    stats = episode_stats(load_episodes(split_file("test")))
    print("\n" + "\n".join(format_stats(stats).splitlines()[:1]))
    shares = stats["difficulty_share"]
    print(f"difficulty easy / moderate / hard: {100 * shares['easy']:.0f} / "
          f"{100 * shares['moderate']:.0f} / {100 * shares['hard']:.0f} % "
          "(paper 25 / 46 / 29 %); full table: evar episodes stats data/episodes/test.json.gz\n")


def evaluate_agents(out: Path, *, full: bool, workers: int, seeds: list[int],
                    compile: str) -> list[dict[str, Any]]:
    """Every agent of :data:`DEMO_AGENTS` with each shipped recognizer on the test split (or
    its first DEMO_EPISODES), Tables 1 and 2; returns the rows."""
    import time

    from evar.data import recognizer_checkpoint, split_file
    from evar.evaluation.runner import evaluate
    from evar.evaluation.tables import report_markdown
    from evar.fileio import atomic_write_json

    agents = list(DEMO_AGENTS)
    count, why = demo_episodes()
    limit = None if full else count
    scope = ("the whole test split" if full else
             f"the first {count} test episodes ({apartments_in(count)} apartments{why})")
    print(f"== Evaluation: {scope}, agents {', '.join(agents)}, seeds "
          f"{','.join(map(str, seeds))} ==")
    start = time.perf_counter()
    results = out / ("results-full.json" if full else "results.json")
    checkpoints = [recognizer_checkpoint(name) for name in SHIPPED_RECOGNIZERS]
    rows = evaluate(split_file("test"), agents, checkpoints, limit=limit,
                    seeds=seeds, workers=workers, compile=compile,
                    parts_dir=results.with_name(results.name + ".parts"), discard_stale=True)
    atomic_write_json(results, rows)
    print(report_markdown(rows))
    print(f"evaluated in {time.perf_counter() - start:.0f} s; results {results}\n")
    return rows


WORKED_AGENTS = ("ours", "fixation")
"""The agents the demo's worked episode compares, on the same episode."""


def worked_episode(rows: list[dict[str, Any]], out: Path,
                   agents: tuple[str, ...] = WORKED_AGENTS) -> None:
    """One hard episode with the evidential recognizer, acted by each of ``agents`` (those
    evaluated): each one's saved per-step and fused opinions, and its filmstrip from a
    replay through the episode loop."""
    from evar.data import recorded_file
    from evar.world.episodes.records import load_episodes

    by_agent = {r["agent"]: r for r in rows
                if r["recognizer"] == "evidential" and r["fusion"] == "ds"}
    agents = tuple(agent for agent in agents if agent in by_agent)
    if not agents:
        return
    first = by_agent[agents[0]]
    episodes = {e.episode_id: e
                for e in load_episodes(recorded_file(first["episodes_file"]))}
    episode = next(episodes[i] for i in first["episode_ids"] if episodes[i].difficulty == 2)
    print(f"== A worked episode: {episode.episode_id}, a hard {episode.target_category} "
          f"{episode.euclidean_distance:.1f} m away, evidential recognizer ==")
    for agent in agents:
        _replay_episode(by_agent[agent], episode, agent, out)


def _replay_episode(row: dict[str, Any], episode: Episode, agent: str, out: Path) -> None:
    """Print ``agent``'s per-step and fused opinions on ``episode`` and write its
    filmstrip."""
    from evar.agents.base import make_agent
    from evar.data import recorded_file
    from evar.evaluation.filmstrip import replay, write_filmstrip
    from evar.evaluation.rollout import row_records
    from evar.recognition.checkpoint import read_checkpoint
    from evar.task import CATEGORIES

    records = row_records(row)
    height, width = read_checkpoint(recorded_file(row["checkpoint"]))[1]["resolution"]
    replayed = replay(episode, make_agent(agent), row["seed_values"][0], records, height,
                      width)
    png, gif = write_filmstrip(replayed, episode.target_category_index,
                               out / f"episode-{agent}")
    print(f"-- {agent} --")
    print(f"{'step':>4}  {'this view':<18}{'u':>6}   {'fused (ds)':<18}{'u':>6}")
    for t in range(len(replayed["frames"])):
        belief, fused = replayed["belief"][t], replayed["fused_belief"][t]
        k, j = int(belief.argmax()), int(fused.argmax())
        print(f"{t + 1:>4}  {CATEGORIES[k]:<12}{float(belief[k]):.2f}  "
              f"{float(replayed['uncertainty'][t]):6.2f}   {CATEGORIES[j]:<12}"
              f"{float(fused[j]):.2f}  {float(replayed['fused_uncertainty'][t]):6.2f}")
    print(f"filmstrip: {png} (animated: {gif})\n")


def run_demo(args: argparse.Namespace) -> int:
    """Fusion example, world tour, evaluation of every agent, a worked episode, report."""
    from evar.evaluation.report import build_report
    from evar.fileio import check_writable

    mode = compile_mode(args)
    check_writable(args.out)  # before any of the work
    fusion_example()
    world_tour(args.out)
    rows = evaluate_agents(args.out, full=args.full, workers=args.workers, seeds=args.seeds,
                           compile=mode)
    worked_episode(rows, args.out)
    written = build_report(rows, args.out / "report")
    print(f"report: {written[-1]}")
    return 0
