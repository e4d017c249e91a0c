#!/usr/bin/env python
"""The cost of strict priority levels: the per-tick time of panda-priority and talos-priority (three levels)
against the same tasks in one weighted QP, in one run (states from each scenario's own MuJoCo loop).

    python benchmarks/priorities.py [--ticks 2000] [--repeat 2] [--core 1]

Prints the median tick of each and their ratio (the target: at most 2.5×).
"""
import argparse

from osc.bench.tick import bench_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ticks", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--core", type=int, default=None, help="pin to this core (default: the last one allowed)")
    args = ap.parse_args()
    pin = True if args.core is None else args.core
    print(f"{'scenario':<16} {'strict [µs]':>12} {'weighted [µs]':>14} {'ratio':>7}  (median full tick)")
    for name in ("panda-priority", "talos-priority"):
        t = {}
        for levels in ("strict", "weighted"):
            r = bench_scenario(name, ticks=args.ticks, repeat=args.repeat, pin_core=pin, metrics=False,
                               overrides={"levels": levels, "compare": "0"})
            t[levels] = r["tick_us"]["median"]
        print(f"{name:<16} {t['strict']:>12.1f} {t['weighted']:>14.1f} {t['strict'] / t['weighted']:>6.2f}×")


if __name__ == "__main__":
    main()
