#!/usr/bin/env python3
"""Purity checks of firmware/core that the compiler cannot do alone.

--includes FILE...   every #include of the core sources/headers is one of the allowed C
                     library headers or the core's own "pcw/..." headers.
--callgraph CI...    no recursion: the call graph from gcc -fcallgraph-info (.ci, VCG format)
                     has no cycle, and no function makes an indirect call (which the graph
                     could not follow).
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ALLOWED_SYSTEM = {"stdint.h", "stdbool.h", "stddef.h", "math.h", "float.h", "string.h"}
INCLUDE_RE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')
NODE_RE = re.compile(r'node:\s*\{\s*title:\s*"([^"]+)"([^}]*)\}')
EDGE_RE = re.compile(r'edge:\s*\{\s*sourcename:\s*"([^"]+)"\s*targetname:\s*"([^"]+)"')


def check_includes(files: list[str], layer: str = "firmware/core", extra_system: frozenset = frozenset(),
                   extra_local: frozenset = frozenset(), forbidden: frozenset = frozenset()) -> list[str]:
    """Every #include is an allowed C header or one of the project's "pcw/..." headers; the
    app's checker (tests/c/app/check_app_purity.py) uses it with its own additions."""
    system = ALLOWED_SYSTEM | extra_system
    errors = []
    for name in files:
        for lineno, line in enumerate(Path(name).read_text().splitlines(), 1):
            m = INCLUDE_RE.match(line)
            if not m:
                continue
            kind, header = m.groups()
            ok = (kind == "<" and header in system) or (
                kind == '"' and header not in forbidden
                and ((header.startswith("pcw/") and "/" not in header[4:]) or header in extra_local)
            )
            if not ok:
                close = ">" if kind == "<" else '"'
                errors.append(f"{name}:{lineno}: include {kind}{header}{close} is not allowed in {layer}")
    return errors


def load_graph(files: list[str]) -> tuple[dict[str, set[str]], list[str]]:
    """Merged call graph. A name defined in several files (a static) stays file-local."""
    defined: dict[str, list[str]] = {}
    per_file = []
    for name in files:
        text = Path(name).read_text()
        nodes = {m.group(1): (m.group(2) or "") for m in NODE_RE.finditer(text)}
        # gcc draws functions defined elsewhere (declarations only) as ellipses
        local = {n for n, rest in nodes.items() if "shape : ellipse" not in rest}
        edges = [(m.group(1), m.group(2)) for m in EDGE_RE.finditer(text)]
        per_file.append((name, local, edges, text))
        for n in local:
            defined.setdefault(n, []).append(name)
    graph: dict[str, set[str]] = {}
    problems = []
    for name, local, edges, text in per_file:
        def key(fn: str) -> str:
            return f"{name}::{fn}" if fn in local and len(defined.get(fn, [])) > 1 else fn

        for src, dst in edges:
            graph.setdefault(key(src), set()).add(key(dst))
        if "__indirect_call" in text:
            problems.append(f"{name}: indirect call (function pointer) in the core")
    return graph, problems


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    # iterative DFS with colours (this checker must not recurse either, for style's sake)
    white, grey, black = 0, 1, 2
    colour: dict[str, int] = {}
    for root in sorted(graph):
        if colour.get(root, white) != white:
            continue
        stack = [(root, iter(sorted(graph.get(root, ()))))]
        path = [root]
        colour[root] = grey
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                colour[node] = black
                stack.pop()
                path.pop()
                continue
            c = colour.get(nxt, white)
            if c == grey:
                return path[path.index(nxt):] + [nxt]
            if c == white:
                colour[nxt] = grey
                stack.append((nxt, iter(sorted(graph.get(nxt, ())))))
                path.append(nxt)
    return None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--includes", nargs="+", metavar="FILE", help="core sources and headers")
    ap.add_argument("--callgraph", nargs="+", metavar="CI", help=".ci files from -fcallgraph-info")
    args = ap.parse_args()
    errors: list[str] = []
    if args.includes:
        errors += check_includes(args.includes)
        if not errors:
            print(f"purity: includes of {len(args.includes)} core files are all allowed")
    if args.callgraph:
        missing = [f for f in args.callgraph if not Path(f).exists()]
        if missing:
            errors.append(f"missing call-graph files: {missing}")
        else:
            graph, problems = load_graph(args.callgraph)
            errors += problems
            cycle = find_cycle(graph)
            if cycle:
                errors.append("recursion in the core call graph: " + " -> ".join(cycle))
            elif not problems:
                n_edges = sum(len(v) for v in graph.values())
                print(f"purity: call graph of {len(graph)} functions, {n_edges} edges, no cycle, no indirect call")
    for e in errors:
        print("FAIL:", e)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
