#include "solver.hpp"

#include <proxsuite/proxqp/dense/dense.hpp>

#include "active_set_guess.hpp"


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

bool ProxQP::solve(const Eigen::Ref<const RowMatrixXd>& H, const Eigen::Ref<const VectorXd>& g,
                   const Eigen::Ref<const RowMatrixXd>& A, const Eigen::Ref<const VectorXd>& b,
                   const Eigen::Ref<const RowMatrixXd>& C, const Eigen::Ref<const VectorXd>& l,
                   const Eigen::Ref<const VectorXd>& u) {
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
    guessed = k.guess.solve(H, g, A, b, C, l, u, k.z, settings.eps_abs, k.gx, k.gy, k.gz);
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
      if ((z[i] > 0.0 && k.cx[i] < u[i] - tol) || (z[i] < 0.0 && k.cx[i] > l[i] + tol)) z[i] = 0.0;
  }
  // ProxSuite stops on the primal and dual residuals alone. From a cold start after an update it can meet
  // both at iteration 1 with multipliers of the wrong sign on rows away from their bound: a feasible point
  // that is not the optimum (the peers' S2 with warm_start off: 116 of 2000 ticks, the contact force 7e-4 N
  // instead of 11 N). Cold solves also test the duality gap (within eps_abs). Warm solves start from the
  // previous optimum's multipliers, cleaned above, and do not need it: on s2 and s3 it changes their answers
  // by < 3e-9 in the objective and on s3 doubles their iterations (1.0 → 2.0 a solve, +15 µs).
  const bool cold = !settings.warm_start || !k.has_prev;  // (a new QP object has no previous solution)
  qp->settings.check_duality_gap = cold;
  qp->solve();
  bool ok = qp->results.info.status == pq::QPSolverOutput::PROXQP_SOLVED;
  if (guessed && ok && qp->results.info.iter == 0) ++guess_hits;
  status_ = status_name(qp->results.info.status);
  if (!ok && settings.warm_start) {
    // a warm start far from the answer can end in a false "primal infeasible": retry once cold
    const std::string first = status_;
    qp->settings.initial_guess = Guess::NO_INITIAL_GUESS;
    qp->settings.check_duality_gap = true;
    qp->solve();
    qp->settings.initial_guess = warm;
    ++cold_retries;
    ok = qp->results.info.status == pq::QPSolverOutput::PROXQP_SOLVED;
    status_ = ok ? status_name(qp->results.info.status) : first + ", cold retry " + status_name(qp->results.info.status);
  }
  iterations_ = static_cast<int>(qp->results.info.iter);
  k.has_prev = ok;
  k.x = qp->results.x;
  k.y = qp->results.y;
  k.z = qp->results.z.head(m_in);  // with has_prev: the multipliers the next guess holds
  return ok;
}

}  // namespace qposc
