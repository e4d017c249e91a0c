// Impedance and stiffness control (tasks/impedance.py): the robot behaves as M_d ë + K_D ė + K_P e = F_ext.
//
// Cartesian, along the axes D = R[:, axes] (3 × k) of a task frame, e = Dᵀ (x − x_r):
//  * with inertia shaping (inertia = M_d given): ẍ* = ẍ_r + M_d⁻¹ (F_ext − K_D ė − K_P e), and the
//    measured F_ext (environment on robot = −wrench) pinned as the contact λ so inverse dynamics cancels it;
//  * without (inertia empty): ẍ* = ẍ_r − Λ⁻¹ (K_D ė + K_P e), Λ⁻¹ = Dᵀ J M⁻¹ Jᵀ D, which gives
//    Λ(q) ë + K_D ė + K_P e = F_ext with the robot's own task-space inertia.
// Damping: ``damping`` per axis, or (empty) from damping_ratio ζ: K_D = 2ζ √(K_P M_d) with shaping,
// K_D = ζ (Λ^½ K_P^½ + K_P^½ Λ^½) without (recomputed every tick).
// Joint space: M q̈ = M q̈_r + K_D (q̇_r − q̇) + K_P (q_r − q), so M ë + K_D ė + K_P e = Jᵀ F.
#pragma once

#include "../contact.hpp"

namespace qposc {

class ImpedanceTask : public Task {
 public:
  // contact: the pinned contact of inertia shaping, or nullptr (no shaping)
  ImpedanceTask(const MatrixXd& D, std::shared_ptr<Contact> contact);
  std::shared_ptr<Contact> contact;
  int fid = -1;
  MatrixXd D;  // 3 × k
  int k = 3;
  VectorXd stiffness;  // K_P (k)
  VectorXd damping;    // K_D (k), or empty: from damping_ratio
  double damping_ratio = 1.0;
  VectorXd inertia;    // M_d (k) with inertia shaping
  Vector3d p_ref = Vector3d::Zero(), v_ref = Vector3d::Zero(), a_ref = Vector3d::Zero();
  bool shaping() const { return contact != nullptr; }
  void bind(const ModelSizes& m) override;
  void update(TickData& d) override;
  unsigned needs() const override { return shaping() ? NEEDS_WRENCH : NEEDS_NOTHING; }

 private:
  Matrix6Xd J6_;
};

class JointImpedanceTask : public Task {
 public:
  VectorXd stiffness, damping, q_ref, v_ref, a_ref;  // nv (fixed base)
  void bind(const ModelSizes& m) override;
  void update(TickData& d) override;
};

}  // namespace qposc
