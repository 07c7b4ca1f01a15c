"""``evar demo``: the main job on the embedded default.

A worked fusion example; the procedural world (preview PNGs, the shipped test split's
statistics, one replayed episode with the shipped recognizer's per-step and fused opinions);
then every agent with both shipped recognizers on the shipped test episodes, Tables 1 and 2,
and the HTML report.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from evar.cli.parsing import add_compile_argument, compile_mode, seed_list
from evar.evidence import FUSION_RULES, fuse, opinion

CLASSES = ("chair", "stool", "seating")
REPO_ROOT = Path(__file__).resolve().parents[3]


SHIPPED_RECOGNIZERS = ("evidential", "softmax")
DEMO_EPISODES = 600  # the first 20 test apartments; --full runs all 2,700


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``evar demo``."""
    demo = subparsers.add_parser(
        "demo", help="run the main job on the embedded default world",
        description=(
            "The main job: a worked fusion example; previews of the procedural world and a "
            "replayed test episode with the shipped recognizer's per-step and fused opinions; "
            f"then every agent (single-view, random, fixation) evaluated on the first "
            f"{DEMO_EPISODES} shipped test episodes (20 apartments; --full: all 2,700) with "
            "the shipped evidential and softmax recognizers, Tables 1 and 2 printed, and the "
            "HTML report written to OUT/report/index.html."),
    )
    demo.add_argument("--out", type=Path, default=Path("out/demo"),
                      help="output directory (default out/demo)")
    demo.add_argument("--full", action="store_true", help="evaluate on the whole test split")
    demo.add_argument("--seeds", type=seed_list, default=[0],
                      help="comma-separated seeds, e.g. 0,1,2,3,4 (default 0)")
    demo.add_argument("--workers", type=int, default=2, help="processes (default 2)")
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
    for rule in FUSION_RULES:
        fused = fuse(beliefs.unsqueeze(1), uncertainties.unsqueeze(1), rule)
        print(_row(f"  {rule}", fused.belief[0], fused.uncertainty[0]))
    print("\nThe first view alone would say 'stool' with u = "
          f"{float(uncertainties[0]):.2f}; ds fusion lets the confident later views decide.\n")


def world_tour(out: Path) -> None:
    """Preview PNGs, the test split's statistics and one replayed episode's frames."""
    import numpy as np

    from evar.world.env import make_env
    from evar.world.episodes import load_episodes
    from evar.world.preview import outline, save_png, write_preview
    from evar.world.stats import episode_stats, format_stats

    print("== The embedded world ==")
    for path in write_preview(out, variants=2, progress=False):
        print(f"wrote {path}")
    test_file = REPO_ROOT / "data" / "episodes" / "test.json.gz"
    episodes = load_episodes(test_file)
    stats = episode_stats(episodes)
    print("\n" + "\n".join(format_stats(stats).splitlines()[:1]))
    shares = stats["difficulty_share"]
    print(f"difficulty easy / moderate / hard: {100 * shares['easy']:.0f} / "
          f"{100 * shares['moderate']:.0f} / {100 * shares['hard']:.0f} % "
          "(paper 25 / 46 / 29 %); full table: evar episodes stats data/episodes/test.json.gz")
    episode = next(e for e in episodes if e.difficulty == 2)
    env = make_env(test_file, height=128, width=160)
    obs, info = env.reset(options={"episode_id": episode.episode_id})
    frames = []
    for action in (0, 0, 3, 1, 0, 0, 2, 0, 0, None):
        frame = obs["rgb"].copy()
        frame[outline(obs["target_mask"])] = (255, 0, 0)
        frames.append(frame)
        if action is not None:
            obs, _, _, _, info = env.step(action)
    env.close()
    strip = save_png(out / "episode.png", np.concatenate(frames, axis=1))
    print(f"replayed {episode.episode_id} (a hard {episode.target_category}, "
          f"{episode.euclidean_distance:.1f} m away); final distance {info['distance']:.1f} m; "
          f"frames: {strip}\n")
    recognize_steps(episode.episode_id, test_file)


def recognize_steps(episode_id: str, episodes_file: Path) -> None:
    """The shipped recognizer on each of an episode's ten views, fused step by step."""
    import numpy as np

    from evar.evidence import RunningFusion
    from evar.recognition.checkpoint import load_recognizer
    from evar.recognition.inference import predict
    from evar.world.categories import CATEGORIES
    from evar.world.env import make_env

    checkpoint = REPO_ROOT / "checkpoints" / "recognizer-evidential.safetensors"
    if not checkpoint.exists():
        print(f"(no shipped recognizer at {checkpoint}; skipping recognition)\n")
        return
    model, meta = load_recognizer(checkpoint, num_classes=len(CATEGORIES))
    height, width = meta["resolution"]
    env = make_env(episodes_file, height=height, width=width)
    obs, info = env.reset(options={"episode_id": episode_id})
    images, boxes = [], []
    for action in (0, 0, 3, 1, 0, 0, 2, 0, 0, None):
        images.append(obs["rgb"])
        boxes.append(obs["query_box"])
        if action is not None:
            obs, _, _, _, _ = env.step(action)
    env.close()
    out = predict(model, np.stack(images), np.stack(boxes))
    fusion = RunningFusion("ds")
    truth = info["target_category"]
    print(f"== The shipped evidential recognizer on that episode (truth: {truth}) ==")
    print(f"{'step':>4}  {'this view':<18}{'u':>6}   {'fused (ds)':<18}{'u':>6}")
    for t in range(len(images)):
        belief = torch.from_numpy(out["belief"][t])
        unc = torch.tensor(float(out["uncertainty"][t]))
        fused = fusion.update(belief, unc)
        k, j = int(belief.argmax()), int(fused.belief.argmax())
        print(f"{t + 1:>4}  {CATEGORIES[k]:<12}{float(belief[k]):.2f}  {float(unc):6.2f}   "
              f"{CATEGORIES[j]:<12}{float(fused.belief[j]):.2f}  {float(fused.uncertainty):6.2f}")
    print()


def evaluate_agents(out: Path, *, full: bool, workers: int, seeds: list[int],
                    compile: str) -> None:
    """Every heuristic agent with each shipped recognizer on the test split (or its first
    DEMO_EPISODES), then the report."""
    import time

    from evar.evaluation.report import build_report
    from evar.evaluation.runner import evaluate
    from evar.evaluation.tables import report_markdown
    from evar.fileio import atomic_write_json

    episodes = REPO_ROOT / "data" / "episodes" / "test.json.gz"
    limit = None if full else DEMO_EPISODES
    print(f"== Evaluation: {'all' if full else f'the first {DEMO_EPISODES}'} test episodes, "
          f"agents single-view, random, fixation, seeds {','.join(map(str, seeds))} ==")
    start = time.perf_counter()
    results = out / ("results-full.json" if full else "results.json")
    checkpoints = [REPO_ROOT / "checkpoints" / f"recognizer-{name}.safetensors"
                   for name in SHIPPED_RECOGNIZERS]
    rows = evaluate(episodes, ["single-view", "random", "fixation"], checkpoints, limit=limit,
                    seeds=seeds, workers=max(1, workers), compile=compile,
                    parts_dir=results.with_name(results.name + ".parts"), discard_stale=True)
    atomic_write_json(results, rows)
    print(report_markdown(rows))
    written = build_report(rows, out / "report")
    print(f"evaluated in {time.perf_counter() - start:.0f} s; results {results}")
    print(f"report: {written[-1]}")


def run_demo(args: argparse.Namespace) -> int:
    """Fusion example, world tour, evaluation of every agent, report."""
    mode = compile_mode(args)
    fusion_example()
    world_tour(args.out)
    evaluate_agents(args.out, full=args.full, workers=args.workers, seeds=args.seeds,
                    compile=mode)
    return 0
