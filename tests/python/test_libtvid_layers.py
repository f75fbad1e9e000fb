# SPDX-License-Identifier: MIT
"""libtvid is built in layers, and this keeps it so, from the sources alone (#includes and calls):

- a module is its public header (include/tvid/tvid_M.h), its sources (src/tvid_M.c, src/tvid_M_*.c)
  and its private headers (src/tvid_M_*.h); tvid_math.h is the one private header every module
  may include, the leaf: it includes nothing of libtvid but tvid_common.h;
- no module includes another module's private header, nor calls a function that another
  module declares privately (in a private header, or defined in a source and declared in no
  public header): what a module exports is its public header;
- no module writes another module's state: an assignment through a member chain whose innermost
  instance (a struct its public header calls opaque: tvid_rls_t, tvid_pipeline_t, ...) belongs to
  another module is that module's business, done by calling it (configurations and outputs are
  plain data, written by whoever fills them);
- every function a source defines with external linkage is declared in the module's public
  header or in one of its own private headers (none is private by accident);
- the graph of modules by their #includes has no circle (a module below never includes one above).

Run alone on another checkout: LIBTVID_ROOT=/path/to/libtvid python -m pytest tests/python/test_libtvid_layers.py
"""
import os
import re
from pathlib import Path

LIB = Path(os.environ.get("LIBTVID_ROOT", Path(__file__).resolve().parents[2] / "libtvid"))
PUBLIC = LIB / "include" / "tvid"
SRC = LIB / "src"
LEAF = "tvid_math.h"            # the shared private header of the library's bottom layer

INCLUDE = re.compile(r'^\s*#\s*include\s+["<]([^">]+)[">]', re.M)
CALL = re.compile(r"\b(tvid_\w+)\s*\(")
# A function definition or declaration at file scope: the name and '(' start a line's
# declarator after its type (the sources put one declaration per line, clang-format style).
DECL = re.compile(r"^(?!\s)(?!typedef|#|/\*|\*)([^;=(){}]*?\b)(tvid_\w+)\s*\(", re.M)


# An assignment through a member chain: root, then ->m / .m with subscripts.
ASSIGN = re.compile(r"(?<![\w.>])([A-Za-z_]\w*)((?:\s*(?:->|\.)\s*[A-Za-z_]\w*(?:\s*\[[^\]]*\])*)+)"
                    r"\s*(?:[-+*/|&^]?=(?!=)|\+\+|--)")
STRUCT = re.compile(r"((?:/\*\*(?:(?!\*/).)*\*/\s*)?)typedef\s+struct\s*\{(.*?)\}\s*(tvid_\w+_t)\s*;", re.S)
MEMBER = re.compile(r"\b(tvid_\w+_t)\s+([A-Za-z_]\w*)\s*(?:\[[^\]]*\])*\s*;")
VAR = re.compile(r"\b(tvid_\w+_t)\b(?:\s*const\b)?\s*\**\s*(?:const\s+)?([A-Za-z_]\w*)\s*[,;=)\[]")


def _strip_comments(text):
    text = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def _modules():
    names = sorted(p.stem[len("tvid_"):] for p in PUBLIC.glob("tvid_*.h"))
    assert "common" in names and "pipeline" in names, f"no libtvid headers under {PUBLIC}"
    return names


def module_of(path, modules):
    """The module a file of libtvid belongs to (None for tvid.h and the leaf header)."""
    if path.name == LEAF or path.name == "tvid.h":
        return None
    stem = path.stem[len("tvid_"):]
    best = max((m for m in modules if stem == m or stem.startswith(m + "_")), key=len, default=None)
    assert best is not None, f"{path.name} belongs to no module (name it tvid_<module>_*)"
    return best


def _resolve(name, here):
    """The libtvid file an #include names, or None (system headers, a TVID_CONFIG_HEADER)."""
    for cand in (here.parent / name, SRC / name, PUBLIC.parent / name, PUBLIC / name):
        if cand.is_file():
            return cand.resolve()
    return None


def _files():
    return sorted(list(SRC.glob("*.c")) + list(SRC.glob("*.h")) + list(PUBLIC.glob("*.h")))


def _private_functions(modules):
    """name -> module, for every function a module keeps to itself: declared or defined in a
    private header, or defined in a source with external linkage and in no public header."""
    public = set()
    for h in PUBLIC.glob("*.h"):
        public.update(m.group(2) for m in DECL.finditer(_strip_comments(h.read_text())))
    private = {}
    for f in list(SRC.glob("*.h")) + list(SRC.glob("*.c")):
        mod = module_of(f, modules)
        if mod is None:
            continue
        for m in DECL.finditer(_strip_comments(f.read_text())):
            if m.group(2) not in public and (f.suffix == ".h" or "static" not in m.group(1)):
                private.setdefault(m.group(2), mod)
    return public, private


def include_violations():
    modules, bad = _modules(), []
    for f in _files():
        mod = module_of(f, modules)
        for name in INCLUDE.findall(_strip_comments(f.read_text())):
            target = _resolve(name, f)
            if target is None:
                continue
            if f.name == LEAF and target.name != "tvid_common.h":
                bad.append(f"{f.name} (the leaf) includes {name}")
            if target.parent == SRC.resolve() and target.name != LEAF:
                owner = module_of(target, modules)
                if owner != mod:
                    bad.append(f"{f.name} ({mod}) includes {name}, private to {owner}")
    return bad


def call_violations():
    modules = _modules()
    public, private = _private_functions(modules)
    bad = []
    for f in SRC.glob("*.c"):
        mod = module_of(f, modules)
        for name in sorted(set(CALL.findall(_strip_comments(f.read_text())))):
            owner = private.get(name)
            if owner is not None and owner != mod:
                bad.append(f"{f.name} ({mod}) calls {name}, private to {owner}")
    return bad


def undeclared_functions():
    """External definitions in a source declared neither publicly nor in a private header."""
    modules = _modules()
    public, _ = _private_functions(modules)
    declared = set(public)
    for h in SRC.glob("*.h"):
        declared.update(m.group(2) for m in DECL.finditer(_strip_comments(h.read_text())))
    bad = []
    for f in SRC.glob("*.c"):
        text = _strip_comments(f.read_text())
        for m in DECL.finditer(text):
            if "static" not in m.group(1) and m.group(2) not in declared:
                bad.append(f"{f.name} defines {m.group(2)}, declared in no header")
    return bad


def _structs(modules):
    """struct type -> (members {name: type}, owning module or None when it is plain data)."""
    out = {}
    for h in PUBLIC.glob("tvid_*.h"):
        for m in STRUCT.finditer(h.read_text()):
            members = {n: t for t, n in MEMBER.findall(_strip_comments(m.group(2)))}
            opaque = "opaque" in m.group(1).lower()
            out[m.group(3)] = (members, module_of(h, modules) if opaque else None)
    return out


def state_violations():
    modules, bad = _modules(), []
    structs = _structs(modules)
    assert {t for t, (_, owner) in structs.items() if owner} >= {"tvid_rls_t", "tvid_pipeline_t", "tvid_sigma_t"}
    for f in SRC.glob("*.c"):
        mod, text = module_of(f, modules), _strip_comments(f.read_text())
        for m in ASSIGN.finditer(text):
            # the root's type: its nearest declaration before the assignment (the sources' scoping)
            decls = [v.group(1) for v in VAR.finditer(text, 0, m.start()) if v.group(2) == m.group(1)]
            typ = decls[-1] if decls else None
            chain = re.sub(r"\[[^\]]*\]", "", m.group(2))
            owner = structs.get(typ, ({}, None))[1]
            for member in re.findall(r"(?:->|\.)\s*([A-Za-z_]\w*)", chain)[:-1]:
                typ = structs.get(typ, ({}, None))[0].get(member)
                owner = structs.get(typ, ({}, owner))[1] or owner
            if owner is not None and owner != mod:
                bad.append(f"{f.name} ({mod}) writes {m.group(0).strip()}, state of {owner}")
    return bad


def module_graph():
    modules = _modules()
    edges = {m: set() for m in modules}
    for f in _files():
        mod = module_of(f, modules)
        if mod is None:
            continue
        for name in INCLUDE.findall(_strip_comments(f.read_text())):
            target = _resolve(name, f)
            owner = module_of(target, modules) if target is not None else None
            if owner is not None and owner != mod:
                edges[mod].add(owner)
    return edges


def circles(edges):
    state, found = {}, []

    def visit(m, path):
        state[m] = "open"
        for t in sorted(edges[m]):
            if state.get(t) == "open":
                found.append(" -> ".join(path[path.index(t):] + [t]))
            elif t not in state:
                visit(t, path + [t])
        state[m] = "done"
    for m in sorted(edges):
        if m not in state:
            visit(m, [m])
    return found


def test_no_module_includes_another_modules_private_header():
    assert include_violations() == []


def test_no_module_calls_another_modules_private_function():
    assert call_violations() == []


def test_no_module_writes_another_modules_state():
    assert state_violations() == []
    # not vacuous: a write into the pipeline's RLS is a chain the parser follows
    assert _structs(_modules())["tvid_pipeline_t"][0]["rls"] == "tvid_rls_t"
    assert ASSIGN.search("pl->rls.theta[0] = x;") and ASSIGN.search("pl->ft_held++;")


def test_every_external_function_is_declared():
    assert undeclared_functions() == []


def test_module_graph_is_acyclic():
    edges = module_graph()
    assert circles(edges) == []
    # the layers as they stand: the pipeline above its stages, the node above the pipeline
    assert {"rls", "d2c", "detect", "iv", "sigma"} <= edges["pipeline"]
    assert "pipeline" in edges["node"] and "can" in edges["node"]
    assert edges["common"] == set()


def test_parser_sees_the_library():
    """The checks above are not vacuous: the parser finds the modules, their calls and includes."""
    public, private = _private_functions(_modules())
    assert {"tvid_pipeline_step", "tvid_rls_step", "tvid_sigma_step"} <= public
    assert private.get("tvid_rls_ud_update") == "rls"
    assert private.get("tvid_detect_sf_step") == "detect"
