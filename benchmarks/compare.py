"""Compare the benchmarks of an older commit with the current tree, in the same run.

``python -m benchmarks.compare --base REV [NAME ...] [--rounds N] [--quick] [--head REV2] [--keep]``

The base commit ``REV`` is checked out into a temporary ``git worktree``. Every benchmark
module then runs in a child process per side, with ``PYTHONPATH=<tree>/src:<tree>`` and the
tree as working directory, so that each side imports its own ``singletrack`` and its own
``benchmarks`` (an old commit's benchmark modules import the module paths of their time). The
sides alternate: per module base then current, and with ``--rounds N`` the order flips every
round (ABBA), so that both see the same machine load. Timings are the median over rounds.

The output is the base table, the current table, and the ratio current/base of every timing
column both sides report (``*_s``, ``s_per_*``, ``us_per_*``) for the rows both share; rows
are matched by their leading text columns (``scheme``, ``settings``; ``case``; ...).

Only the harness contract is assumed of either side: ``benchmarks/bench_<name>.py`` defines
``run(quick: bool) -> list[dict]``. A module that times only what any tree's package offers (whole
commands in fresh processes) says so with ``PORTABLE = True``; when the base tree has no such
module, the current tree's runs against the base's package (its ``src`` first on the path).

**Warm-up (default; ``--no-warm`` skips it).** Before the first round, each side gets caches of its
own, built in a plain process: a warm-up child per side imports that side's package and runs each
benchmark once with ``quick=True``, and its rows are discarded. Every child of a side (the warm-up,
the timed runs, and the processes they start, which inherit the environment) uses

* ``NUMBA_CACHE_DIR=<tmp>/numba-<side>``: numba's on-disk cache of the compiled kernels, empty at
  the start, so the warm-up compiles every kernel the benchmarks call and the timed runs load them.
  A cache compiled elsewhere (inside a test run, under a tracer or other options) can load code
  that runs measurably slower (a kernel was 15 % slower until its cache was compiled again in a
  plain process), and a fresh base worktree has no cache at all, so its first timed run would
  compile inside the timing;
* ``PYTHONPYCACHEPREFIX=<tmp>/pyc-<side>``, with ``PYTHONDONTWRITEBYTECODE`` unset: the bytecode
  of every imported module, written by the warm-up outside both trees, so that no timed run
  compiles Python sources (an installed package never does; with ``PYTHONDONTWRITEBYTECODE`` set
  in the environment every process would compile the whole package again, and a larger package
  would pay more for it).

The folders are removed with the temporary worktrees (``--keep`` keeps them). With ``--no-warm``
the children inherit this process's environment and the trees' own caches, as before.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .harness import print_table

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
MARK = "@@singletrack-benchmark-rows@@"
IGNORED_ID_COLUMNS = ("note", "reference")

# Runs inside the child: import this tree's singletrack and benchmarks, run one module, print JSON.
CHILD = r"""
import importlib, json, math, os, sys
tree, name, quick, mark = sys.argv[1], sys.argv[2], sys.argv[3] == "1", sys.argv[4]
import singletrack
src = os.path.realpath(singletrack.__file__)
if not src.startswith(os.path.realpath(tree) + os.sep):
    sys.exit(f"singletrack was imported from {src}, not from the tree {tree}: "
             "an installed copy shadows PYTHONPATH")
mod = importlib.import_module("benchmarks.bench_" + name)
rows = mod.run(quick=quick)

def plain(v):
    if hasattr(v, "item") and not isinstance(v, (list, tuple, dict, str)):
        try:
            v = v.item()
        except (TypeError, ValueError):
            return str(v)
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, (bool, int, float, str)) or v is None:
        return v
    return str(v)

rows = [{k: plain(v) for k, v in r.items()} for r in rows]
print(mark + json.dumps({"rows": rows, "singletrack": src,
                         "version": getattr(singletrack, "__version__", "?")}))
"""

# The warm-up child: this tree's singletrack and benchmarks, every named module once with quick
# settings, rows discarded (module docstring); prints which modules failed.
WARM = r"""
import importlib, json, os, sys, traceback
tree, names, mark = sys.argv[1], sys.argv[2].split(","), sys.argv[3]
import singletrack
src = os.path.realpath(singletrack.__file__)
if not src.startswith(os.path.realpath(tree) + os.sep):
    sys.exit(f"singletrack was imported from {src}, not from the tree {tree}: "
             "an installed copy shadows PYTHONPATH")
failed = {}
for name in names:
    try:
        importlib.import_module("benchmarks.bench_" + name).run(quick=True)
    except Exception as e:
        failed[name] = f"{type(e).__name__}: {e}"
        traceback.print_exc()
print(mark + json.dumps({"failed": failed}))
"""


def _git(*args, cwd=ROOT) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True, text=True).stdout.strip()


def _modules(tree: Path) -> list[str]:
    return sorted(p.stem.removeprefix("bench_") for p in (tree / "benchmarks").glob("bench_*.py"))


def _portable(tree: Path, name: str) -> bool:
    """``benchmarks/bench_<name>.py`` of ``tree`` declares ``PORTABLE = True`` (module docstring)."""
    p = tree / "benchmarks" / f"bench_{name}.py"
    return p.is_file() and any(ln.strip() == "PORTABLE = True" for ln in p.read_text(encoding="utf-8").splitlines())


def _child_env(tree: Path, bench_tree: Path | None, caches: dict | None) -> dict:
    """A child's environment: ``tree``'s ``src`` and ``bench_tree``'s benchmarks on the path, and the
    side's cache folders (``caches``: ``{"numba": DIR, "pyc": DIR}``, module docstring) if any."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(tree / "src"), str(bench_tree or tree)])
    if caches is not None:
        env["NUMBA_CACHE_DIR"] = str(caches["numba"])
        env["PYTHONPYCACHEPREFIX"] = str(caches["pyc"])
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def _run_child(tree: Path, name: str, quick: bool, python: str, timeout: float | None,
               bench_tree: Path | None = None, caches: dict | None = None) -> dict:
    """One module on one side: ``tree``'s package, the benchmarks of ``bench_tree`` (default ``tree``)."""
    env = _child_env(tree, bench_tree, caches)
    t0 = time.perf_counter()
    try:
        # the working directory comes first on the child's path: the tree whose benchmarks run
        p = subprocess.run([python, "-c", CHILD, str(tree), name, "1" if quick else "0", MARK], cwd=bench_tree or tree,
                           env=env,
                           capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"timed out after {timeout:g} s", "wall_s": time.perf_counter() - t0}
    wall = time.perf_counter() - t0
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith(MARK)]
    if p.returncode != 0 or not lines:
        tail = (p.stderr or p.stdout).strip().splitlines()[-8:]
        return {"error": f"exit status {p.returncode}: " + " | ".join(tail), "wall_s": wall}
    out = json.loads(lines[-1][len(MARK):])
    out["wall_s"] = wall
    return out


def _warm_child(tree: Path, names: list[str], python: str, timeout: float | None, bench_tree: Path | None,
                caches: dict) -> dict:
    """The warm-up of one side: ``names`` run once each with ``quick=True`` in one plain child
    process with the side's ``caches``; returns ``failed`` (module -> error) and ``wall_s``."""
    env = _child_env(tree, bench_tree, caches)
    t0 = time.perf_counter()
    try:
        p = subprocess.run([python, "-c", WARM, str(tree), ",".join(names), MARK], cwd=bench_tree or tree, env=env,
                           capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"failed": {",".join(names): f"timed out after {timeout:g} s"}, "wall_s": time.perf_counter() - t0}
    wall = time.perf_counter() - t0
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith(MARK)]
    if p.returncode != 0 or not lines:
        tail = (p.stderr or p.stdout).strip().splitlines()[-8:]
        return {"failed": {",".join(names): f"exit status {p.returncode}: " + " | ".join(tail)}, "wall_s": wall}
    return {"failed": json.loads(lines[-1][len(MARK):])["failed"], "wall_s": wall}


def _is_timing(key: str, value) -> bool:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return False
    return key.endswith("_s") or key.startswith(("s_per_", "us_per_", "ms_per_"))


def _row_ids(rows: list[dict]) -> list[tuple]:
    """Identity of each row: its leading text columns (and a counter for repeated ones)."""
    ids, seen = [], {}
    for r in rows:
        key = []
        for k, v in r.items():
            if k in IGNORED_ID_COLUMNS:
                continue
            if not isinstance(v, str):
                break
            key.append(v)
        key = tuple(key) or (str(len(ids)),)
        seen[key] = seen.get(key, 0) + 1
        ids.append(key if seen[key] == 1 else (*key, f"#{seen[key]}"))
    return ids


def _median_rows(rounds: list[list[dict]]) -> list[dict]:
    """The first round's rows with every timing replaced by its median over the rounds."""
    first = [dict(r) for r in rounds[0]]
    by_round = [dict(zip(_row_ids(rows), rows, strict=True)) for rows in rounds]
    for rid, r in zip(_row_ids(first), first, strict=True):
        for k, v in r.items():
            if _is_timing(k, v):
                vals = [b[rid][k] for b in by_round if rid in b and _is_timing(k, b[rid].get(k))]
                r[k] = statistics.median(vals)
    return first


def _ratios(name: str, base: list[dict], cur: list[dict]) -> list[dict]:
    b = dict(zip(_row_ids(base), base, strict=True))
    out = []
    for rid, r in zip(_row_ids(cur), cur, strict=True):
        if rid not in b:
            continue
        for k, v in r.items():
            bv = b[rid].get(k)
            if _is_timing(k, v) and _is_timing(k, bv):
                out.append({"module": name, "row": " / ".join(rid), "timing": k, "base": bv, "current": v,
                            "current/base": v / bv if bv else float("nan")})
    return out


def _worktree(rev: str, parent: Path, label: str) -> Path:
    path = parent / label
    _git("worktree", "add", "--detach", "--quiet", str(path), rev)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.compare", description=__doc__.split("\n\n")[0])
    ap.add_argument("names", nargs="*", help="benchmark modules (without bench_); default: all present on both sides")
    ap.add_argument("--base", required=True, metavar="REV", help="the commit to compare against (any git revision)")
    ap.add_argument("--head", metavar="REV", help="compare this commit instead of the working tree")
    ap.add_argument("--rounds", type=int, default=1, help="alternating rounds per module (median over rounds)")
    ap.add_argument("--quick", action="store_true", help="pass --quick to the benchmarks (smaller cases)")
    ap.add_argument("--timeout", type=float, default=None, help="seconds per child process")
    ap.add_argument("--python", default=sys.executable, help="interpreter of both sides (default: this one)")
    ap.add_argument("--keep", action="store_true", help="keep the temporary worktrees (and cache folders)")
    ap.add_argument("--no-warm", dest="warm", action="store_false",
                    help="no warm-up: the children use the trees' own numba and bytecode caches (module docstring)")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        ap.error("--rounds must be >= 1")

    base_sha = _git("rev-parse", "--verify", f"{args.base}^{{commit}}")
    tmp = Path(tempfile.mkdtemp(prefix="singletrack-compare-"))
    made = []
    try:
        base_tree = _worktree(base_sha, tmp, "base")
        made.append(base_tree)
        if args.head:
            cur_tree = _worktree(_git("rev-parse", "--verify", f"{args.head}^{{commit}}"), tmp, "head")
            made.append(cur_tree)
            cur_label = f"{args.head} ({_git('rev-parse', '--short', args.head)})"
        else:
            cur_tree = ROOT
            dirty = " + uncommitted changes" if _git("status", "--porcelain", "--untracked-files=no") else ""
            cur_label = f"working tree ({_git('rev-parse', '--short', 'HEAD')}{dirty})"
        sides = {"base": base_tree, "current": cur_tree}
        labels = {"base": f"{args.base} ({base_sha[:9]})", "current": cur_label}
        common = sorted(set(_modules(base_tree)) & set(_modules(cur_tree)))
        names = [n.removeprefix("bench_") for n in args.names] or common
        borrowed = {n for n in names if n not in _modules(base_tree) and _portable(cur_tree, n)}
        missing = {s: [n for n in names if n not in _modules(t) and not (s == "base" and n in borrowed)]
                   for s, t in sides.items()}
        if any(missing.values()):
            print(f"benchmark modules missing: {missing}; on both sides: {common}", file=sys.stderr)
            return 2

        print(f"base:    {labels['base']}  ({base_tree})")
        print(f"current: {labels['current']}  ({cur_tree})")
        print("caches:  " + ("fresh numba and bytecode caches per side, built by a warm-up child (quick runs, "
                             "discarded)" if args.warm else "the trees' own (--no-warm)"))
        results = {n: {"base": [], "current": []} for n in names}
        errors = []

        def bench_tree(side, n):
            return cur_tree if (side == "base" and n in borrowed) else None

        caches = {side: None for side in sides}
        if args.warm:
            for side in sides:
                caches[side] = {"numba": tmp / f"numba-{side}", "pyc": tmp / f"pyc-{side}"}
                for d in caches[side].values():
                    d.mkdir()
                # one plain child per side (and per benchmark folder: borrowed modules use the current tree's)
                groups: dict = {}
                for n in names:
                    groups.setdefault(bench_tree(side, n), []).append(n)
                for bt, group in groups.items():
                    print(f"[warm-up] {side}: {', '.join(group)} (quick, discarded) ...", file=sys.stderr, flush=True)
                    w = _warm_child(sides[side], group, args.python, args.timeout, bt, caches[side])
                    print(f"    {w['wall_s']:.1f} s" + "".join(f"  FAILED {k}: {v}" for k, v in w["failed"].items()),
                          file=sys.stderr, flush=True)
        for rnd in range(args.rounds):
            order = ("base", "current") if rnd % 2 == 0 else ("current", "base")
            for n in names:
                for side in order:
                    print(f"[round {rnd + 1}/{args.rounds}] {n}: {side} ...", file=sys.stderr, flush=True)
                    r = _run_child(sides[side], n, args.quick, args.python, args.timeout, bench_tree(side, n),
                                   caches[side])
                    if "error" in r:
                        errors.append(f"{n} ({side}, round {rnd + 1}): {r['error']}")
                    else:
                        results[n][side].append(r["rows"])
                    print(f"    {r['wall_s']:.1f} s" + (f"  FAILED: {r['error']}" if "error" in r else ""),
                          file=sys.stderr, flush=True)

        ratios = []
        for n in names:
            med = {}
            for side in ("base", "current"):
                if results[n][side]:
                    med[side] = _median_rows(results[n][side])
                    rounds = len(results[n][side])
                    note = f" (median of {rounds} rounds)" if rounds > 1 else ""
                    print_table(f"{n} — {side}: {labels[side]}{note}", med[side])
            if len(med) == 2:
                ratios += _ratios(n, med["base"], med["current"])
        print_table("current/base (< 1: the current tree is faster)", ratios)
        for e in errors:
            print(f"error: {e}", file=sys.stderr)
        return 1 if errors else 0
    finally:
        if args.keep:
            print(f"worktrees kept under {tmp} (remove with: git worktree remove --force PATH)", file=sys.stderr)
        else:
            for path in made:
                subprocess.run(["git", "worktree", "remove", "--force", str(path)], cwd=ROOT, capture_output=True)
            subprocess.run(["git", "worktree", "prune"], cwd=ROOT, capture_output=True)
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
