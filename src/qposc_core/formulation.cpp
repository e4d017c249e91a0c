#include "formulation.hpp"

#include "model.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace qposc {

Formulation::Formulation(const ModelSizes& m, std::vector<std::shared_ptr<Task>> tasks,
                         std::vector<std::shared_ptr<Contact>> contacts_, bool reduced_, double regularization_)
    : reduced(reduced_), sizes(m), regularization(regularization_), contacts(std::move(contacts_)) {
  for (auto& c : contacts) {
    c->lam0 = nlam;
    nlam += c->dim;
    c->J.setZero(c->dim, m.nv);
    c->J6.setZero(6, m.nv);
    if (c->last_lambda.size() != c->dim) c->last_lambda.setZero(c->dim);
  }
  lam_off = reduced ? m.nv : m.nv + m.na;
  n = lam_off + nlam;
  m_dyn = reduced ? m.nu : m.nv;
  // layout: soft tasks (cost rows), then hard tasks (equalities after the dynamics rows), then constraints
  int r_eq = m_dyn, r_in = 0;
  for (auto& t : tasks) {
    Item it;
    it.task = t;
    it.role = t->is_constraint() ? ROLE_CONSTRAINT : (t->hard ? ROLE_HARD : ROLE_SOFT);
    it.tau_rows = t->tau_identity || t->A_tau.size() > 0;
    it.constant = t->constant && !(reduced && it.tau_rows);
    if (t->A.size() && (t->A.rows() != t->dim || t->A.cols() != m.nv))
      throw std::invalid_argument(t->name + ": A must be dim × nv");
    if (t->A_lam.size() && (t->A_lam.rows() != t->dim || t->A_lam.cols() != nlam))
      throw std::invalid_argument(t->name + ": A_lam must be dim × nλ = " + std::to_string(t->dim) + " × " +
                                  std::to_string(nlam));
    for (const LambdaBlock& L : t->lam) {
      bool known = false;
      for (auto& c : contacts) known = known || c == L.contact;
      if (!known) throw std::invalid_argument(t->name + ": rows on the λ of a contact that is not in the stack");
    }
    if (it.role == ROLE_HARD) {
      it.row = r_eq;
      r_eq += t->dim;
    } else if (it.role == ROLE_CONSTRAINT) {
      it.row = r_in;
      r_in += t->dim;
    } else {
      m_cost += t->dim;
    }
    it.rhs.setZero(t->dim);
    items.push_back(std::move(it));
  }
  // strict levels of the soft tasks
  for (const Item& it : items)
    if (it.role == ROLE_SOFT) {
      const int lv = it.task->level;
      if (lv < 1) throw std::invalid_argument(it.task->name + ": a soft task's level must be >= 1");
      if (std::find(level_values.begin(), level_values.end(), lv) == level_values.end()) level_values.push_back(lv);
    }
  std::sort(level_values.begin(), level_values.end());
  nlevels = std::max<int>(1, static_cast<int>(level_values.size()));
  item_level.assign(items.size(), -1);
  level_tasks.assign(nlevels, std::string());
  std::vector<int> level_rows(nlevels, 0);
  for (size_t i = 0; i < items.size(); ++i)
    if (items[i].role == ROLE_SOFT) {
      const int k = static_cast<int>(std::find(level_values.begin(), level_values.end(), items[i].task->level) -
                                     level_values.begin());
      item_level[i] = k;
      items[i].row = level_rows[k];
      level_rows[k] += items[i].task->dim;
      level_tasks[k] += (level_tasks[k].empty() ? "" : ", ") + items[i].task->name;
    }
  if (nlevels > 1)
    for (int k = 0; k < nlevels; ++k) {
      R_lvl.emplace_back(RowMatrixXd::Zero(level_rows[k], n));
      r_lvl.emplace_back(VectorXd::Zero(level_rows[k]));
      s_lvl.emplace_back(VectorXd::Zero(level_rows[k]));
    }
  m_eq = r_eq;
  m_in = r_in;
  H.setZero(n, n);
  g.setZero(n);
  A.setZero(m_eq, n);
  b.setZero(m_eq);
  C.setZero(m_in, n);
  l.setZero(m_in);
  u.setZero(m_in);
  Jc.setZero(nlam, m.nv);
  eq_relaxable.assign(m_eq, false);
  in_relaxable.assign(m_in, false);
  for (Item& it : items) {
    const Task& t = *it.task;
    if (it.role == ROLE_HARD)
      for (int r = 0; r < t.dim; ++r) eq_relaxable[it.row + r] = t.relaxable;
    if (it.role == ROLE_CONSTRAINT)
      for (int r = 0; r < t.dim; ++r) in_relaxable[it.row + r] = t.relaxable;
  }
  if (!reduced)  // the dynamics rows' τ columns: −Sᵀ
    for (int j = 0; j < m.na; ++j) A(m.nu + j, m.nv + j) = -1.0;
  // constant equality and inequality rows (and the constant rows of the strict levels), once
  for (size_t i = 0; i < items.size(); ++i) {
    Item& it = items[i];
    if (!it.constant) continue;
    if (it.role == ROLE_SOFT && nlevels == 1) continue;
    blocks(it, nullptr, scratch_);
    put_rows(it, it.role == ROLE_SOFT ? R_lvl[item_level[i]] : it.role == ROLE_HARD ? A : C);
  }
  stack_constants();
}

// the column blocks of an item's rows over x at this tick (kin: nullptr for constant rows)
void Formulation::blocks(Item& it, Kinematics* kin, std::vector<Block>& out) {
  out.clear();
  Task& t = *it.task;
  const int nv = sizes.nv, na = sizes.na;
  if (it.tau_rows && reduced) {  // τ = M_a q̈ + h_a − J_aᵀ λ
    const auto Ma = kin->M().bottomRows(na);
    if (t.tau_identity) {
      it.Aq = Ma;
      if (nlam) it.Alam = -Jc.rightCols(na).transpose();
    } else {
      it.Aq.noalias() = t.A_tau * Ma;
      if (t.A.size()) it.Aq += t.A;
      if (nlam) it.Alam.noalias() = -t.A_tau * Jc.rightCols(na).transpose();
    }
    out.push_back({0, &it.Aq});
    if (nlam) out.push_back({lam_off, &it.Alam});
  } else {
    if (t.A.size()) out.push_back({0, &t.A});
    if (it.tau_rows) out.push_back({nv, &t.A_tau});  // full: the τ columns (A_tau = I for tau_identity rows)
  }
  for (const LambdaBlock& L : t.lam) out.push_back({lam_off + L.contact->lam0, &L.B});
  if (t.A_lam.size()) out.push_back({lam_off, &t.A_lam});
  it.c0 = n;
  it.c1 = 0;
  for (const Block& bl : out) {
    it.c0 = std::min(it.c0, bl.col);
    it.c1 = std::max(it.c1, bl.col + static_cast<int>(bl.B->cols()));
  }
  if (it.c1 <= it.c0) it.c0 = it.c1 = 0;
}

void Formulation::rows_times(int level, const MatrixXd& N, MatrixXd& out) const {
  const RowMatrixXd& Q = level < 0 ? C : R_lvl[level];
  out.resize(Q.rows(), N.cols());
  for (size_t i = 0; i < items.size(); ++i) {
    const Item& it = items[i];
    if (level < 0 ? it.role != ROLE_CONSTRAINT : item_level[i] != level) continue;
    const int dim = it.task->dim;
    if (it.c1 > it.c0)
      out.middleRows(it.row, dim).noalias() = Q.block(it.row, it.c0, dim, it.c1 - it.c0) * N.middleRows(it.c0, it.c1 - it.c0);
    else
      out.middleRows(it.row, dim).setZero();
  }
}

void Formulation::stack_constants() {
  H_const_ = regularization * RowMatrixXd::Identity(n, n);
  for (size_t i = 0; i < items.size(); ++i) {
    Item& it = items[i];
    if (!it.constant || it.role != ROLE_SOFT || item_level[i] != 0) continue;
    RowMatrixXd& Hc = H_const_;
    const double w = it.task->weight;
    blocks(it, nullptr, scratch_);
    for (const Block& bi : scratch_)
      for (const Block& bj : scratch_)
        Hc.block(bi.col, bj.col, bi.B->cols(), bj.B->cols()).noalias() += w * bi.B->transpose() * *bj.B;
    it.weight_seen = w;
  }
}

// the scratch_ blocks of an item (blocks()) as its rows of Q: Q's rows it.row … it.row + dim − 1, zeroed first
void Formulation::put_rows(const Item& it, RowMatrixXd& Q) {
  auto rows = Q.middleRows(it.row, it.task->dim);
  rows.setZero();
  for (const Block& bl : scratch_) rows.middleCols(bl.col, bl.B->cols()) += *bl.B;
}

// A_τ h_a (h_a for τ rows themselves): what the right-hand side of a τ row loses when τ is eliminated
const VectorXd& Formulation::tau_shift(Item& it, const VectorXd& h) {
  const Task& t = *it.task;
  if (t.tau_identity)
    it.shift = h.tail(sizes.na);
  else
    it.shift.noalias() = t.A_tau * h.tail(sizes.na);
  return it.shift;
}

void Formulation::update_contacts(Kinematics& kin) {
  for (auto& c : contacts) {  // λ columns and motion rows share them
    c->update_jacobian(kin);
    Jc.middleRows(c->lam0, c->dim) = c->J;
  }
}

void Formulation::assemble(Kinematics& kin) {
  const MatrixXd& M = kin.M();
  const VectorXd& h = kin.h();
  const int nv = sizes.nv, na = sizes.na;
  for (size_t i = 0; i < items.size(); ++i)  // (levels below the first read their weights each tick)
    if (items[i].constant && items[i].role == ROLE_SOFT && item_level[i] == 0 &&
        items[i].task->weight != items[i].weight_seen) {
      stack_constants();
      break;
    }
  H = H_const_;
  g.setZero();
  for (size_t i = 0; i < items.size(); ++i) {
    Item& it = items[i];
    Task& t = *it.task;
    if (it.role != ROLE_CONSTRAINT && t.hard != (it.role == ROLE_HARD))  // the layout would be wrong
      throw std::logic_error(t.name + ": switched between hard and soft without a new layout (osc.Controller "
                                      "re-layouts when task.hard is set)");
    const bool corr = it.tau_rows && reduced;  // the rhs loses A_τ h_a
    if (it.role == ROLE_SOFT) {
      const int k = item_level[i];
      if (k > 0) {  // a level below the first: its rows, right-hand side and √weight (its cost is built per level)
        if (!it.constant) {
          blocks(it, &kin, scratch_);
          put_rows(it, R_lvl[k]);
        }
        auto r = r_lvl[k].segment(it.row, t.dim);
        r = t.b;
        if (corr) r -= tau_shift(it, h);
        s_lvl[k].segment(it.row, t.dim).setConstant(std::sqrt(t.weight));
        continue;
      }
      RowMatrixXd& Hk = H;
      VectorXd& gk = g;
      if (it.constant) {  // w AᵀA is in H_const (and its rows in R_lvl)
        blocks(it, nullptr, scratch_);
        for (const Block& bl : scratch_)
          gk.segment(bl.col, bl.B->cols()).noalias() -= t.weight * bl.B->transpose() * t.b;
        continue;
      }
      blocks(it, &kin, scratch_);
      if (nlevels > 1) put_rows(it, R_lvl[0]);  // the rows the levels below must keep
      const double w = t.weight;
      if (corr) it.rhs = t.b - tau_shift(it, h);
      const VectorXd& rhs = corr ? it.rhs : t.b;
      for (size_t a = 0; a < scratch_.size(); ++a) {
        const Block& bi = scratch_[a];
        const int ni = static_cast<int>(bi.B->cols());
        Hk.block(bi.col, bi.col, ni, ni).noalias() += w * bi.B->transpose() * *bi.B;
        for (size_t c = a + 1; c < scratch_.size(); ++c) {
          const Block& bj = scratch_[c];
          const int nj = static_cast<int>(bj.B->cols());
          Hk.block(bi.col, bj.col, ni, nj).noalias() += w * bi.B->transpose() * *bj.B;
          Hk.block(bj.col, bi.col, nj, ni).noalias() += w * bj.B->transpose() * *bi.B;
        }
        gk.segment(bi.col, ni).noalias() -= w * bi.B->transpose() * rhs;
      }
      continue;
    }
    // equality or inequality rows
    const bool hard = it.role == ROLE_HARD;
    RowMatrixXd& Q = hard ? A : C;
    if (!it.constant) {
      blocks(it, &kin, scratch_);
      put_rows(it, Q);
    }
    if (hard) {
      b.segment(it.row, t.dim) = t.b;
      if (corr) b.segment(it.row, t.dim) -= tau_shift(it, h);
    } else {
      l.segment(it.row, t.dim) = t.lower;
      u.segment(it.row, t.dim) = t.upper;
      if (corr) {
        const VectorXd& shift = tau_shift(it, h);
        l.segment(it.row, t.dim) -= shift;
        u.segment(it.row, t.dim) -= shift;
      }
    }
  }
  if (m_dyn) {  // the dynamics rows: the base rows (reduced) or all of them (full)
    A.topLeftCorner(m_dyn, nv) = M.topRows(m_dyn);
    if (nlam) A.block(0, lam_off, m_dyn, nlam) = -Jc.leftCols(m_dyn).transpose();
    b.head(m_dyn) = -h.head(m_dyn);
  }
}

void Formulation::torque(const VectorXd& x, Kinematics& kin, Eigen::Ref<VectorXd> tau) const {
  const int nv = sizes.nv, na = sizes.na;
  if (!reduced) {
    tau = x.segment(nv, na);
    return;
  }
  tau = kin.h().tail(na);
  tau.noalias() += kin.M().bottomRows(na) * x.head(nv);
  if (nlam) tau.noalias() -= Jc.rightCols(na).transpose() * x.tail(nlam);
}

void Formulation::extract(const VectorXd& x, Kinematics& kin, Eigen::Ref<VectorXd> qdd, Eigen::Ref<VectorXd> tau,
                          Eigen::Ref<VectorXd> lam) const {
  qdd = x.head(sizes.nv);
  if (nlam) lam = x.tail(nlam);
  torque(x, kin, tau);
}

}  // namespace qposc
