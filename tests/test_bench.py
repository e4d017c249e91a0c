"""Benchmark tooling: statistics, JSON schema, compare ratios, solver comparison, scaling plan,
peers runner without environments. No timing is asserted (machines are noisy)."""

import json

import numpy as np
import pytest

from osc.bench import tick as bench
from osc.bench.solvers import (
    RecordedQP,
    compare_solvers,
    record_qps,
    solve_proxsuite,
    solve_qpsolvers,
)
from osc.cli import main


# ----------------------------------------------------------------------------- statistics
def test_stats_us_known_values():
    s = bench.stats_us(np.arange(1, 101) * 1e-6)  # 1 … 100 µs
    assert s["median"] == pytest.approx(50.5)
    assert s["p90"] == pytest.approx(np.percentile(np.arange(1, 101), 90))
    assert s["p99"] == pytest.approx(99.01)
    assert s["max"] == pytest.approx(100.0) and s["min"] == pytest.approx(1.0) and s["n"] == 100
    with pytest.raises(ValueError):
        bench.stats_us([])


def _fake_result(scale=1.0, scenario="x"):
    r = {"schema": bench.SCHEMA, "scenario": scenario, "qp_size": {"variables": 7}, "machine": {"cpu": "c"}}
    for i, (key, _) in enumerate(bench.PHASES):
        base = 10.0 * (i + 1)
        r[key] = {"median": base * scale, "p90": 1.5 * base * scale, "p99": 2 * base * scale}
    return r


def test_compare_ratios():
    c = bench.compare(_fake_result(2.0), _fake_result(1.0))
    for key, _ in bench.PHASES:
        assert c["ratios"][key] == pytest.approx({"median": 2.0, "p90": 2.0, "p99": 2.0})
    assert c["same_qp_size"] and c["same_cpu"]
    text = bench.format_compare(c)
    assert "2.00x (slower" in text
    assert "faster" in bench.format_compare(bench.compare(_fake_result(0.5), _fake_result(1.0)))


def test_load_results_shapes(tmp_path):
    one, two = _fake_result(1.0, "a"), _fake_result(1.0, "b")
    for i, payload in enumerate((one, [one, two], {"results": [one, two]})):
        p = tmp_path / f"r{i}.json"
        p.write_text(json.dumps(payload))
        assert bench.load_results(str(p))[0]["scenario"] == "a"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"foo": 1}))
    with pytest.raises(ValueError, match="not an `osc bench --json` result"):
        bench.load_results(str(bad))


# ----------------------------------------------------------------------------- bench_scenario
@pytest.fixture(scope="module")
def hold_result():
    return bench.bench_scenario("hold", ticks=30, warmup=5, pin_core=False, repeat=2, keep_samples=True)


def test_bench_result_schema(hold_result):
    r = hold_result
    assert r["schema"] == bench.SCHEMA and r["scenario"] == "hold"
    for key, _ in bench.PHASES:
        assert set(r[key]) >= set(bench.STAT_KEYS)
        assert r[key]["n"] == 30
        assert 0 <= r[key]["median"] <= r[key]["p90"] <= r[key]["p99"] <= r[key]["max"]
    # torque limits and the Panda's torque-rate limit: 7 + 7 rows on τ
    assert r["qp_size"] == {"variables": 7, "equalities": 0, "inequalities": 14, "cost_rows": 7, "contact_wrench": 0}
    assert r["iterations"]["max"] >= 0 and r["all_solved"]
    assert len(r["repeat_medians_us"]) == 2 and r["tick_us"]["median"] == pytest.approx(min(r["repeat_medians_us"]))
    assert r["robot"]["nv"] == 7 and r["stack"]["tasks"] == 1 and r["stack"]["constraints"] == 2  # τ, τ rate
    assert {"cpu", "cores", "python", "numpy", "pinocchio", "proxsuite", "mujoco"} <= set(r["machine"])
    assert r["metrics"]["drift"]["pass"] in (True, False)
    json.loads(json.dumps(r, default=float))  # serialisable


def test_phases_add_up_per_tick(hold_result):
    s = {k: np.array(v) for k, v in hold_result["samples_us"].items()}
    parts = s["refs_us"] + s["model_us"] + s["assembly_us"] + s["solve_us"] + s["extraction_us"]
    assert np.all(parts <= s["tick_us"] + 1e-6)  # the phases are inside the tick
    assert np.all(s["solve_us"] > 0) and np.all(s["model_us"] > 0)


def test_cli_bench_json_plot_compare(tmp_path, capsys):
    js, png = tmp_path / "b.json", tmp_path / "h.png"
    assert main(["bench", "hold", "--ticks", "20", "--warmup", "5", "--no-pin", "--json", str(js), "--plot", str(png)]) == 0
    d = json.loads(js.read_text())
    assert d["scenario"] == "hold" and "tick_us" in d and "samples_us" not in d
    assert png.stat().st_size > 1000
    assert main(["bench", "hold", "--ticks", "20", "--warmup", "5", "--no-pin", "--compare", str(js)]) == 0
    out = capsys.readouterr().out
    assert "ratio current / baseline" in out and "full tick median" in out
    assert main(["bench", "nope", "--ticks", "5"]) == 2
    assert main(["bench"]) == 2


# ----------------------------------------------------------------------------- solvers
def _qp(H, g, A=None, b=None, C=None, l=None, u=None):
    n = len(g)
    A = np.zeros((0, n)) if A is None else np.atleast_2d(np.array(A, float))
    C = np.zeros((0, n)) if C is None else np.atleast_2d(np.array(C, float))
    return RecordedQP(np.array(H, float), np.array(g, float), A, np.array(b if b is not None else [], float),
                      C, np.array(l if l is not None else [], float), np.array(u if u is not None else [], float),
                      None, 0)


KNOWN = [
    # min ½|x|² − [1, 1]·x  s.t. x1 + x2 = 1, −1 ≤ x ≤ 0.7      → x = (0.5, 0.5)
    (_qp(np.eye(2), [-1.0, -1.0], A=[[1.0, 1.0]], b=[1.0], C=np.eye(2), l=[-1.0, -1.0], u=[0.7, 0.7]), [0.5, 0.5]),
    # min ½|x − (2, 0)|²  s.t. x1 ≤ 1 (active), x2 ≥ −inf      → x = (1, 0)
    (_qp(np.eye(2), [-2.0, 0.0], A=np.zeros((0, 2)), C=[[1.0, 0.0]], l=[-np.inf], u=[1.0]), [1.0, 0.0]),
]


@pytest.mark.parametrize("qp,x", KNOWN)
def test_backends_solve_known_qps(qp, x):
    for backend in ("dense", "sparse"):
        for warm in (True, False):
            _, xs, _ = solve_proxsuite([qp, qp], backend, warm, 1e-9)
            assert np.allclose(xs[1], x, atol=1e-6), (backend, warm)
    for s in ("quadprog", "daqp", "proxqp", "osqp"):
        _, xs, _ = solve_qpsolvers([qp], s, 1e-8)
        assert xs[0] is not None and np.allclose(xs[0], x, atol=1e-5), s


def test_solver_comparison_agrees_on_recorded_s2():
    qps, ctrl, _ = record_qps("s2", ticks=15, warmup=5)
    assert len(qps) == 20 and ctrl.qp_size["equalities"] == 3
    # copies of each tick's QP (not views of the controller's buffers) with the controller's answer
    assert not np.array_equal(qps[0].g, qps[-1].g)
    for qp in qps:
        np.testing.assert_allclose(qp.A @ qp.x, qp.b, atol=1e-6)
        assert np.all(qp.C @ qp.x <= qp.u + 1e-6) and np.all(qp.C @ qp.x >= qp.l - 1e-6)
    res = compare_solvers("s2", warmup=5, qps=qps, solvers=["quadprog", "daqp", "osqp"], pin_core=False)
    rows = {r["solver"]: r for r in res["rows"]}
    assert "proxsuite dense warm eps=1e-7" in rows and "daqp direct (daqp.solve)" in rows
    for name, r in rows.items():
        assert "error" not in r, name
        assert r["failed"] == 0, name
        # every answer is the same optimum, to within the tolerances in play
        assert r["max_abs_diff_vs_tight"] < 1e-3, (name, r["max_abs_diff_vs_tight"])
    # the controller's own settings reproduce its answer exactly; exact active-set solvers agree closely
    assert rows["proxsuite dense warm+guess eps=1e-7"]["max_abs_diff_vs_proxsuite"] < 1e-9
    # without the active-set guess ProxSuite stops within its tolerance of the same optimum
    assert rows["proxsuite dense warm eps=1e-7"]["max_abs_diff_vs_proxsuite"] < 1e-5
    assert rows["quadprog"]["max_abs_diff_vs_tight"] < 1e-6
    assert rows["proxsuite sparse warm eps=1e-7"]["max_abs_diff_vs_proxsuite"] < 1e-5
    from osc.bench.solvers import format_solvers

    assert "quadprog" in format_solvers(res)


# ----------------------------------------------------------------------------- scaling / peers
def test_scaling_plan_is_data_driven(monkeypatch):
    from osc.bench import scaling as bench_scaling

    assert bench_scaling._scenario_for("talos", ["hold", "s3"]) == "s3"
    assert bench_scaling._scenario_for("g1", ["g1-stand", "hold"]) == "g1-stand"
    assert bench_scaling._scenario_for("go2", ["hold"]) is None
    plan, skipped = bench_scaling.scaling_plan()
    import robots
    from osc.validation.scenarios import names

    dof = {p["overrides"].get("robot") for p in plan if p["sweep"] == "dof" and p["scenario"] is None}
    assert {"panda", "ur5"} <= dof
    assert len([p for p in plan if p["sweep"] == "tasks"]) == 6
    if "s3" not in names():
        assert any("'s3' is not registered" in s for s in skipped)
    assert len(plan) >= len(robots.available())


def test_scaling_point_runs():
    from osc.bench.scaling import format_scaling, run_scaling

    res = run_scaling(ticks=10, warmup=2, pin_core=False,
                      plan=[{"sweep": "contacts", "label": "panda 2 contact(s)", "scenario": None,
                             "overrides": {"robot": "panda", "n_contacts": 2}}])
    assert not res["skipped"], res["skipped"]
    (row,) = res["rows"]
    assert row["stack"]["contacts"] == 2 and row["qp_size"]["variables"] == 7 + 6
    assert "panda 2 contact(s)" in format_scaling(res)


def test_peers_without_environments(tmp_path):
    from osc.bench.peers import find_peers, format_peers, peer_ratios, run_peers

    found, missing = find_peers(peers_dir=str(tmp_path), work=str(tmp_path))
    assert found == [] and any("setup_envs.sh" in m for m in missing)
    res = run_peers(ticks=5, warmup=2, core=None, peers_dir=str(tmp_path), work=str(tmp_path), log=lambda s: None)
    assert set(res["scenarios"]) >= {"S1", "S2"} and res["scenarios"]["S1"]["peers"] == {}
    text = format_peers(res)
    assert "qposc (ours)" in text and "setup_envs.sh" in text
    ours = {"tick_us": {"median": 30.0, "p99": 60.0}}
    peer = {"replay_timing": {"median_us": 20.0, "p99_us": 40.0}, "timing": {"median_us": 60.0, "p99_us": 120.0}}
    r = peer_ratios(ours, peer)
    assert r["replay_timing"] == pytest.approx({"median": 1.5, "p99": 1.5})
    assert r["timing"] == pytest.approx({"median": 0.5, "p99": 0.5})


def test_the_bench_records_the_scenarios_own_closed_loop_actuation_delay_included():
    """What `osc bench` and `--solvers` time is the loop `osc validate` runs: fault-delay with its delay."""
    from osc.validation.scenarios import get

    sc = get("fault-delay")
    params = sc.resolve({"delay": 2})
    duration = 0.2
    validated = sc.run(params, duration).log
    _, recorded, _ = bench.record_closed_loop(sc, params, duration)
    np.testing.assert_array_equal(recorded.q, validated.q)
    undelayed = sc.run(sc.resolve({"delay": 0}), duration).log
    assert np.abs(undelayed.q - validated.q).max() > 1e-9   # the delay changes the motion
    delayed = record_qps("fault-delay", ticks=150, warmup=50, overrides={"delay": 2})[0]
    prompt = record_qps("fault-delay", ticks=150, warmup=50, overrides={"delay": 0})[0]
    assert np.abs(delayed[-1].g - prompt[-1].g).max() > 1e-9   # --solvers records the delayed loop's QPs
