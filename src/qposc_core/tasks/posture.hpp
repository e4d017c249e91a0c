// Joint posture task (tasks/posture.py): q̈_j = q̈_r + K_P (q_r − q_j) + K_D (q̇_r − q̇_j) on the joints
// (a floating base is left to other tasks).
#pragma once

#include "../task.hpp"

namespace qposc {

class PostureTask : public Task {
 public:
  PostureTask() { constant = true; }
  VectorXd kp, kd;                // na
  VectorXd q_ref, v_ref, a_ref;   // na
  VectorXd q_lo, q_hi;            // the joint limits the per-tick reference setter checks q_ref against
  void bind(const ModelSizes& m) override;
  void update(TickData& d) override;
  int nq = 0, nv = 0;             // the robot's (a reference may be a whole q / v)
  VectorXd q_new, v_new, a_new;   // scratch of the per-tick setter (checked before they replace the reference)
};

}  // namespace qposc
