"""Benchmarks of the controller tick: per-tick timing of a scenario (:mod:`~osc.bench.tick`), ours beside
TSID and PlaCo (:mod:`~osc.bench.peers`), QP solvers on recorded QPs (:mod:`~osc.bench.solvers`) and
scaling with DoF, tasks and contacts (:mod:`~osc.bench.scaling`). Timings are printed, never asserted."""
