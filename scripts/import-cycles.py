#!/usr/bin/env python3
"""Cycles among the library's source files (docs/ARCHITECTURE.md: the house has no cycle).

Every `crate::…`, `super::…` and `self::…` path in a file outside `src/cli/` (tests excluded) is
resolved to the file that defines its module, following `pub use child::Item` re-exports of a
module file to the child; a strongly connected component of more than one file is a cycle.
Prints each cycle and exits 1 if there is one. Usage: scripts/import-cycles.py [SRC_DIR]
"""
import os
import re
import sys

root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "src")
files = {}
for dirpath, _, names in os.walk(root):
    for name in names:
        if name.endswith(".rs"):
            path = os.path.join(dirpath, name)
            with open(path, encoding="utf-8") as f:
                files[os.path.relpath(path, root)] = f.read()


def module_path(rel):
    parts = rel[:-3].split("/")
    return tuple(parts[:-1] if parts[-1] in ("mod", "lib", "main") else parts)


modules = {module_path(rel): rel for rel in files}
reexports = {}
for rel, text in files.items():
    here = module_path(rel)
    for m in re.finditer(r"pub use ([a-z_]+)::\{([^}]*)\};|pub use ([a-z_]+)::(\w+);", text, re.S):
        child = m.group(1) or m.group(3)
        for item in re.split(r"[,\s]+", m.group(2) or m.group(4)):
            if item:
                reexports[(here, item)] = here + (child,)


def resolve(base, segments):
    path = list(base)
    for s in segments:
        if tuple(path + [s]) in modules:
            path.append(s)
            continue
        return reexports.get((tuple(path), s), tuple(path))
    return tuple(path)


edges = {}
for rel, text in files.items():
    if rel.startswith("cli/") or rel == "main.rs":
        continue
    here = module_path(rel)
    code = re.split(r"#\[cfg\(test\)\]", re.sub(r"//.*", "", text))[0]
    targets = set()
    for m in re.finditer(r"\b(crate|super|self)((?:::[A-Za-z_]\w*)+)(::\{([^}]*)\})?", code):
        head, segments = m.group(1), [s for s in m.group(2).split("::") if s]
        base = () if head == "crate" else here[:-1] if head == "super" else here
        groups = [[g.strip().split("::")[0]] for g in (m.group(4) or "").split(",") if g.strip() not in ("", "self")]
        for group in groups or [[]]:
            target = resolve(base, segments + group)
            if target != here and target in modules:
                targets.add(modules[target])
    edges[rel] = targets - {rel}

index, low, stack, on_stack, cycles = {}, {}, [], set(), []
sys.setrecursionlimit(10000)


def visit(v):
    index[v] = low[v] = len(index)
    stack.append(v)
    on_stack.add(v)
    for w in edges.get(v, ()):
        if w not in index:
            visit(w)
            low[v] = min(low[v], low[w])
        elif w in on_stack:
            low[v] = min(low[v], index[w])
    if low[v] == index[v]:
        component = []
        while True:
            w = stack.pop()
            on_stack.discard(w)
            component.append(w)
            if w == v:
                break
        if len(component) > 1:
            cycles.append(sorted(component))


for v in edges:
    if v not in index:
        visit(v)
for c in cycles:
    print("cycle:", " ".join(c))
print(f"{len(edges)} library files, {len(cycles)} cycles")
sys.exit(1 if cycles else 0)
