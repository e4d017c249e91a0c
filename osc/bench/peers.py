"""Ours beside the peers (TSID, PlaCo) on the shared scenarios S1–S3, in one run on one pinned core.

The peers' benchmark scripts and scenario definitions live in ``../shared/peers``
(``bench_tsid.py``, ``bench_placo.py``, ``common.py``); their Python environments are made by
``bash ../shared/peers/setup_envs.sh`` in ``/tmp/peers`` (``venv-tsid``, optionally
``venv-tsid110``, ``venv-placo``). :func:`run_peers`:

1. pins this process to one core (the peers' scripts started from here inherit it);
2. for each round: times our ``s1``, ``s2``, ``s3`` (those registered; :func:`osc.bench.tick.bench_scenario`),
   then runs each peer script found with ``--only`` the same scenarios, writing its JSON into a
   private results folder (``PEERS_WORK`` pointed at a temporary directory; the shared
   ``/tmp/peers/results`` is left alone);
3. keeps, per library and scenario, the round with the lowest median, and prints the table with
   the ratios ours / peer (< 1: ours faster) of the median and the p99.

The peers' numbers used for the ratios are their ``replay_timing`` (back-to-back ticks on the
states logged from their closed loop: the same method as ours); their closed-loop
``timing`` is shown beside it. Without the peers' environments it says how to make them and
prints ours alone.
"""

from __future__ import annotations

import glob
import json
import os
import subprocess
import sys
import tempfile

__all__ = ["PEER_SCENARIOS", "TARGETS", "find_peers", "format_peers", "peer_ratios", "run_peers"]

#: peers' scenario name → ours
PEER_SCENARIOS = {"S1": "s1", "S2": "s2", "S3": "s3"}
#: the targets: our median ≤ factor × TSID's median
TARGETS = {"S1": 0.8, "S2": 0.8, "S3": 0.45}
P99_OVER_MEDIAN = 2.0


def default_peers_dir() -> str | None:
    here = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # the repository
    for cand in (os.environ.get("QPOSC_PEERS_DIR"), os.path.join(here, "..", "shared", "peers"),
                 os.path.join(os.getcwd(), "..", "shared", "peers")):
        if cand and os.path.isfile(os.path.join(cand, "bench_tsid.py")):
            return os.path.abspath(cand)
    return None


def find_peers(peers_dir: str | None = None, work: str | None = None) -> tuple[list[dict], list[str]]:
    """The peer benchmarks that can run here: ``[{"name", "python", "script"}]`` and what is missing."""
    peers_dir = peers_dir or default_peers_dir()
    work = work or os.environ.get("PEERS_WORK", "/tmp/peers")
    missing = []
    if peers_dir is None:
        return [], [("the peers' scripts (../shared/peers/bench_tsid.py, bench_placo.py) were not found; "
                     "give --peers-dir")]
    found = []
    for name, venv, script in (("tsid", "venv-tsid", "bench_tsid.py"), ("tsid110", "venv-tsid110", "bench_tsid.py"),
                               ("placo", "venv-placo", "bench_placo.py")):
        py = os.path.join(work, venv, "bin", "python")
        sc = os.path.join(peers_dir, script)
        if os.access(py, os.X_OK) and os.path.isfile(sc):
            found.append({"name": name, "python": py, "script": sc})
        elif name != "tsid110":  # optional (compiled, ~10 min)
            missing.append(f"{name}: no environment {os.path.join(work, venv)} — make it with "
                           f"`bash {os.path.join(peers_dir, 'setup_envs.sh')}`")
    return found, missing


def _run_peer(peer: dict, only: list[str], tag: str, timeout: float) -> tuple[dict | None, str]:
    with tempfile.TemporaryDirectory(prefix="qposc-peers-") as tmp:
        env = dict(os.environ, PEERS_WORK=tmp, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
        env.pop("PYTHONPATH", None)  # the peer venvs must not see our packages
        cmd = [peer["python"], peer["script"], "--only", ",".join(only), "--tag", tag]
        try:
            proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            return None, f"{peer['name']}: timed out after {timeout:.0f} s"
        files = glob.glob(os.path.join(tmp, "results", "*.json"))
        if proc.returncode != 0 or not files:
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
            return None, f"{peer['name']}: exit {proc.returncode}: {' | '.join(tail)}"
        with open(files[0]) as f:
            data = json.load(f)
        data["_file"] = os.path.basename(files[0])
        return data, ""


def _peer_label(data: dict, fallback: str) -> str:
    lib = data.get("library", fallback)
    ver = data.get("env", {}).get(lib, "")
    return f"{lib} {ver}".strip()


def peer_ratios(ours: dict, peer: dict) -> dict:
    """Ratios ours / peer of the median and p99 (peer: one scenario entry of a peer's JSON)."""
    t = ours["tick_us"]
    out = {}
    for key in ("replay_timing", "timing"):
        p = peer.get(key) or {}
        if p.get("median_us"):
            out[key] = {"median": t["median"] / p["median_us"], "p99": t["p99"] / p["p99_us"]}
    return out


def run_peers(ticks: int = 2000, warmup: int = 100, rounds: int = 1, repeat: int = 1, core: int | None = None,
              peers_dir: str | None = None, work: str | None = None, timeout: float = 900.0,
              log=print) -> dict:
    from .tick import SCHEMA, bench_scenario, machine_info, pin_one_core
    from ..validation.scenarios import names

    pinned = pin_one_core(core)
    registered = names()
    ours_names = {S: n for S, n in PEER_SCENARIOS.items() if n in registered}
    notes = [f"{S}: our scenario {n!r} is not registered yet (S3 needs the floating-base robot 'talos' and a "
             "CoM task); skipped, for us and for the peers" for S, n in PEER_SCENARIOS.items() if n not in registered]
    peers, missing = find_peers(peers_dir, work)
    only = list(ours_names)
    ours_rounds: dict[str, list] = {S: [] for S in only}
    peer_rounds: dict[str, dict[str, list]] = {}
    labels: dict[str, str] = {}
    errors: list[str] = []
    for k in range(rounds):
        for S, n in ours_names.items():
            log(f"round {k + 1}/{rounds}: ours {n} …")
            ours_rounds[S].append(bench_scenario(n, ticks=ticks, warmup=warmup, pin_core=False, repeat=repeat))
        for peer in peers:
            if not only:
                break
            log(f"round {k + 1}/{rounds}: {peer['name']} {','.join(only)} …")
            data, err = _run_peer(peer, only, f"qposc{k}", timeout)
            if data is None:
                errors.append(err)
                continue
            labels[peer["name"]] = _peer_label(data, peer["name"])
            for S in only:
                entry = data.get("scenarios", {}).get(S)
                if entry:
                    peer_rounds.setdefault(peer["name"], {}).setdefault(S, []).append(entry)

    def best_ours(rs):
        return min(rs, key=lambda r: r["tick_us"]["median"])

    def best_peer(es):
        return min(es, key=lambda e: (e.get("replay_timing") or e["timing"])["median_us"])

    ours = {S: best_ours(rs) for S, rs in ours_rounds.items() if rs}
    table = {}
    for S, r in ours.items():
        row = {"ours": r, "ours_round_medians": [x["tick_us"]["median"] for x in ours_rounds[S]], "peers": {}}
        for pname, per in peer_rounds.items():
            if S in per:
                e = best_peer(per[S])
                row["peers"][pname] = {
                    "label": labels[pname], "timing": e.get("timing"), "replay_timing": e.get("replay_timing"),
                    "round_medians": [(x.get("replay_timing") or x["timing"])["median_us"] for x in per[S]],
                    "track": {a: b for a, b in e.get("track", {}).items() if a != "final_q"},
                    "qp": e.get("qp"), "breakdown_median_us": e.get("breakdown_median_us"),
                    "ratio": peer_ratios(r, e)}
        table[S] = row
    return {"schema": SCHEMA, "kind": "peers", "ticks": ticks, "warmup": warmup, "rounds": rounds,
            "pinned_core": pinned, "scenarios": table, "missing_peers": missing, "notes": notes,
            "errors": errors, "machine": machine_info()}


def _fmt_t(t: dict | None, suffix: str = "_us") -> str:
    if not t:
        return f"{'-':>17}"
    return f"{t['median' + suffix]:8.1f} {t['p99' + suffix]:8.1f}"


def format_peers(res: dict) -> str:
    lines = [(f"ours vs peers: {res['ticks']} timed ticks after {res['warmup']}, best of {res['rounds']} round(s), "
              f"one pinned core ({res['pinned_core']}); µs per tick, median / p99"),
             (f"{'scenario':<9} {'library':<22} {'median':>8} {'p99':>8}   {'closed loop':>17}   "
              f"{'ours/peer median':>16} {'p99':>6}")]
    for S, row in res["scenarios"].items():
        o = row["ours"]
        lines.append(f"{S:<9} {'qposc (ours)':<22} {_fmt_t(o['tick_us'], '')}   {'(replay)':>17}")
        for p in row["peers"].values():
            rr = p["ratio"].get("replay_timing") or p["ratio"].get("timing") or {}
            lines.append(f"{'':<9} {p['label']:<22} {_fmt_t(p['replay_timing'])}   {_fmt_t(p['timing'])}   "
                         f"{rr.get('median', float('nan')):16.2f} {rr.get('p99', float('nan')):6.2f}")
    lines.append("")
    factors = ", ".join(f"{k} {v:g}" for k, v in TARGETS.items())
    lines.append(f"targets: median ≤ factor × TSID's ({factors}); p99 ≤ {P99_OVER_MEDIAN:g} × median")
    for S, row in res["scenarios"].items():
        o = row["ours"]["tick_us"]
        ratio99 = o["p99"] / o["median"]
        tsid = next((p for name, p in row["peers"].items() if name == "tsid"), None)
        if tsid and (tsid["ratio"].get("replay_timing") or tsid["ratio"].get("timing")):
            r = (tsid["ratio"].get("replay_timing") or tsid["ratio"]["timing"])["median"]
            verdict = "met" if r <= TARGETS[S] else "NOT met"
            lines.append(f"  {S}: ours/TSID median {r:.2f} (target ≤ {TARGETS[S]}) {verdict}; "
                         f"p99/median {ratio99:.2f} {'met' if ratio99 <= P99_OVER_MEDIAN else 'NOT met'}")
        else:
            lines.append(f"  {S}: no TSID number; p99/median {ratio99:.2f}")
        trk = []
        m = row["ours"].get("metrics") or {}
        if "pos_err_at_2s" in m:
            trk.append(f"ours {m['pos_err_at_2s']['measured']:.2e} m (MuJoCo)")
        for p in row["peers"].values():
            if "pos_err_at_2s_m" in p["track"]:
                trk.append(f"{p['label']} {p['track']['pos_err_at_2s_m']:.2e} m")
        if trk:
            lines.append(f"      position error at t = 2 s: {', '.join(trk)}")
    for msg in res["notes"] + res["missing_peers"] + res["errors"]:
        lines.append("note: " + msg)
    if res["missing_peers"]:
        lines.append("note: without the peers' environments only our numbers are printed "
                     "(bash ../shared/peers/setup_envs.sh makes them in /tmp/peers)")
    m = res["machine"]
    lines.append(f"machine: {m['cpu']}, {m['cores']} cores, load average {m['loadavg'][0]:.2f} "
                 f"(shared machine: timings are noisy)" if m.get("loadavg") else f"machine: {m['cpu']}")
    return "\n".join(lines)


def main(argv=None) -> int:
    import argparse

    from .tick import dump_json

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ticks", type=int, default=2000)
    ap.add_argument("--warmup", type=int, default=100)
    ap.add_argument("--rounds", type=int, default=1, help="alternate ours/peers N times; best round reported")
    ap.add_argument("--repeat", type=int, default=1, help="replays of ours per round")
    ap.add_argument("--core", type=int, default=None, help="core to pin to (default: the last allowed)")
    ap.add_argument("--peers-dir", default=None, help="folder with bench_tsid.py (default ../shared/peers)")
    ap.add_argument("--work", default=None, help="folder with the peers' venvs (default $PEERS_WORK or /tmp/peers)")
    ap.add_argument("--json", help="write everything as JSON")
    args = ap.parse_args(argv)
    res = run_peers(ticks=args.ticks, warmup=args.warmup, rounds=args.rounds, repeat=args.repeat, core=args.core,
                    peers_dir=args.peers_dir, work=args.work, log=lambda s: print(s, file=sys.stderr))
    print(format_peers(res))
    if args.json:
        dump_json(res, args.json)
        print(f"written to {args.json}")
    return 0
