"""Package-level promises: light import, every module importable alone (no hidden cycle),
lint-clean sources."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_import_pulls_in_no_heavy_dependency():
    code = ("import sys, coloc_fg, coloc_fg.cli, coloc_fg.io; "
            "heavy = [m for m in ('gtsam', 'cv2', 'rerun', 'matplotlib', 'filterpy') "
            "if m in sys.modules]; print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == ""


def test_ruff_is_clean():
    ruff = shutil.which("ruff")
    if ruff is None:
        pytest.skip("ruff is not installed (it is in the test extras)")
    folders = [d for d in ("coloc_fg", "tests", "benchmarks", "experiments")
               if (ROOT / d).is_dir()]
    proc = subprocess.run([ruff, "check", *folders], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


MODULES = sorted(".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
                 for p in (ROOT / "coloc_fg").rglob("*.py") if p.name != "__main__.py")


#: imports each module named on its command line first, on a clean slate of the project's
#: modules: a fork (where there is one) of a process that has imported only the third-party
#: libraries the modules import at their top (they cannot hide a cycle of the project's, and
#: importing them once instead of once per module is most of the cost), else a fresh
#: interpreter per module; prints the ones that fail, with their error
_IMPORT_EACH_FIRST = """
import os, subprocess, sys
failed = []
if hasattr(os, "fork"):
    import numpy, scipy.optimize, scipy.spatial.transform, scipy.special, scipy.stats, yaml
    import threadpoolctl
for name in sys.argv[1:]:
    if not hasattr(os, "fork"):
        p = subprocess.run([sys.executable, "-c", f"import {name}"], capture_output=True,
                           text=True)
        if p.returncode:
            failed.append(name + ": " + p.stderr.strip().splitlines()[-1])
        continue
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        try:
            __import__(name)
            code = 0
        except BaseException as exc:
            os.write(w, f"{type(exc).__name__}: {exc}".encode()[:2000])
            code = 1
        os._exit(code)
    os.close(w)
    with os.fdopen(r, "rb") as pipe:
        message = pipe.read().decode(errors="replace")
    if os.waitpid(pid, 0)[1]:
        failed.append(name + ": " + message)
print("\\n".join(failed))
"""


def _failing_imports(names: list[str]) -> str:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-c", _IMPORT_EACH_FIRST, *names], cwd=ROOT,
                          capture_output=True, text=True, check=True, env=env).stdout.strip()


def test_every_module_imports_alone_in_a_fresh_interpreter():
    """An import cycle that function-level imports used to hide shows as an ImportError when
    the module on the cycle is the first one imported; so import each first, on a clean slate
    (``_IMPORT_EACH_FIRST``), and check that a module that cannot be imported is reported."""
    assert len(MODULES) > 40
    assert _failing_imports(MODULES) == ""
    assert _failing_imports(["coloc_fg.geometry", "coloc_fg.no_such_module"]) \
        == "coloc_fg.no_such_module: ModuleNotFoundError: No module named " \
           "'coloc_fg.no_such_module'"


def _project_imports() -> dict[str, set[str]]:
    """Module -> the project modules it imports anywhere in it (a package's submodules by
    name)."""
    import ast

    graph: dict[str, set[str]] = {}
    for path in (ROOT / "coloc_fg").rglob("*.py"):
        name = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        targets = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(parts + ([node.module] if node.module else []))
                for alias in node.names:  # ``from . import x`` imports the module x
                    full = f"{base}.{alias.name}"
                    targets.add(full if full in MODULES else base)
            elif isinstance(node, ast.Import):
                targets |= {a.name for a in node.names}
        graph[name] = {t for t in targets if t in MODULES and t != name}
    return graph


def test_imports_form_a_one_way_stack():
    """No import cycle among the project's modules (a package's face importing its own
    submodules does not count)."""
    graph = _project_imports()

    def reachable(start: str) -> set[str]:
        seen, todo = set(), [start]
        while todo:
            for nxt in graph[todo.pop()]:
                if nxt not in seen and not nxt.startswith(start + "."):
                    seen.add(nxt)
                    todo.append(nxt)
        return seen

    cycles = sorted((a, b) for a in graph for b in graph[a]
                    if not b.startswith(a + ".") and not a.startswith(b + ".")
                    and a in reachable(b))
    assert cycles == []


def test_no_function_level_import_of_a_project_module():
    """Imports of coloc_fg modules are at the top of each module (the stack is one-way);
    inside functions only heavy optional libraries are imported."""
    import ast

    inner = []
    for path in (ROOT / "coloc_fg").rglob("*.py"):
        tree = ast.parse(path.read_text())
        top = set(tree.body)
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node not in top and (
                    node.level or (node.module or "").startswith("coloc_fg")):
                inner.append(f"{path.relative_to(ROOT)}:{node.lineno}")
            if isinstance(node, ast.Import) and node not in top and any(
                    a.name.startswith("coloc_fg") for a in node.names):
                inner.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert inner == []


def test_every_error_survives_pickling():
    """Errors raised in a worker process come back pickled: each must unpickle as itself."""
    import pickle

    from coloc_fg import errors

    for cls in (getattr(errors, n) for n in dir(errors)):
        if isinstance(cls, type) and issubclass(cls, errors.ColocError):
            exc = cls("f.txt", "bad", line=3) if cls is errors.FormatError else cls("bad")
            back = pickle.loads(pickle.dumps(exc))
            assert type(back) is cls and str(back) == str(exc)
