// The one interface every task and constraint of the compiled core implements.
//
// A task writes ``dim`` rows over the QP variables x = [q̈ (nv), τ (na), λ (nλ)] as blocks:
//
//     A  (dim × nv) on q̈,   A_tau (dim × na) on τ,   one block B (dim × contact.dim) per contact's λ
//     (or A_lam, dim × nλ, over the whole λ vector in the controller's contact order),
//
// and a right-hand side: ``b`` for a task (a cost w ‖A x − b‖², or an equality when ``hard``), or
// ``lower ≤ A x ≤ upper`` for a constraint. A block left empty (0 × 0) is zero. ``update`` fills the
// rows for the state of one tick (TickData: the one pinocchio pass, q, v, t, the measured wrench) and
// the task's ``error`` (reference − measured, in the task's own units). The formulation stacks the
// rows it is given and knows no task kind; a task knows nothing about the solver.
//
// Built-in task families live in tasks/*.cpp (one file per family, as tasks/*.py); a user's Python
// task is a PyTask (bindings/py_task.cpp): its update calls the Python ``compute`` and copies its rows.
#pragma once

#include "types.hpp"

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace qposc {

class Kinematics;
class Contact;

// The wrench the robot applies to the environment, [f; m] in world axes about the tool frame origin
// (the wrist F/T reading with the payload compensated), and how fresh it is.
struct MeasuredWrench {
  Vector6d value = Vector6d::Zero();
  bool valid = false;  // a valid reading has arrived
  int stale = 0;       // ticks since the last valid reading (0: this tick's)
};

// Robot sizes: nq, nv; na actuated joints; nu = nv − na unactuated base dofs (0 or 6, first in v);
// nq_base = nq − na configuration entries of the base (0 or 7, first in q).
// nlam: the λ size of the controller the task is bound to (0 outside one).
struct ModelSizes {
  int nq = 0, nv = 0, na = 0, nu = 0, nq_base = 0, nlam = 0;
};

// What every task reads at one tick.
struct TickData {
  Kinematics* kin = nullptr;
  ModelSizes sizes;
  VectorXd q, v;
  double t = 0.0;
  double dt = 1e-3;
  MeasuredWrench wrench;
  // the estimated offset of the true centre of mass from the model's, world axes [m] (zero without a CoM
  // estimator, see Controller::estimate_com_offset): the CoM task regulates com() + com_offset
  Vector3d com_offset = Vector3d::Zero();
  // the torque the controller returned at the previous tick (na) and whether there was one
  VectorXd tau_prev;
  bool has_tau_prev = false;
  // the joints' part of q and v (all of q, v for a fixed base)
  Eigen::VectorBlock<const VectorXd> qj() const { return q.segment(sizes.nq_base, sizes.na); }
  Eigen::VectorBlock<const VectorXd> vj() const { return v.segment(sizes.nu, sizes.na); }
};

// rows on the λ columns of one contact
struct LambdaBlock {
  std::shared_ptr<Contact> contact;
  MatrixXd B;  // dim × contact->dim
};

// what a task needs from the tick besides the lean pinocchio pass
enum Needs : unsigned { NEEDS_NOTHING = 0u, NEEDS_COM = 1u, NEEDS_WRENCH = 2u };

class Task {
 public:
  virtual ~Task() = default;

  std::string name;
  double weight = 1.0;    // w of the cost w ‖A x − b‖² (soft tasks)
  bool hard = false;      // an equality A x = b instead of a cost
  int level = 1;          // strict priority level of a soft task (1 first; see Formulation, levels)
  bool relaxable = true;  // the relaxed QP of a failed tick may violate these rows (false: physics, hardware)

  int dim = 0;
  bool constant = false;      // A, A_tau and the λ blocks never change after bind (b or the bounds may)
  bool tau_identity = false;  // the rows are τ itself (A_tau = I, no other block): torque limits
  MatrixXd A;                 // dim × nv on q̈, or 0 × 0
  MatrixXd A_tau;             // dim × na on τ, or 0 × 0
  std::vector<LambdaBlock> lam;
  MatrixXd A_lam;             // dim × nλ on all of λ, or 0 × 0
  VectorXd b;                 // tasks
  VectorXd lower, upper;      // constraints
  VectorXd error;             // reference − measured

  virtual bool is_constraint() const { return false; }
  // size the rows for a robot (called when a controller is built)
  virtual void bind(const ModelSizes&) {}
  // the rows at this tick
  virtual void update(TickData& d) = 0;
  virtual unsigned needs() const { return NEEDS_NOTHING; }
  // a short word on the task's state for status() (force laws: "contact", "searching", …)
  virtual std::string status() const { return {}; }

 protected:
  // A (dim × nv) and b / error sized and zeroed
  void size_rows(int nv, int error_dim = -1) {
    A.setZero(dim, nv);
    b.setZero(dim);
    error.setZero(error_dim < 0 ? dim : error_dim);
  }
  // dim = na rows A = [0 I] on the joints' accelerations (the joints below a floating base)
  void select_joints(const ModelSizes& m) {
    dim = m.na;
    A.setZero(m.na, m.nv);
    for (int j = 0; j < m.na; ++j) A(j, m.nu + j) = 1.0;
  }
};

// Thrown by a task whose rows are not finite at this tick (a user's Python task): the controller then
// returns the safe hold, naming the task, instead of solving a QP with NaN in it.
struct NonFiniteRows : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Constraint : public Task {
 public:
  bool is_constraint() const override { return true; }
};

}  // namespace qposc
