#include "solver.hpp"

#include <proxsuite/proxqp/dense/dense.hpp>

#include "active_set_guess.hpp"
#include "clock.hpp"

#include <algorithm>
#include <cmath>

namespace qposc {

namespace pq = proxsuite::proxqp;

struct ProxQP::Impl {
  std::unique_ptr<pq::dense::QP<double>> qp;
  int n = -1, m_eq = -1, m_in = -1;
  ActiveSetGuess guess;
  bool use_guess = false;
  bool has_prev = false;  // the last solve succeeded: its multipliers define the next guess
  VectorXd gx, gy, gz, cx;
  VectorXd x, y, z;
};

ProxQP::ProxQP(const SolverSettings& s) : settings(s), impl_(new Impl) {}
ProxQP::~ProxQP() = default;

void ProxQP::reset() {
  impl_->qp.reset();
  impl_->has_prev = false;
}

const VectorXd& ProxQP::x() const { return impl_->x; }
const VectorXd& ProxQP::y() const { return impl_->y; }
const VectorXd& ProxQP::z() const { return impl_->z; }

static std::string status_name(pq::QPSolverOutput s) {
  switch (s) {
    case pq::QPSolverOutput::PROXQP_SOLVED: return "PROXQP_SOLVED";
    case pq::QPSolverOutput::PROXQP_MAX_ITER_REACHED: return "PROXQP_MAX_ITER_REACHED";
    case pq::QPSolverOutput::PROXQP_PRIMAL_INFEASIBLE: return "PROXQP_PRIMAL_INFEASIBLE";
    case pq::QPSolverOutput::PROXQP_DUAL_INFEASIBLE: return "PROXQP_DUAL_INFEASIBLE";
    default: return "PROXQP_STATUS_" + std::to_string(static_cast<int>(s));
  }
}

// how far row i (value cx) is from the bound its multiplier z names: u − cx for z > 0, cx − l for z < 0, 0 for
// z = 0 (the slack whose product with |z| complementarity asks to be zero)
static double held_bound_slack(double z, double cx, double l, double u) {
  if (z > 0.0) return u - cx;
  if (z < 0.0) return cx - l;
  return 0.0;
}

// ProxSuite's loops capped at about `total` inner iterations in all: max_iter outer loops of at most
// max_iter_in + 1 inner ones each, within the settings' own caps
static void cap_iterations(pq::Settings<double>& s, const SolverSettings& cfg, double total) {
  const double full = static_cast<double>(cfg.max_iter) * (cfg.max_iter_in + 1);
  if (!(total < full)) {
    s.max_iter = cfg.max_iter;
    s.max_iter_in = cfg.max_iter_in;
    return;
  }
  // a solve of the library's stacks takes about one inner iteration per outer one: many outer loops, short
  // inner ones. The inner cap is fixed (not derived from the time): twin controllers given the same inputs
  // then take the same iterations — the answers stay bit for bit the same — unless the outer cap binds.
  const long K = std::max(1L, static_cast<long>(total));
  const long inner = std::min(3L, static_cast<long>(cfg.max_iter_in));
  s.max_iter_in = inner;
  s.max_iter = std::clamp(K / (inner + 1), 1L, static_cast<long>(cfg.max_iter));
}

bool ProxQP::solve(const Eigen::Ref<const RowMatrixXd>& H, const Eigen::Ref<const VectorXd>& g,
                   const Eigen::Ref<const RowMatrixXd>& A, const Eigen::Ref<const VectorXd>& b,
                   const Eigen::Ref<const RowMatrixXd>& C, const Eigen::Ref<const VectorXd>& l,
                   const Eigen::Ref<const VectorXd>& u, double time_limit) {
  const double t_start = std::isfinite(time_limit) ? steady_seconds() : 0.0;
  Impl& k = *impl_;
  const int n = static_cast<int>(H.rows()), m_eq = static_cast<int>(A.rows()), m_in = static_cast<int>(C.rows());
  const bool has_eq = m_eq > 0, has_in = m_in > 0;
  using Guess = pq::InitialGuessStatus;
  const Guess warm = settings.warm_start ? Guess::WARM_START_WITH_PREVIOUS_RESULT : Guess::NO_INITIAL_GUESS;
  auto& qp = k.qp;
  const bool same_qp = qp && n == k.n && m_eq == k.m_eq && m_in == k.m_in;
  // the previous solve's active set, solved exactly: the answer when it is this QP's optimum
  bool guessed = false;
  // ProxSuite's (warm) start at the guess
  auto start_at_guess = [&] {
    qp->results.x = k.gx;
    if (has_eq) qp->results.y = k.gy;
    if (has_in) qp->results.z.head(m_in) = k.gz;
  };
  if (same_qp && k.has_prev && k.use_guess) {
    ++guess_tries;
    guessed = k.guess.solve(H, g, A, b, C, l, u, k.z, settings.eps_abs, k.gx, k.gy, k.gz,
                            settings.active_set_updates);
    if (guessed) guess_updates += k.guess.last_updates();
    if (guessed && !settings.confirm_with_proxsuite) {
      ++guess_hits;
      k.x = k.gx;
      k.y = k.gy;
      k.z = k.gz;
      start_at_guess();  // ProxSuite's next warm start (when the active set changes) begins here
      status_ = "ACTIVE_SET_SOLVED";
      iterations_ = 0;
      return true;
    }
  }
  if (!same_qp) {
    k.n = n, k.m_eq = m_eq, k.m_in = m_in;
    qp.reset(new pq::dense::QP<double>(n, m_eq, m_in));
    auto& s = qp->settings;
    s.eps_abs = settings.eps_abs;
    s.eps_rel = 0.0;
    s.max_iter = settings.max_iter;
    s.max_iter_in = settings.max_iter_in;
    s.default_rho = settings.rho;
    s.verbose = false;
    s.compute_timings = false;
    if (settings.eps_infeasible >= 0) s.eps_primal_inf = s.eps_dual_inf = settings.eps_infeasible;
    if (!settings.detect_dual_infeasible) s.eps_dual_inf = 0.0;
    s.eps_duality_gap_abs = settings.eps_abs;  // the duality gap test of cold solves (below)
    s.eps_duality_gap_rel = 0.0;
    s.initial_guess = warm;
    k.guess.resize(n, m_eq, m_in);
    k.use_guess = uses_active_set_guess(settings, n);
    k.has_prev = false;
    if (has_eq && has_in)
      qp->init(H, g, A, b, C, l, u);
    else if (has_eq)
      qp->init(H, g, A, b, proxsuite::nullopt, proxsuite::nullopt, proxsuite::nullopt);
    else if (has_in)
      qp->init(H, g, proxsuite::nullopt, proxsuite::nullopt, C, l, u);
    else
      qp->init(H, g, proxsuite::nullopt, proxsuite::nullopt, proxsuite::nullopt, proxsuite::nullopt,
               proxsuite::nullopt);
  } else {
    const bool pre = settings.update_preconditioner;
    if (has_eq && has_in)
      qp->update(H, g, A, b, C, l, u, pre);
    else if (has_eq)
      qp->update(H, g, A, b, proxsuite::nullopt, proxsuite::nullopt, proxsuite::nullopt, pre);
    else if (has_in)
      qp->update(H, g, proxsuite::nullopt, proxsuite::nullopt, C, l, u, pre);
    else
      qp->update(H, g, proxsuite::nullopt, proxsuite::nullopt, proxsuite::nullopt, proxsuite::nullopt,
                 proxsuite::nullopt, pre);
  }
  if (guessed) {  // confirm_with_proxsuite: ProxSuite starts from the guess (and accepts it at iteration 0)
    start_at_guess();
  } else if (settings.warm_start && k.has_prev && has_in) {
    // ProxSuite's stopping test reads the primal and dual residuals, not complementarity: from the previous
    // solution, a row whose bound was loosened since (a contact activated, f_max raised) keeps a multiplier
    // that still zeroes the dual residual, and the old x would be returned at iteration 0. Start instead from
    // the multipliers of the rows still at their bound.
    auto z = qp->results.z.head(m_in);
    k.cx.noalias() = C * qp->results.x;
    const double tol = settings.eps_abs;
    for (int i = 0; i < m_in; ++i)
      if (held_bound_slack(z[i], k.cx[i], l[i], u[i]) > tol) z[i] = 0.0;
  }
  // ProxSuite stops on the primal and dual residuals alone. From a cold start after an update it can meet
  // both at iteration 1 with multipliers of the wrong sign on rows away from their bound: a feasible point
  // that is not the optimum (the peers' S2 with warm_start off: 116 of 2000 ticks, the contact force 7e-4 N
  // instead of 11 N). Cold solves also test the duality gap (within eps_abs). Warm solves start from the
  // previous optimum's multipliers, cleaned above, and need it only when their answer breaks complementarity
  // (tested after the solve, below): on every solve it changes the answers of s2 and s3 by < 3e-9 in the
  // objective and on s3 doubles their iterations (1.0 → 2.0 a solve, +15 µs).
  const bool cold = !settings.warm_start || !k.has_prev;  // (a new QP object has no previous solution)
  qp->settings.check_duality_gap = cold;
  // the iterations the time left allows, from the measured time of one iteration (Talos: 28 µs at n + m = 124 on
  // a feasible QP, up to 125 µs on an infeasible one; its relaxed QP 100–220 µs at n + m = 254). Before this
  // solver has measured one: a prior of 2e-9 (n + m)² s, at most kFirstSolveIterations — except for this
  // solver's very first solve, which gets kFirstSolveCap iterations whatever the time (the first tick is the one
  // the time budget does not bound; a time-derived cap there made the first answer depend on the machine's
  // speed: an ill-conditioned first QP — a strict level with few rows, ~490 inner iterations on Talos — was
  // solved or held at random).
  const bool limited = std::isfinite(time_limit);
  double this_qp = 0.0;  // the time of one iteration on this very QP (after its first solve)
  const double prior = 2e-9 * double(n + m_eq + m_in) * double(n + m_eq + m_in) + 1e-7;
  auto iterations_left = [&] {
    if (!limited) return std::numeric_limits<double>::infinity();
    const bool measured = sec_per_iter > 0.0 || this_qp > 0.0;
    // (85 %: an iteration's time varies — a factorisation when the active set changes — and must not overrun)
    if (!measured && first_solve_) return double(kFirstSolveCap);
    const double per_iter = measured ? std::max(sec_per_iter, this_qp) : prior;
    const double k = 0.85 * (time_limit - (steady_seconds() - t_start)) / per_iter;
    return measured ? k : std::min(k, double(kFirstSolveIterations));
  };
  // one ProxSuite solve within the time left; false if not even one iteration fits
  long total_iter = 0;
  auto solve_capped = [&](double iters) {
    cap_iterations(qp->settings, settings, iters);
    const double t0 = steady_seconds();
    qp->solve();
    first_solve_ = false;  // (a retry is capped by the time measured here)
    const double dt = steady_seconds() - t0;
    const double it = static_cast<double>(qp->results.info.iter);
    total_iter += static_cast<long>(it);
    if (it >= 1.0) {  // the time of one iteration, the solve's fixed cost shared out (an over-estimate: safe)
      const double measured = dt / it;
      this_qp = measured;
      sec_per_iter = sec_per_iter > 0.0 ? 0.8 * sec_per_iter + 0.2 * measured : measured;
    }
  };
  auto run = [&](double iters) {  // (unlimited: iters is infinite, the settings' own caps)
    if (!(iters >= 1.0)) return false;
    solve_capped(iters);
    return true;
  };
  bool ok = false;
  if (run(iterations_left())) {
    ok = qp->results.info.status == pq::QPSolverOutput::PROXQP_SOLVED;
    status_ = status_name(qp->results.info.status);
  } else {
    status_ = "TIME_BUDGET_EXCEEDED";
  }
  if (guessed && ok && qp->results.info.iter == 0) ++guess_hits;
  if (ok && !cold && !guessed && has_in) {
    // Warm solves stop on the residuals alone (above). They can also end, a few iterations after a switch, at
    // a point whose multipliers zero the dual residual while their rows are off their bounds: not the optimum
    // (a trot's landing feet held at f_min through their whole activation ramp, then a jump to the optimum
    // at its end). Complementarity, Σ |z_i| · (the distance of row i from the bound z_i's sign names), is the
    // duality gap such a point leaves; above eps_abs, the solve goes on with ProxSuite's duality-gap test.
    k.cx.noalias() = C * qp->results.x;
    const auto z = qp->results.z.head(m_in);
    double gap = 0.0;
    for (int i = 0; i < m_in; ++i) gap += std::abs(z[i]) * held_bound_slack(z[i], k.cx[i], l[i], u[i]);
    if (!(gap <= settings.eps_abs)) {
      ++gap_resolves;
      qp->settings.check_duality_gap = true;
      const bool ran = run(iterations_left());
      qp->settings.check_duality_gap = false;
      ok = ran && qp->results.info.status == pq::QPSolverOutput::PROXQP_SOLVED;
      status_ = ran ? status_name(qp->results.info.status) : "TIME_BUDGET_EXCEEDED";
    }
  }
  if (!ok && settings.warm_start && iterations_left() >= kMinRetryIterations) {
    // a warm start far from the answer can end in a false "primal infeasible": retry once cold
    const std::string first = status_;
    qp->settings.initial_guess = Guess::NO_INITIAL_GUESS;
    qp->settings.check_duality_gap = true;
    const bool ran = run(iterations_left());
    qp->settings.initial_guess = warm;
    ++cold_retries;
    ok = ran && qp->results.info.status == pq::QPSolverOutput::PROXQP_SOLVED;
    status_ = ok ? status_name(qp->results.info.status) : first + ", cold retry " + status_name(qp->results.info.status);
  } else if (!ok && settings.warm_start) {
    status_ += ", no time for the cold retry";
  }
  iterations_ = static_cast<int>(total_iter);
  k.has_prev = ok;
  k.x = qp->results.x;
  k.y = qp->results.y;
  k.z = qp->results.z.head(m_in);  // with has_prev: the multipliers the next guess holds
  return ok;
}

}  // namespace qposc
