// The active-set guess: the previous tick's active set, solved exactly (tests/oracles/active_set_guess.py is
// its readable numpy oracle).
//
// For   min ½ xᵀH x + gᵀx   s.t.   A x = b,   l ≤ C x ≤ u   (H positive definite)
// and a working set W of inequality rows, each held at one bound (the rows whose multiplier
// z_prev was beyond ±tol at the previous tick: z > tol at u, z < −tol at l; ProxSuite leaves
// multipliers of 1e-17 and less on inactive rows), solve the KKT system
//
//     [ H    A_Wᵀ ] [ x ]   [ −g  ]
//     [ A_W  0    ] [ y ] = [ b_W ]        A_W = [A; C_W],  b_W = [b; bound_W]
//
// through the Schur complement S = A_W H⁻¹ A_Wᵀ (Cholesky of H, then of S), with one step of
// iterative refinement when A_W x = b_W is off by more than 1e-3 tol. The guess is kept only if it is a
// KKT point of the whole QP within tol, as a solver's convergence test reads it: A_W x = b_W and
// H x + g + A_Wᵀ y = 0 (the multipliers outside W are zero) to tol, every row outside W within
// [l − tol, u + tol], and every multiplier of W of its bound's sign unless the row's l = u (ProxSuite's sign convention:
// H x + g + Aᵀy + Cᵀz = 0, z ≥ 0 at u, z ≤ 0 at l). A kept guess is the QP's optimum: ProxSuite at
// iteration 0 from it would return it as it stands. A W that fails the test can be changed one row at a time
// and solved again (solve's max_updates; the Cholesky of H is reused). Nothing is allocated per call once
// resize() has run.
#pragma once

#include <Eigen/Dense>

#include <cmath>
#include <vector>

namespace qposc {

class ActiveSetGuess {
 public:
  // tests/oracles/active_set_guess.py DEPENDENT_ROWS_RATIO, REFINE_RATIO
  static constexpr double kDependentRowsRatio = 1e-7;  // smallest diag ratio of S's Cholesky factor
  static constexpr double kRefineRatio = 1e-3;         // refine when A_W x − b_W exceeds this × tol

  using MatrixXd = Eigen::MatrixXd;
  using VectorXd = Eigen::VectorXd;

  void resize(int n, int m_eq, int m_in) {
    n_ = n;
    m_eq_ = m_eq;
    m_in_ = m_in;
    const int m = m_eq + m_in;
    L_.resize(n, n);
    G_.resize(n, m);
    S_.resize(m, m);
    AW_.resize(m, n);
    bW_.resize(m);
    y_.resize(m);
    dy_.resize(m);
    r2_.resize(m);
    h_.resize(n);
    r1_.resize(n);
    rows_.reserve(m_in);
    upper_.reserve(m_in);
    in_w_.reserve(m_in);
    eq_.reserve(m_eq);
    fixed_.reserve(m_in);
  }

  int n() const { return n_; }
  int m_eq() const { return m_eq_; }
  int m_in() const { return m_in_; }

  // z_prev: the previous solution's inequality multipliers (> tol: held at u; < −tol: held at l);
  // tol also bounds the violation of the rows outside W. On success fills x (n), y (m_eq), z (m_in)
  // and returns true. With max_updates > 0, a working set that fails the test is changed by one row and solved
  // again, up to max_updates times: the row outside W furthest beyond a bound enters it at that bound, or, if
  // none, the row of W whose multiplier has the most wrong sign leaves it (an active-set method's step,
  // without its line search: a contact switch changes a row or two, which ProxSuite would otherwise find in
  // a full solve). Whatever the path, an answer is returned only when it passes the whole KKT test above: it
  // is the QP's optimum.
  template <class M, class V>
  bool solve(const M& H, const V& g, const M& A, const V& b, const M& C, const V& l, const V& u,
             const VectorXd& z_prev, double tol, VectorXd& x, VectorXd& y, VectorXd& z, int max_updates = 0) {
    rows_.clear();
    upper_.clear();
    fixed_.clear();
    for (int i = 0; i < m_in_; ++i) {
      if (z_prev[i] > tol && std::isfinite(u[i])) {
        hold(i, true, l, u);
      } else if (z_prev[i] < -tol && std::isfinite(l[i])) {
        hold(i, false, l, u);
      }
    }
    // equality rows that are all zero (a released contact's motion rows, 0 = 0, which keep the QP's size) are
    // left out of W: they would make S singular (the guess would fail on every tick of a swing); they hold if
    // their b is within tol, and their multiplier is zero
    eq_.clear();
    for (int i = 0; i < m_eq_; ++i) {
      if (A.row(i).cwiseAbs().maxCoeff() > 0.0)
        eq_.push_back(i);
      else if (std::abs(b[i]) > tol)
        return false;
    }
    L_ = H;
    Eigen::LLT<Eigen::Ref<MatrixXd>> llt(L_);  // in place, once for every working set
    if (llt.info() != Eigen::Success) return false;
    h_ = g;
    llt.matrixL().solveInPlace(h_);  // h = L⁻¹ g
    for (int update = 0;; ++update) {
      const Verdict v = solve_working_set(llt, H, g, A, b, C, l, u, tol, x, y, z);
      if (v == Verdict::kOptimal) {
        last_updates_ = update;
        return true;
      }
      if (v == Verdict::kFailed || update >= max_updates) return false;
      // the next working set, one change: the row outside W furthest beyond a bound enters it at that bound;
      // if none, the row of W whose multiplier has the most wrong sign leaves it
      in_w_.assign(m_in_, false);
      for (int i : rows_) in_w_[i] = true;
      int enter = -1;
      bool enter_upper = false;
      double worst_v = tol;
      for (int i = 0; i < m_in_; ++i) {
        if (in_w_[i]) continue;
        const double c = C.row(i).dot(x);
        if (c - u[i] > worst_v) {
          enter = i, enter_upper = true, worst_v = c - u[i];
        } else if (l[i] - c > worst_v) {
          enter = i, enter_upper = false, worst_v = l[i] - c;
        }
      }
      if (enter >= 0) {
        hold(enter, enter_upper, l, u);
        continue;
      }
      const int me = static_cast<int>(eq_.size());
      int leave = -1;
      double worst_z = -1.0;
      for (size_t k = 0; k < rows_.size(); ++k) {
        if (fixed_[k]) continue;
        const double wrong = upper_[k] ? -y_[me + static_cast<int>(k)] : y_[me + static_cast<int>(k)];
        if (wrong >= 0.0 && wrong > worst_z) {
          leave = static_cast<int>(k);
          worst_z = wrong;
        }
      }
      if (leave < 0) return false;  // (a change was asked for: cannot happen)
      rows_.erase(rows_.begin() + leave);
      upper_.erase(upper_.begin() + leave);
      fixed_.erase(fixed_.begin() + leave);
    }
  }

  // the working-set changes the last successful solve made (0: the previous active set was the answer)
  int last_updates() const { return last_updates_; }

 private:
  enum class Verdict { kOptimal, kChange, kFailed };

  template <class V>
  void hold(int i, bool at_upper, const V& l, const V& u) {
    rows_.push_back(i);
    upper_.push_back(at_upper);
    fixed_.push_back(l[i] == u[i]);
  }

  // the KKT solution on the working set (rows_, upper_; eq_), and whether it is the QP's optimum (kOptimal),
  // whether W should change (kChange: a multiplier of the wrong sign or a violated row outside W; y_ then
  // holds W's multipliers and x the point), or whether no answer can come from W (kFailed: degenerate,
  // not finite, residuals beyond tol)
  template <class M, class V>
  Verdict solve_working_set(Eigen::LLT<Eigen::Ref<MatrixXd>>& llt, const M& H, const V& g, const M& A, const V& b,
                            const M& C, const V& l, const V& u, double tol, VectorXd& x, VectorXd& y, VectorXd& z) {
    const int me = static_cast<int>(eq_.size());
    const int nw = static_cast<int>(rows_.size());
    const int m = me + nw;
    if (m > n_) return Verdict::kFailed;  // more active rows than variables: degenerate
    for (int k = 0; k < me; ++k) {
      AW_.row(k) = A.row(eq_[k]);
      bW_[k] = b[eq_[k]];
    }
    for (int k = 0; k < nw; ++k) {
      const int i = rows_[k];
      AW_.row(me + k) = C.row(i);
      bW_[me + k] = upper_[k] ? u[i] : l[i];
    }
    const auto Lh = llt.matrixL();
    auto Aw = AW_.topRows(m);
    auto G = G_.leftCols(m);
    auto yw = y_.head(m);
    double r2max = 0.0;   // max |b_W − A_W x| of the answer
    if (m > 0) {
      G = Aw.transpose();
      Lh.solveInPlace(G);  // G = L⁻¹ A_Wᵀ
      auto S = S_.topLeftCorner(m, m);
      S.noalias() = G.transpose() * G;
      Eigen::LLT<Eigen::Ref<MatrixXd>> lls(S);
      if (lls.info() != Eigen::Success) return Verdict::kFailed;
      // rows of W (nearly) dependent on each other: leave the problem to ProxSuite
      const auto d = S.diagonal().cwiseAbs();
      if (!(d.minCoeff() > kDependentRowsRatio * d.maxCoeff())) return Verdict::kFailed;
      yw.noalias() = -G.transpose() * h_;
      yw -= bW_.head(m);
      lls.solveInPlace(yw);
      x = -h_;
      x.noalias() -= G * yw;
      Lh.transpose().solveInPlace(x);
      // one step of iterative refinement on the unregularised KKT system, unless the rows of W already
      // hold to 1e-3 tol (the Schur complement loses accuracy in A_W x = b_W first, when H is badly
      // conditioned: force regularisations of 1e-5 on whole-body stacks)
      r2_.head(m) = bW_.head(m);
      r2_.head(m).noalias() -= Aw * x;
      r2max = r2_.head(m).cwiseAbs().maxCoeff();
      if (r2max > kRefineRatio * tol) {
        r1_ = -g;
        r1_.noalias() -= H * x;
        r1_.noalias() -= Aw.transpose() * yw;
        Lh.solveInPlace(r1_);
        auto dy = dy_.head(m);
        dy.noalias() = G.transpose() * r1_;
        dy -= r2_.head(m);
        lls.solveInPlace(dy);
        r1_.noalias() -= G * dy;
        Lh.transpose().solveInPlace(r1_);
        x += r1_;
        yw += dy;
        r2_.head(m) = bW_.head(m);  // the refined answer's
        r2_.head(m).noalias() -= Aw * x;
        r2max = r2_.head(m).cwiseAbs().maxCoeff();
      }
    } else {
      x = -h_;
      Lh.transpose().solveInPlace(x);
    }
    if (!x.allFinite() || !yw.allFinite()) return Verdict::kFailed;
    // the primal and dual residuals of the answer within tol
    r1_ = g;
    r1_.noalias() += H * x;
    if (m > 0) {
      if (!(r2max <= tol)) return Verdict::kFailed;
      r1_.noalias() += Aw.transpose() * yw;
    }
    if (!(r1_.cwiseAbs().maxCoeff() <= tol)) return Verdict::kFailed;
    z.setZero(m_in_);
    for (int k = 0; k < nw; ++k) {
      const int i = rows_[k];
      const double zi = yw[me + k];
      // this row would leave W (a row with l = u, an equality, holds whatever its multiplier's sign)
      if (!fixed_[k] && (upper_[k] ? !(zi > 0.0) : !(zi < 0.0))) return Verdict::kChange;
      z[i] = zi;
    }
    for (int i = 0; i < m_in_; ++i) {
      if (z[i] != 0.0) continue;
      const double c = C.row(i).dot(x);
      if (c > u[i] + tol || c < l[i] - tol) return Verdict::kChange;  // this row would enter W
    }
    y.setZero(m_eq_);
    for (int k = 0; k < me; ++k) y[eq_[k]] = yw[k];
    return Verdict::kOptimal;
  }

  int n_ = 0, m_eq_ = 0, m_in_ = 0;
  int last_updates_ = 0;
  std::vector<bool> in_w_;
  MatrixXd L_, G_, S_, AW_;
  VectorXd bW_, y_, dy_, r2_, h_, r1_;
  std::vector<int> rows_;
  std::vector<bool> upper_;
  std::vector<int> eq_;  // the equality rows in W (the nonzero ones)
  std::vector<bool> fixed_;  // rows of W with l = u
};

}  // namespace qposc
