#!/usr/bin/env python
"""Per-tick time against degrees of freedom and the number of tasks / contacts
(robots and scenarios taken from the registries: new ones join automatically).

    python benchmarks/scaling.py [--ticks 1000] [--plot scaling.png] [--json scaling.json]

(the same as ``osc bench --scaling``). See osc/bench/scaling.py.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from osc.bench.tick import dump_json
from osc.bench.scaling import format_scaling, plot_scaling, run_scaling


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ticks", type=int, default=1000)
    ap.add_argument("--warmup", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--core", type=int, default=None)
    ap.add_argument("--plot")
    ap.add_argument("--json")
    args = ap.parse_args()
    res = run_scaling(ticks=args.ticks, warmup=args.warmup, repeat=args.repeat,
                      pin_core=True if args.core is None else args.core)
    print(format_scaling(res))
    if args.plot:
        plot_scaling(res, args.plot)
    if args.json:
        dump_json(res, args.json)


if __name__ == "__main__":
    main()
