"""Argument parsing helpers: one-line errors with exit code 2, comma-separated lists."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import NoReturn


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line on stderr (then exit code 2)."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"{self.prog}: error: {message} (see --help)\n")
        sys.exit(2)


def int_list(text: str) -> list[int]:
    """Parse ``"1,1000,1e6"`` into ``[1, 1000, 1000000]``."""
    try:
        values = [int(float(item)) for item in text.split(",") if item.strip()]
    except (ValueError, OverflowError):  # "x", or "inf" / "1e400"
        message = f"expected comma-separated integers, got {text!r}"
        raise argparse.ArgumentTypeError(message) from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"expected positive integers, got {text!r}")
    return values


def _integer(text: str) -> int:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if not value.is_integer():
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}")
    return int(value)


def positive_int(text: str) -> int:
    """Parse an integer >= 1 (a count: episodes, workers, shards, ...)."""
    value = _integer(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


def nonnegative_int(text: str) -> int:
    """Parse an integer >= 0 (a seed, or a count where 0 means none)."""
    value = _integer(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return value


def seed_list(text: str) -> list[int]:
    """Parse ``"0,1,2"`` into non-negative integers."""
    try:
        values = [int(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated seeds, got {text!r}") from None
    if not values or min(values) < 0:
        raise argparse.ArgumentTypeError(f"expected non-negative seeds, got {text!r}")
    if len(set(values)) != len(values):
        raise argparse.ArgumentTypeError(f"seeds repeat in {text!r}")
    return values


def name_path_pairs(text: str) -> dict[str, Path]:
    """Parse ``"ours=a.safetensors,ours-binary=b.safetensors"`` into a name -> path dict."""
    pairs: dict[str, Path] = {}
    for item in (i.strip() for i in text.split(",") if i.strip()):
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise argparse.ArgumentTypeError(f"expected NAME=PATH, got {item!r}")
        if name in pairs:
            raise argparse.ArgumentTypeError(f"{name!r} is given twice")
        pairs[name] = Path(path)
    return pairs


def positive_float(text: str) -> float:
    """Parse a float > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value


def add_compile_argument(parser: argparse.ArgumentParser) -> None:
    """``--compile auto|on|off`` (default ``$EVAR_COMPILE``, else ``auto``)."""
    parser.add_argument(
        "--compile", metavar="auto|on|off", default=None,
        help="torch.compile the recognizer: ~1.6x faster inference after a ~30 s compile per "
             "process (benchmarks/results/recognizer.json); auto = when a C++ compiler is "
             "installed (default $EVAR_COMPILE, else auto)")


def compile_mode(args: argparse.Namespace) -> str:
    """The ``--compile`` value, checked (``ConfigError`` names the valid ones)."""
    from evar.recognition.inference import compile_mode_default, resolve_compile

    mode = args.compile or compile_mode_default()
    resolve_compile(mode)  # validates
    return mode


def add_export_arguments(parser: argparse.ArgumentParser, checkpoint_help: str) -> None:
    """``--checkpoint``, ``--out`` and ``--fp32`` of an ``export`` subcommand."""
    parser.add_argument("--checkpoint", required=True, type=Path, help=checkpoint_help)
    parser.add_argument("--out", required=True, type=Path, help="output .safetensors")
    parser.add_argument("--fp32", action="store_true", help="keep fp32 weights")


def announce_run(out: Path, resume: bool) -> None:
    """Say on stderr (rank 0 only) whether a training command resumes the run in ``out`` or
    starts one: ``--resume`` also starts a run where ``out`` holds none, so a mistyped
    ``--out`` shows at once."""
    if os.environ.get("RANK", "0") != "0":
        return
    if (out / "last.safetensors").exists():
        if resume:  # without --resume the command refuses the run with its own message
            print(f"resuming the run in {out}", file=sys.stderr)
    else:
        print(f"{out} holds no run: starting a new one", file=sys.stderr)
