"""Does a calibration chosen on val hold on test? (docs/RESULTS.md, "Calibration and
selective prediction").

Two evaluations of one agent (``evar eval --json``; their records in ``*.json.parts``), one on
val and one on test, with the evidential recognizer. The script measures:

- the ds-fused top-1 at T on val, on test, and on val reweighted to the test split's mix of
  (category, difficulty) (how much of the val-test gap the split's design explains; the rest
  is the test split's held-out style);
- a post-fusion evidence map: the ds-fused total evidence ``E`` becomes ``c E**gamma``, class
  shares kept. It changes neither the answer nor the ranking by u, so top-1 and the AUROC of u
  for errors stay exactly ds's and only calibration moves. ``(c, gamma)`` is chosen on val by
  the ECE (15 bins) of the fused top projected probability at T, then scored on test. For
  reference only, the pair that would be best on test is printed too (an oracle: never a
  choice to ship);
- whether the recognizer's own uncertainty sees the shift: episodes binned by their views'
  mean u (val's quintiles), the val-chosen map's calibration gap (mean top projected
  probability minus accuracy) per bin on val and on test. Equal gaps at equal u would let a
  map conditioned on u transfer; a test gap above val's at the same u means the views are
  as sure on test and wrong more often.

    python benchmarks/calibration_transfer.py runs/policy/val-heuristics.json \\
        docs/results/test-full.json --agent fixation --json docs/results/calibration-transfer.json
"""

from __future__ import annotations

import argparse
import sys
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np
import torch

from evar.errors import EvarError
from evar.evaluation.calibration import GRIDS, fused_ece, grid_eces
from evar.evaluation.metrics import auroc_uncertainty_error, fused_by_step
from evar.evaluation.rollout import Records, evaluation_records
from evar.evidence import evidence_map
from evar.evidence.opinion import Opinion
from evar.fileio import atomic_write_json
from evar.recognition.metrics import topk_correct

GRID = GRIDS["ds_calibrated"]
"""The grid of the map ``E -> c E**gamma`` (``evar fusion calibrate``'s for ds_calibrated):
``gamma`` (1: a plain evidence scale) and ``ln c``."""


def fused_at_t(records: Records) -> tuple[torch.Tensor, torch.Tensor]:
    """ds-fused beliefs [E, K] and uncertainties [E] at T."""
    belief, unc = fused_by_step(records, "ds")
    return torch.from_numpy(belief[:, -1]), torch.from_numpy(unc[:, -1])


def calibration_grid(records: Records) -> np.ndarray:
    """ECE [len(gamma), len(ln c)] of ds_calibrated's top projected probability at T."""
    return np.array(grid_eces(records, "ds_calibrated")).reshape(
        len(GRID["gamma"]), len(GRID["log_c"]))


def reweighted_top1(val: Records, hits: np.ndarray, test: Records) -> tuple[float, float]:
    """Val top-1 with each (category, difficulty) cell weighted to its share of the test
    split, and the share of test episodes whose cell val has."""
    key_val, key_test = val.labels * 3 + val.difficulty, test.labels * 3 + test.difficulty
    weight = np.zeros(len(key_val))
    for key in np.unique(key_test):
        in_cell = key_val == key
        if in_cell.any():
            weight[in_cell] = (key_test == key).mean() / in_cell.mean()
    return 100 * float(np.average(hits, weights=weight)), float(np.isin(key_test,
                                                                          key_val).mean())


def gap_by_view_uncertainty(records: dict[str, Records], mapped: dict[str, Opinion],
                             hits: dict[str, np.ndarray], bins: int = 5
                             ) -> list[dict[str, Any]]:
    """Per bin of the episodes' mean single-view u (edges: val's quantiles), each split's
    episode count and calibration gap at T of its ``mapped`` fused opinions [E, K]."""
    mean_u = {s: r.uncertainty.mean(axis=1) for s, r in records.items()}
    edges = np.quantile(mean_u["val"], np.linspace(0, 1, bins + 1))
    edges[0], edges[-1] = -np.inf, np.inf
    confidence = {}
    for split, (belief, unc) in mapped.items():
        projected = belief + unc[:, None] / belief.shape[-1]
        confidence[split] = projected.max(dim=-1).values.numpy()
    rows = []
    for low, high in pairwise(edges):
        row: dict[str, Any] = {"u_low": None if np.isinf(low) else float(low),
                               "u_high": None if np.isinf(high) else float(high)}
        for split in records:
            inside = (mean_u[split] > low) & (mean_u[split] <= high)
            row[split] = {"episodes": int(inside.sum()), "gap": float(
                confidence[split][inside].mean() - hits[split][inside].mean())
                if inside.any() else None}
        rows.append(row)
    return rows


def transfer(val: Records, test: Records) -> dict[str, Any]:
    """Every figure of the module docstring, as one JSON-ready dict."""
    records = {"val": val, "test": test}
    fused = {s: fused_at_t(r) for s, r in records.items()}
    hits = {s: topk_correct(fused[s][0].numpy(), r.labels) for s, r in records.items()}
    grids = {s: calibration_grid(r) for s, r in records.items()}
    chosen = np.unravel_index(np.argmin(grids["val"]), grids["val"].shape)
    oracle = np.unravel_index(np.argmin(grids["test"]), grids["test"].shape)
    gamma, log_c = GRID["gamma"][chosen[0]], GRID["log_c"][chosen[1]]
    mapped = {s: evidence_map(belief, unc, gamma=gamma, log_c=log_c)
              for s, (belief, unc) in fused.items()}
    auroc = {s: {"ds": auroc_uncertainty_error(fused[s][1].numpy(), ~hits[s]),
                 "mapped": auroc_uncertainty_error(mapped[s].uncertainty.numpy(), ~hits[s])}
             for s in records}
    weighted, covered = reweighted_top1(val, hits["val"], test)
    return {"top1": {s: 100 * float(c.mean()) for s, c in hits.items()},
            "val_top1_in_test_mix": weighted, "test_cells_in_val": covered,
            "episodes": {s: len(r.labels) for s, r in records.items()},
            "ece_ds": {s: fused_ece(r, "ds") for s, r in records.items()},
            "chosen_on_val": {"gamma": gamma, "log_c": log_c,
                              "ece_val": float(grids["val"][chosen]),
                              "ece_test": float(grids["test"][chosen])},
            "oracle_on_test": {"gamma": GRID["gamma"][oracle[0]],
                               "log_c": GRID["log_c"][oracle[1]],
                               "ece_val": float(grids["val"][oracle]),
                               "ece_test": float(grids["test"][oracle])},
            "auroc_u_error": auroc,
            "gap_by_view_uncertainty": gap_by_view_uncertainty(records, mapped, hits),
            "gammas": list(GRID["gamma"]), "log_c": list(GRID["log_c"])}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("val", type=Path, help="evar eval JSON of the agent on val")
    parser.add_argument("test", type=Path, help="evar eval JSON of the same agent on test")
    parser.add_argument("--agent", help="the agent in both files (default: their only one)")
    parser.add_argument("--recognizer", default="evidential")
    parser.add_argument("--json", type=Path, help="write the figures here")
    args = parser.parse_args(argv)
    try:
        names, records = zip(*(evaluation_records(path, recognizer=args.recognizer,
                                                  agent=args.agent)
                               for path in (args.val, args.test)), strict=True)
        if names[0] != names[1]:
            raise EvarError(f"{args.val} holds {names[0]}, {args.test} {names[1]}: "
                            "compare one agent (--agent)")
    except EvarError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    result = {"agent": names[0], "recognizer": args.recognizer, "val": str(args.val),
              "test": str(args.test)} | transfer(*records)
    top1, chosen, oracle = result["top1"], result["chosen_on_val"], result["oracle_on_test"]
    print(f"{names[0]} ({args.recognizer}, ds, T = 10)")
    print(f"  top-1: val {top1['val']:.1f}, test {top1['test']:.1f}; val in the test mix "
          f"{result['val_top1_in_test_mix']:.1f}")
    print(f"  ECE of ds: val {result['ece_ds']['val']:.3f}, test {result['ece_ds']['test']:.3f}")
    print(f"  evidence map chosen on val (gamma {chosen['gamma']}, ln c {chosen['log_c']}): "
          f"ECE val {chosen['ece_val']:.3f}, test {chosen['ece_test']:.3f}")
    print(f"  oracle, chosen on test (gamma {oracle['gamma']}, ln c {oracle['log_c']}): "
          f"ECE val {oracle['ece_val']:.3f}, test {oracle['ece_test']:.3f}")
    print("  calibration gap of that map by the views' mean u (val's quintiles):")
    for row in result["gap_by_view_uncertainty"]:
        gaps = ", ".join(f"{s} {row[s]['gap']:+.3f} ({row[s]['episodes']})"
                         for s in ("val", "test") if row[s]["gap"] is not None)
        low, high = (f"{x:.4f}" if x is not None else "" for x in (row["u_low"], row["u_high"]))
        print(f"    u in ({low or '-inf'}, {high or 'inf'}]: {gaps}")
    if args.json:
        atomic_write_json(args.json, result)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
