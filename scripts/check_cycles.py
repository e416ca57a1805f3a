#!/usr/bin/env python3
"""Report import cycles among the modules of a package, statically (from the AST; nothing is imported).

Usage::

    python3 check_cycles.py [ROOT] [--package mitsuba_algebraic] [--eager-only] [--strict-packages]

Every ``import`` / ``from ... import`` in every module of ``ROOT/PACKAGE`` counts, at any depth
(imports inside functions too: a lazy import is still a coupling; ``--eager-only`` keeps only
those that run when the module is imported). ``from X import n`` depends on the submodule ``X.n``
when that is a module, else on ``X``. Parent packages are not counted (importing ``a.b`` runs
``a/__init__`` first, but that is the package containing it, not a dependency of its design).

Prints each strongly connected component of the module graph (a cycle) with the import lines
that form it, and the cycles between subpackages (modules collapsed to their first-level
subpackage or top-level module). Exit status 1 if there is a module cycle (or, with
``--strict-packages``, a subpackage cycle), else 0.
"""
import argparse
import ast
import sys
from pathlib import Path


def modules(root, package):
    """``{dotted name: path}`` of every module of the package (``__init__.py`` as the package)."""
    out = {}
    for path in sorted((root / package).rglob("*.py")):
        rel = path.relative_to(root).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _eager_nodes(tree):
    """Import nodes executed at import time (module body, class bodies, if/try at top level)."""
    stack = list(tree.body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            continue
        else:
            stack.extend(ast.iter_child_nodes(node))


def imports(name, path, known, eager_only):
    """``[(target module, line number, source line)]`` of the package-internal imports of a module."""
    source = path.read_text()
    tree = ast.parse(source, str(path))
    lines = source.splitlines()
    is_package = path.name == "__init__.py"
    nodes = _eager_nodes(tree) if eager_only else (n for n in ast.walk(tree)
                                                    if isinstance(n, (ast.Import, ast.ImportFrom)))
    out = []
    for node in nodes:
        targets = []
        if isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                while parts and ".".join(parts) not in known:
                    parts.pop()
                if parts:
                    targets.append(".".join(parts))
        else:
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[:len(base) - (node.level - 1)] if node.level > 1 else base
                base = ".".join(base + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                if sub in known:
                    targets.append(sub)
                elif base in known:
                    targets.append(base)
        for t in targets:
            if t != name:
                out.append((t, node.lineno, lines[node.lineno - 1].strip()))
    return out


def strongly_connected(graph):
    """Tarjan's algorithm: the components with more than one node."""
    index, low, on_stack, stack, comps, counter = {}, {}, set(), [], [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return comps


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("root", nargs="?", default=".", type=Path)
    ap.add_argument("--package", default="mitsuba_algebraic")
    ap.add_argument("--eager-only", action="store_true", help="ignore imports inside functions")
    ap.add_argument("--strict-packages", action="store_true", help="also fail on cycles between subpackages")
    args = ap.parse_args(argv)
    known = modules(args.root, args.package)
    if not known:
        ap.error(f"no package {args.package!r} under {args.root}")
    edges = {m: imports(m, p, known, args.eager_only) for m, p in known.items()}
    graph = {m: {t for t, _, _ in e} for m, e in edges.items()}
    status = 0
    comps = strongly_connected(graph)
    kind = "eager " if args.eager_only else ""
    print(f"{len(known)} modules, {sum(len(g) for g in graph.values())} {kind}internal import edges")
    for comp in comps:
        status = 1
        print(f"\nmodule cycle: {' <-> '.join(comp)}")
        members = set(comp)
        for m in comp:
            for t, line, text in edges[m]:
                if t in members:
                    print(f"  {known[m].relative_to(args.root)}:{line}: {text}   [-> {t}]")

    def group(m):
        parts = m.split(".")
        return ".".join(parts[:2])

    pgraph = {}
    witness = {}
    for m, e in edges.items():
        for t, line, text in e:
            a, b = group(m), group(t)
            if a != b and a != args.package and b != args.package:
                pgraph.setdefault(a, set()).add(b)
                witness.setdefault((a, b), f"{known[m].relative_to(args.root)}:{line}: {text}")
    packages = {m for m, p in known.items() if p.name == "__init__.py"}
    for comp in strongly_connected(pgraph):
        if not packages.intersection(comp):
            continue  # plain modules only: already reported above
        if args.strict_packages:
            status = 1
        print(f"\nsubpackage cycle: {' <-> '.join(comp)}")
        members = set(comp)
        for (a, b), w in sorted(witness.items()):
            if a in members and b in members:
                print(f"  {a} -> {b}: {w}")
    if status == 0:
        print("no module import cycle")
    return status


if __name__ == "__main__":
    sys.exit(main())
