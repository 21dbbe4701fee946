#!/usr/bin/env python3
"""Fails when a crate's top-level modules import each other in a circle.

ARCHITECTURE.md says the modules depend downward only; this holds it to
that. For each crate (`core/src`, `app/src`) a file belongs to its
top-level module (`views/ds.rs` to `views`); every `crate::name` it
mentions outside comments (in `use` lines, grouped `use crate::{a, b}`
lists and paths in code) is an edge to module `name`. A strongly
connected component of more than one module is a cycle: printed with
the files that close it, and the exit status is 1.

One exception, by design: a mode's section of the session file
(`app/src/modes/<mode>/content.rs`) sits below the session that holds
it, while the rest of its mode sits above the studio's state. So each
such file is a node of its own, `modes::<mode>::content`, reached by
that full path; a `super::` in it is an edge to `modes` (any other path
into its mode goes through `modes` too, and would close a cycle).
"""
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
CRATES = {"lfd-core": ROOT / "core" / "src", "lfd-studio": ROOT / "app" / "src"}
IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def strip_comments(text):
    # Line comments only (the crates use no block comments); strings that
    # contain `//` are rare enough here and only hide edges, never add them.
    return "\n".join(line.split("//", 1)[0] for line in text.splitlines())


def referenced(text):
    """The top-level module names after every `crate::`."""
    names = set()
    for m in re.finditer(r"\bcrate::", text):
        rest = text[m.end():]
        if rest.startswith("{"):
            depth, item, items = 0, "", []
            for ch in rest:
                if ch == "{":
                    depth += 1
                    if depth == 1:
                        continue
                elif ch == "}":
                    depth -= 1
                    if depth == 0:
                        items.append(item)
                        break
                if depth == 1 and ch == ",":
                    items.append(item)
                    item = ""
                else:
                    item += ch
            for it in items:
                word = IDENT.match(it.strip())
                if word:
                    names.add(word.group(0))
        else:
            word = IDENT.match(rest)
            if word:
                names.add(word.group(0))
    return names


CONTENT = re.compile(r"\bcrate::modes::(\w+)::content\b")


def node_of(rel):
    """The node a file belongs to (its top-level module, or a mode's content)."""
    parts = rel.parts
    if len(parts) == 3 and parts[0] == "modes" and parts[2] == "content.rs":
        return f"modes::{parts[1]}::content"
    return parts[0].removesuffix(".rs")


def graph(src):
    edges = {}
    for path in sorted(src.rglob("*.rs")):
        rel = path.relative_to(src)
        module = node_of(rel)
        if module in ("lib", "main"):
            continue
        text = strip_comments(path.read_text(encoding="utf-8"))
        names = referenced(CONTENT.sub("", text))
        names |= {f"modes::{m}::content" for m in CONTENT.findall(text)}
        if "::content" in module and re.search(r"\bsuper::", text):
            names.add("modes")
        for name in names:
            if "::content" in name:
                if name != module:
                    edges.setdefault(module, {}).setdefault(name, set()).add(str(rel))
                continue
            if name != module and (src / f"{name}.rs").exists() or (src / name).is_dir():
                if name != module:
                    edges.setdefault(module, {}).setdefault(name, set()).add(str(rel))
        edges.setdefault(module, {})
    return edges


def cycles(edges):
    """Tarjan's strongly connected components with more than one module."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, {}):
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
                out.append(sorted(component))

    sys.setrecursionlimit(10000)
    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def main():
    failed = False
    for crate, src in CRATES.items():
        edges = graph(src)
        found = cycles(edges)
        if not found:
            print(f"{crate}: {len(edges)} modules, no cycles")
            continue
        failed = True
        for component in found:
            print(f"{crate}: a cycle among {', '.join(component)}:")
            for a in component:
                for b, files in sorted(edges[a].items()):
                    if b in component:
                        print(f"  {a} → {b}  ({', '.join(sorted(files))})")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
