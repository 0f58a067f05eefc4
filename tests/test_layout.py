"""The layout: no module imports one that imports it back (directly or around a circle), lazy
imports inside functions included; the listing names the stages."""

import ast
import os

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")


def _modules():
    out = {}
    for top in ("bakery", "cli"):
        for d, _, files in os.walk(os.path.join(ROOT, top)):
            if "__pycache__" in d:
                continue
            for f in files:
                if f.endswith(".py"):
                    path = os.path.join(d, f)
                    rel = os.path.relpath(path, ROOT)[:-3].replace(os.sep, ".")
                    out[rel[: -len(".__init__")] if rel.endswith(".__init__") else rel] = path
    return out


def _imports(name, path, modules):
    """The project modules a module imports anywhere in it (functions included)."""
    tree = ast.parse(open(path).read())
    pkg = name if path.endswith("__init__.py") else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(tree):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = pkg.split(".")
                parts = parts[: len(parts) - (node.level - 1)]
                base = ".".join(parts + ([base] if base else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        for t in targets:
            # the deepest project module the name is (a name imported from a package is one when
            # it is a submodule, else the package itself is what is imported)
            while t and t not in modules:
                t = t.rsplit(".", 1)[0] if "." in t else ""
            if t and t != name:
                found.add(t)
    return found


def test_no_import_circles():
    modules = _modules()
    graph = {m: _imports(m, p, modules) for m, p in modules.items()}
    # a package's __init__ importing its own submodules is not a circle the reader meets
    for m in graph:
        graph[m] = {t for t in graph[m] if not (t.startswith(m + ".") and modules[m].endswith("__init__.py"))}
    cycles = []
    state = {}

    def visit(m, stack):
        state[m] = "open"
        stack.append(m)
        for t in sorted(graph[m]):
            if state.get(t) == "open":
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t, stack)
        stack.pop()
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [])
    assert not cycles, "\n".join(" -> ".join(c) for c in cycles)


def test_the_listing_names_the_stages():
    listing = set(os.listdir(os.path.join(ROOT, "bakery")))
    assert {"io", "low", "bake", "preview", "batch", "scenes"} <= listing
    top_modules = {f for f in listing if f.endswith(".py")}
    assert len(top_modules) <= 10, sorted(top_modules)
    commands = {f[:-3] for f in os.listdir(os.path.join(ROOT, "cli", "commands")) if f.endswith(".py")}
    assert {"bake", "demo", "config", "batch", "bench", "mips", "height2normal", "preview", "envmap"} <= commands
