#!/usr/bin/env python
"""The cost of collision rows: the median tick of the README's reach stack (Panda) with 0, 10 and 50 candidate
pairs (the arm's 4 capsules against spheres: all far, or one pair within the activation band).

    python benchmarks/collision.py [--ticks 2000]

The rows and coal's distance queries run in the compiled core (src/qposc_core/tasks/collision.cpp): a far pair
costs its bounding-sphere test, a pair in the band one GJK distance and its row.
"""
import argparse
import os
import time

import numpy as np

import osc
import robots
import tasks


def stack(panda, n_pairs: int, near: bool):
    caps = tasks.link_capsules(panda, ["panda_link4", "panda_link5", "panda_link7", "panda_hand_tcp"], 0.04)
    pairs = []
    k = 0
    while len(pairs) < n_pairs:
        ob = tasks.Sphere(0.04, name=f"ob{k}")
        ob.set_pose([0.45 + 0.1 * k, 2.0, 0.4])  # far away
        for c in caps:
            if len(pairs) < n_pairs:
                pairs.append((c, ob))
        k += 1
    if near and pairs:  # one obstacle 6 cm from the tool: its pairs in the band
        pairs[0][1].set_pose(np.array([0.307, 0.0, 0.59]) + np.array([0.0, 0.1, 0.0]))
    items = [tasks.FrameTask("panda_hand_tcp", kp=100.0), tasks.PostureTask(), tasks.TorqueLimit()]
    if pairs:
        items.append(tasks.CollisionAvoidance(pairs, margin=0.02, activation=0.1))
    return osc.Controller(panda, items), (items[-1] if pairs else None)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ticks", type=int, default=2000)
    args = ap.parse_args()
    try:
        os.sched_setaffinity(0, {max(os.sched_getaffinity(0))})
    except (AttributeError, OSError):
        pass
    panda = robots.load("panda")
    q, v = panda.q_home, np.zeros(panda.nv)
    print(f"{'pairs':>6} {'in band':>8} {'median tick [µs]':>17}")
    for n in (0, 10, 50):
        for near in ((False, True) if n else (False,)):
            ctrl, col = stack(panda, n, near)
            ctrl.step(q, v)
            t = []
            for _ in range(args.ticks):
                t0 = time.perf_counter()
                ctrl.step(q, v)
                t.append(time.perf_counter() - t0)
            active = 0 if col is None else int(np.sum(np.isfinite(col.error) & (col.error < col.activation)))
            print(f"{n:>6} {active:>8} {np.median(t) * 1e6:>17.1f}")


if __name__ == "__main__":
    main()
