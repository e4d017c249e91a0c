"""Command line: ``osc validate …`` (MuJoCo validation scenarios), ``osc sweep …`` (randomised runs of a
scenario on Dask) and ``osc bench …``.

    osc validate --list
    osc validate panda-reach --params
    osc validate panda-reach --set radius=0.05 --set kp=200 --json out.json --plot out.png
    osc sweep slider-stiffness --set mass_error="uniform(-0.1,0.1)" --samples 20 --json sweep.json
    osc --version

Every input is checked before the run starts (parameter values against their declared ranges, the
duration against the shortest one the scenario's metrics need, the output paths), so that a
mistake costs no simulation and says what is accepted. Exit codes: see :data:`EXIT_CODES`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

__all__ = ["EXIT_BAD_INPUT", "EXIT_CODES", "EXIT_FAILED", "EXIT_INTERNAL", "EXIT_INTERRUPTED", "EXIT_PASSED", "main"]

EXIT_PASSED = 0  #: every metric passed (osc bench: the run completed; osc sweep: every sample ran)
EXIT_FAILED = 1  #: a metric failed
EXIT_BAD_INPUT = 2  #: usage, unknown scenario / parameter, value out of range, duration too short, unwritable output
EXIT_INTERNAL = 3  #: an unexpected exception during the run (traceback printed)
EXIT_INTERRUPTED = 130  #: osc sweep stopped by Ctrl-C (the finished samples are written)

EXIT_CODES = """\
exit codes:
  0  every metric passed (osc bench: the run completed; osc sweep: every sample
     ran, whatever its pass rate)
  1  a metric failed (osc validate)
  2  bad input, refused before the run: usage, unknown scenario or parameter, a value
     outside its accepted range (see `osc validate NAME --params`), a --duration shorter
     than the scenario's metric windows need, an output path that cannot be written
  3  internal error: an unexpected exception during the run (its traceback is printed)
  130  osc sweep interrupted (Ctrl-C): the samples that finished are written
"""


class BadInput(Exception):
    """A mistake in the command line: one line on stderr, exit code 2, before the run."""


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line usage error (exit code 2) pointing at ``--help``."""

    def error(self, message: str):  # argparse's hook
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _version() -> str:
    """The installed distribution's version (``qposc``, pyproject.toml), else the package's own."""
    from importlib import metadata

    try:
        return metadata.version("qposc")
    except metadata.PackageNotFoundError:  # a source tree on sys.path, not installed
        return getattr(sys.modules.get("osc"), "__version__", "unknown")


def _internal(prog: str) -> int:
    """Report an unexpected exception of the run: its traceback, a one-line summary, exit code 3."""
    import traceback

    traceback.print_exc()
    print(f"{prog}: internal error: the run raised an unexpected exception (traceback above)", file=sys.stderr)
    return EXIT_INTERNAL


# ----------------------------------------------------------------------------- input checks
def _plot_formats() -> list[str]:
    from matplotlib.backend_bases import FigureCanvasBase

    return sorted(FigureCanvasBase.get_supported_filetypes())


def _output_path(option: str, path: str, *, suffix: str | None = None, plot: bool = False) -> str:
    """The file ``path`` given to ``option`` will be written as (``suffix`` appended if it lacks it, as
    numpy does for ``.npz``; ``.png`` for a plot without an extension, as matplotlib does), checked
    writable now: ``BadInput`` if its directory is missing or not writable, or if it is a directory."""
    if not path:
        raise BadInput(f"{option}: empty path")
    if os.path.isdir(path):
        raise BadInput(f"{option} {path!r} is a directory, not a file")
    final = path
    if plot:
        ext = os.path.splitext(path)[1][1:].lower()
        if not ext:
            final = path + ".png"
        else:
            formats = _plot_formats()
            if ext not in formats:
                raise BadInput(f"{option} {path!r}: cannot write .{ext} plots; use one of "
                               + ", ".join("." + f for f in formats))
    elif suffix and not path.endswith(suffix):
        final = path + suffix
    if os.path.isdir(final):
        raise BadInput(f"{option} {final!r} is a directory, not a file")
    parent = os.path.dirname(os.path.abspath(final))
    if not os.path.isdir(parent):
        what = "is not a directory" if os.path.exists(parent) else "does not exist"
        raise BadInput(f"{option} {path!r}: the directory {parent!r} {what}")
    try:
        if os.path.exists(final):
            with open(final, "a"):  # appends nothing: the file stays as it is until the run writes it
                pass
        else:
            import tempfile

            fd, probe = tempfile.mkstemp(prefix=".osc-write-test-", dir=parent)
            os.close(fd)
            os.unlink(probe)
    except OSError as exc:
        raise BadInput(f"{option} {path!r} cannot be written ({exc.strerror or exc})") from None
    return final


def _outputs(args, specs) -> dict[str, str]:
    """``{option: final path}`` of the output options given (``specs``: ``(option, attribute, kw)``),
    each checked by :func:`_output_path`; two options naming one file are refused."""
    out: dict[str, str] = {}
    for option, attr, kw in specs:
        path = getattr(args, attr, None)
        if path is not None:
            out[option] = _output_path(option, path, **kw)
    seen: dict[str, str] = {}
    for option, path in out.items():
        key = os.path.realpath(path)
        if key in seen:
            raise BadInput(f"{seen[key]} and {option} name the same file {path!r}")
        seen[key] = option
    return out


def _scenario(scenarios, name: str):
    try:
        return scenarios.get(name)
    except KeyError as exc:
        raise BadInput(exc.args[0]) from None


def _resolve(scenarios, sc, items: list[str] | None):
    """The overrides of ``--set`` and the parameters in force, each value checked (``BadInput``)."""
    try:
        overrides = scenarios.parse_overrides(items or [])
        return overrides, sc.resolve(overrides)
    except (KeyError, ValueError) as exc:
        raise BadInput(exc.args[0] if exc.args else str(exc)) from None


def _at_least(option: str, value, low: int) -> None:
    if value < low:
        raise BadInput(f"{option} must be an integer >= {low}, got {value}")


# ----------------------------------------------------------------------------- osc validate
def _print_params(sc) -> None:
    """The parameters: name, default, unit, accepted values (a range; ``choice``: see the description)."""
    shortest = sc.min_duration(sc.resolve())
    rows = []
    for key, p in sc.params.items():
        allowed = p.allowed()
        accepted = "choice" if allowed is not None else p.accepted()
        notes = f" (one of {', '.join(map(str, allowed))})" if allowed is not None else ""
        notes += f" (formerly {', '.join(p.aliases)})" if p.aliases else ""
        rows.append((key, str(p.default), p.unit, accepted, p.help + notes))
    rows.append(("--duration", str(sc.default_duration), "s", f">= {shortest:.6g}",
                 "simulated time (its minimum: what the metric windows need with the defaults)"))
    header = ("parameter", "default", "unit", "accepted", "description")
    w = [max(len(r[i]) for r in [header, *rows]) for i in range(4)]
    for r in [header, *rows]:
        print(f"{r[0]:<{w[0]}}  {r[1]:>{w[1]}}  {r[2]:<{w[2]}}  {r[3]:<{w[3]}}  {r[4]}")


def _validate(args) -> int:
    if getattr(args, "video", None):  # MuJoCo picks its OpenGL platform when it is first imported: headless EGL
        os.environ.setdefault("MUJOCO_GL", "egl")
    from .validation import scenarios

    if args.list:
        for name in scenarios.names():
            sc = scenarios.get(name)
            print(f"{name:<20} {sc.description}")
        return EXIT_PASSED
    if not args.name:
        raise BadInput("give a scenario NAME or --list")
    sc = _scenario(scenarios, args.name)
    if args.params:
        _print_params(sc)
        return EXIT_PASSED
    overrides, params = _resolve(scenarios, sc, args.set)
    try:
        duration = sc.check_duration(params, args.duration, "--duration")
    except ValueError as exc:
        raise BadInput(exc.args[0]) from None
    outputs = _outputs(args, [("--json", "json", {}), ("--plot", "plot", {"plot": True}),
                              ("--log", "log", {"suffix": ".npz"})])
    for old, new in scenarios.former_names(sc.params).items():
        if old in overrides:
            print(f"osc validate: note: parameter {old!r} is now called {new!r}", file=sys.stderr)
    if args.view:
        from .validation.viewer import check_display

        try:
            check_display()
        except RuntimeError as exc:
            raise BadInput(exc.args[0]) from None
    video = None
    if args.video:
        from .validation.video import parse_camera, parse_size

        if not args.video.lower().endswith((".mp4", ".gif")):
            raise BadInput(f"--video must name a .mp4 or .gif file, got {args.video!r}")
        try:
            camera = parse_camera(args.camera) if args.camera is not None else (sc.camera or parse_camera(None))
            video = {"path": args.video, "size": parse_size(args.video_size), "camera": camera}
        except ValueError as exc:
            raise BadInput(exc.args[0]) from None
    print(f"scenario {sc.name}: {sc.description}")
    changed = {k: v for k, v in params.items() if v != sc.params[k].default}
    if changed:
        print("parameters changed: " + ", ".join(f"{k}={v}" for k, v in changed.items()))
    try:
        result = sc.run(params, duration, progress=not args.no_progress and sys.stderr.isatty(),
                        **({"video": video} if video is not None else {}), **({"view": True} if args.view else {}))
        print(result.table())
        for knob in result.info.get("idle_knobs", ()):
            print(f"osc validate: note: {knob} has no effect in scenario {sc.name!r} (see docs/sweeps.md)")
        if video is not None:
            print(f"video written to {video['path']}")
        info = result.info
        if "tick_median_us" in info:
            print(
                f"controller tick in closed loop: median {info['tick_median_us']:.1f} µs, "
                f"p99 {info['tick_p99_us']:.1f} µs (solve median {info['solve_median_us']:.1f} µs), "
                f"QP {info['qp_size']}"
            )
        if "--json" in outputs:
            with open(outputs["--json"], "w") as f:
                json.dump(result.as_dict(), f, indent=1, default=float)
            print(f"metrics written to {outputs['--json']}")
        if "--plot" in outputs:
            from .validation.plots import plot_log

            plot_log(result, outputs["--plot"])
            print(f"plot written to {outputs['--plot']}")
        if "--log" in outputs:
            result.log.save(outputs["--log"])
            print(f"log written to {outputs['--log']} (numpy.load, or osc.validation.harness.Log.load)")
        passed = result.passed
    except Exception:  # noqa: BLE001 - every input was checked: what is left is ours
        return _internal("osc validate")
    return EXIT_PASSED if passed else EXIT_FAILED


# ----------------------------------------------------------------------------- osc sweep
def _sweep(args) -> int:
    from .validation import distributions, scenarios, sweep

    if not args.name:
        raise BadInput("give a scenario NAME (see osc validate --list)")
    sc = _scenario(scenarios, args.name)
    _at_least("--samples", args.samples, 1)
    if args.scheduler is not None and args.workers is not None:
        raise BadInput("--workers starts a local cluster, --scheduler uses an existing one: give one of them")
    workers = 2 if args.workers is None else args.workers
    _at_least("--workers", workers, 1)
    _at_least("--worst", args.worst, 0)
    try:
        items = scenarios.parse_overrides(args.set or [])
    except ValueError as exc:
        raise BadInput(exc.args[0]) from None
    dists = {}
    for key, text in items.items():
        try:
            dists[key] = distributions.parse(text)
        except ValueError as exc:
            raise BadInput(f"--set {key}: {exc.args[0]}") from None
    try:
        planned = sweep.plan(sc.name, dists, args.samples, args.seed, args.duration)
    except (KeyError, ValueError) as exc:
        raise BadInput(exc.args[0] if exc.args else str(exc)) from None
    outputs = _outputs(args, [("--json", "json", {}), ("--plot", "plot", {"plot": True})])
    where = f"the cluster at {args.scheduler}" if args.scheduler else f"{workers} local worker process(es)"
    print(f"osc sweep {sc.name}: {len(planned)} samples on {where}")
    last = [0.0]

    def write(doc) -> None:
        if "--json" in outputs:
            with open(outputs["--json"], "w") as f:
                json.dump(doc, f, indent=1)

    def checkpoint(_sample) -> None:  # the JSON so far, every 10 s at most
        if time.monotonic() - last[0] > 10.0:
            last[0] = time.monotonic()
            write(sweep.document(sc.name, dists, args.seed, args.duration, len(planned), outcome_so_far()))

    done: list[dict] = []

    def outcome_so_far() -> dict:
        return {"samples": sorted(done, key=lambda s: s["index"]), "interrupted": False, "elapsed_s": None,
                "workers": None, "in_progress": True}

    try:
        outcome = sweep.run(sc.name, planned, args.duration, workers=workers, scheduler=args.scheduler,
                            progress=not args.no_progress, on_sample=lambda s: (done.append(s), checkpoint(s)))
    except ConnectionError as exc:
        raise BadInput(exc.args[0]) from None
    except Exception:  # noqa: BLE001 - every input was checked: what is left is ours
        return _internal("osc sweep")
    try:
        doc = sweep.document(sc.name, dists, args.seed, args.duration, len(planned), outcome)
        write(doc)
        samples = doc["samples"]
        k = sum(s["passed"] for s in samples)
        lo, hi = doc["pass_rate_ci"]
        state = "interrupted: " if outcome["interrupted"] else ""
        rate = f"{100 * k / len(samples):.1f} %" if samples else "-"
        print(f"{state}{len(samples)}/{len(planned)} samples in {outcome['elapsed_s']:.1f} s: passed {k}/"
              f"{len(samples)} = {rate} (Wilson 95 % CI {100 * lo:.1f}–{100 * hi:.1f} %)")
        errors = sum(bool(s.get("error")) for s in samples)
        if errors:
            print(f"{errors} sample(s) raised (their 'error' in the JSON)")
        idle = sorted({knob for s in samples for knob in s.get("idle_knobs", ())})
        if idle:
            print(f"note: {', '.join(idle)} had no effect in scenario {sc.name!r} (see docs/sweeps.md)")
        rows = [r for r in sweep.worst(samples, args.worst) if not r[2]["passed"]] or sweep.worst(samples, args.worst)
        if rows and args.worst:
            print("worst samples (violation: the worst metric's distance from its expected value over what it "
                  "allows; > 1 fails):")
            for v, what, s in rows:
                print(f"  #{s['index']:<4} {v:10.3g}  {what}  {'FAIL' if not s['passed'] else 'pass'}\n"
                      f"        {s['command']}")
        if "--json" in outputs:
            print(f"sweep written to {outputs['--json']}")
        if "--plot" in outputs:
            sweep.plot(doc, outputs["--plot"], {k: sc.params[k].unit for k in sc.params})
            print(f"plot written to {outputs['--plot']}")
    except Exception:  # noqa: BLE001 - every input was checked: what is left is ours
        return _internal("osc sweep")
    return EXIT_INTERRUPTED if outcome["interrupted"] else EXIT_PASSED


# ----------------------------------------------------------------------------- osc bench
def _bench(args) -> int:
    from .validation import scenarios

    _at_least("--ticks", args.ticks, 1)
    _at_least("--warmup", args.warmup, 0)
    _at_least("--repeat", args.repeat, 1)
    if not (math.isfinite(args.eps) and args.eps > 0):
        raise BadInput(f"--eps must be a finite number > 0, got {args.eps!r}")
    if args.core is not None and not args.no_pin and hasattr(os, "sched_getaffinity"):
        allowed = sorted(os.sched_getaffinity(0))
        if args.core not in allowed:
            raise BadInput(f"--core {args.core} is not a core this process may run on; allowed: "
                           + ", ".join(map(str, allowed)))
    if args.scaling:
        given = [opt for opt, on in (("NAME", args.name), ("--set", args.set), ("--compare", args.compare),
                                     ("--solvers", args.solvers)) if on]
        if given:
            raise BadInput(f"--scaling sweeps its own robots and stacks: {', '.join(given)} would be ignored")
    else:
        if not args.name:
            raise BadInput("give a scenario NAME (see osc validate --list), or --scaling")
        sc = _scenario(scenarios, args.name)
        _resolve(scenarios, sc, args.set)
        if args.solvers:
            given = [opt for opt, on in (("--plot", args.plot), ("--compare", args.compare),
                                         ("--repeat", args.repeat != 1)) if on]
            if given:
                raise BadInput(f"--solvers compares solvers on one recording: {', '.join(given)} would be ignored")
    _outputs(args, [("--json", "json", {}), ("--plot", "plot", {"plot": True})])
    if args.compare:
        from .bench.tick import load_results

        try:
            load_results(args.compare)
        except OSError as exc:
            raise BadInput(f"--compare {args.compare!r} cannot be read ({exc.strerror or exc})") from None
        except (ValueError, KeyError, TypeError) as exc:  # json.JSONDecodeError is a ValueError
            raise BadInput(f"--compare {args.compare!r}: {exc}") from None
    from .bench.tick import run_bench

    try:
        return run_bench(args)
    except Exception:  # noqa: BLE001 - every input was checked: what is left is ours
        return _internal("osc bench")


# ----------------------------------------------------------------------------- parser
def _parser() -> argparse.ArgumentParser:
    raw = argparse.RawDescriptionHelpFormatter
    parser = _Parser(prog="osc", description="QP-based operational-space control: validation and benchmarks",
                     epilog=EXIT_CODES, formatter_class=raw)
    parser.add_argument("--version", action="version", version=f"%(prog)s (qposc) {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="{validate,sweep,bench}")
    v = sub.add_parser("validate", help="run a MuJoCo validation scenario and check its metrics",
                       description="Run a MuJoCo validation scenario and check its metrics against their "
                                   "predictions. Parameters, durations and output paths are checked before "
                                   "the run.", epilog=EXIT_CODES, formatter_class=raw)
    v.add_argument("name", nargs="?", help="scenario name (see --list)")
    v.add_argument("--list", action="store_true", help="list the scenarios")
    v.add_argument("--params", action="store_true",
                   help="list the scenario's parameters with defaults, units and accepted ranges")
    v.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a parameter (repeatable; the value must be in its range, see --params)")
    v.add_argument("--duration", type=float, metavar="S",
                   help="simulated time [s] (at least what the scenario's metric windows need, see --params)")
    v.add_argument("--json", metavar="PATH", help="write the metrics as JSON")
    v.add_argument("--plot", metavar="PATH", help="write a plot of the key signals (.png unless another extension)")
    v.add_argument("--log", metavar="PATH", help="write the per-tick log (.npz, appended if missing)")
    v.add_argument("--no-progress", action="store_true", help="no progress bar")
    v.add_argument("--video", metavar="PATH", help="render the run to a video (.mp4, or .gif): MuJoCo's offscreen "
                   "renderer (EGL; MUJOCO_GL=osmesa for OSMesa), the robot's visual meshes, 30 fps")
    v.add_argument("--view", action="store_true", help="show the run in MuJoCo's interactive viewer, paced to real "
                   "time (needs a display)")
    v.add_argument("--video-size", metavar="WxH", default="1280x720", help="video size in pixels (default 1280x720)")
    v.add_argument("--camera", metavar="AZ,EL[,DIST]", help="camera azimuth, elevation [deg] and distance [m] "
                   "(default 135,-20 and a distance from the model's extent)")
    w = sub.add_parser("sweep", help="run a scenario many times with randomised parameters on Dask",
                       description="Run a scenario on samples of its parameters drawn from distributions "
                                   "(uniform(a,b), normal(m,s), choice(a,b,...), grid(a,b,n) or a plain value), "
                                   "on a local Dask cluster or an existing one, and report its pass rate. Every "
                                   "sample is checked before the sweep starts, and records the osc validate "
                                   "command that reproduces it.", epilog=EXIT_CODES, formatter_class=raw)
    w.add_argument("name", nargs="?", help="scenario name (osc validate --list)")
    w.add_argument("--set", action="append", metavar="KEY=DIST",
                   help="a parameter's distribution: uniform(a,b), normal(m,s), choice(a,b,...), grid(a,b,n) or a "
                        "plain value (repeatable; see osc validate NAME --params)")
    w.add_argument("--samples", type=int, default=20, help="samples (at each grid point), >= 1 (default 20)")
    w.add_argument("--seed", type=int, default=0, help="seed of the draws (default 0)")
    w.add_argument("--workers", type=int, default=None, help="local worker processes, one thread each (default 2)")
    w.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    w.add_argument("--duration", type=float, metavar="S", help="simulated time of each run [s]")
    w.add_argument("--json", metavar="PATH", help="write the samples and the pass rate as JSON (qposc-sweep/1)")
    w.add_argument("--plot", metavar="PATH", help="plot the pass rate against each swept parameter")
    w.add_argument("--worst", type=int, default=5, help="list this many worst samples (default 5)")
    w.add_argument("--no-progress", action="store_true", help="no progress bar")
    b = sub.add_parser("bench", help="time the controller tick of a scenario (see benchmarks/)",
                       description="Time a scenario's controller tick by tick on states recorded from its own "
                                   "MuJoCo closed loop (pinned to one core); or compare QP solvers on its "
                                   "recorded QPs (--solvers); or sweep robots/tasks/contacts (--scaling).",
                       epilog=EXIT_CODES.replace("  1  a metric failed (osc validate)\n", ""), formatter_class=raw)
    b.add_argument("name", nargs="?", help="scenario name (osc validate --list), e.g. s1, s2, panda-reach")
    b.add_argument("--ticks", type=int, default=2000, help="timed ticks, >= 1 (default 2000)")
    b.add_argument("--warmup", type=int, default=100, help="untimed ticks first, >= 0 (default 100)")
    b.add_argument("--repeat", type=int, default=1, help="replay N >= 1 times, report the lowest-median run")
    b.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scenario parameter (in its range, see osc validate NAME --params)")
    b.add_argument("--json", metavar="PATH", help="write the result as JSON")
    b.add_argument("--plot", metavar="PATH", help="histogram PNG of the tick times (scaling plot with --scaling)")
    b.add_argument("--compare", metavar="BASELINE.json", help="print the ratios to a stored --json result")
    b.add_argument("--solvers", action="store_true", help="compare QP solvers on the scenario's recorded QPs")
    b.add_argument("--eps", type=float, default=1e-7, help="--solvers: common absolute tolerance, > 0 (default 1e-7)")
    b.add_argument("--scaling", action="store_true", help="per-tick time against DoF and number of tasks/contacts")
    b.add_argument("--core", type=int, default=None, help="CPU core to pin to (default: the last allowed)")
    b.add_argument("--no-pin", action="store_true", help="do not pin the process to one core")
    return parser


def main(argv: list[str] | None = None) -> int:
    """``osc``: the exit code (see :data:`EXIT_CODES`); ``--help`` and ``--version`` return 0."""
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:  # usage errors (2), --help / --version (0)
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    command = {"validate": _validate, "sweep": _sweep, "bench": _bench}[args.command]
    try:
        return command(args)
    except BadInput as exc:
        print(f"osc {args.command}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
