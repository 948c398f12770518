#!/usr/bin/env python3
"""The import graph of lbm-server's modules, one node per source file, from the `crate::`
and `super::` paths in each file (its tests left out), and its cycles.

    python3 scripts/module_graph.py            # the graph between top-level modules, and cycles
    python3 scripts/module_graph.py --check    # exit 1 if any file-level cycle exists (CI)

Arrows point from the user to the used; docs/model.md (Module graph) shows the layers.
"""
import collections
import os
import re
import sys
from pathlib import Path

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "lbm-server", "src")


def modules():
    """Module path (a::b) -> file, for every .rs under ROOT."""
    out = {}
    for d, _, files in os.walk(ROOT):
        for f in files:
            if f.endswith(".rs"):
                rel = os.path.relpath(os.path.join(d, f), ROOT)[:-3].replace(os.sep, "::")
                out[rel[:-5] if rel.endswith("::mod") else rel] = os.path.join(d, f)
    return out


def graph(mods):
    def resolve(path):
        parts = path.strip(":").split("::")
        for k in range(len(parts), 0, -1):
            if "::".join(parts[:k]) in mods:
                return "::".join(parts[:k])
        return None

    edges = collections.defaultdict(set)
    for mod, path in mods.items():
        if mod in ("lib", "main"):
            continue
        text = Path(path).read_text().split("#[cfg(test)]")[0]
        parent = "::".join(mod.split("::")[:-1])
        found = [resolve(m) for m in re.findall(r"crate::([A-Za-z_:]+)", text)]
        found += [resolve((parent + "::" if parent else "") + m) for m in re.findall(r"\bsuper::([A-Za-z_:]+)", text)]
        if path.endswith("mod.rs"):
            found += [resolve(mod + "::" + m) for m in re.findall(r"^\s*(?:pub )?use ([a-z_]+)::", text, re.M)]
        edges[mod] |= {t for t in found if t and t != mod}
    return edges


def cycles(nodes, edges):
    state, stack, found = {}, [], []

    def visit(u):
        state[u] = 1
        stack.append(u)
        for v in sorted(edges.get(u, ())):
            if state.get(v) == 1:
                found.append(stack[stack.index(v):] + [v])
            elif v not in state:
                visit(v)
        stack.pop()
        state[u] = 2

    for u in sorted(nodes):
        if u not in state:
            visit(u)
    return found


def main():
    mods = modules()
    edges = graph(mods)
    found = cycles(mods, edges)
    if "--check" not in sys.argv:
        top = collections.defaultdict(set)
        for u, vs in edges.items():
            for v in vs:
                if u.split("::")[0] != v.split("::")[0]:
                    top[u.split("::")[0]].add(v)
        for u in sorted(top):
            print(f"{u} -> {', '.join(sorted(top[u]))}")
    for c in found:
        print("import cycle: " + " -> ".join(c), file=sys.stderr)
    print(f"module_graph: {len(mods)} files, {sum(map(len, edges.values()))} imports, {len(found)} cycles", file=sys.stderr)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
