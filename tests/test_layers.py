"""The package layers (README "Layout") hold: import-linter's contracts (pyproject.toml) pass, they cover every
package, a reversed contract is caught, function-local imports say why, and no code dispatches on a task's name
or an algorithm's family outside the config-driven factories."""
from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")
SOURCES = sorted([*(ROOT / "tracking_rl").rglob("*.py"), *(ROOT / "envs").rglob("*.py")])


def contracts() -> list[dict]:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]


def lint(config: Path | None = None) -> subprocess.CompletedProcess:
    args = [str(LINT), "--no-cache"] + (["--config", str(config)] if config else [])
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_the_layer_contracts_pass():
    proc = lint()
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert "0 broken" in proc.stdout and "2 kept" in proc.stdout


def test_every_package_and_module_is_in_a_layer():
    layers = next(c for c in contracts() if c["type"] == "layers")["layers"]
    named = {m.strip() for layer in layers for m in re.split(r"[|:]", layer)}
    present = {"envs"} | {f"tracking_rl.{p.stem if p.is_file() else p.name}" for p in (ROOT / "tracking_rl").iterdir()
                          if (p.suffix == ".py" and p.stem != "__init__") or (p / "__init__.py").is_file()}
    assert present - named == set(), "add these to a layer in pyproject.toml [tool.importlinter]"
    assert named - present == set(), "layers name modules that do not exist"


def test_an_upward_import_is_caught(tmp_path):
    """The same checker with two layers swapped must fail: it sees the real imports (experiment uses core)."""
    config = tmp_path / "reversed.toml"
    config.write_text('[tool.importlinter]\nroot_packages = ["tracking_rl", "envs"]\n\n'
                      '[[tool.importlinter.contracts]]\nname = "reversed"\ntype = "layers"\n'
                      'layers = ["tracking_rl.core", "tracking_rl.experiment"]\n')
    proc = lint(config)
    assert proc.returncode != 0
    assert "tracking_rl.experiment is not allowed to import tracking_rl.core" in proc.stdout


def function_local_imports(path: Path) -> list[tuple[int, str]]:
    """``(line, source line)`` of every import statement inside a function of ``path``."""
    lines = path.read_text().splitlines()
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for sub in ast.walk(node):
                if isinstance(sub, (ast.Import, ast.ImportFrom)):
                    out.append((sub.lineno, lines[sub.lineno - 1]))
    return sorted(set(out))


def test_every_function_local_import_says_why():
    """Only optional extras and start-up time justify an import inside a function; each says which."""
    unexplained = [f"{p.relative_to(ROOT)}:{n}: {line.strip()}" for p in SOURCES
                   for n, line in function_local_imports(p) if "# lazy:" not in line]
    assert unexplained == [], "lift these to the top of the module, or add '# lazy: <reason>'"


def test_the_lazy_import_scan_finds_imports_inside_functions(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("import os\n\ndef g():\n    import json  # lazy: test\n    from re import compile\n")
    assert function_local_imports(f) == [(4, "    import json  # lazy: test"), (5, "    from re import compile")]


DISPATCH = re.compile(r"task\.name\s*(==|!=|\bin\b|\bnot in\b)|\bfamily\s*(==|!=)|algo\.family|\.get\(\s*[\"']td3")


def test_no_dispatch_on_task_names_or_algorithm_families():
    hits = [f"{p.relative_to(ROOT)}:{n}: {line.strip()}" for p in SOURCES
            for n, line in enumerate(p.read_text().splitlines(), 1) if DISPATCH.search(line)]
    assert hits == []
    assert DISPATCH.search('if cfg.task.name == "mot":') and DISPATCH.search("cfg.algo.family != 'dqn'")
