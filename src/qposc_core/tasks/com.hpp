// Centre-of-mass task (tasks/com.py): J_com q̈ = c̈_r + K_P (c_r − c) + K_D (ċ_r − ċ) − J̇_com v on the
// kept world axes.
#pragma once

#include "../task.hpp"

namespace qposc {

class CoMTask : public Task {
 public:
  explicit CoMTask(std::vector<int> axes);
  std::vector<int> axes;
  VectorXd kp, kd;  // one per kept axis
  Vector3d c_ref = Vector3d::Zero(), v_ref = Vector3d::Zero(), a_ref = Vector3d::Zero();
  void bind(const ModelSizes& m) override;
  void update(TickData& d) override;
  unsigned needs() const override { return NEEDS_COM; }
};

}  // namespace qposc
