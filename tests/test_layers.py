"""The layers hold: every import of the package's own modules is read against ``singletrack.layers.ROOMS``.

The scan reads every ``import`` and ``from … import`` at any indentation, and counts the implicit
import of each parent package (``from ..schemes.base import X`` runs ``schemes/__init__.py``, so it
loads every scheme). Run this file as a script to print the counts of another source tree:
``python tests/test_layers.py path/to/src/singletrack``.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path
from typing import NamedTuple

import pytest

import singletrack
from singletrack.layers import LAZY_IMPORTS, ROOMS, render, room_of

SRC = Path(singletrack.__file__).parent
ROOT = SRC.parents[1]


class Edge(NamedTuple):
    module: str      #: the importing module
    line: int
    target: str      #: the imported module (or a parent package it loads)
    names: tuple     #: the names taken from it (empty for ``import x`` or a parent package)
    local: bool      #: inside a function or class body
    implicit: bool   #: a parent package loaded by the import, not named in it


def _modules(src: Path) -> dict[str, tuple[Path, bool]]:
    mods = {}
    for p in src.rglob("*.py"):
        parts = ["singletrack", *p.relative_to(src).with_suffix("").parts]
        init = parts[-1] == "__init__"
        mods[".".join(parts[:-1] if init else parts)] = (p, init)
    return mods


def _top_nodes(tree: ast.Module) -> set[int]:
    """Ids of the nodes that run at import (module body, and inside module-level if/try blocks)."""
    top: set[int] = set()
    todo = list(tree.body)
    while todo:
        n = todo.pop()
        top.add(id(n))
        if isinstance(n, (ast.If, ast.Try)):
            handlers = [x for h in getattr(n, "handlers", []) for x in h.body]
            todo += n.body + n.orelse + getattr(n, "finalbody", []) + handlers
    return top


def scan(src: Path = SRC) -> list[Edge]:
    """Every import edge between the package's modules under ``src``."""
    mods = _modules(src)
    edges = []
    for m, (p, init) in sorted(mods.items()):
        tree = ast.parse(p.read_text(encoding="utf-8"))
        top = _top_nodes(tree)
        pkg = m.split(".") if init else m.split(".")[:-1]
        for node in ast.walk(tree):
            found = []  # (target module, names)
            if isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = pkg[: len(pkg) - node.level + 1]
                    base = ".".join(up + ([node.module] if node.module else []))
                if base.split(".")[0] != "singletrack":
                    continue
                plain = []
                for a in node.names:
                    sub = f"{base}.{a.name}"
                    if sub in mods:
                        found.append((sub, ()))
                    else:
                        plain.append(a.name)
                if plain or not found:
                    found.append((base, tuple(plain)))
            elif isinstance(node, ast.Import):
                found = [(a.name, ()) for a in node.names if a.name.split(".")[0] == "singletrack"]
            local = id(node) not in top
            for target, names in found:
                edges.append(Edge(m, node.lineno, target, names, local, False))
                parts = target.split(".")
                for k in range(2, len(parts)):  # parent packages below the root (the root is every module's parent)
                    parent = ".".join(parts[:k])
                    if parent in mods and not m.startswith(parent + ".") and m != parent:
                        edges.append(Edge(m, node.lineno, parent, (), local, True))
    return edges


def _rank():
    return {r.name: i for i, r in enumerate(ROOMS)}


def _is_private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def findings(src: Path = SRC) -> dict[str, list]:
    """The breaches of the rules of :mod:`singletrack.layers` in the tree under ``src``."""
    rank = _rank()
    edges = scan(src)
    mods = _modules(src)
    out = {"unassigned": sorted({room_of(m) for m in mods} - set(rank)), "upward": [], "local": [],
           "private": [], "cycles": []}
    graph: dict[str, set] = {}
    for e in edges:
        a, b = room_of(e.module), room_of(e.target)
        if a in rank and b in rank and rank[b] > rank[a]:
            out["upward"].append(f"{e.module}:{e.line} -> {e.target} ({a} below {b})")
        if a != b:
            graph.setdefault(a, set()).add(b)
        declared = (e.module, e.target) in LAZY_IMPORTS
        if e.local and not e.implicit and a != "cli" and not mods[e.module][1] and not declared:
            out["local"].append(f"{e.module}:{e.line} -> {e.target}")
        if a != b and not e.implicit:
            sub = e.target.split(".")[1:]
            priv = [n for n in sub if _is_private(n)] + [n for n in e.names if _is_private(n)]
            if priv:
                out["private"].append(f"{e.module}:{e.line} -> {e.target} {', '.join(priv)}")
    out["upward"] = sorted(set(out["upward"]))
    out["local"] = sorted(set(out["local"]))
    out["cycles"] = _cycles(graph)
    return out


def _cycles(graph):
    """Strongly connected components with more than one node (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    nodes = set(graph) | {w for v in graph.values() for w in v}

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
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
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(nodes):
        if v not in index:
            visit(v)
    return out


@pytest.fixture(scope="module")
def found():
    return findings()


def test_every_module_is_in_a_room(found):
    assert found["unassigned"] == []


def test_no_upward_import(found):
    assert found["upward"] == []


def test_package_imports_sit_at_the_top_of_the_file(found):
    assert found["local"] == []


def test_no_private_name_crosses_rooms(found):
    assert found["private"] == []


def test_the_rooms_form_no_cycle(found):
    assert found["cycles"] == []


def test_every_declared_lazy_import_exists_and_says_why():
    edges = {(e.module, e.target) for e in scan() if e.local}
    for key, why in LAZY_IMPORTS.items():
        assert key in edges, f"declared lazy import {key} not found"
        assert len(why) > 10


def test_architecture_page_shows_the_rendered_room_list():
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    assert render() in text, "docs/architecture.md is stale: paste singletrack.layers.render() into it"


def _write(tmp_path, files):
    src = tmp_path / "singletrack"
    for name, body in files.items():
        p = src / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(body)
    return src


def test_the_scan_sees_what_it_must_forbid(tmp_path):
    """Each rule fails on a tree built to break it (a test that can fail)."""
    src = _write(tmp_path, {
        "__init__.py": "",
        "errors.py": "def f():\n    from .schemes.base import X\n",          # upward, local, via a parent
        "model.py": "from .steady import _private\n",                         # upward and private
        "steady.py": "from .model import y\n",                                # with model.py: a cycle
        "schemes/__init__.py": "",
        "schemes/base.py": "X = 1\n",
        "unknown_room.py": "",
    })
    f = findings(src)
    assert f["unassigned"] == ["unknown_room"]
    assert any("errors" in u and "schemes.base" in u for u in f["upward"])
    assert any(u.startswith("singletrack.errors:2 -> singletrack.schemes ") for u in f["upward"])  # the parent package
    assert f["local"] == ["singletrack.errors:2 -> singletrack.schemes.base"]
    assert f["private"] == ["singletrack.model:1 -> singletrack.steady _private"]
    assert f["cycles"] == [["model", "steady"]]


def _counts(f):
    return {k: len(v) for k, v in f.items()}


if __name__ == "__main__":
    paths = [a for a in sys.argv[1:] if not a.startswith("-")]
    src = Path(paths[0]) if paths else SRC
    f = findings(src)
    verbose = "-v" in sys.argv
    for k, v in f.items():
        print(f"{k}: {len(v)}")
        if verbose:
            for x in v:
                print("   ", x)
