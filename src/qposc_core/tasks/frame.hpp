// Frame motion tasks (tasks/frame.py): full pose, position only, orientation only.
//
// e = [p_r − p; log₃(R_r Rᵀ)] (world axes) and the rows J q̈ + J̇ v = a_r + K_P e + K_D (v_r − J v) of the
// kept rows r0 … r0 + dim of [linear; angular].
#pragma once

#include "../task.hpp"

namespace qposc {

class FrameTask : public Task {
 public:
  FrameTask(int r0, int dim);
  int fid = -1;
  int r0 = 0;
  VectorXd kp, kd;  // dim
  Vector3d p_ref = Vector3d::Zero();
  Matrix3d R_ref = Matrix3d::Identity();
  Vector6d v_ref = Vector6d::Zero(), a_ref = Vector6d::Zero();  // reference twist and acceleration
  void bind(const ModelSizes& m) override;
  void update(TickData& d) override;

 private:
  Matrix6Xd J6_;
};

}  // namespace qposc
