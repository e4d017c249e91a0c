// ProxSuite's dense QP solver kept alive between ticks (osc/solvers.py ProxQPSolver is its Python face).
//
// For QPs of at most kActiveSetGuessAutoMaxN variables (unless told otherwise), each solve first tries the
// previous solve's active set: its exact KKT solution (active_set_guess.hpp), kept only if it is the QP's
// optimum within eps_abs (primal and dual residuals, multiplier signs, every other row feasible). While
// the active set holds — most ticks of a smooth motion — that is the answer, as ProxSuite would return it
// at iteration 0 from it (status "ACTIVE_SET_SOLVED"; confirm_with_proxsuite makes ProxSuite run anyway).
// Otherwise ProxSuite solves: the first solve (or a change of size) runs init, later ones update (the Ruiz
// equilibration of the first init is kept unless update_preconditioner) and solve warm-started from the
// previous solution; a failed warm-started solve is retried once cold. solver.cpp is the only translation
// unit that includes ProxSuite.
#pragma once

#include "types.hpp"

#include <limits>
#include <memory>
#include <string>

namespace qposc {

struct SolverSettings {
  double eps_abs = 1e-7;
  int max_iter = 1000;
  int max_iter_in = 200;
  double rho = 1e-8;
  bool warm_start = true;
  bool update_preconditioner = false;
  double eps_infeasible = -1.0;  // < 0: ProxSuite's default
  // false: never report dual infeasibility (a Hessian ⪰ ε I cannot be unbounded; on an ill-conditioned one — a
  // strict level with few rows — ProxSuite's test can fire falsely)
  bool detect_dual_infeasible = true;
  int active_set_guess = -1;     // -1: auto (QPs of at most kActiveSetGuessAutoMaxN variables), 0 off, 1 on
  bool confirm_with_proxsuite = false;  // hand an accepted guess to ProxSuite as its warm start (slower)
  int active_set_updates = 3;  // working-set changes the guess may make before ProxSuite solves
};

// the largest QP (number of variables) that uses the active-set guess by default. Measured, `osc bench NAME
// --repeat 2`, threshold 20 → 100 interleaved twice (median µs a tick): go2-stand (30 variables) 31.2–31.4 →
// 25.2; go2-lift-leg (30, contacts switching) 37.4–37.5 → 30.6–30.7, its p90 45 → 58 (a tick where the active
// set changes pays the guess and ProxSuite); g1-push (47) 59.5–59.6 → 53.9; s3 (50) 60.1–60.4 → 56.5. Its
// Cholesky factorisations grow as n³ like ProxSuite's own; beyond the whole-body stacks measured here it is
// left to ProxSuite.
constexpr int kActiveSetGuessAutoMaxN = 100;

// whether a QP of n variables is solved from the active-set guess first under settings s
inline bool uses_active_set_guess(const SolverSettings& s, int n) {
  if (!s.warm_start || s.active_set_guess == 0) return false;
  return s.active_set_guess == 1 || n <= kActiveSetGuessAutoMaxN;
}

class ProxQP {
 public:
  explicit ProxQP(const SolverSettings& s = SolverSettings());
  ~ProxQP();
  ProxQP(const ProxQP&) = delete;
  ProxQP& operator=(const ProxQP&) = delete;

  SolverSettings settings;
  // solve; returns whether ProxSuite reports success (x, y, z, status, iterations describe the answer).
  // time_limit [s]: the time this call may take (its ProxSuite solves and the cold retry). ProxSuite cannot
  // be stopped from outside, so the limit becomes an iteration cap: the time left divided by the measured
  // time of one iteration (sec_per_iter, from this solver's earlier solves; before any, a prior from the QP's
  // size), spread over ProxSuite's outer and inner loops (total ≤ max_iter × (max_iter_in + 1)). The retry
  // runs only if the time left allows kMinRetryIterations. A solve stopped by the cap fails (status
  // PROXQP_MAX_ITER_REACHED, or TIME_BUDGET_EXCEEDED when no iteration fits).
  bool solve(const Eigen::Ref<const RowMatrixXd>& H, const Eigen::Ref<const VectorXd>& g,
             const Eigen::Ref<const RowMatrixXd>& A, const Eigen::Ref<const VectorXd>& b,
             const Eigen::Ref<const RowMatrixXd>& C, const Eigen::Ref<const VectorXd>& l,
             const Eigen::Ref<const VectorXd>& u, double time_limit = std::numeric_limits<double>::infinity());
  void reset();  // forget the QP object: the next solve initialises

  const VectorXd& x() const;
  const VectorXd& y() const;
  const VectorXd& z() const;
  const std::string& status() const { return status_; }
  int iterations() const { return iterations_; }
  int cold_retries = 0;  // solves that failed warm-started and were retried from scratch
  int guess_updates = 0;  // working-set changes in the accepted guesses (active_set_updates)
  int gap_resolves = 0;  // warm solves continued with the duality-gap test (complementarity above eps_abs)
  int guess_tries = 0;   // solves that tried the previous active set
  int guess_hits = 0;    // … where it was the optimum (ProxSuite not needed, or accepting it at iteration 0)
  // the measured time of one ProxSuite iteration [s] (0: not measured yet); what time_limit is converted with
  double sec_per_iter = 0.0;
  static constexpr int kMinRetryIterations = 10;
  static constexpr int kFirstSolveIterations = 200;  // the cap of a limited solve before any measurement
  static constexpr int kFirstSolveCap = 1000;        // the cap of a solver's very first solve, whatever its limit

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string status_;
  int iterations_ = 0;
  bool first_solve_ = true;  // no solve yet: the first gets kFirstSolveIterations whatever its time limit
};

}  // namespace qposc
