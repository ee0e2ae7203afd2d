"""Run the benchmarks: ``python -m benchmarks [NAME ...] [--quick]``."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from pathlib import Path

from .harness import print_table


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks",
                                 epilog="To compare with an older commit in the same run: "
                                        "python -m benchmarks.compare --base REV [NAME ...] (docs/benchmarks.md).")
    ap.add_argument("names", nargs="*", help="benchmark modules to run (default: all), e.g. simulation")
    ap.add_argument("--quick", action="store_true", help="fewer repeats, smaller cases")
    args = ap.parse_args(argv)
    here = Path(__file__).parent
    mods = sorted(m.name for m in pkgutil.iter_modules([str(here)]) if m.name.startswith("bench_"))
    if args.names:
        want = {n if n.startswith("bench_") else f"bench_{n}" for n in args.names}
        unknown = want - set(mods)
        if unknown:
            print(f"unknown benchmark(s) {sorted(unknown)}; available: {mods}", file=sys.stderr)
            return 2
        mods = [m for m in mods if m in want]
    for m in mods:
        mod = importlib.import_module(f"benchmarks.{m}")
        print_table(m.removeprefix("bench_"), mod.run(quick=args.quick))
    return 0


if __name__ == "__main__":
    sys.exit(main())
