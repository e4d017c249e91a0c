#include "formulation.hpp"

#include "model.hpp"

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
  // constant equality and inequality rows, once
  for (Item& it : items) {
    if (!it.constant || it.role == ROLE_SOFT) continue;
    blocks(it, nullptr, scratch_);
    RowMatrixXd& Q = it.role == ROLE_HARD ? A : C;
    for (const Block& bl : scratch_) Q.block(it.row, bl.col, bl.B->rows(), bl.B->cols()) += *bl.B;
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
}

void Formulation::stack_constants() {
  H_const_ = regularization * RowMatrixXd::Identity(n, n);
  for (Item& it : items) {
    if (!it.constant || it.role != ROLE_SOFT) continue;
    const double w = it.task->weight;
    blocks(it, nullptr, scratch_);
    for (const Block& bi : scratch_)
      for (const Block& bj : scratch_)
        H_const_.block(bi.col, bj.col, bi.B->cols(), bj.B->cols()).noalias() += w * bi.B->transpose() * *bj.B;
    it.weight_seen = w;
  }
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
  for (const Item& it : items)
    if (it.constant && it.role == ROLE_SOFT && it.task->weight != it.weight_seen) {
      stack_constants();
      break;
    }
  H = H_const_;
  g.setZero();
  for (Item& it : items) {
    Task& t = *it.task;
    if (it.role != ROLE_CONSTRAINT && t.hard != (it.role == ROLE_HARD))  // the layout would be wrong
      throw std::logic_error(t.name + ": switched between hard and soft without a new layout (osc.Controller "
                                      "re-layouts when task.hard is set)");
    const bool corr = it.tau_rows && reduced;  // the rhs loses A_τ h_a
    if (it.role == ROLE_SOFT) {
      if (it.constant) {  // w AᵀA is in H_const
        blocks(it, nullptr, scratch_);
        for (const Block& bl : scratch_)
          g.segment(bl.col, bl.B->cols()).noalias() -= t.weight * bl.B->transpose() * t.b;
        continue;
      }
      blocks(it, &kin, scratch_);
      const double w = t.weight;
      if (corr) {
        it.rhs = t.b;
        if (t.tau_identity)
          it.rhs -= h.tail(na);
        else
          it.rhs.noalias() -= t.A_tau * h.tail(na);
      }
      const VectorXd& rhs = corr ? it.rhs : t.b;
      for (size_t i = 0; i < scratch_.size(); ++i) {
        const Block& bi = scratch_[i];
        const int ni = static_cast<int>(bi.B->cols());
        H.block(bi.col, bi.col, ni, ni).noalias() += w * bi.B->transpose() * *bi.B;
        for (size_t j = i + 1; j < scratch_.size(); ++j) {
          const Block& bj = scratch_[j];
          const int nj = static_cast<int>(bj.B->cols());
          H.block(bi.col, bj.col, ni, nj).noalias() += w * bi.B->transpose() * *bj.B;
          H.block(bj.col, bi.col, nj, ni).noalias() += w * bj.B->transpose() * *bi.B;
        }
        g.segment(bi.col, ni).noalias() -= w * bi.B->transpose() * rhs;
      }
      continue;
    }
    // equality or inequality rows
    const bool hard = it.role == ROLE_HARD;
    RowMatrixXd& Q = hard ? A : C;
    if (!it.constant) {
      blocks(it, &kin, scratch_);
      auto rows = Q.middleRows(it.row, t.dim);
      rows.setZero();
      for (const Block& bl : scratch_) rows.middleCols(bl.col, bl.B->cols()) += *bl.B;
    }
    if (corr) {
      if (t.tau_identity)
        it.rhs = h.tail(na);
      else
        it.rhs.noalias() = t.A_tau * h.tail(na);
    }
    if (hard) {
      b.segment(it.row, t.dim) = t.b;
      if (corr) b.segment(it.row, t.dim) -= it.rhs;
    } else {
      l.segment(it.row, t.dim) = t.lower;
      u.segment(it.row, t.dim) = t.upper;
      if (corr) {
        l.segment(it.row, t.dim) -= it.rhs;
        u.segment(it.row, t.dim) -= it.rhs;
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
