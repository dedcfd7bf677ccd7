"""Results folders: coloc-fg writes, replaces and deletes only what it created.

Rules (each refusal is a :class:`~coloc_fg.errors.OutputError`, before anything runs):

- a folder coloc-fg made carries a small marker file, ``.coloc-fg``, listing the files it
  wrote there; only those are ever replaced or deleted;
- an existing folder that is not empty and has no marker is never written into, with or
  without ``--force``; an empty one is taken (and marked);
- a folder of coloc-fg's that already holds results is replaced only with ``--force``, one that
  holds an interrupted run only with ``--force`` (start over) or ``--resume`` (continue);
- ``.``, the working folder's parents, the home folder (and its parents) and ``/`` are refused
  whatever they hold, and so is a path that names an existing file.

While a run is going, what it is (``run.yaml``, the resolved config), its finished cells
(``cells/<key>/``, each written atomically when the cell ends) and its staged outputs live in
the hidden ``.partial`` folder inside the results folder; :meth:`OutputFolder.publish` moves
the outputs into place (each file atomically, ``results.csv`` last) when the run has finished,
so a folder shows results only once they are complete. An interrupted run keeps its finished
cells, and ``--resume`` (the same config) computes only the others. Files and folders get the
user's normal permissions (``0666``/``0777`` less the umask).
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

from .errors import OutputError
from .version import __version__

MARKER = ".coloc-fg"
PARTIAL = ".partial"
RESULTS = "results.csv"
RUN = "run.yaml"
CELLS = "cells"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (a temporary file beside it, then a rename), with
    the permissions a plain ``open`` would give."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def refusal(path: Path) -> str | None:
    """Why ``path`` may never be a results folder (None if it may)."""
    p = path.expanduser().resolve()
    if p == Path(p.anchor):
        return "is the file system root"
    home = Path.home().resolve()
    if p == home or p in home.parents:
        return "is your home folder or one of its parents"
    cwd = Path.cwd().resolve()
    if p == cwd or p in cwd.parents:
        return "is the working folder or one of its parents"
    if p.exists() and not p.is_dir():
        return "is an existing file, not a folder"
    return None


class OutputFolder:
    """A results folder of coloc-fg's; open one with :meth:`open`."""

    def __init__(self, path: Path, created: bool, manifest: list[str], resume: bool = False,
                 kept_cells: bool = False):
        self.path = path
        self.created = created  #: this process made the folder
        self.manifest = manifest  #: files coloc-fg wrote here (relative paths)
        self.resume = resume  #: reuse the finished cells of an interrupted run
        #: the cells are outputs (``cells/``, kept after the run; a sweep's) rather than
        #: ``.partial/cells`` (dropped when the run has finished; a run's)
        self.kept_cells = kept_cells
        self.cells = path / CELLS if kept_cells else path / PARTIAL / CELLS

    # --- opening ---------------------------------------------------------------------------

    @classmethod
    def open(cls, path: str | Path, force: bool = False, resume: bool = False,
             kept_cells: bool = False) -> OutputFolder:
        """Check ``path`` against the rules above and make it ready for a run. With
        ``kept_cells`` (a sweep) the cells stay in ``cells/``, and ``--resume`` may rerun the
        failed ones of a finished folder."""
        p = Path(path).expanduser()
        why = refusal(p)
        if why is not None:
            raise OutputError(f"--out {path}: {why}; name a new folder for the results")
        created = not p.exists()
        if not created and any(p.iterdir()) and not (p / MARKER).is_file():
            raise OutputError(
                f"--out {path}: the folder exists, is not empty and was not made by coloc-fg "
                f"(no {MARKER} marker); coloc-fg writes only into new or empty folders or its "
                "own, with or without --force: name another folder")
        manifest = cls._read_manifest(p) if not created else []
        finished = (p / RESULTS).is_file()
        partial = (p / PARTIAL).is_dir() or (
            kept_cells and (p / CELLS).is_dir() and any((p / CELLS).iterdir()) and not finished)
        if force and resume:
            raise OutputError("--force starts over and --resume continues: give one of them")
        if not (force or resume):
            if finished:
                raise OutputError(f"--out {path}: already holds {RESULTS}; choose another "
                                  "--out or pass --force to replace it")
            if partial:
                raise OutputError(f"--out {path}: holds an interrupted run; pass --resume to "
                                  "finish it or --force to start over")
        if resume and finished and not partial and not kept_cells:
            raise OutputError(f"--out {path}: holds a finished run, nothing to resume; pass "
                              "--force to run it again")
        p.mkdir(parents=True, exist_ok=True)
        folder = cls(p, created, manifest, resume, kept_cells)
        if force and partial:
            shutil.rmtree(p / PARTIAL)
        if force and kept_cells:
            shutil.rmtree(folder.cells, ignore_errors=True)
        folder._write_manifest()
        return folder

    @staticmethod
    def _read_manifest(p: Path) -> list[str]:
        marker = p / MARKER
        if not marker.is_file():
            return []  # an empty folder: ours from now on
        try:
            data = json.loads(marker.read_text(encoding="utf-8"))
            files = data["files"]
            if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
                raise TypeError
        except (OSError, ValueError, KeyError, TypeError):
            raise OutputError(f"{marker}: not a coloc-fg marker (expected JSON with a list "
                              "'files'); remove the folder by hand if it is yours") from None
        return files

    def _write_manifest(self) -> None:
        data = {"written_by": f"coloc-fg {__version__}", "files": sorted(set(self.manifest))}
        atomic_write(self.path / MARKER, (json.dumps(data, indent=1) + "\n").encode())

    # --- the run and its cells ---------------------------------------------------------------

    def begin(self, description: str) -> None:
        """Record what this run is (its resolved config). Resuming, an interrupted run of
        another description is refused; otherwise an earlier one's cells are dropped."""
        partial = self.path / PARTIAL
        run = partial / RUN
        if run.is_file() and run.read_text(encoding="utf-8") != description:
            if self.resume:
                raise OutputError(f"--resume: {self.path} holds an interrupted run of another "
                                  f"config (see {run}); pass --force to start over or name "
                                  "another --out")
            shutil.rmtree(self.cells, ignore_errors=True)
        partial.mkdir(exist_ok=True)
        atomic_write(run, description.encode())

    def finished_cells(self) -> list[str]:
        """Keys of the cells finished so far (by this run or an interrupted one)."""
        cells = self.cells
        return sorted(c.name for c in cells.iterdir()
                      if c.is_dir() and not c.name.startswith(".")) if cells.is_dir() else []

    def read_cell(self, key: str) -> dict[str, bytes] | None:
        """A finished cell's files by name (those directly in its folder), or None."""
        cell = self.cells / key
        if not cell.is_dir():
            return None
        return {f.name: f.read_bytes() for f in cell.iterdir() if f.is_file()}

    def write_cell(self, key: str, files: dict[str, bytes]) -> None:
        """Keep a finished cell's files, atomically (a hidden folder renamed into place)."""
        cells = self.cells
        cells.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{key}.", dir=cells))
        try:
            os.chmod(tmp, 0o777 & ~_umask())
            for name, data in files.items():  # a name may hold a folder: figures/a.png
                (tmp / name).parent.mkdir(parents=True, exist_ok=True)
                (tmp / name).write_bytes(data)
            if (cells / key).exists():  # the same cell, finished again: the same files
                shutil.rmtree(cells / key)
            os.rename(tmp, cells / key)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise

    # --- staging and publishing -------------------------------------------------------------

    @property
    def staging(self) -> Path:
        """Where a run's outputs are written before :meth:`publish` (made on first use)."""
        s = self.path / PARTIAL / "out"
        s.mkdir(parents=True, exist_ok=True)
        return s

    def publish(self) -> list[Path]:
        """Move the staged outputs into place, ``results.csv`` last; delete what an earlier run
        wrote here and this one did not; drop ``.partial``. Returns the files written."""
        staged = sorted((f.relative_to(self.staging) for f in self.staging.rglob("*")
                         if f.is_file()), key=lambda r: (r.as_posix() == RESULTS, r.as_posix()))
        written = []
        for rel in staged:
            dst = self.path / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            os.replace(self.staging / rel, dst)
            self.manifest.append(rel.as_posix())
            self._write_manifest()
            written.append(dst)
        new = {r.as_posix() for r in staged}
        for old in sorted(set(self.manifest) - new):
            stale = self.path / old
            stale.unlink(missing_ok=True)
            for parent in stale.parents:
                if parent == self.path or any(parent.iterdir()):
                    break
                parent.rmdir()
        self.manifest = sorted(new)
        self._write_manifest()
        shutil.rmtree(self.path / PARTIAL, ignore_errors=True)
        return written

    def abandon(self) -> int:
        """After a failed or interrupted run: drop the staged outputs and half-written cells,
        keep the finished cells (for ``--resume``); with none, drop ``.partial``, and a folder
        this process made that holds nothing else. Returns how many cells are kept."""
        partial = self.path / PARTIAL
        shutil.rmtree(partial / "out", ignore_errors=True)
        cells = self.cells
        if cells.is_dir():
            for tmp in cells.glob(".*"):
                shutil.rmtree(tmp, ignore_errors=True)
        kept = len(self.finished_cells())
        if not kept or self.kept_cells:
            shutil.rmtree(partial, ignore_errors=True)
        if self.kept_cells and cells.is_dir() and not any(cells.iterdir()):
            cells.rmdir()
        if self.created and [f.name for f in self.path.iterdir()] == [MARKER]:
            shutil.rmtree(self.path)
        return kept
