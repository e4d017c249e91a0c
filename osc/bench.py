"""Per-tick timing of a scenario's controller on states recorded from its own closed loop.

1. The scenario runs in MuJoCo for ``warmup + ticks`` control ticks; ``(t, q, v)`` of every
   tick is recorded.
2. A *fresh* controller of the same scenario replays these states (and the recorded sensor
   readings, if its tasks use them): each timed tick is ``hook(t)`` (push the tick's
   references) + ``controller.step(q, v, sensors, t)``, timed
   with ``perf_counter_ns``; the first ``warmup`` ticks are not counted.
3. Reported: median, p90, p99, max [µs] of the full tick and of its phases — model update
   (pinocchio pass and input checks), task assembly, QP solve, and the rest (extraction,
   result, reference push) — the QP size, solver iterations and the machine.

The process is pinned to one core when possible (as the peers' scripts do). Timings are
machine-dependent: they are printed, never asserted in a test.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time

import numpy as np

__all__ = ["bench_scenario", "run_bench", "machine_info", "stats_us"]


def stats_us(seconds) -> dict:
    a = np.asarray(seconds, dtype=float) * 1e6
    return {
        "median": float(np.median(a)),
        "p90": float(np.percentile(a, 90)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
        "mean": float(a.mean()),
    }


def machine_info() -> dict:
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
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "affinity": sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "pinocchio": pinocchio.__version__,
        "proxsuite": proxsuite.__version__,
        "mujoco": mujoco.__version__,
        "platform": platform.platform(),
    }


def _pin_one_core() -> int | None:
    if not hasattr(os, "sched_setaffinity"):
        return None
    cores = sorted(os.sched_getaffinity(0))
    core = cores[-1]
    try:
        os.sched_setaffinity(0, {core})
    except OSError:  # pragma: no cover
        return None
    return core


def bench_scenario(name: str, ticks: int = 2000, warmup: int = 100, overrides: dict | None = None,
                   pin_core: bool = True) -> dict:
    """Time ``ticks`` controller ticks of scenario ``name``; see the module docstring."""
    from .harness import run_closed_loop
    from .scenarios import get

    sc = get(name)
    params = sc.resolve(overrides)
    dt = params.get("dt", 1e-3)
    n = warmup + ticks
    duration = n * dt
    st = sc.setup(params, duration)
    readings = []
    read = st.sensors
    if read is None and st.controller.needs_wrench:
        read = type(st.sim).read_sensors

    def sensors(sim):
        r = read(sim)
        readings.append(r)
        return r

    log = run_closed_loop(st.sim, st.controller, duration, hook=st.hook,
                          sensors=sensors if read is not None else None)
    # fresh controller, same scenario, replayed on the recorded states
    st2 = sc.setup(params, duration)
    ctrl, hook = st2.controller, st2.hook
    core = _pin_one_core() if pin_core else None
    perf = time.perf_counter_ns
    total = np.zeros(n)
    model = np.zeros(n)
    assembly = np.zeros(n)
    solve = np.zeros(n)
    iters = np.zeros(n, dtype=int)
    step = ctrl.step
    for k in range(n):
        q, v, t = log.q[k], log.v[k], log.t[k]
        reading = readings[k] if readings else None
        t0 = perf()
        if hook is not None:
            hook(t, ctrl)
        _, res = step(q, v, reading, t)
        t1 = perf()
        total[k] = (t1 - t0) * 1e-9
        model[k] = res.t_model
        assembly[k] = res.t_assembly
        solve[k] = res.t_solve
        iters[k] = res.iterations
    sl = slice(warmup, n)
    other = total - model - assembly - solve
    return {
        "scenario": name,
        "params": params,
        "ticks": ticks,
        "warmup": warmup,
        "pinned_core": core,
        "tick_us": stats_us(total[sl]),
        "model_us": stats_us(model[sl]),
        "assembly_us": stats_us(assembly[sl]),
        "solve_us": stats_us(solve[sl]),
        "other_us": stats_us(other[sl]),
        "iterations": {"mean": float(iters[sl].mean()), "max": int(iters[sl].max())},
        "qp_size": ctrl.qp_size,
        "solver": getattr(ctrl.solver, "name", type(ctrl.solver).__name__),
        "formulation": ctrl.formulation.mode,
        "machine": machine_info(),
    }


def format_report(r: dict) -> str:
    lines = [
        f"scenario {r['scenario']}: {r['ticks']} timed ticks after {r['warmup']} warm-up "
        f"(states from its own MuJoCo closed loop; pinned core {r['pinned_core']})",
        f"QP: {r['qp_size']}  solver {r['solver']}  formulation {r['formulation']}  "
        f"iterations mean {r['iterations']['mean']:.2f} max {r['iterations']['max']}",
        f"{'µs per tick':<22} {'median':>8} {'p90':>8} {'p99':>8} {'max':>8}",
    ]
    for key, label in (("tick_us", "full tick"), ("model_us", "  model update"), ("assembly_us", "  task assembly"),
                       ("solve_us", "  QP solve"), ("other_us", "  extraction+refs")):
        s = r[key]
        lines.append(f"{label:<22} {s['median']:8.1f} {s['p90']:8.1f} {s['p99']:8.1f} {s['max']:8.1f}")
    m = r["machine"]
    lines.append(f"machine: {m['cpu']}, {m['cores']} cores; python {m['python']}, numpy {m['numpy']}, "
                 f"pinocchio {m['pinocchio']}, proxsuite {m['proxsuite']}, mujoco {m['mujoco']}")
    return "\n".join(lines)


def run_bench(args) -> int:
    from .scenarios import parse_overrides

    overrides = parse_overrides(getattr(args, "set", None) or [])
    r = bench_scenario(args.name, ticks=args.ticks, overrides=overrides)
    print(format_report(r))
    if getattr(args, "json", None):
        with open(args.json, "w") as f:
            json.dump(r, f, indent=1, default=float)
        print(f"written to {args.json}")
    return 0
