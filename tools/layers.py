#!/usr/bin/env python3
"""How the parts of src/ depend on each other, counted from the code.

A *room* (part) is a top-level file or folder of src/; src/sim/builtin/ and
src/coppelia/server/ are rooms of their own (the simulator's physics and the twin are jobs
apart from the shared vocabulary and the client). An *arrow* is a distinct part→part import:
any `use crate::…` (grouped braces included), `crate::x::…` path written in code, `super::`
path that leaves its part, or `odolab::…` path in the binary (src/main.rs). Comments and string
literals are ignored; imports inside `#[cfg(test)]` items count too (tests live in the layers
as well) and are marked [test].

A folder's door to a nested part — `pub use builtin::BuiltinSim;` in src/sim/mod.rs — is not an
arrow of the folder's own (its code does not use the item, it only hands it on): an import of
the re-exported name (`crate::sim::BuiltinSim`) is drawn as an arrow straight to the nested part
that defines it, so the graph shows who really depends on the built-in simulator.

A *circle* is a strongly connected component of the part graph with more than one part (each
mutual pair inside it is named). An *upward import* is an arrow from a part to a part in a
higher layer than its own (LAYERS below, top first). Circles inside one part are not counted.

Usage: python3 tools/layers.py [SRC_DIR] [--quiet]   (exit status 0 always; it reports)
"""
import os
import re
import sys
from collections import defaultdict

# The layer order, top first: a part may import parts of its own layer or below.
# Commands on top; then the loop and sinks; then `sim/` (shared words) and the backends;
# then the pure math and small shared helpers.
LAYERS = [
    # What the user runs: each command wires the layers below; none of them imports another's
    # internals, and nothing below imports them.
    ("commands", ["main", "cli", "run", "export", "calibration", "serve_sim", "check"]),
    # The settings resolved, and the source they name opened (above sim/ and every backend).
    ("settings and sources", ["config", "source"]),
    # The stepping loop and what it feeds: viewer/file streams, summary, exports, --compare,
    # the terminal's status, recordings read back (the replay source and export's re-run).
    ("loop and sinks", ["pipeline", "steering", "controls", "progress", "viz", "report",
                        "recording", "replay", "compare"]),
    # Sample in, StepRecord and metrics out: no I/O, but it speaks sim's Sample, so it sits
    # above sim/.
    ("estimator", ["estimator", "metrics"]),
    # The shared words (Simulator, Sample, drive programs, arena) and the backends.
    ("sim and backends", ["sim", "sim/builtin", "coppelia", "coppelia/server"]),
    # Pure math, and small helpers every layer may use.
    ("pure math and helpers", ["frames", "odometry", "uncertainty", "umbmark", "error",
                               "untrusted", "terminal"]),
]
# Parts that are rooms of their own although they sit in a folder.
NESTED_PARTS = [("sim", "builtin"), ("coppelia", "server")]


def layer_of(part):
    for i, (_, parts) in enumerate(LAYERS):
        if part in parts:
            return i
    return None


def strip_comments_and_strings(text):
    """Blank out comments, string and char literals (keeping newlines so lines still count)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            i = j
        elif text.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if text.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif text.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            out.append("\n" * text.count("\n", i, j))
            i = j
        elif c == "r" and re.match(r'r#*"', text[i:i + 10]) and not (i and (text[i - 1].isalnum() or text[i - 1] == "_")):
            m = re.match(r'r(#*)"', text[i:])
            end = text.find('"' + m.group(1), i + len(m.group(0)))
            end = n if end < 0 else end + 1 + len(m.group(1))
            out.append('""' + "\n" * text.count("\n", i, end))
            i = end
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append('""' + "\n" * text.count("\n", i, j))
            i = j + 1
        elif c == "'" and re.match(r"'(\\.[^']*|[^'\\])'", text[i:i + 12]):
            m = re.match(r"'(\\.[^']*|[^'\\])'", text[i:i + 12])
            out.append("' '")
            i += len(m.group(0))
        else:
            out.append(c)
            i += 1
    return "".join(out)


def module_path(rel):
    """src-relative file path → module path (list of names)."""
    parts = rel[:-3].split("/")
    if parts[-1] in ("mod", "lib", "main") and len(parts) > 1:
        parts = parts[:-1]
    if parts in (["lib"],):
        return []
    return parts


def part_of_path(mod):
    """Module path (list) → part name, or None for the crate root."""
    if not mod:
        return None
    for outer, inner in NESTED_PARTS:
        if len(mod) >= 2 and mod[0] == outer and mod[1] == inner:
            return f"{outer}/{inner}"
    return mod[0]


def expand_use_tree(tree):
    """`a::{b, c::{d, e}}` → ["a::b", "a::c::d", "a::c::e"]."""
    tree = re.sub(r"\s+", "", tree)
    results = []

    def rec(prefix, s):
        # split s at top-level commas
        items, depth, cur = [], 0, ""
        for ch in s:
            if ch == "{":
                depth += 1
            elif ch == "}":
                depth -= 1
            if ch == "," and depth == 0:
                items.append(cur)
                cur = ""
            else:
                cur += ch
        if cur:
            items.append(cur)
        for it in items:
            if "{" in it:
                k = it.index("{")
                head = it[:k]
                inner = it[k + 1:it.rindex("}")]
                rec(prefix + head, inner)
            else:
                results.append(prefix + it)

    rec("", tree)
    return results


def test_regions(code):
    """Character spans of items under `#[cfg(test)]` (a `mod … { … }`, a fn, or one `use`)."""
    spans = []
    for m in re.finditer(r"#\[cfg\(test\)\]", code):
        j = m.end()
        # skip further attributes
        while True:
            k = re.match(r"\s*#\[[^\]]*\]", code[j:])
            if not k:
                break
            j += k.end()
        semi = code.find(";", j)
        brace = code.find("{", j)
        if brace < 0 or (0 <= semi < brace):
            spans.append((m.start(), semi + 1))
            continue
        depth, k = 0, brace
        while k < len(code):
            if code[k] == "{":
                depth += 1
            elif code[k] == "}":
                depth -= 1
                if depth == 0:
                    break
            k += 1
        spans.append((m.start(), k + 1))
    return spans


def inline_mod_depth(code, pos):
    """How many inline `mod x {` blocks enclose pos (for resolving `super::`)."""
    depth = 0
    for m in re.finditer(r"\bmod\s+\w+\s*\{", code[:pos]):
        # the block encloses pos if its braces are not closed before pos
        b, k = 0, m.end() - 1
        while k < pos:
            if code[k] == "{":
                b += 1
            elif code[k] == "}":
                b -= 1
                if b == 0:
                    break
            k += 1
        if b > 0:
            depth += 1
    return depth


# `pub use` declarations (possibly `pub(crate) use`), the only ones that can be a door.
PUB_USE = r"\bpub(?:\s*\([^)]*\))?\s+use\s+([^;]+);"


def doors(src):
    """{(outer, name): nested part} for every name a folder's mod.rs re-exports from a nested
    part of its own (`pub use builtin::BuiltinSim;` in sim/mod.rs → ("sim", "BuiltinSim"))"""
    out = {}
    for outer, inner in NESTED_PARTS:
        path = os.path.join(src, outer, "mod.rs")
        if not os.path.exists(path):
            continue
        with open(path, encoding="utf-8") as f:
            code = strip_comments_and_strings(f.read())
        for m in re.finditer(PUB_USE, code):
            for item in expand_use_tree(re.sub(r"\s+as\s+", "@as@", m.group(1))):
                segs = [x for x in item.split("::") if x]
                if len(segs) >= 2 and segs[0] == inner and segs[-1] not in ("*", "self"):
                    out[(outer, segs[-1].split("@as@")[-1])] = f"{outer}/{inner}"
    return out


def imports_of(src, rel, door_names=None):
    """Yield (target module path list, line number, text, is_test) for every crate path."""
    door_names = door_names or {}
    with open(os.path.join(src, rel), encoding="utf-8") as f:
        raw = f.read()
    code = strip_comments_and_strings(raw)
    tests = test_regions(code)
    root = "odolab" if rel == "main.rs" else "crate"
    mod = module_path(rel)
    found = []
    # A folder's own doors to its nested part are not arrows of the folder (see doors()).
    door_spans = []
    if any(mod == [o] for o, _ in NESTED_PARTS):
        door_spans = [(m.start(), m.end()) for m in re.finditer(PUB_USE, code)
                      if all(p.split("::")[0] in [i for o, i in NESTED_PARTS if mod == [o]]
                             for p in expand_use_tree(m.group(1)))]
    # use declarations (possibly grouped over several lines)
    for m in re.finditer(r"\buse\s+([^;]+);", code):
        if any(a <= m.start() < b for a, b in door_spans):
            continue
        for path in expand_use_tree(m.group(1)):
            found.append((m.start(), path))
    # paths written in code (not in use declarations)
    use_spans = [(m.start(), m.end()) for m in re.finditer(r"\buse\s+[^;]+;", code)]
    for m in re.finditer(rf"(?<![\w:])((?:{root}|super)(?:::\w+)+)", code):
        if any(a <= m.start() < b for a, b in use_spans):
            continue
        found.append((m.start(), m.group(1)))
    # A folder's mod.rs naming a child that is a part of its own (`builtin::…` in sim/mod.rs).
    for outer, inner in NESTED_PARTS:
        if mod == [outer]:
            for m in re.finditer(rf"(?<![\w:]){inner}::\w+", code):
                if not any(a <= m.start() < b for a, b in use_spans):
                    found.append((m.start(), f"crate::{outer}::{m.group(0)}"))
    for pos, path in found:
        segs = [s for s in path.split("::") if s]
        if not segs:
            continue
        if segs[0] == root:
            target = segs[1:]
        elif segs[0] == "super":
            base = mod + ["<inline>"] * inline_mod_depth(code, pos)
            while segs and segs[0] == "super":
                base = base[:-1]
                segs = segs[1:]
            target = [s for s in base if s != "<inline>"] + segs
        elif segs[0] == "self":
            continue
        elif any(mod == [o] and segs[0] == i for o, i in NESTED_PARTS):
            target = mod + segs
        else:
            continue
        target = [s for s in target if s not in ("self", "*")] or target
        line = code.count("\n", 0, pos) + 1
        text = raw.splitlines()[line - 1].strip()
        is_test = any(a <= pos < b for a, b in tests)
        found_part = part_of_path(target)
        if found_part is None:
            continue
        if len(target) >= 2 and (target[0], target[1]) in door_names:
            found_part = door_names[(target[0], target[1])]
        yield target, found_part, line, text, is_test


def tarjan(nodes, edges):
    index, low, on, stack, out = {}, {}, set(), [], []
    counter = [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(nodes):
        if v not in index:
            strong(v)
    return out


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    quiet = "--quiet" in sys.argv
    src = args[0] if args else os.path.join(os.path.dirname(__file__), "..", "src")
    files = []
    for d, _, names in os.walk(src):
        for name in names:
            if name.endswith(".rs"):
                files.append(os.path.relpath(os.path.join(d, name), src))
    files.sort()
    rooms = set()
    for rel in files:
        if rel == "lib.rs":
            continue
        rooms.add(part_of_path(module_path(rel)))
    arrows = defaultdict(list)  # (from, to) -> [(file, line, text, is_test)]
    door_names = doors(src)
    for rel in files:
        if rel == "lib.rs":
            continue
        here = part_of_path(module_path(rel))
        for _target, there, line, text, is_test in imports_of(src, rel, door_names):
            if there != here and there in rooms:
                arrows[(here, there)].append((rel, line, text, is_test))
    edges = defaultdict(set)
    for a, b in arrows:
        edges[a].add(b)
    circles = [c for c in tarjan(rooms, edges) if len(c) > 1]
    mutual = sorted((a, b) for (a, b) in arrows if a < b and (b, a) in arrows)
    unplaced = sorted(r for r in rooms if layer_of(r) is None)
    upward = sorted((a, b) for (a, b) in arrows
                    if layer_of(a) is not None and layer_of(b) is not None
                    and layer_of(b) < layer_of(a))

    def sites(key):
        seen = []
        for rel, line, text, is_test in arrows[key]:
            tag = " [test]" if is_test else ""
            site = f"      src/{rel}:{line}: {text}{tag}"
            if site not in seen:
                seen.append(site)
        return seen

    print(f"rooms: {len(rooms)}")
    if not quiet:
        for i, (name, parts) in enumerate(LAYERS):
            here = sorted(p for p in rooms if p in parts)
            print(f"  layer {i} ({name}): {', '.join(here)}")
        if unplaced:
            print(f"  not placed in a layer (add them to LAYERS): {', '.join(unplaced)}")
    print(f"arrows: {len(arrows)}")
    if not quiet:
        for a, b in sorted(arrows):
            print(f"  {a} -> {b} ({len(arrows[(a, b)])})")
    print(f"circles: {len(circles)} (strongly connected groups of parts; "
          f"{len(mutual)} mutual pairs)")
    for c in circles:
        print(f"  circle: {' <-> '.join(c)}")
    for a, b in mutual:
        print(f"  mutual pair {a} <-> {b}:")
        for s in sites((a, b)) + sites((b, a)):
            print(s)
    print(f"upward imports: {len(upward)} (part -> part in a higher layer)")
    for a, b in upward:
        print(f"  {a} (layer {layer_of(a)}) -> {b} (layer {layer_of(b)}):")
        for s in sites((a, b)):
            print(s)
    # Item 3 of issue 19: who names the built-in simulator outside sim/ and the twin.
    allowed = ("sim/", "coppelia/server/")
    builtin_names = []
    outside = [(os.path.join(src, "..", d), d) for d in ("tests", "benches", "examples")]
    for base, label in [(src, "src")] + outside:
        for d, _, names in os.walk(base):
            for name in sorted(names):
                if not name.endswith(".rs"):
                    continue
                rel = os.path.relpath(os.path.join(d, name), base)
                if label == "src" and rel.startswith(allowed):
                    continue
                with open(os.path.join(d, name), encoding="utf-8") as f:
                    code = strip_comments_and_strings(f.read()).splitlines()
                for n, text in enumerate(code, 1):
                    if re.search(r"\bsim::(\{[^}]*)?\bbuiltin\b", text):
                        builtin_names.append(f"  {label}/{rel}:{n}: {text.strip()}")
    print(f"names of sim::builtin outside src/sim/ and src/coppelia/server/ (tests, benches "
          f"and examples included): "
          f"{len(builtin_names)} lines")
    if not quiet:
        for line in builtin_names:
            print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
