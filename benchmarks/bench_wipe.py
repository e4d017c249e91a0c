#!/usr/bin/env python
"""Per-tick time of panda-wipe (hybrid force/position, contact wrench, F/T compensation)
beside panda-reach, both on states from their own MuJoCo closed loops.

    python benchmarks/bench_wipe.py [--ticks 2000]

Reference: panda-wipe's median against panda-reach's (the cost of force sensing and the hybrid rows).
"""
import argparse

from osc.bench.tick import bench_scenario, format_report


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ticks", type=int, default=2000)
    args = ap.parse_args()
    reach = bench_scenario("panda-reach", ticks=args.ticks)
    wipe = bench_scenario("panda-wipe", ticks=args.ticks)
    print(format_report(reach))
    print()
    print(format_report(wipe))
    r = wipe["tick_us"]["median"] / reach["tick_us"]["median"]
    r99 = wipe["tick_us"]["p99"] / reach["tick_us"]["p99"]
    print(f"\npanda-wipe / panda-reach: median {r:.2f}x, p99 {r99:.2f}x")


if __name__ == "__main__":
    main()
