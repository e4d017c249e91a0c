"""Command line: ``osc validate …`` (MuJoCo validation scenarios) and ``osc bench …``.

    osc validate --list
    osc validate panda-reach --params
    osc validate panda-reach --set radius=0.05 --set kp=200 --json out.json --plot out.png
"""

from __future__ import annotations

import argparse
import json
import sys

__all__ = ["main"]


def _validate(args) -> int:
    from .validation import scenarios

    if args.list:
        for name in scenarios.names():
            sc = scenarios.get(name)
            print(f"{name:<20} {sc.description}")
        return 0
    if not args.name:
        print("osc validate: give a scenario NAME or --list", file=sys.stderr)
        return 2
    try:
        sc = scenarios.get(args.name)
    except KeyError as exc:
        print(f"osc validate: {exc.args[0]}", file=sys.stderr)
        return 2
    if args.params:
        print(f"{'parameter':<16} {'default':>12} {'unit':<8} description")
        for key, p in sc.params.items():
            choices = f" (one of {', '.join(map(str, p.choices))})" if p.choices else ""
            formerly = f" (formerly {', '.join(p.aliases)})" if p.aliases else ""
            print(f"{key:<16} {p.default!s:>12} {p.unit:<8} {p.help}{choices}{formerly}")
        print(f"{'--duration':<16} {sc.default_duration:>12} {'s':<8} simulated time")
        return 0
    try:
        overrides = scenarios.parse_overrides(args.set or [])
        params = sc.resolve(overrides)
    except (KeyError, ValueError) as exc:
        print(f"osc validate: {exc.args[0]}", file=sys.stderr)
        return 2
    for old, new in scenarios.former_names(sc.params).items():
        if old in overrides:
            print(f"osc validate: note: parameter {old!r} is now called {new!r}", file=sys.stderr)
    duration = sc.default_duration if args.duration is None else args.duration
    print(f"scenario {sc.name}: {sc.description}")
    changed = {k: v for k, v in params.items() if v != sc.params[k].default}
    if changed:
        print("parameters changed: " + ", ".join(f"{k}={v}" for k, v in changed.items()))
    result = sc.run(params, duration, progress=not args.no_progress and sys.stderr.isatty())
    print(result.table())
    info = result.info
    if "tick_median_us" in info:
        print(
            f"controller tick in closed loop: median {info['tick_median_us']:.1f} µs, p99 {info['tick_p99_us']:.1f} µs "
            f"(solve median {info['solve_median_us']:.1f} µs), QP {info['qp_size']}"
        )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result.as_dict(), f, indent=1, default=float)
        print(f"metrics written to {args.json}")
    if args.plot:
        from .validation.plots import plot_log

        plot_log(result, args.plot)
        print(f"plot written to {args.plot}")
    if args.log:
        result.log.save(args.log)
        print(f"log written to {args.log} (numpy.load, or osc.validation.harness.Log.load)")
    return 0 if result.passed else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="osc", description="QP-based operational-space control: validation and benchmarks")
    sub = parser.add_subparsers(dest="command", required=True)
    v = sub.add_parser("validate", help="run a MuJoCo validation scenario and check its metrics")
    v.add_argument("name", nargs="?", help="scenario name (see --list)")
    v.add_argument("--list", action="store_true", help="list the scenarios")
    v.add_argument("--params", action="store_true", help="list the scenario's parameters with defaults and units")
    v.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a parameter (repeatable)")
    v.add_argument("--duration", type=float, metavar="S", help="simulated time [s]")
    v.add_argument("--json", metavar="PATH", help="write the metrics as JSON")
    v.add_argument("--plot", metavar="PATH", help="write a PNG plot of the key signals")
    v.add_argument("--log", metavar="PATH", help="write the per-tick log (.npz)")
    v.add_argument("--no-progress", action="store_true", help="no progress bar")
    b = sub.add_parser("bench", help="time the controller tick of a scenario (see benchmarks/)",
                       description="Time a scenario's controller tick by tick on states recorded from its own "
                                   "MuJoCo closed loop (pinned to one core); or compare QP solvers on its "
                                   "recorded QPs (--solvers); or sweep robots/tasks/contacts (--scaling).")
    b.add_argument("name", nargs="?", help="scenario name (osc validate --list), e.g. s1, s2, panda-reach")
    b.add_argument("--ticks", type=int, default=2000, help="timed ticks (default 2000)")
    b.add_argument("--warmup", type=int, default=100, help="untimed ticks first (default 100)")
    b.add_argument("--repeat", type=int, default=1, help="replay N times, report the lowest-median run")
    b.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario parameter")
    b.add_argument("--json", metavar="PATH", help="write the result as JSON")
    b.add_argument("--plot", metavar="PATH", help="histogram PNG of the tick times (scaling plot with --scaling)")
    b.add_argument("--compare", metavar="BASELINE.json", help="print the ratios to a stored --json result")
    b.add_argument("--solvers", action="store_true", help="compare QP solvers on the scenario's recorded QPs")
    b.add_argument("--eps", type=float, default=1e-7, help="--solvers: common absolute tolerance (default 1e-7)")
    b.add_argument("--scaling", action="store_true", help="per-tick time against DoF and number of tasks/contacts")
    b.add_argument("--core", type=int, default=None, help="CPU core to pin to (default: the last allowed)")
    b.add_argument("--no-pin", action="store_true", help="do not pin the process to one core")
    args = parser.parse_args(argv)
    if args.command == "validate":
        return _validate(args)
    from .bench.tick import run_bench

    try:
        return run_bench(args)
    except (KeyError, ValueError) as exc:
        print(f"osc bench: {exc.args[0] if exc.args else exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
