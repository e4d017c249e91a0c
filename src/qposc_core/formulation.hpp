// The QP of one control tick, stacked from the rows the tasks wrote (it knows no task kind).
//
//     min ½ xᵀ H x + gᵀ x   s.t.   A x = b,   l ≤ C x ≤ u
//
// Physics (λ: wrenches of the environment on the robot, see contact.hpp):
//     M(q) q̈ + h(q, v) = Sᵀ τ + J_cᵀ λ,   S = [0 I] (na × nv), h = C(q, v) v + g(q) + D v.
// A floating base has nu = 6 unactuated rows first: M = [M_u; M_a], h = [h_u; h_a], J_c = [J_u J_a].
//
// "reduced" (default): τ = M_a q̈ + h_a − J_aᵀ λ is eliminated; x = [q̈, λ]. A task row
//     A q̈ + A_τ τ + B λ ≈ b   becomes   (A + A_τ M_a) q̈ + (B − A_τ J_aᵀ) λ ≈ b − A_τ h_a,
//     and the base rows M_u q̈ − J_uᵀ λ = −h_u stay as equalities (none for a fixed base).
// "full": x = [q̈, τ, λ] and the dynamics is the equality [M  −Sᵀ  −J_cᵀ] x = −h.
//
// Cost: ½ (Σ_soft w ‖A_i x − b_i‖² + ε ‖x‖²), i.e. H = ε I + Σ w A_iᵀ A_i and g = −Σ w A_iᵀ b_i.
// Equalities: the dynamics rows, then the hard tasks in order; inequalities: the constraints in order.
// Rows whose blocks never change (Task::constant: posture, limits, force references) are stacked once;
// a soft one's w AᵀA is kept in H_const (refreshed when its weight changes).
//
// Strict priorities: soft tasks carry a level (Task::level, 1, 2, …). With one level the QP above is the
// whole story. With L > 1 the distinct levels, in increasing order, are solved one after the other
// (lexicographic least squares, see Controller::solve_levels): H, g are the first level's cost; every level's
// task rows are stacked in R_k (the rows A_i, which the levels below k keep at level k's optimum), and below the
// first also their right-hand sides r_k and the square roots of their weights s_k: level k's cost is
// ½ ‖s_k ∘ (R_k x − r_k)‖² + ½ ε ‖x‖².
#pragma once

#include "contact.hpp"

#include <memory>
#include <vector>

namespace qposc {

class Kinematics;

enum Role { ROLE_SOFT = 0, ROLE_HARD = 1, ROLE_CONSTRAINT = 2 };

class Formulation {
 public:
  Formulation(const ModelSizes& sizes, std::vector<std::shared_ptr<Task>> tasks,
              std::vector<std::shared_ptr<Contact>> contacts, bool reduced, double regularization);

  // the QP at this tick: after the contacts' Jacobians (update_contacts) and every task's update
  void update_contacts(Kinematics& kin);
  void assemble(Kinematics& kin);
  // (q̈, τ, λ) of a solution x at the state of the last assembly
  void extract(const VectorXd& x, Kinematics& kin, Eigen::Ref<VectorXd> qdd, Eigen::Ref<VectorXd> tau,
               Eigen::Ref<VectorXd> lam) const;
  // τ of a solution (the actuated rows of the dynamics, or the τ columns)
  void torque(const VectorXd& x, Kinematics& kin, Eigen::Ref<VectorXd> tau) const;
  // out = Q N for the inequality rows C (level < 0) or a strict level's rows R_lvl[level], each item's rows
  // times the rows of N in the columns it can be non-zero in (friction cones: their contact's λ only)
  void rows_times(int level, const MatrixXd& N, MatrixXd& out) const;

  bool reduced;
  ModelSizes sizes;
  int nlam = 0, n = 0, lam_off = 0, m_dyn = 0, m_eq = 0, m_in = 0, m_cost = 0;
  double regularization;
  RowMatrixXd H, A, C;
  VectorXd g, b, l, u;
  MatrixXd Jc;  // nλ × nv: the contacts' Jacobians stacked in λ order

  struct Item {
    std::shared_ptr<Task> task;
    Role role;
    int row = 0;             // first row in its block (equalities: after the dynamics rows)
    bool constant = false;   // mapped rows never change
    bool tau_rows = false;   // has τ rows (A_tau or tau_identity)
    double weight_seen = 0;  // the weight baked into H_const (constant soft rows)
    int c0 = 0, c1 = 0;      // the columns of x its rows can be non-zero in (set by blocks())
    // scratch of the mapped rows
    MatrixXd Aq, Alam;
    VectorXd rhs, shift;
  };
  std::vector<Item> items;
  // strict levels (see above): their number, each soft item's level index (0 = first), every level's rows,
  // and the right-hand sides and √weights of levels 1…L−1 (index k: level k)
  int nlevels = 1;
  std::vector<int> level_values;  // the Task::level of each level index
  std::vector<int> item_level;    // per item (−1: not soft)
  std::vector<RowMatrixXd> R_lvl;
  std::vector<VectorXd> r_lvl, s_lvl;
  std::vector<std::string> level_tasks;  // the names of each level's tasks, for messages
  std::vector<std::shared_ptr<Contact>> contacts;
  // rows the relaxed QP of a failed tick may violate (Task::relaxable; the dynamics rows never)
  std::vector<bool> eq_relaxable, in_relaxable;

 private:
  struct Block {
    int col;
    const MatrixXd* B;
  };
  void blocks(Item& it, Kinematics* kin, std::vector<Block>& out);
  void stack_constants();
  void put_rows(const Item& it, RowMatrixXd& Q);
  const VectorXd& tau_shift(Item& it, const VectorXd& h);
  std::vector<Block> scratch_;
  RowMatrixXd H_const_;
};

}  // namespace qposc
