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


# the modules whose import loads no JAX: the NumPy runtime's (no MuJoCo either) and the host side's
NUMPY_RUNTIME = ("jaxwalk", "jaxwalk.types", "jaxwalk.xp", "jaxwalk.rotation", "jaxwalk.kinematics", "jaxwalk.params",
                 "jaxwalk.limits", "jaxwalk.export", "jaxwalk.balance", "jaxwalk.balance.synthetic", "jaxwalk.gait",
                 "jaxwalk.runtime", "jaxwalk.servo", "jaxwalk.metrics")
HOST_NO_JAX = ("jaxwalk.logs", "jaxwalk.model_file", "jaxwalk.robot", "jaxwalk.terrain", "jaxwalk.scenarios", "jaxwalk.replay",
               "jaxwalk.plant_c", "jaxwalk.gait.feasibility", "jaxwalk.cli", "tuning", "tuning.job", "tuning.scenarios",
               "tuning.space", "tuning.objective", "tuning.optimizers", "tuning.evaluators", "tuning.runner")


def test_the_numpy_side_imports_no_jax():
    """The NumPy runtime loads neither JAX nor MuJoCo; the host-side modules, the CLI and tuning load no JAX."""
    import subprocess
    import sys

    code = (f"import importlib, sys\n"
            f"for m in {NUMPY_RUNTIME!r}: importlib.import_module(m)\n"
            f"print(sorted(m for m in sys.modules if m.split('.')[0] in ('jax', 'jaxlib', 'mujoco')))\n"
            f"for m in {HOST_NO_JAX!r}: importlib.import_module(m)\n"
            f"print(sorted(m for m in sys.modules if m.split('.')[0] in ('jax', 'jaxlib')))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    runtime, host = r.stdout.strip().splitlines()[-2:]
    assert runtime == "[]", f"the NumPy runtime's modules load {runtime}"
    assert host == "[]", f"the host-side modules load {host}"


def _local_imports(path: Path):
    """``(line, text, marked)`` of every import inside a function: marked when it, the comment line
    above it or the first import of its block says why (a ``#`` comment)."""
    lines = path.read_text().split("\n")
    tree = ast.parse("\n".join(lines))
    for fn in ast.walk(tree):
        if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        for node in ast.walk(fn):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                k = node.lineno - 1
                while k > 0 and lines[k - 1].strip().startswith(("import ", "from ")):
                    k -= 1  # the first import of the block
                marked = any("#" in lines[j] for j in range(k, node.end_lineno)) or lines[k - 1].strip().startswith("#")
                yield node.lineno, lines[node.lineno - 1].strip(), marked


def test_function_local_imports_are_marked_boundaries():
    """Imports sit at the top of a module; the few inside a function (JAX kept out of the NumPy side,
    optional rerun-sdk / rich / rosbags, the CLI's boundary, an import cycle) each say why."""
    files = [p for root in ("jaxwalk", "tuning") for p in sorted((ROOT / root).rglob("*.py"))]
    bad = [f"{p.relative_to(ROOT)}:{line}: {text}" for p in files for line, text, marked in _local_imports(p)
           if not marked]
    assert not bad, "function-local imports without a comment saying why:\n" + "\n".join(bad)
