"""The ``coloc-fg`` command: one module per group of subcommands (:mod:`.experiments`:
``run``, ``sweep``, ``compare``; :mod:`.trajectories`: ``eval``, ``calibrate``;
:mod:`.simulation`: ``simulate``, ``replay``; :mod:`.view`: ``view``; :mod:`.remote`:
``remote``; :mod:`.aruco`: ``aruco detect|calibrate-camera|print``).

Every :class:`~coloc_fg.errors.ColocError` is printed as one line ``coloc-fg: error: ...`` on
stderr with exit status 2 (as argparse does for bad arguments); no traceback. SIGTERM and
SIGHUP clean up as Ctrl-C does.
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Sequence

from ..errors import ColocError
from ..version import __version__
from . import aruco, experiments, remote, signals, simulation, trajectories, view
from .signals import Interrupted


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="coloc-fg",
        description="Co-located multi-user VR: headset SLAM aligned to motion capture.",
    )
    parser.add_argument("--version", action="version", version=f"coloc-fg {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    experiments.add_commands(sub)
    trajectories.add_commands(sub)
    simulation.add_commands(sub)
    view.add_commands(sub)
    remote.add_commands(sub)
    aruco.add_commands(sub)
    return parser


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> str:
    return f"coloc-fg: warning: {message}\n"


def main(argv: Sequence[str] | None = None) -> int:
    import warnings

    warnings.formatwarning = _one_line_warning
    parser = build_parser()
    args = parser.parse_args(argv)
    previous = signals.install()
    try:
        return int(args.func(args))
    except ColocError as exc:
        print(f"coloc-fg: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        signum = exc.signum if isinstance(exc, Interrupted) else signal.SIGINT
        print(f"coloc-fg: interrupted ({signal.Signals(signum).name})", file=sys.stderr)
        return 128 + signum
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
