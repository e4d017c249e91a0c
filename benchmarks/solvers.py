#!/usr/bin/env python
"""QP solvers on the QPs a scenario's controller solved in its MuJoCo closed loop:
qpsolvers backends at one tolerance, ProxSuite's own settings (warm start, eps_abs,
dense/sparse), agreement with the controller's ProxSuite answer.

    python benchmarks/solvers.py [s1 s2 …] [--ticks 500] [--eps 1e-7] [--json out.json]

(the same as ``osc bench NAME --solvers``). See osc/bench/solvers.py.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from osc.bench.tick import dump_json, pin_one_core
from osc.bench.solvers import compare_solvers, format_solvers


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("names", nargs="*", default=["s1", "s2"])
    ap.add_argument("--ticks", type=int, default=500)
    ap.add_argument("--warmup", type=int, default=100)
    ap.add_argument("--eps", type=float, default=1e-7)
    ap.add_argument("--core", type=int, default=None)
    ap.add_argument("--json")
    args = ap.parse_args()
    core = pin_one_core(args.core)
    results = []
    for name in args.names:
        r = compare_solvers(name, ticks=args.ticks, warmup=args.warmup, eps=args.eps, pin_core=False)
        r["pinned_core"] = core
        print(format_solvers(r))
        print()
        results.append(r)
    if args.json:
        dump_json({"results": results}, args.json)


if __name__ == "__main__":
    main()
