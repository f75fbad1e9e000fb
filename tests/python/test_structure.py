# SPDX-License-Identifier: MIT
"""The package's structure holds: no import circle between its modules (counting imports inside
functions too), no module importing another module's private names, the layers (the binding
imports nothing of the simulator, experiment, bus or CLI), no subcommand module importing
another's, and no Python module over 700 lines."""
import ast
from pathlib import Path

import tvid

ROOT = Path(tvid.__file__).resolve().parent


def _imports():
    mods = {}
    for p in ROOT.rglob("*.py"):
        parts = p.relative_to(ROOT.parent).with_suffix("").parts
        mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    edges, private = {m: set() for m in mods}, []
    for m, p in mods.items():
        for n in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(n, ast.ImportFrom) and n.module and n.module.split(".")[0] == "tvid":
                for a in n.names:
                    target = f"{n.module}.{a.name}" if f"{n.module}.{a.name}" in mods else n.module
                    if target != m and target in mods:
                        edges[m].add(target)
                    if a.name.startswith("_") and not a.name.startswith(("__", "_libtvid")):
                        private.append(f"{m} imports {n.module}.{a.name}")
    return mods, edges, private


def test_no_import_circles():
    mods, edges, _ = _imports()
    state = {}

    def visit(m, path):
        state[m] = "open"
        for t in sorted(edges[m]):
            assert state.get(t) != "open", "import circle: " + " -> ".join(path + [t])
            if t not in state:
                visit(t, path + [t])
        state[m] = "done"
    for m in sorted(mods):
        if m not in state:
            visit(m, [m])
    assert len(mods) > 20


def test_no_private_names_across_modules():
    assert _imports()[2] == []


# --- layers, the command line's modules, module size ---------------------------------------------

# The package's layers, bottom up: a module imports only modules of its own layer or below
# (imports inside functions count). The binding knows nothing of the simulator, the simulator
# nothing of the experiment, and only the command line (and the benchmark beside it) sits on top.
LAYERS = (
    ("tvid", "tvid.lib", "tvid.tables", "tvid.csvio"),   # the binding; leaf utilities
    ("tvid.sim",),
    ("tvid.experiment",),
    ("tvid.bus", "tvid.bench", "tvid.lab"),
    ("tvid.cli",),
)


def _layer(module):
    parts = module.split(".")
    for name in (".".join(parts[:2]), parts[0]):
        for i, layer in enumerate(LAYERS):
            if name in layer:
                return i
    raise AssertionError(f"{module} is in no layer of LAYERS")


def _all_imports():
    """(module, imported tvid module) for every import, ``import tvid.x`` included."""
    mods, edges, _ = _imports()
    out = {(m, t) for m, ts in edges.items() for t in ts}
    for m, p in mods.items():
        for n in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(n, ast.Import):
                out |= {(m, a.name) for a in n.names if a.name.split(".")[0] == "tvid"}
    return mods, out


def test_layers_import_only_downwards():
    mods, imports = _all_imports()
    bad = [f"{m} (layer {_layer(m)}) imports {t} (layer {_layer(t)})"
           for m, t in sorted(imports) if _layer(t) > _layer(m)]
    assert bad == []
    lib = [t for m, t in imports if m.startswith("tvid.lib") and not t.startswith("tvid.lib")]
    assert lib == [], "the binding imports nothing of the simulator, experiment, bus or CLI"
    assert {_layer(m) for m in mods} == set(range(len(LAYERS)))


def test_cli_subcommands_import_no_other_subcommand():
    """A subcommand module (one with add_parser) imports from tvid.cli only the shared modules
    (no add_parser of their own): what two subcommands share lives in one of those."""
    mods, imports = _all_imports()
    cli = {m for m in mods if m.startswith("tvid.cli.")}
    subcommands = {m for m in cli if "def add_parser(" in mods[m].read_text(encoding="utf-8")}
    from tvid.cli import COMMANDS

    assert subcommands == {f"tvid.cli.{c}" for c in COMMANDS}
    bad = [f"{m} imports {t}" for m, t in sorted(imports) if m in subcommands and t in subcommands]
    assert bad == []


MAX_LINES = 700
REPO = Path(__file__).resolve().parents[2]


def test_no_python_module_over_700_lines():
    """Every Python file of the package, its build scripts and the tests (tools/ and studies/
    too) stays within MAX_LINES lines: a longer one has more than one job, split it by job."""
    files = [p for d in ("host_tools", "tests", "tools", "studies") if (REPO / d).is_dir()
             for p in (REPO / d).rglob("*.py") if not {"build", ".venv", ".pytest_cache"} & set(p.parts)]
    assert len(files) > 50
    long = {str(p.relative_to(REPO)): n for p in files
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert long == {}
