"""Randomised sweeps of a scenario on Dask: ``osc sweep NAME --set KEY=DIST … --samples N --seed S``.

:func:`plan` draws every sample's parameters up front from the sweep's seed (:mod:`.distributions`), each
checked as ``osc validate`` checks it, so that a mistake costs no simulation. :func:`run` submits one task per
sample (:func:`run_sample`: the scenario's name and a plain dict of parameters; the controller is built in the
worker) to a Dask ``LocalCluster`` of single-threaded worker processes, or to an existing cluster, and collects
the results as they finish; a Ctrl-C keeps what finished. Each sample carries the ``osc validate`` command that
reproduces it (floats written with ``repr``, so they read back to the same bits).
"""

from __future__ import annotations

import contextlib
import itertools
import logging
import math
import os
import shlex
import signal
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from .distributions import Distribution

__all__ = ["SCHEMA", "THREAD_ENV", "WORKER_CONFIG", "command", "document", "plan", "plot", "run", "run_sample",
           "violation", "wilson", "worst"]

#: the ``schema`` of a sweep's JSON
SCHEMA = "qposc-sweep/1"
#: the environment of the worker processes: one BLAS / OpenMP thread each (the sweep's parallelism is the workers)
THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
#: the Dask configuration of the local workers: no statistical profiler (its thread samples the running task's
#: stack every 10 ms) and the worker's periodic checks once a second instead of every 20–500 ms; each takes the
#: GIL from the running sample (measured on panda-wipe: a sample ran 16–42 % slower in a worker than in a plain
#: process with Dask's defaults, 5 % with these)
WORKER_CONFIG = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                 "distributed.worker.memory.monitor-interval": "1s", "distributed.admin.system-monitor.interval": "1s"}


def _text(value: Any) -> str:
    """A parameter value as ``--set`` reads it back exactly (floats by ``repr``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def command(name: str, params: dict[str, Any], duration: float | None = None) -> str:
    """The ``osc validate`` line running scenario ``name`` with ``params`` (and ``--duration`` if given).

    Args:
        name: the scenario.
        params: the overrides, ``{name: value}`` (values of the parameters' types).
        duration: the simulated time [s], or ``None`` for the scenario's default.

    Returns:
        A shell command line; its floats are written with ``repr`` so that they parse back to the same bits.
    """
    parts = ["osc", "validate", shlex.quote(name)]
    for key, value in params.items():
        parts += ["--set", shlex.quote(f"{key}={_text(value)}")]
    if duration is not None:
        parts += ["--duration", repr(float(duration))]
    return " ".join(parts)


def plan(name: str, distributions: dict[str, Distribution], samples: int, seed: int,
         duration: float | None = None) -> list[dict]:
    """Every sample of a sweep: ``samples`` draws at each point of the grids' product (one point without grids),
    the random distributions drawn in order from ``numpy.random.default_rng(seed)``, and a world ``seed`` of its
    own for each sample unless ``seed`` is swept.

    Args:
        name: the scenario.
        distributions: ``{parameter: distribution}`` (a parameter's former name is accepted).
        samples: draws per grid point, >= 1.
        seed: the sweep's seed.
        duration: the simulated time [s] of every run (``None``: the scenario's default).

    Returns:
        ``[{"index", "params", "command"}]``: ``params`` are the overrides of the sample, each value of its
        parameter's type and checked against its range, the duration checked against what they need.

    Raises:
        KeyError: an unknown scenario or parameter.
        ValueError: a distribution that does not suit its parameter, a ``normal`` draw outside its range, a
            duration too short, ``samples`` < 1.
    """
    from . import scenarios

    if samples < 1:
        raise ValueError(f"--samples must be an integer >= 1, got {samples}")
    sc = scenarios.get(name)
    renamed = scenarios.former_names(sc.params)
    dists: dict[str, Distribution] = {}
    for key, dist in distributions.items():
        key = renamed.get(key, key)
        if key not in sc.params:
            sc.resolve({key: None})  # raises the KeyError naming the parameter (and the close ones)
        dist.check(key, sc.params[key])
        dists[key] = dist
    grids = {k: d.grid_values() for k, d in dists.items() if d.kind == "grid"}
    own_seed = "seed" in sc.params and "seed" not in dists
    rng = np.random.default_rng(seed)
    out = []
    for point in itertools.product(*grids.values()):
        at = dict(zip(grids, point))
        for _ in range(samples):
            over = {k: d.draw(k, sc.params[k], rng, at.get(k)) for k, d in dists.items()}
            if own_seed:
                over["seed"] = int(rng.integers(2 ** 31 - 1))
            sc.check_duration(sc.resolve(over), duration, "--duration")
            out.append({"index": len(out), "params": over, "command": command(name, over, duration)})
    return out


def run_sample(name: str, params: dict[str, Any], duration: float | None = None) -> dict:
    """One sample, in a worker: scenario ``name`` built and run with ``params`` exactly as ``osc validate`` runs
    it (what is submitted to Dask: nothing but names and numbers crosses to the worker).

    Args:
        name: the scenario.
        params: the overrides (values of the parameters' types).
        duration: the simulated time [s] (``None``: the scenario's default).

    Returns:
        ``{"metrics": {name: Metric.as_dict()}, "passed", "wall_s", "idle_knobs"}``, and ``"error"`` (the
        exception's type and message; no metrics, not passed) if the run raised.
    """
    for var, value in THREAD_ENV.items():  # (for what the worker loads from now on)
        os.environ.setdefault(var, value)
    from . import scenarios

    start = time.perf_counter()
    sc = scenarios.get(name)
    p = sc.resolve(params)
    try:
        result = sc.run(p, sc.check_duration(p, duration, "--duration"))
    except Exception as exc:  # noqa: BLE001 - a failed run is a failed sample, reported with its cause
        return {"metrics": {}, "passed": False, "wall_s": time.perf_counter() - start,
                "error": f"{type(exc).__name__}: {exc}"}
    return {"metrics": {k: m.as_dict() for k, m in result.metrics.items()}, "passed": bool(result.passed),
            "wall_s": time.perf_counter() - start, "idle_knobs": result.info.get("idle_knobs", [])}


def wilson(passed: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval of a pass rate (95 % for the default ``z``).

    Args:
        passed: the samples that passed.
        n: the samples.
        z: the normal quantile of the confidence level.

    Returns:
        ``(low, high)``, within ``[0, 1]``; ``(0, 1)`` when ``n`` is 0.
    """
    if n == 0:
        return 0.0, 1.0
    p = passed / n
    d = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / d
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, centre - half), min(1.0, centre + half)


def run(name: str, samples: list[dict], duration: float | None = None, *, workers: int = 2,
        scheduler: str | None = None, progress: bool = True, on_sample: Callable[[dict], None] | None = None) -> dict:
    """Run the planned ``samples`` (:func:`plan`) on Dask and collect them as they finish.

    Args:
        name: the scenario.
        samples: from :func:`plan`.
        duration: the simulated time [s] of every run.
        workers: worker processes of the ``LocalCluster`` (one thread each, :data:`THREAD_ENV`); unused with
            ``scheduler``.
        scheduler: the address of an existing Dask scheduler (``tcp://host:8786``), or ``None`` for a local
            cluster.
        progress: a progress bar (tqdm, stderr).
        on_sample: called with each finished sample (e.g. to checkpoint the JSON).

    Raises:
        ConnectionError: no scheduler answers at ``scheduler`` within 10 s.

    Returns:
        ``{"samples": [finished samples, by index], "interrupted", "elapsed_s", "workers"}``: a sample is its
        plan entry with :func:`run_sample`'s result. A Ctrl-C cancels what is left and returns what finished.
    """
    import dask
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        # the workers are spawned ignoring SIGINT: a Ctrl-C reaches this process only, which stops them
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            with dask.config.set(WORKER_CONFIG):
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, env=dict(THREAD_ENV),
                                       dashboard_address=None, silence_logs=logging.ERROR)
        finally:
            signal.signal(signal.SIGINT, previous)
    try:
        client = Client(cluster if cluster is not None else scheduler, timeout=10)
    except (OSError, TimeoutError) as exc:
        if cluster is not None:
            cluster.close()
        raise ConnectionError(f"cannot reach the Dask scheduler at {scheduler!r} ({exc})") from None
    nworkers = len(client.scheduler_info(n_workers=-1)["workers"]) if cluster is None else workers
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(samples), unit="sample", desc=name, mininterval=0.25)
    done: list[dict] = []
    interrupted = False
    start = time.perf_counter()
    try:
        futures = {client.submit(run_sample, name, s["params"], duration, pure=False): s for s in samples}
        for fut in as_completed(futures):
            try:
                out = fut.result()
            except Exception as exc:  # noqa: BLE001 - a lost worker: the sample failed, the sweep goes on
                out = {"metrics": {}, "passed": False, "wall_s": float("nan"), "error": f"{type(exc).__name__}: {exc}"}
            sample = {**futures[fut], **out}
            done.append(sample)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(passed=f"{sum(s['passed'] for s in done)}/{len(done)}")
            if on_sample is not None:
                on_sample(sample)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        elapsed = time.perf_counter() - start
        if bar is not None:
            bar.close()
        with contextlib.suppress(Exception):  # shutting down after a Ctrl-C: what finished is kept regardless
            if interrupted:
                client.cancel(list(futures))
            client.close()
            if cluster is not None:
                cluster.close()
    return {"samples": sorted(done, key=lambda s: s["index"]), "interrupted": interrupted, "elapsed_s": elapsed,
            "workers": nworkers}


def document(name: str, distributions: dict[str, Distribution], seed: int, duration: float | None, planned: int,
             outcome: dict) -> dict:
    """The sweep's JSON document (schema :data:`SCHEMA`): the scenario, the distributions as typed, the seed,
    the finished samples and their pass rate with its Wilson 95 % interval (``in_progress``: a checkpoint written
    while the sweep runs).

    Args:
        name: the scenario.
        distributions: ``{parameter: distribution}`` as swept.
        seed: the sweep's seed.
        duration: the simulated time [s] of every run (``None``: the scenario's default).
        planned: the number of planned samples.
        outcome: what :func:`run` returned (``"in_progress": True`` for a checkpoint).

    Returns:
        The document, ready for ``json.dump``.
    """
    done = outcome["samples"]
    passed = sum(s["passed"] for s in done)
    return {"schema": SCHEMA, "scenario": name, "distributions": {k: d.text for k, d in distributions.items()},
            "seed": seed, "duration": duration, "planned": planned, "interrupted": outcome["interrupted"],
            "workers": outcome["workers"], "elapsed_s": outcome["elapsed_s"], "samples": done,
            "pass_rate": passed / len(done) if done else None, "pass_rate_ci": list(wilson(passed, len(done))),
            **({"in_progress": True} if outcome.get("in_progress") else {})}


def violation(metric: dict) -> float:
    """How far a metric is from failing: its distance from the expected value over what is allowed (``abs``: over
    the tolerance, ``rel``: over tolerance · |expected|, ``le``: measured / bound, or 1 + the excess for a bound
    <= 0).

    Args:
        metric: a ``Metric.as_dict()``.

    Returns:
        The ratio: above 1 the metric fails; ``inf`` if the measurement is not finite.
    """
    m, e, tol, mode = metric["measured"], metric["expected"], metric["tolerance"], metric["mode"]
    if not math.isfinite(m):
        return math.inf
    if mode == "le":
        return m / e if e > 0 else 1.0 + (m - e)
    allowed = tol * abs(e) if mode == "rel" else tol
    gap = abs(m - e)
    return gap / allowed if allowed > 0 else (0.0 if gap == 0 else math.inf)


def worst(samples: list[dict], count: int = 5) -> list[tuple[float, str, dict]]:
    """The ``count`` worst samples: those that raised first, then by their largest :func:`violation`.

    Args:
        samples: finished samples (:func:`run`).
        count: how many.

    Returns:
        ``[(violation, worst metric's name or the error, sample)]``, worst first.
    """
    rows = []
    for s in samples:
        if s.get("error"):
            rows.append((math.inf, s["error"], s))
        elif s["metrics"]:
            key, v = max(((k, violation(m)) for k, m in s["metrics"].items()), key=lambda kv: kv[1])
            rows.append((v, key, s))
    rows.sort(key=lambda r: (not r[2].get("error"), -r[0]))
    return rows[:count]


def plot(doc: dict, path: str, units: dict[str, str] | None = None) -> None:
    """Pass rate against each swept parameter (binned; Wilson 95 % bars, samples per bin written above), one panel
    each, to ``path`` (matplotlib, Agg).

    Args:
        doc: the sweep's JSON document (:func:`document`).
        path: the image file.
        units: ``{parameter: unit}`` for the axis labels.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    units = units or {}
    samples = doc["samples"]
    from .distributions import parse

    kinds = {k: parse(text).kind for k, text in doc["distributions"].items()}
    swept = [k for k, kind in kinds.items() if kind != "value"] or ["(all)"]
    cols = min(3, len(swept))
    rows = math.ceil(len(swept) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows + 0.4), squeeze=False)
    for ax in axes.flat[len(swept):]:
        ax.set_visible(False)
    for ax, key in zip(axes.flat, swept):
        xs = [s["params"].get(key, "all") for s in samples] if key != "(all)" else ["all"] * len(samples)
        ok = np.array([s["passed"] for s in samples], dtype=bool)
        labels, groups = _bins(xs, kinds.get(key) in ("uniform", "normal"))
        rates, lo, hi, counts = [], [], [], []
        for g in groups:
            n, k = int(g.sum()), int(ok[g].sum())
            a, b = wilson(k, n)
            r = k / n if n else np.nan
            rates.append(r)
            lo.append(max(0.0, r - a) if n else 0.0)  # (the interval's ends are rounded: never below 0)
            hi.append(max(0.0, b - r) if n else 0.0)
            counts.append(n)
        pos = np.arange(len(labels))
        ax.errorbar(pos, rates, yerr=[lo, hi], fmt="o-", capsize=3)
        for x, r, n in zip(pos, rates, counts):
            if n:
                ax.annotate(f"n={n}", (x, r), textcoords="offset points", xytext=(0, 6), ha="center", fontsize=7)
        ax.set_xticks(pos, labels, rotation=45 if len(labels) > 5 else 0, fontsize=7)
        unit = units.get(key, "")
        ax.set_xlabel(key + (f" [{unit}]" if unit else ""))
        ax.set_ylim(-0.05, 1.1)
        ax.set_ylabel("pass rate")
        ax.grid(alpha=0.3)
    rate = doc["pass_rate"]
    lo, hi = doc["pass_rate_ci"]
    total = ("no samples" if rate is None
             else f"pass rate {100 * rate:.1f} % (95 % CI {100 * lo:.1f}–{100 * hi:.1f} %)")
    fig.suptitle(f"osc sweep {doc['scenario']}: {len(samples)} samples, {total}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _bins(xs: list, continuous: bool, most: int = 8) -> tuple[list[str], list[np.ndarray]]:
    """Bin labels and masks: equal-width bins (about √n, at most ``most``) of a continuous draw; else (a choice,
    a grid, an integer draw) one bin per value."""
    numeric = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in xs)
    values = sorted(set(xs)) if numeric else sorted(set(xs), key=str)
    if not (continuous and numeric and len(values) > 1) or all(isinstance(x, int) for x in xs):
        arr = np.array(xs, dtype=object)
        return [f"{v:.4g}" if isinstance(v, float) else str(v) for v in values], [arr == v for v in values]
    x = np.array(xs, dtype=float)
    nb = int(min(most, max(2, round(math.sqrt(len(x))))))
    edges = np.linspace(x.min(), x.max(), nb + 1)
    idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, nb - 1)
    return [f"{0.5 * (a + b):.3g}" for a, b in itertools.pairwise(edges)], [idx == i for i in range(nb)]
