// Hybrid position/force control in a task frame (tasks/hybrid.py).
//
// Task frame rotation R (world): axis force_axis is force-controlled (the ForceTask ``force`` along
// R[:, force_axis]); the two free axes F = R[:, free] are position-controlled,
//     Fᵀ (J_lin q̈ + J̇_lin v) = Fᵀ (ẍ_r + K_D (ẋ_r − ẋ)) + K_P Fᵀ (x_r − x),
// and, with hold_orientation, the orientation too (3 rows, world axes, as an OrientationTask). Rows:
// the n_motion motion rows first, then the force task's 4 rows.
#pragma once

#include "force.hpp"

namespace qposc {

class HybridTask : public Task {
 public:
  HybridTask(std::shared_ptr<ForceTask> force, const Matrix3d& R, int force_axis, bool hold_orientation);
  std::shared_ptr<ForceTask> force;
  int fid = -1;
  Matrix3d R = Matrix3d::Identity();  // task frame rotation (world)
  int force_axis = 2;
  bool hold_orientation = true;
  int n_motion = 5;
  VectorXd kp, kd;                     // the two free axes
  Vector3d orientation_kp = Vector3d::Zero(), orientation_kd = Vector3d::Zero();
  Vector3d p_ref = Vector3d::Zero(), v_ref = Vector3d::Zero(), a_ref = Vector3d::Zero();
  Matrix3d R_ref = Matrix3d::Identity();
  void bind(const ModelSizes& m) override;
  void update(TickData& d) override;
  unsigned needs() const override { return NEEDS_WRENCH; }
  std::string status() const override { return force->status(); }
  // the free axes (3 × 2, the columns of R other than force_axis)
  Eigen::Matrix<double, 3, 2> free_axes() const;

 private:
  Matrix6Xd J6_;
};

}  // namespace qposc
