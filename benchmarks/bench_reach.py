#!/usr/bin/env python
"""Per-tick time of the panda-reach stack (median, p90, p99, split) and the QP size.

    python benchmarks/bench_reach.py [--ticks 2000] [--formulation reduced|full] [--json out.json]

The states come from panda-reach's own MuJoCo closed loop; see osc/bench/tick.py.
Compare with the peers (../shared/peers/README.md, scenario S1: TSID ~30 µs median).
"""
import argparse

from osc.bench.tick import bench_scenario, dump_json, format_report


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ticks", type=int, default=2000)
    ap.add_argument("--formulation", choices=["reduced", "full", "both"], default="both")
    ap.add_argument("--json", help="write the results as JSON")
    args = ap.parse_args()
    forms = ["reduced", "full"] if args.formulation == "both" else [args.formulation]
    results = []
    for form in forms:
        r = bench_scenario("panda-reach", ticks=args.ticks, overrides={"formulation": form})
        print(format_report(r))
        print()
        results.append(r)
    if args.json:
        dump_json(results, args.json)


if __name__ == "__main__":
    main()
