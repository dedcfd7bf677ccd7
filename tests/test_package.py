"""Package-level promises: light import, every module importable alone (no hidden cycle),
lint-clean sources."""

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


def test_every_module_imports_alone_in_a_fresh_interpreter():
    """An import cycle that function-level imports used to hide shows as an ImportError when
    the module on the cycle is the first one imported; so import each first, in its own
    interpreter (one process imports them one after another, each after a clean slate)."""
    code = ("import importlib, subprocess, sys\n"
            "failed = []\n"
            "for name in sys.argv[1:]:\n"
            "    p = subprocess.run([sys.executable, '-c', f'import {name}'],\n"
            "                       capture_output=True, text=True)\n"
            "    if p.returncode:\n"
            "        failed.append(name + ': ' + p.stderr.strip().splitlines()[-1])\n"
            "print('\\n'.join(failed))\n")
    assert len(MODULES) > 40
    out = subprocess.run([sys.executable, "-c", code, *MODULES], capture_output=True,
                         text=True, check=True).stdout.strip()
    assert out == ""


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
