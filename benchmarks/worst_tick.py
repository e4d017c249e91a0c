"""The longest ``Controller.step`` over failing and absurd inputs: infeasible QPs, absurd velocities, a
user task with NaN rows, the fault scenarios' closed loops. What the bounded tick (``time_budget``)
promises, measured.

    python benchmarks/worst_tick.py                 # pinned to the last allowed core
    python benchmarks/worst_tick.py --budget 1e-3   # a 1 ms budget (a 1 kHz loop)

Each case builds a fresh controller and runs ``--ticks`` ticks; the table lists its first tick (which
pays ProxSuite's ``init`` and, with no iteration timed yet, caps the solve from a prior: an absurd QP's
iterations can cost several times it) and its worst later tick, with its status and why it fell back.
Timings only: nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import osc
import robots
import tasks
from osc.validation.scenarios.whole_body import foot_contacts


def _talos_stack(talos, hard: bool = False):
    feet = foot_contacts(talos, mu=0.3, f_min=5.0, f_max=1000.0, kp=10.0)
    return [*feet, tasks.CoMTask(kp=10.0), tasks.PostureTask(kp=10.0, hard=hard)]


class _NaNRows(tasks.Constraint):
    def __init__(self):
        super().__init__("nan_rows")
        self.dim = 1

    def bind(self, robot, dt):
        self.A_qdd = np.zeros((1, robot.nv))
        self.lower, self.upper = np.full(1, -1.0), np.full(1, 1.0)

    def compute(self, rd):
        self.lower[0] = np.nan


def cases(budget: float):
    panda, talos = robots.load("panda"), robots.load("talos")
    kw = {"time_budget": budget}
    zt, zp = np.zeros(talos.nv), np.zeros(7)

    def reach(*extra):
        return osc.Controller(panda, [tasks.FrameTask(panda.tool_frame), tasks.PostureTask(), tasks.TorqueLimit(),
                                      tasks.TorqueRateLimit(), *extra], **kw)

    v8 = zt.copy()
    v8[8] = 1e10
    yield "talos: hard posture, TorqueLimit(scale=0.2)", \
        osc.Controller(talos, [*_talos_stack(talos, hard=True), tasks.TorqueLimit(scale=0.2)], **kw), talos.q_home, zt
    yield "talos: v[8] = 1e10", osc.Controller(talos, [*_talos_stack(talos), tasks.TorqueLimit()], **kw), \
        talos.q_home, v8
    yield "talos: nominal stand (reference)", osc.Controller(talos, [*_talos_stack(talos), tasks.TorqueLimit()], **kw), \
        talos.q_home, zt
    yield "panda: v = 1e6", reach(), panda.q_home, np.full(7, 1e6)
    yield "panda: v = -1e12", reach(), panda.q_home, np.full(7, -1e12)
    yield "panda: a user constraint with NaN rows", reach(_NaNRows()), panda.q_home, zp
    yield "panda: hard pose + hard posture (conflict)", \
        osc.Controller(panda, [tasks.FrameTask(panda.tool_frame, hard=True),
                               tasks.PostureTask(hard=True, reference=panda.q_home + 0.3), tasks.TorqueLimit()], **kw), \
        panda.q_home, zp
    yield "panda: nominal reach (reference)", reach(), panda.q_home, zp


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--budget", type=float, default=5e-3, help="Controller(time_budget=…) [s] (default 5 ms)")
    ap.add_argument("--ticks", type=int, default=20, help="ticks per case (default 20)")
    ap.add_argument("--core", type=int, default=None, help="CPU core to pin to (default: the last allowed)")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        core = args.core if args.core is not None else max(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {core})
    print(f"time_budget {args.budget * 1e3:.3g} ms, {args.ticks} ticks a case (the first includes ProxSuite's init)")
    print(f"{'case':<46} {'first ms':>9} {'worst later':>12} {'median':>8}  status of the worst later tick")
    worst_first = worst_later = 0.0
    for name, ctrl, q, v in cases(args.budget):
        times, worst = [], (0.0, None)
        for k in range(args.ticks):
            t0 = time.perf_counter()
            _, res = ctrl.step(q, v, t=1e-3 * k)
            dt = time.perf_counter() - t0
            times.append(dt)
            if k and dt >= worst[0]:
                worst = (dt, res)
        res = worst[1]
        why = f"{res.status.name} {res.fallback or ''}"
        print(f"{name:<46} {times[0] * 1e3:9.3f} {worst[0] * 1e3:12.3f} {np.median(times) * 1e3:8.3f}  {why[:100]}")
        worst_first, worst_later = max(worst_first, times[0]), max(worst_later, worst[0])
    print(f"worst tick: {worst_later * 1e3:.3f} ms after the first; {worst_first * 1e3:.3f} ms at a controller's "
          f"first tick (budget {args.budget * 1e3:.3g} ms)")


if __name__ == "__main__":
    main()
