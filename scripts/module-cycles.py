#!/usr/bin/env python3
"""Finds cycles between the modules of a Rust crate, reading its sources only.

Usage: python3 scripts/module-cycles.py crates/app/src

Each .rs file under the directory is one module (`main.rs`/`lib.rs` the crate
root, `a/mod.rs` and `a.rs` module `a`, `a/b.rs` module `a::b`). A module
depends on another where it names it: a `use crate::...`, `use super::...` or
`use self::...` tree, a `crate::x::`/`super::x::` path anywhere in its code, or
a path through one of its own child modules (`commands::run` in `main.rs`).
Inline modules (`mod tests { ... }`) belong to their file; `super` inside one
climbs out of it first. A name the root re-exports from another crate
(`use other_crate as cli;`) is not a module of this one.

Prints each set of modules that reach one another, with a shortest cycle
through each of its modules, and exits 1; or prints nothing and exits 0.
"""

import os
import re
import sys

IDENT = r"[A-Za-z_][A-Za-z0-9_]*"


def module_of(src, path):
    """The module path (a tuple of names) of the file `path` under `src`."""
    parts = os.path.relpath(path, src)[: -len(".rs")].split(os.sep)
    if parts[-1] == "mod" or (len(parts) == 1 and parts[0] in ("main", "lib")):
        parts = parts[:-1]
    return tuple(parts)


def strip(code):
    """`code` with comments, string and char literals blanked (lengths and braces of code kept)."""
    out, i, n = [], 0, len(code)
    while i < n:
        c = code[i]
        if code.startswith("//", i):
            j = code.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif code.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if code.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif code.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            out.append(re.sub(r"[^\n]", " ", code[i:j]))
            i = j
        elif c == "r" and re.match(r'r#*"', code[i:]) and not re.match(r"[A-Za-z0-9_]", code[i - 1 : i] or " "):
            hashes = re.match(r"r(#*)\"", code[i:]).group(1)
            end = code.find('"' + hashes, i + 2 + len(hashes))
            j = n if end < 0 else end + 1 + len(hashes)
            out.append(re.sub(r"[^\n]", " ", code[i:j]))
            i = j
        elif c == '"':
            j = i + 1
            while j < n and code[j] != '"':
                j += 2 if code[j] == "\\" else 1
            out.append(re.sub(r"[^\n]", " ", code[i : j + 1]))
            i = j + 1
        elif c == "'" and re.match(r"'(\\.[^']*|[^\\'])'", code[i:]):
            j = i + re.match(r"'(\\.[^']*|[^\\'])'", code[i:]).end()
            out.append(" " * (j - i))
            i = j
        else:
            out.append(c)
            i += 1
    return "".join(out)


def inline_modules(code):
    """(start, end) spans of the bodies of `mod name { ... }` blocks in stripped `code`."""
    spans = []
    for m in re.finditer(r"\bmod\s+" + IDENT + r"\s*\{", code):
        depth, j = 1, m.end()
        while j < len(code) and depth:
            depth += {"{": 1, "}": -1}.get(code[j], 0)
            j += 1
        spans.append((m.end(), j))
    return spans


def expand_tree(tree):
    """The paths (lists of names) of a use tree such as `a::{b, c::{d, e as f}}`."""
    tree = re.sub(r"\s+as\s+" + IDENT, "", tree)
    tree = re.sub(r"\s+", "", tree)
    if "{" not in tree:
        return [[p for p in tree.split("::") if p]]
    k = tree.index("{")
    prefix, inner = tree[:k], tree[k + 1 : tree.rindex("}")]
    items, level, start = [], 0, 0
    for q, c in enumerate(inner + ","):
        level += {"{": 1, "}": -1}.get(c, 0)
        if c == "," and level == 0:
            if inner[start:q]:
                items.append(inner[start:q])
            start = q + 1
    base = [p for p in prefix.split("::") if p]
    return [base + sub for item in items for sub in expand_tree(item)]


def resolve(path, here, modules, externals):
    """The module that `path` (names, from a module at `here`) lands in, or None."""
    if not path:
        return None
    head, rest = path[0], path[1:]
    if head == "crate":
        base = ()
    elif head in ("self", "super"):
        base = here
        while path and path[0] in ("self", "super"):
            if path[0] == "super":
                base = base[:-1]
            path = path[1:]
        rest = path
    elif here + (head,) in modules:
        base, rest = here + (head,), rest
    else:
        return None
    if base == () and rest and rest[0] in externals:
        return None
    best = base
    for k in range(1, len(rest) + 1):
        if base + tuple(rest[:k]) in modules:
            best = base + tuple(rest[:k])
    return best


def references(code, spans):
    """(position, path) of every module path in stripped `code`: use trees and inline paths."""
    found = []
    for m in re.finditer(r"\buse\s+([^;]+);", code):
        for path in expand_tree(m.group(1)):
            found.append((m.start(), path))
    uses = [(m.start(), m.end()) for m in re.finditer(r"\buse\s+[^;]+;", code)]
    pattern = r"(?<![A-Za-z0-9_:])((?:" + IDENT + r"::)+" + IDENT + r")"
    for m in re.finditer(pattern, code):
        if not any(a <= m.start() < b for a, b in uses):
            found.append((m.start(), m.group(1).split("::")))
    depth_at = lambda pos: sum(1 for a, b in spans if a <= pos < b)
    return [(depth_at(pos), path) for pos, path in found]


def externals_of(root_code):
    """Names that the crate root binds to other crates with `use other as name;` or `use other;`."""
    names = set()
    for m in re.finditer(r"\buse\s+(" + IDENT + r")(?:\s+as\s+(" + IDENT + r"))?\s*;", root_code):
        if m.group(1) not in ("crate", "self", "super"):
            names.add(m.group(2) or m.group(1))
    return names


def graph(src):
    """Module -> set of modules it depends on, for every .rs file under `src`."""
    files = {}
    for dirpath, _, names in os.walk(src):
        for name in names:
            if name.endswith(".rs"):
                path = os.path.join(dirpath, name)
                with open(path, encoding="utf-8") as f:
                    files[module_of(src, path)] = strip(f.read())
    modules = set(files)
    externals = externals_of(files.get((), ""))
    edges = {m: set() for m in modules}
    for here, code in files.items():
        for depth, path in references(code, inline_modules(code)):
            # `super` in an inline module first climbs out of it, to the file.
            while depth and path and path[0] == "super":
                path, depth = path[1:], depth - 1
            if not path:
                continue
            if path[0] not in ("crate", "self", "super") and here + (path[0],) not in modules:
                continue
            target = resolve(path, here, modules, externals)
            if target is not None and target != here:
                edges[here].add(target)
    return edges


def cycles(edges):
    """The strongly connected sets of more than one module (Tarjan)."""
    index, low, stack, on, sets = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                sets.append(set(group))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return sets


def shortest_cycle(edges, group, start):
    """A shortest cycle from `start` back to itself, within `group`."""
    paths, seen = [[start]], {start}
    while paths:
        path = paths.pop(0)
        for w in sorted(edges[path[-1]] & group):
            if w == start:
                return path + [start]
            if w not in seen:
                seen.add(w)
                paths.append(path + [w])
    return [start]


def distinct_cycles(edges, group):
    """A shortest cycle through each module of `group`, each cycle once."""
    seen, out = set(), []
    for start in sorted(group):
        cycle = shortest_cycle(edges, group, start)
        key = frozenset(zip(cycle, cycle[1:]))
        if key not in seen:
            seen.add(key)
            out.append(cycle)
    return out


def name(module):
    return "::".join(module) or "crate"


def main():
    if len(sys.argv) != 2 or not os.path.isdir(sys.argv[1]):
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    edges = graph(sys.argv[1])
    found = cycles(edges)
    for group in found:
        print("modules in a cycle: " + ", ".join(name(m) for m in sorted(group)))
        for cycle in distinct_cycles(edges, group):
            print("  " + " -> ".join(name(m) for m in cycle))
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
