"""Per-tick timing of a scenario's controller on states recorded from its own closed loop.

1. The scenario runs in MuJoCo for ``warmup + ticks`` control ticks; ``(t, q, v)`` of every
   tick (and the sensor readings, if its tasks use them) is recorded, and the scenario's
   metrics are computed on that run when it is long enough.
2. A *fresh* controller of the same scenario replays these states back to back: each timed
   tick is ``hook(t)`` (push the tick's references, as the peers do) +
   ``controller.step(q, v, sensors, t)``, timed with ``perf_counter_ns``; the first
   ``warmup`` ticks are not counted. With ``repeat > 1`` the replay is done ``repeat`` times
   (a fresh controller each time) and the repetition with the lowest median is reported
   (best of N, as ``timeit`` does: the noise of a shared machine only ever adds time); every
   repetition's median is kept in ``repeat_medians_us``.
3. Reported [µs]: median, p90, p99, max, mean, min of the full tick and of its phases —
   ``refs`` (the reference push), ``model`` (input checks + pinocchio pass), ``assembly``
   (task rows and QP matrices), ``solve`` (the QP solver), ``extraction`` (τ from the
   solution, task errors, the result) — plus the QP size, the solver iterations and the
   machine (CPU, cores, affinity, load average, versions).

The process is pinned to one core when possible (as the peers' scripts do). Timings are
machine-dependent: they are printed, never asserted in a test. ``compare`` gives the ratios
of a result to a stored one (``osc bench NAME --compare baseline.json``).
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time

import numpy as np

__all__ = [
    "PHASES",
    "SCHEMA",
    "bench_scenario",
    "compare",
    "dump_json",
    "format_compare",
    "format_report",
    "load_results",
    "machine_info",
    "pin_one_core",
    "plot_histogram",
    "run_bench",
    "stats_us",
]

SCHEMA = "qposc-bench/1"
#: (key in the result, label) of the timed phases; ``tick_us`` is their sum (one perf_counter pair)
PHASES = (
    ("tick_us", "full tick"),
    ("refs_us", "  reference push"),
    ("model_us", "  model update"),
    ("assembly_us", "  task assembly"),
    ("solve_us", "  QP solve"),
    ("extraction_us", "  extraction"),
)
STAT_KEYS = ("median", "p90", "p99", "max", "mean", "min")


def stats_us(seconds) -> dict:
    """Statistics [µs] of times given in seconds: median, p90, p99, max, mean, min, n."""
    a = np.asarray(seconds, dtype=float).ravel() * 1e6
    if a.size == 0:
        raise ValueError("no samples")
    return {
        "median": float(np.median(a)),
        "p90": float(np.percentile(a, 90)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
        "mean": float(a.mean()),
        "min": float(a.min()),
        "n": int(a.size),
    }


def _version(dist: str) -> str | None:
    try:
        from importlib.metadata import version

        return version(dist)
    except Exception:  # noqa: BLE001 - not installed
        return None


def machine_info() -> dict:
    """CPU, cores, affinity, load average and the versions that matter for the timings."""
    import mujoco
    import pinocchio
    import proxsuite

    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:  # pragma: no cover
        pass
    info = {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "affinity": sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "loadavg": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "pinocchio": pinocchio.__version__,
        "proxsuite": proxsuite.__version__,
        "mujoco": mujoco.__version__,
        "platform": platform.platform(),
        "time": time.strftime("%Y-%m-%d %H:%M:%S"),
    }
    for dist in ("qpsolvers", "osqp", "daqp", "quadprog", "piqp", "clarabel", "scipy"):
        v = _version(dist)
        if v is not None:
            info[dist] = v
    return info


def pin_one_core(core: int | None = None) -> int | None:
    """Pin this process (and the processes it starts) to one core: ``core``, or the last allowed."""
    if not hasattr(os, "sched_setaffinity"):
        return None
    allowed = sorted(os.sched_getaffinity(0))
    if core is None:
        core = allowed[-1]
    try:
        os.sched_setaffinity(0, {int(core)})
    except OSError:
        return None
    return int(core)


def cpu_steal(core: int | None) -> tuple[float, float] | None:
    """(steal, total) jiffies of ``core`` (or of all cores) from ``/proc/stat``; ``None`` if unknown.

    Steal time is what the hypervisor gave to other virtual machines while this one wanted to run:
    on a shared VM it is the main source of timing outliers, so every result reports it.
    """
    key = "cpu" if core is None else f"cpu{core}"
    try:
        with open("/proc/stat") as f:
            for line in f:
                parts = line.split()
                if parts and parts[0] == key:
                    vals = [float(x) for x in parts[1:]]
                    return (vals[7] if len(vals) > 7 else 0.0), sum(vals[:8])
    except OSError:
        return None
    return None


def _steal_fraction(before, after) -> float | None:
    if before is None or after is None or after[1] <= before[1]:
        return None
    return (after[0] - before[0]) / (after[1] - before[1])


# ----------------------------------------------------------------------------- recording
def record_closed_loop(sc, params: dict, duration: float):
    """Run scenario ``sc`` in MuJoCo; return ``(setup, log, readings)`` (readings: the sensor
    values handed to every tick, or ``[]`` if the controller reads none)."""
    st = sc.setup(params, duration)
    readings: list = []
    read = st.sensors
    if read is None and st.controller.needs_wrench:
        read = type(st.sim).read_sensors

    def sensors(sim):
        r = read(sim)
        readings.append(r)
        return r

    log = st.run(duration, sensors=sensors if read is not None else None)
    return st, log, readings


def replay(ctrl, hook, log, readings, n: int) -> dict:
    """Time ``n`` ticks of ``ctrl`` on the logged states; per-phase arrays in seconds."""
    perf = time.perf_counter_ns
    out = {k: np.zeros(n) for k in ("tick", "refs", "model", "assembly", "solve", "step")}
    iters = np.zeros(n, dtype=int)
    solved = np.zeros(n, dtype=bool)
    step = ctrl.step
    tick, refs, model, assembly, solve, stp = (out[k] for k in ("tick", "refs", "model", "assembly", "solve", "step"))
    Q, V, T = log.q, log.v, log.t
    for k in range(n):
        q, v, t = Q[k], V[k], float(T[k])
        reading = readings[k] if readings else None
        t0 = perf()
        if hook is not None:
            hook(t, ctrl)
        t1 = perf()
        _, res = step(q, v, reading, t)
        t2 = perf()
        tick[k] = (t2 - t0) * 1e-9
        refs[k] = (t1 - t0) * 1e-9
        model[k] = res.t_model
        assembly[k] = res.t_assembly
        solve[k] = res.t_solve
        stp[k] = res.t_total
        iters[k] = res.iterations
        solved[k] = res.solved
    out["extraction"] = np.maximum(stp - model - assembly - solve, 0.0)
    out["iterations"] = iters
    out["solved"] = solved
    return out


def bench_scenario(name: str, ticks: int = 2000, warmup: int = 100, overrides: dict | None = None,
                   pin_core: bool | int = True, repeat: int = 1, keep_samples: bool = False,
                   metrics: bool = True) -> dict:
    """Time ``ticks`` controller ticks of scenario ``name``; see the module docstring.

    ``pin_core``: ``True`` (last allowed core), a core number, or ``False``.
    ``keep_samples``: also return the per-tick times [µs] under ``"samples_us"`` (for plots).
    """
    from ..validation.scenarios import get

    if ticks < 1 or warmup < 0 or repeat < 1:
        raise ValueError(f"need ticks >= 1, warmup >= 0, repeat >= 1; got {ticks}, {warmup}, {repeat}")
    sc = get(name)
    params = sc.resolve(overrides)
    dt = params.get("dt", 1e-3)
    n = warmup + ticks
    duration = n * dt
    core = None
    if pin_core is not False:
        core = pin_one_core(None if pin_core is True else int(pin_core))
    st, log, readings = record_closed_loop(sc, params, duration)
    scenario_metrics = None
    if metrics:
        try:
            scenario_metrics = {k: m.as_dict() for k, m in sc.evaluate(st, log, params).items()}
        except (ValueError, IndexError, KeyError) as exc:  # run too short for a metric
            scenario_metrics = {"error": str(exc)}
    best = None
    medians, steals = [], []
    for _ in range(repeat):
        st2 = sc.setup(params, duration)  # fresh controller, same scenario
        s0 = cpu_steal(core)
        r = replay(st2.controller, st2.hook, log, readings, n)
        steal = _steal_fraction(s0, cpu_steal(core))
        med = float(np.median(r["tick"][warmup:]))
        medians.append(med * 1e6)
        steals.append(steal)
        if best is None or med < best[0]:
            best = (med, r, st2.controller, steal)
    _, r, ctrl, steal = best
    sl = slice(warmup, n)
    out = {
        "schema": SCHEMA,
        "scenario": name,
        "params": params,
        "ticks": ticks,
        "warmup": warmup,
        "repeat": repeat,
        "repeat_medians_us": medians,
        "pinned_core": core,
        "cpu_steal": steal,
        "repeat_cpu_steal": steals,
    }
    for key, _label in PHASES:
        out[key] = stats_us(r[key[:-3]][sl])
    it = r["iterations"][sl]
    out["iterations"] = {"mean": float(it.mean()), "median": float(np.median(it)), "max": int(it.max())}
    out["all_solved"] = bool(np.all(r["solved"][sl]))
    out["qp_size"] = ctrl.qp_size
    out["robot"] = {"name": ctrl.robot.name, "nq": int(ctrl.robot.nq), "nv": int(ctrl.robot.nv),
                    "na": int(ctrl.robot.na)}
    out["stack"] = {"tasks": len(ctrl.tasks), "constraints": len(ctrl.constraints),
                    "contacts": len(ctrl.contacts)}
    out["solver"] = getattr(ctrl.solver, "name", type(ctrl.solver).__name__)
    out["formulation"] = ctrl.formulation
    out["metrics"] = scenario_metrics
    out["machine"] = machine_info()
    if keep_samples:
        out["samples_us"] = {key: (r[key[:-3]][sl] * 1e6).tolist() for key, _ in PHASES}
    return out


# ----------------------------------------------------------------------------- output
def format_report(r: dict) -> str:
    reps = ""
    if r.get("repeat", 1) > 1:
        reps = f"; best of {r['repeat']} replays (medians {', '.join(f'{m:.1f}' for m in r['repeat_medians_us'])} µs)"
    lines = [
        (f"scenario {r['scenario']}: {r['ticks']} timed ticks after {r['warmup']} warm-up "
         f"(states from its own MuJoCo closed loop; pinned core {r['pinned_core']}{reps})"),
        (f"QP: {r['qp_size']['variables']} variables, {r['qp_size']['equalities']} equalities, "
         f"{r['qp_size']['inequalities']} inequalities ({r['qp_size'].get('cost_rows', '?')} cost rows); "
         f"solver {r['solver']}, formulation {r['formulation']}; iterations mean {r['iterations']['mean']:.2f} "
         f"max {r['iterations']['max']}{'' if r.get('all_solved', True) else '  (SOME TICKS NOT SOLVED)'}"),
        f"{'µs per tick':<22} {'median':>8} {'p90':>8} {'p99':>8} {'max':>8}",
    ]
    for key, label in PHASES:
        s = r[key]
        lines.append(f"{label:<22} {s['median']:8.1f} {s['p90']:8.1f} {s['p99']:8.1f} {s['max']:8.1f}")
    t = r["tick_us"]
    steal = r.get("cpu_steal")
    lines.append(f"p99 / median = {t['p99'] / t['median']:.2f}"
                 + ("" if steal is None else f"; CPU steal time during the replay {100 * steal:.1f} % "
                    "(time the hypervisor gave to other machines)"))
    mets = r.get("metrics")
    if mets and "error" not in mets:
        lines.append("closed-loop metrics: " + ", ".join(
            f"{k} {m['measured']:.3g}{(' ' + m['unit']) if m['unit'] else ''} {'PASS' if m['pass'] else 'FAIL'}"
            for k, m in mets.items()))
    m = r["machine"]
    load = m.get("loadavg")
    lines.append(f"machine: {m['cpu']}, {m['cores']} cores"
                 + (f", load average {load[0]:.2f}" if load else "")
                 + f"; python {m['python']}, numpy {m['numpy']}, pinocchio {m['pinocchio']}, "
                 f"proxsuite {m['proxsuite']}, mujoco {m['mujoco']}")
    return "\n".join(lines)


def dump_json(obj, path: str) -> None:
    with open(path, "w") as f:
        json.dump(obj, f, indent=1, default=float)


def load_results(path: str) -> list[dict]:
    """Bench results from a JSON file: one result, a list of them, or ``{"results": [...]}``."""
    with open(path) as f:
        data = json.load(f)
    if isinstance(data, dict) and "results" in data:
        data = data["results"]
    if isinstance(data, dict):
        data = [data]
    if not isinstance(data, list) or not all(isinstance(d, dict) and "tick_us" in d for d in data):
        raise ValueError(f"{path}: not an `osc bench --json` result (expected 'tick_us' in every entry)")
    return data


def compare(current: dict, baseline: dict) -> dict:
    """Ratios current / baseline of every phase's median, p90, p99 (> 1: slower than the baseline)."""
    ratios = {}
    for key, _label in PHASES:
        if key not in current or key not in baseline:
            continue
        ratios[key] = {s: (current[key][s] / baseline[key][s] if baseline[key][s] > 0 else float("nan"))
                       for s in ("median", "p90", "p99")}
    return {
        "scenario": current.get("scenario"),
        "baseline_scenario": baseline.get("scenario"),
        "same_qp_size": current.get("qp_size") == baseline.get("qp_size"),
        "same_cpu": current.get("machine", {}).get("cpu") == baseline.get("machine", {}).get("cpu"),
        "ratios": ratios,
    }


def format_compare(c: dict, baseline_path: str = "baseline") -> str:
    lines = [f"compared with {baseline_path} (scenario {c['baseline_scenario']}): ratio current / baseline"
             + ("" if c["same_qp_size"] else "  [QP size differs]")
             + ("" if c["same_cpu"] else "  [different CPU]"),
             f"{'':<22} {'median':>8} {'p90':>8} {'p99':>8}"]
    for key, label in PHASES:
        if key in c["ratios"]:
            x = c["ratios"][key]
            lines.append(f"{label:<22} {x['median']:8.2f} {x['p90']:8.2f} {x['p99']:8.2f}")
    med = c["ratios"]["tick_us"]["median"]
    verdict = "slower" if med > 1.1 else "faster" if med < 0.9 else "within ±10 %"
    lines.append(f"full tick median: {med:.2f}x ({verdict}; machines are noisy, this is not a test)")
    return "\n".join(lines)


def plot_histogram(results: list[dict], path: str) -> str:
    """Histogram PNG of the per-tick times (needs results made with ``keep_samples=True``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(results), 1, figsize=(9, 3.2 * len(results)), squeeze=False)
    for ax, r in zip(axes[:, 0], results):
        samples = r.get("samples_us")
        if not samples:
            raise ValueError("plot_histogram needs results made with keep_samples=True")
        hi = float(np.percentile(samples["tick_us"], 99.5)) * 1.1
        bins = np.linspace(0.0, hi, 120)
        for key, label in PHASES:
            ax.hist(np.clip(samples[key], 0, hi), bins=bins, histtype="step", label=label.strip(),
                    linewidth=2.0 if key == "tick_us" else 1.0)
        t = r["tick_us"]
        for stat, style in (("median", "-"), ("p99", "--")):
            ax.axvline(t[stat], color="k", linestyle=style, linewidth=0.8)
        ax.set_title(f"{r['scenario']}: full tick median {t['median']:.1f} µs, p99 {t['p99']:.1f} µs "
                     f"(QP {r['qp_size']['variables']} var, {r['qp_size']['equalities']} eq, "
                     f"{r['qp_size']['inequalities']} in)", fontsize=9)
        ax.set_xlabel("µs per tick")
        ax.set_ylabel("ticks")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------- command
def run_bench(args) -> int:
    """``osc bench``: see ``osc bench --help``."""
    from ..validation.scenarios import parse_overrides

    overrides = parse_overrides(getattr(args, "set", None) or [])
    pin = False if getattr(args, "no_pin", False) else (True if args.core is None else args.core)
    if getattr(args, "scaling", False):
        from .scaling import format_scaling, plot_scaling, run_scaling

        res = run_scaling(ticks=args.ticks, warmup=args.warmup, pin_core=pin, repeat=args.repeat)
        print(format_scaling(res))
        if args.json:
            dump_json(res, args.json)
            print(f"written to {args.json}")
        if args.plot:
            plot_scaling(res, args.plot)
            print(f"plot written to {args.plot}")
        return 0
    if not args.name:
        print("osc bench: give a scenario NAME (see osc validate --list), or --scaling", file=sys.stderr)
        return 2
    if getattr(args, "solvers", False):
        from .solvers import compare_solvers, format_solvers

        res = compare_solvers(args.name, ticks=args.ticks, warmup=args.warmup, overrides=overrides,
                              eps=args.eps, pin_core=pin)
        print(format_solvers(res))
        if args.json:
            dump_json(res, args.json)
            print(f"written to {args.json}")
        return 0
    r = bench_scenario(args.name, ticks=args.ticks, warmup=args.warmup, overrides=overrides, pin_core=pin,
                       repeat=args.repeat, keep_samples=bool(args.plot))
    print(format_report(r))
    if args.compare:
        base = load_results(args.compare)
        match = [b for b in base if b.get("scenario") == args.name] or base[:1]
        print()
        print(format_compare(compare(r, match[0]), args.compare))
    if args.plot:
        plot_histogram([r], args.plot)
        print(f"histogram written to {args.plot}")
    if args.json:
        dump_json({k: v for k, v in r.items() if k != "samples_us"}, args.json)
        print(f"written to {args.json}")
    return 0
