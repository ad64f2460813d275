"""The layers run one way: the library ``jaxwalk`` never imports the application ``tuning``.

``jaxwalk/cli.py`` is the application's entry point (the ``jaxwalk`` command): it may import
``tuning``, and no library module imports it.
"""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
APPLICATION = {Path("jaxwalk/cli.py")}  # the command line: the application, in the package's namespace


def _imports(path: Path):
    """``(line, imported module)`` of every import statement in a file, at any depth."""
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            yield from ((node.lineno, a.name) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.lineno, node.module
            if node.module == "jaxwalk":  # from jaxwalk import cli
                yield from ((node.lineno, f"jaxwalk.{a.name}") for a in node.names)


def _library_files():
    files = sorted(p.relative_to(ROOT) for p in (ROOT / "jaxwalk").rglob("*.py"))
    assert Path("jaxwalk/sim.py") in files and Path("jaxwalk/balance/controller.py") in files
    return [f for f in files if f not in APPLICATION]


def test_the_library_never_imports_tuning():
    bad = [f"{f}:{line}: {mod}" for f in _library_files() for line, mod in _imports(ROOT / f)
           if mod == "tuning" or mod.startswith("tuning.")]
    assert not bad, "jaxwalk (the library) imports tuning (the application):\n" + "\n".join(bad)


def test_the_library_never_imports_the_cli():
    bad = [f"{f}:{line}: {mod}" for f in _library_files() for line, mod in _imports(ROOT / f)
           if mod == "jaxwalk.cli"]
    assert not bad, "a library module imports the command line (the application):\n" + "\n".join(bad)


def test_the_library_looks_up_no_module_by_name():
    """No ``importlib.import_module`` / ``__import__`` in the library: every dependency is an import statement."""
    bad = []
    for f in _library_files():
        for node in ast.walk(ast.parse((ROOT / f).read_text())):
            if isinstance(node, ast.Call):
                fn = node.func
                name = fn.attr if isinstance(fn, ast.Attribute) else getattr(fn, "id", "")
                if name in ("import_module", "__import__"):
                    bad.append(f"{f}:{node.lineno}")
    assert not bad, "\n".join(bad)


def test_ruff_is_clean():
    """Lint and import order (``[tool.ruff]`` in pyproject.toml; .ci/run runs it before pytest too)."""
    import shutil
    import subprocess
    import sys

    import pytest

    ruff = shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")
    if ruff is None:
        pytest.skip("ruff is not installed here (it comes with the dev extra: pip install -e '.[dev]')")
    r = subprocess.run([ruff, "check", "--no-cache", "."], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
