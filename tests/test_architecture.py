"""The house's rules, read from the import statements of every module (function-level
imports included) with Python's own parser: the same contract an import-linter
configuration would state, without the extra dependency.

* No import cycle among salacia's modules.
* The sub-model rooms (sea, hull, leg, jackhouse, seabed, drives) and the run's input and
  output (io) import no glue (config, geometrybuilder, plant, triton, runner, statics,
  extremes), no post-processing or study, and nothing of the top-level scripts.
  Post-processing (post) reads a run's files and the rooms, never the integrator.  The
  study room runs whole runs, so it stands above the runner.
* No module takes a private name (``_name``) from a module of another room.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "salacia"
SCRIPTS = {"solver", "study", "animator", "visualiser", "tools", "benchmarks"}
GLUE = {"salacia.config", "salacia.geometrybuilder", "salacia.plant", "salacia.triton", "salacia.runner",
        "salacia.statics", "salacia.extremes"}
ROOMS = ("sea", "hull", "leg", "jackhouse", "seabed", "drives", "io", "post", "study")
#: what each room may not import (besides the top-level scripts, refused for every module)
FORBIDDEN = {**{room: GLUE | {"salacia.post", "salacia.study"}
                for room in ("sea", "hull", "leg", "jackhouse", "seabed", "drives", "io")},
             "post": GLUE - {"salacia.config"},  # post reads a run's config.ini
             "study": set()}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in PACKAGE.rglob("*.py")}


def _imports(module: str):
    """``(imported module, name or None, line)`` of every import in ``module``, at any depth."""
    tree = ast.parse(MODULES[module].read_text())
    package = module if MODULES[module].name == "__init__.py" else module.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, None, node.lineno
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: resolve against the module's package
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            for alias in node.names:
                full = f"{base}.{alias.name}"
                if full in MODULES:
                    yield full, None, node.lineno
                else:
                    yield base, alias.name, node.lineno


def _room(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in ROOMS else None


GRAPH = {m: sorted({target for target, _, _ in _imports(m) if target in MODULES and target != m})
         for m in MODULES}


def test_the_reader_sees_every_module_and_its_imports():
    # a check that reads nothing passes anything: the rooms and the glue are all there
    assert {"salacia.hull.model", "salacia.drives.control.kernels", "salacia.plant", "salacia.config"} <= set(MODULES)
    assert "salacia.hull.radiation" in GRAPH["salacia.hull.model"]  # a function-level import
    assert "salacia.jit" in GRAPH["salacia.hull.radiation"]


def test_no_import_cycles():
    cycles, state = [], {}

    def visit(m, stack):
        state[m] = "open"
        stack.append(m)
        for t in GRAPH[m]:
            if state.get(t) == "open":
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t, stack)
        stack.pop()
        state[m] = "done"

    for m in sorted(GRAPH):
        if m not in state:
            visit(m, [])
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


@pytest.mark.parametrize("room", ROOMS)
def test_rooms_import_no_glue_and_no_script(room):
    bad = []
    for m in MODULES:
        if _room(m) != room:
            continue
        for target, _, line in _imports(m):
            top = target.split(".")[0]
            if target in FORBIDDEN[room] or any(target == g or target.startswith(g + ".") for g in FORBIDDEN[room]) \
                    or top in SCRIPTS:
                bad.append(f"{MODULES[m].relative_to(PACKAGE.parent)}:{line} imports {target}")
    assert not bad, "\n".join(bad)


def test_the_contract_catches_a_room_that_imports_config(tmp_path, monkeypatch):
    # the rule is not vacuous: a hull module importing config is refused
    fake = tmp_path / "salacia" / "hull" / "bad.py"
    fake.parent.mkdir(parents=True)
    fake.write_text("def f():\n    from salacia.config import load_config\n")
    monkeypatch.setitem(MODULES, "salacia.hull.bad", fake)
    found = [(t, line) for t, _, line in _imports("salacia.hull.bad")]
    assert ("salacia.config", 2) in found
    assert "salacia.config" in FORBIDDEN["hull"]


def test_no_private_names_across_rooms():
    bad = []
    for m in MODULES:
        for target, name, line in _imports(m):
            if name and name.startswith("_") and target.startswith("salacia"):
                own = _room(m) or m
                other = _room(target) or target
                if own != other:
                    bad.append(f"{MODULES[m].relative_to(PACKAGE.parent)}:{line} takes {target}.{name}")
    assert not bad, "\n".join(bad)
