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
// iteration 0 from it would return it as it stands. Nothing is allocated per call once resize() has run.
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
    eq_.reserve(m_eq);
    fixed_.reserve(m_in);
  }

  int n() const { return n_; }
  int m_eq() const { return m_eq_; }
  int m_in() const { return m_in_; }

  // z_prev: the previous solution's inequality multipliers (> tol: held at u; < −tol: held at l);
  // tol also bounds the violation of the rows outside W. On success fills x (n), y (m_eq), z (m_in)
  // and returns true.
  template <class M, class V>
  bool solve(const M& H, const V& g, const M& A, const V& b, const M& C, const V& l, const V& u,
             const VectorXd& z_prev, double tol, VectorXd& x, VectorXd& y, VectorXd& z) {
    rows_.clear();
    upper_.clear();
    fixed_.clear();
    for (int i = 0; i < m_in_; ++i) {
      if (z_prev[i] > tol && std::isfinite(u[i])) {
        rows_.push_back(i);
        upper_.push_back(true);
        fixed_.push_back(l[i] == u[i]);
      } else if (z_prev[i] < -tol && std::isfinite(l[i])) {
        rows_.push_back(i);
        upper_.push_back(false);
        fixed_.push_back(l[i] == u[i]);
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
    const int me = static_cast<int>(eq_.size());
    const int nw = static_cast<int>(rows_.size());
    const int m = me + nw;
    if (m > n_) return false;  // more active rows than variables: degenerate
    for (int k = 0; k < me; ++k) {
      AW_.row(k) = A.row(eq_[k]);
      bW_[k] = b[eq_[k]];
    }
    for (int k = 0; k < nw; ++k) {
      const int i = rows_[k];
      AW_.row(me + k) = C.row(i);
      bW_[me + k] = upper_[k] ? u[i] : l[i];
    }
    L_ = H;
    Eigen::LLT<Eigen::Ref<MatrixXd>> llt(L_);  // in place
    if (llt.info() != Eigen::Success) return false;
    const auto Lh = llt.matrixL();
    auto Aw = AW_.topRows(m);
    auto G = G_.leftCols(m);
    auto yw = y_.head(m);
    h_ = g;
    Lh.solveInPlace(h_);  // h = L⁻¹ g
    double r2max = 0.0;   // max |b_W − A_W x| of the answer
    if (m > 0) {
      G = Aw.transpose();
      Lh.solveInPlace(G);  // G = L⁻¹ A_Wᵀ
      auto S = S_.topLeftCorner(m, m);
      S.noalias() = G.transpose() * G;
      Eigen::LLT<Eigen::Ref<MatrixXd>> lls(S);
      if (lls.info() != Eigen::Success) return false;
      // rows of W (nearly) dependent on each other: leave the problem to ProxSuite
      const auto d = S.diagonal().cwiseAbs();
      if (!(d.minCoeff() > kDependentRowsRatio * d.maxCoeff())) return false;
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
    if (!x.allFinite() || !yw.allFinite()) return false;
    // the primal and dual residuals of the answer within tol
    r1_ = g;
    r1_.noalias() += H * x;
    if (m > 0) {
      if (!(r2max <= tol)) return false;
      r1_.noalias() += Aw.transpose() * yw;
    }
    if (!(r1_.cwiseAbs().maxCoeff() <= tol)) return false;
    z.setZero(m_in_);
    for (int k = 0; k < nw; ++k) {
      const int i = rows_[k];
      const double zi = yw[me + k];
      // this row would leave W (a row with l = u, an equality, holds whatever its multiplier's sign)
      if (!fixed_[k] && (upper_[k] ? !(zi > 0.0) : !(zi < 0.0))) return false;
      z[i] = zi;
    }
    for (int i = 0; i < m_in_; ++i) {
      if (z[i] != 0.0) continue;
      const double c = C.row(i).dot(x);
      if (c > u[i] + tol || c < l[i] - tol) return false;  // this row would enter W
    }
    y.setZero(m_eq_);
    for (int k = 0; k < me; ++k) y[eq_[k]] = yw[k];
    return true;
  }

 private:
  int n_ = 0, m_eq_ = 0, m_in_ = 0;
  MatrixXd L_, G_, S_, AW_;
  VectorXd bW_, y_, dy_, r2_, h_, r1_;
  std::vector<int> rows_;
  std::vector<bool> upper_;
  std::vector<int> eq_;  // the equality rows in W (the nonzero ones)
  std::vector<bool> fixed_;  // rows of W with l = u
};

}  // namespace qposc
