"""Compare cameras (field of view x start tilts) on the same apartments (docs/WORLD.md, "Camera").

For each horizontal FOV and each set of start tilts (the camera tilts an episode may start
at), val and test episodes are sampled in the same apartments with the same seeds (the
sampler's acceptance depends on the view, so the episodes themselves differ), then measured:
the test episodes' difficulty mix, the fixation agent's motion on them (blocked and colliding
forward moves, identical frames), the shortcut audit (k-NN on the query box, and on box +
visible colour, fitted on val, scored on test) and where the floor first appears in a level
view.

    python benchmarks/compare_camera.py --fov 36 41.8 --start-tilts=0 --start-tilts=-10,0 \
        --start-tilts=-10,0,10 --json benchmarks/results/camera.json
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

import evar.world  # noqa: F401  (chooses the GL backend before MuJoCo loads)
from evar.bench.machine import cpu_model
from evar.bench.world import fixation_motion
from evar.evaluation.audit import shortcut_audit
from evar.fileio import atomic_write_json
from evar.task import GENERATOR_VERSION
from evar.world.episodes.sampling import make_episodes
from evar.world.episodes.stats import episode_stats
from evar.world.sim.kinematics import AgentConfig
from evar.world.sim.render import vertical_fov

FOVS = (36.0, 41.8)
"""Horizontal FOVs compared by default: world v4's and v3's (34 deg vertical); world v2 also
measured 60 and Habitat's 90 (benchmarks/results/fov.json)."""

START_TILTS = ((0.0,), (-10.0, 0.0), (-10.0, 0.0, 10.0))
"""Start-tilt sets compared by default: level, level or one look down, or one look either way."""


def parse_tilts(text: str) -> tuple[float, ...]:
    """``"-10,0"`` -> ``(-10.0, 0.0)``."""
    try:
        return tuple(float(t) for t in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"start tilts must be comma-separated degrees, got "
                                         f"{text!r}") from None


def measure(hfov: float, tilts: tuple[float, ...], *, val_apartments: int,
            test_apartments: int, per_apartment: int, height: int, width: int,
            workers: int) -> dict[str, Any]:
    """Every measure of one camera."""
    body = AgentConfig(hfov_deg=hfov, start_tilts_deg=tilts)
    val = make_episodes("val", count=val_apartments * per_apartment,
                        apartments=val_apartments, workers=workers, agent=body)
    test = make_episodes("test", count=test_apartments * per_apartment,
                         apartments=test_apartments, workers=workers, agent=body,
                         category_floor=0)  # the natural mix
    audit = shortcut_audit(val, test, height=height, width=width, body=body, progress=True)
    vfov = vertical_fov(hfov, height, width)
    return {"hfov_deg": hfov, "vfov_deg": vfov, "start_tilts_deg": list(tilts),
            "floor_visible_from_m": body.camera_height / math.tan(math.radians(vfov) / 2),
            "val_episodes": len(val), "test_episodes": len(test),
            "difficulty_percent": {level: 100 * share for level, share
                                   in episode_stats(test)["difficulty_share"].items()},
            **fixation_motion(len(test), height, width, episodes=test, body=body),
            "box_top1": audit["box_top1"], "box_colour_top1": audit["box_colour_top1"],
            "majority_top1": audit["majority_top1"]}


def table(rows: list[dict[str, Any]]) -> str:
    """The comparison as a Markdown table."""
    lines = ["| horizontal / vertical FOV | start tilts | floor seen from | "
             "easy / moderate / hard | blocked forward | touching | identical frames | "
             "box k-NN | box+colour k-NN |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        mix = " / ".join(f"{r['difficulty_percent'][k]:.0f}"
                         for k in ("easy", "moderate", "hard"))
        lines.append(
            f"| {r['hfov_deg']:.1f} / {r['vfov_deg']:.1f} deg "
            f"| {', '.join(f'{t:g}' for t in r['start_tilts_deg'])} deg "
            f"| {r['floor_visible_from_m']:.2f} m "
            f"| {mix} % | {100 * r['blocked_forward_rate']:.1f} % "
            f"| {100 * r['collided_forward_rate']:.1f} % | {100 * r['identical_frame_rate']:.1f} % "
            f"| {r['box_top1']:.1f} % | {r['box_colour_top1']:.1f} % |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fov", type=float, nargs="+", default=list(FOVS),
                        help="horizontal FOVs to compare (deg)")
    parser.add_argument("--start-tilts", type=parse_tilts, action="append",
                        help="a set of start tilts (deg, comma-separated; repeat for several "
                             "sets; a set starting with '-' needs --start-tilts=-10,0); "
                             "default: 0 | -10,0 | -10,0,10")
    parser.add_argument("--val-apartments", type=int, default=20)
    parser.add_argument("--test-apartments", type=int, default=20)
    parser.add_argument("--per-apartment", type=int, default=20,
                        help="episodes sampled per apartment")
    parser.add_argument("--height", type=int, default=256)
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", help="write the measures here")
    args = parser.parse_args(argv)
    rows = [measure(fov, tilts, val_apartments=args.val_apartments,
                    test_apartments=args.test_apartments, per_apartment=args.per_apartment,
                    height=args.height, width=args.width, workers=args.workers)
            for fov in args.fov for tilts in args.start_tilts or START_TILTS]
    print(table(rows))
    if args.json:
        atomic_write_json(args.json, {"cpu": cpu_model(), "generator": GENERATOR_VERSION,
                                      "rows": rows, "settings": vars(args)})
    return 0


if __name__ == "__main__":
    sys.exit(main())
