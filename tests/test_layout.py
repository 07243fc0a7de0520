"""The house: no import cycles between the project's modules, no module over ~400 lines, and
the engine-free parts import no engine."""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("harness", "backends", "robots", "reports")


def _modules() -> dict:
    out = {}
    for pkg in PACKAGES:
        for p in (ROOT / pkg).rglob("*.py"):
            parts = p.relative_to(ROOT).with_suffix("").parts
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return out


def _imports(name: str, path: Path, known: dict) -> set:
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    deps = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            deps |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            deps |= {base} | {f"{base}.{a.name}" for a in node.names}
    return {d for d in deps if d in known and d != name}


def test_no_import_cycles():
    mods = _modules()
    graph = {m: _imports(m, p, mods) for m, p in mods.items()}
    state, cycles = {}, []

    def visit(u, stack):
        state[u] = 1
        stack.append(u)
        for v in sorted(graph[u]):
            if state.get(v) == 1:
                cycles.append(" -> ".join(stack[stack.index(v) :] + [v]))
            elif v not in state:
                visit(v, stack)
        stack.pop()
        state[u] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [])
    assert cycles == []


def test_modules_stay_small():
    long = {str(p.relative_to(ROOT)): n for p in _modules().values() if (n := len(p.read_text().splitlines())) > 400}
    assert long == {}


def test_model_and_studies_import_no_engine():
    code = (
        "import sys, harness.studies.oscillation, harness.core.fitness, harness.core.ga, robots.model; "
        "print([m for m in ('mujoco', 'pybullet', 'dartpy', 'backends.ode', 'backends.mujoco') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "[]"


def test_the_cli_imports_no_engine_and_none_of_scipys_heavy_parts():
    """Every command starts by importing the CLI: engines and scipy's statistics, integrators
    and rotations (0.2-0.5 s each) are imported where they are used, not by every command."""
    heavy = ("mujoco", "pybullet", "dartpy", "ray", "scipy.stats", "scipy.integrate", "scipy.spatial", "matplotlib")
    code = f"import sys, harness.cli.commands; print([m for m in {heavy!r} if m in sys.modules])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "[]"
