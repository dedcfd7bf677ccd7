"""``coloc-fg view FILE.rrd|OUT``: open rerun recordings in the viewer where there is a
display, and otherwise say how to open them."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

from ..errors import ColocError
from ..rrd import rerun_cli


def _add_view(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "view",
        help="open rerun recordings (a .rrd file, or a results folder's recordings/)",
        description="Open rerun recordings in the rerun viewer: a .rrd file, or every "
        "recording of a results folder (OUT/recordings/*.rrd, written by coloc-fg run "
        "--rerun). Without a display it says how to open them elsewhere or in a browser.",
    )
    p.add_argument("target", nargs="+", metavar="FILE.rrd|OUT")
    p.set_defaults(func=_cmd_view)


def recordings_of(target: Path) -> list[Path]:
    """The recordings a file or folder names (an error says what is wrong)."""
    if target.is_dir():
        found = sorted((target / "recordings").glob("*.rrd")) or sorted(target.glob("*.rrd"))
        if not found:
            raise ColocError(f"{target}: no recordings (recordings/*.rrd); write them with "
                             "coloc-fg run --rerun")
        return found
    if not target.exists():
        raise ColocError(f"{target}: no such file or folder")
    if target.suffix != ".rrd":
        raise ColocError(f"{target}: not a .rrd file (a rerun recording) or a results folder")
    return [target]


def has_display() -> bool:
    return sys.platform in ("darwin", "win32") or bool(
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _cmd_view(args: argparse.Namespace) -> int:
    files = [f for t in args.target for f in recordings_of(Path(t))]
    names = " ".join(str(f) for f in files)
    if has_display():
        subprocess.Popen([rerun_cli(), *map(str, files)], start_new_session=True)
        print(f"opening {len(files)} recording(s) in the rerun viewer: {names}")
        return 0
    print(f"no display here, so no viewer: {len(files)} recording(s): {names}\n"
          f"- on a machine with a display (with rerun-sdk installed): rerun {names}\n"
          f"- or in a browser, served from here: rerun --serve-web {names}  (then open "
          "http://localhost:9090; over ssh, forward ports 9090 and 9876)")
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    _add_view(sub)
