"""Entry point of the ``evar`` command."""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Sequence

from evar import __version__
from evar.cli import bench, demo, episodes, evaluate, fusion, policy, recognizer, report, world
from evar.cli.parsing import Parser
from evar.errors import EvarError
from evar.interrupts import Terminated, raise_terminated

COMMANDS = (demo, world, episodes, recognizer, policy, evaluate, fusion, report, bench)


def build_parser() -> Parser:
    """The full ``evar`` argument parser."""
    parser = Parser(
        prog="evar",
        description=(
            "Evidential active recognition: an embodied agent in a 3-D indoor world is shown a "
            "box around an object, may move and look around for 9 steps (10 views), and must "
            "name the object together with how sure it is (CVPR 2024, Fan et al.)."
        ),
        epilog="Run 'evar COMMAND --help' for the options of a command.",
    )
    parser.add_argument("--version", action="version", version=f"evar {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True,
                                       parser_class=Parser)
    for command in COMMANDS:
        command.add_parser(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``evar``; user errors print one line on stderr and return exit code 2.

    SIGINT and SIGTERM stop the command cleanly: worker processes are terminated, finished
    parts and outputs are kept, and the exit code is 130 (SIGINT) or 143 (SIGTERM).
    """
    args = build_parser().parse_args(argv)
    previous = signal.signal(signal.SIGTERM, raise_terminated)
    try:
        return int(args.func(args))
    except EvarError as error:
        print(f"evar: error: {error}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader of stdout (e.g. `| head`) stopped reading: quietly
        _silence_stdout()
        return 141  # as a process killed by SIGPIPE
    except OSError as error:  # the last resort for a file the checks above did not foresee
        print(f"evar: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as interrupt:
        name = "terminated" if isinstance(interrupt, Terminated) else "interrupted"
        print(f"evar: {name}; finished outputs were left as they were", file=sys.stderr)
        return 143 if isinstance(interrupt, Terminated) else 130
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that Python's flush at exit does not fail again."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (AttributeError, OSError, ValueError):  # a stdout without a file descriptor
        pass
