"""Results folders: coloc-fg writes, replaces and deletes only what it created."""

import json
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from coloc_fg.cli import main
from coloc_fg.errors import OutputError
from coloc_fg.output_folder import MARKER, PARTIAL, OutputFolder, atomic_write

ROOT = Path(__file__).resolve().parents[1]


def _publish(folder: OutputFolder, files: dict[str, str]) -> list[Path]:
    for rel, text in files.items():
        (folder.staging / rel).parent.mkdir(parents=True, exist_ok=True)
        (folder.staging / rel).write_text(text)
    return folder.publish()


def test_a_new_folder_is_marked_and_lists_what_it_holds(tmp_path):
    out = tmp_path / "a" / "b"
    folder = OutputFolder.open(out)
    written = _publish(folder, {"results.csv": "x\n", "figures/line.png": "png"})
    assert written[-1] == out / "results.csv"  # results last
    marker = json.loads((out / MARKER).read_text())
    assert marker["files"] == ["figures/line.png", "results.csv"]
    assert not (out / PARTIAL).exists()


def test_a_foreign_folder_is_never_written_into_even_with_force(tmp_path):
    home = tmp_path / "home"
    (home / "Documents").mkdir(parents=True)
    (home / ".bashrc").write_text("alias x=y\n")
    (home / "Documents" / "thesis.txt").write_text("years of work\n")
    for force in (False, True):
        with pytest.raises(OutputError, match="not made by coloc-fg"):
            OutputFolder.open(home, force=force)
    assert (home / "Documents" / "thesis.txt").read_text() == "years of work\n"
    assert sorted(p.name for p in home.iterdir()) == [".bashrc", "Documents"]


def test_an_empty_existing_folder_is_taken(tmp_path):
    folder = OutputFolder.open(tmp_path)
    _publish(folder, {"results.csv": "x\n"})
    assert (tmp_path / MARKER).is_file()


def test_results_are_replaced_only_with_force_and_only_what_coloc_fg_wrote(tmp_path):
    out = tmp_path / "res"
    _publish(OutputFolder.open(out), {"results.csv": "old\n", "figures/line.png": "a",
                                      "figures/circle.png": "b"})
    (out / "notes.txt").write_text("mine\n")
    (out / "figures" / "sketch.png").write_text("mine too\n")
    with pytest.raises(OutputError, match="already holds results.csv; .*--force"):
        OutputFolder.open(out)
    folder = OutputFolder.open(out, force=True)
    # nothing is lost until the new run has finished
    assert (out / "results.csv").read_text() == "old\n"
    _publish(folder, {"results.csv": "new\n", "figures/line.png": "c"})
    assert (out / "results.csv").read_text() == "new\n"
    assert not (out / "figures" / "circle.png").exists()  # ours, from the old run
    assert (out / "notes.txt").read_text() == "mine\n"
    assert (out / "figures" / "sketch.png").read_text() == "mine too\n"


@pytest.mark.parametrize("where", ["root", "home", "cwd", "cwd parent"])
def test_dangerous_places_are_refused(where, tmp_path, monkeypatch):
    work = tmp_path / "w"
    work.mkdir()
    monkeypatch.chdir(work)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    (tmp_path / "home").mkdir()
    path = {"root": Path("/"), "home": Path("~"), "cwd": Path("."), "cwd parent": Path("..")
            }[where]
    with pytest.raises(OutputError, match="is the|is your home"):
        OutputFolder.open(path, force=True)


def test_an_existing_file_is_refused(tmp_path):
    f = tmp_path / "file.csv"
    f.write_text("data\n")
    with pytest.raises(OutputError, match="is an existing file"):
        OutputFolder.open(f, force=True)
    assert f.read_text() == "data\n"


def test_abandon_removes_only_a_folder_this_run_made(tmp_path):
    new = OutputFolder.open(tmp_path / "new")
    (new.staging / "results.csv").write_text("half\n")
    new.abandon()
    assert not (tmp_path / "new").exists()
    old = tmp_path / "old"
    _publish(OutputFolder.open(old), {"results.csv": "done\n"})
    again = OutputFolder.open(old, force=True)
    (again.staging / "results.csv").write_text("half\n")
    again.abandon()
    assert (old / "results.csv").read_text() == "done\n" and not (old / PARTIAL).exists()


def test_files_get_the_users_normal_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        out = tmp_path / "perm"
        _publish(OutputFolder.open(out), {"results.csv": "x\n"})
        atomic_write(out / "extra.txt", b"y")
    finally:
        os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == 0o755
    assert stat.S_IMODE((out / "results.csv").stat().st_mode) == 0o644
    assert stat.S_IMODE((out / "extra.txt").stat().st_mode) == 0o644


def _cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "coloc_fg.cli", *args], capture_output=True,
                          text=True, timeout=120, cwd=cwd)


@pytest.mark.parametrize("args", [["--out", "."], ["--set", "experiment=.."],
                                  ["--set", "experiment=a/b"]])
def test_run_refuses_before_anything_runs(args, tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    (work / "keep.txt").write_text("keep\n")
    proc = _cli("run", "--quiet", *args, cwd=work)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert sorted(p.name for p in work.iterdir()) == ["keep.txt"]


def test_run_into_an_existing_file_is_refused_before_the_run(tmp_path):
    f = tmp_path / "out.csv"
    f.write_text("x\n")
    t0 = time.monotonic()
    assert main(["run", "--out", str(f), "--quiet"]) == 2
    assert time.monotonic() - t0 < 10 and f.read_text() == "x\n"


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_signal_cleans_up_like_ctrl_c(sig, tmp_path):
    out = tmp_path / "res"
    proc = subprocess.Popen([sys.executable, "-m", "coloc_fg.cli", "run", "--out", str(out),
                             "--quiet", "--set", "calibration.compare=[paper]"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (out / PARTIAL).exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, err
    assert f"interrupted ({signal.Signals(sig).name})" in err and "Traceback" not in err
    # nothing left behind: not the folder (made by this run), no hidden temp folder
    assert list(tmp_path.iterdir()) == []
