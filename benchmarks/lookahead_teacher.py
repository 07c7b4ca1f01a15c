"""How much a policy could gain over fixation: greedy look-ahead teachers in the simulator.

At every step a teacher previews all five actions (``ActiveRecognitionEnv.preview``), scores
each candidate view with the recognizer and takes the action whose view, fused with the views
so far (ds), scores best:

``oracle`` (the fused belief in the true class) or ``confident`` (the fused top belief)
(:mod:`evar.agents.lookahead`).

Fixation drives the same episodes through the same loop. A teacher far above fixation is a
target a cloned policy could learn from (DAgger); one level with it is not. Prints top-1 at
T = 10 (ds) by difficulty and writes JSON.

    python benchmarks/lookahead_teacher.py --episodes val --limit 200 --json PATH
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from evar.agents.heuristics import FixationAgent
from evar.agents.lookahead import candidate_scores
from evar.bench.machine import cpu_model
from evar.data import split_file
from evar.evidence.fusion import ds_combine
from evar.recognition.checkpoint import load_recognizer
from evar.recognition.inference import Predictor
from evar.task import ACTIONS, EPISODE_STEPS, LEVELS
from evar.world.env import make_env
from evar.world.episodes.records import Episode, load_episodes


def opinion(predictor: Predictor, images: np.ndarray, boxes: np.ndarray
            ) -> tuple[torch.Tensor, torch.Tensor]:
    """Beliefs [N, K] and uncertainties [N] of N views."""
    out = predictor(images, boxes)
    return torch.from_numpy(out["belief"]), torch.from_numpy(out["uncertainty"])


def run(episodes: list[Episode], predictor: Predictor, objective: str | None, *, height: int,
        width: int) -> dict[str, list]:
    """Drive each episode with the look-ahead teacher of ``objective`` (None: fixation); per
    episode the ds-fused answer's correctness at T = 10 and the actions taken."""
    env = make_env(episodes, height=height, width=width, cache_apartments=1)
    agent = FixationAgent()
    state = agent.initial_state(1)
    correct, taken = [], []
    try:
        for episode in tqdm(episodes, desc=objective or "fixation", unit="ep"):
            observation, info = env.reset(options={"episode_id": episode.episode_id})
            label = torch.tensor(info["target_category_index"])
            belief, u = (x[0] for x in opinion(predictor, observation["rgb"][None],
                                               observation["query_box"][None]))
            actions = []
            for t in range(EPISODE_STEPS - 1):
                if objective is None:
                    views = {k: observation[k][None] for k in ("rgb", "query_box")}
                    action = int(agent.act(views, state, np.array([t == 0]))[0][0])
                    observation, *_ = env.step(action)
                    view_b, view_u = (x[0] for x in opinion(
                        predictor, observation["rgb"][None], observation["query_box"][None]))
                else:
                    previews = [env.preview(a) for a in range(len(ACTIONS))]
                    candidate_b, candidate_u = opinion(
                        predictor, np.stack([p["rgb"] for p in previews]),
                        np.stack([p["query_box"] for p in previews]))
                    action = int(candidate_scores(belief, u, candidate_b, candidate_u, label,
                                                  objective).argmax())
                    env.step(action)
                    view_b, view_u = candidate_b[action], candidate_u[action]
                belief, u = ds_combine(belief, u, view_b, view_u)
                actions.append(action)
            correct.append(bool(int(belief.argmax()) == int(label)))
            taken.append(actions)
    finally:
        env.close()
    return {"correct": correct, "actions": taken}


def top1_by_difficulty(episodes: list[Episode], correct: list[bool]) -> dict[str, float]:
    """Top-1 (%) per difficulty level and over all."""
    hits = np.array(correct, float)
    levels = np.array([e.difficulty for e in episodes])
    result = {name: round(100 * float(hits[levels == level].mean()), 1)
              for level, name in enumerate(LEVELS) if (levels == level).any()}
    return result | {"all": round(100 * float(hits.mean()), 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", default="val", help="split name or episodes file")
    parser.add_argument("--limit", type=int, default=200, help="first N episodes")
    parser.add_argument("--recognizer", default="checkpoints/recognizer-evidential.safetensors")
    parser.add_argument("--teachers", default="fixation,oracle,confident")
    parser.add_argument("--json", type=Path, required=True)
    args = parser.parse_args()
    torch.set_num_threads(1)
    episodes = load_episodes(split_file(args.episodes))[:args.limit]
    model, meta = load_recognizer(args.recognizer)
    height, width = meta["resolution"]
    predictor = Predictor(model.eval(), batch_size=len(ACTIONS), compile="off")
    rows = {}
    for name in args.teachers.split(","):
        began = time.perf_counter()
        result = run(episodes, predictor, None if name == "fixation" else name,
                     height=height, width=width)
        actions = np.array(result["actions"])
        rows[name] = {"top1": top1_by_difficulty(episodes, result["correct"]),
                      "action_shares": {a: round(float((actions == i).mean()), 3)
                                        for i, a in enumerate(ACTIONS)},
                      "seconds": round(time.perf_counter() - began, 1)}
        print(name, rows[name]["top1"], rows[name]["action_shares"], flush=True)
    record = {"episodes": args.episodes, "limit": len(episodes), "recognizer": args.recognizer,
              "fusion": "ds", "cpu": cpu_model(), "rows": rows}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    main()
