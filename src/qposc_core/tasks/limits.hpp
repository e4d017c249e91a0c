// Joint position, joint velocity and torque limits as inequality rows (tasks/limits.py).
//
//  * velocity, horizon T:  (−v_max − v)/T ≤ q̈ ≤ (v_max − v)/T
//  * position, horizon T:  a constant q̈ held for T must not carry q past its limit,
//    2 (q_min − q − v T)/T² ≤ q̈ ≤ 2 (q_max − q − v T)/T²
//  * torque:               −τ_max ≤ τ ≤ τ_max (hardware: kept hard by the relaxed QP)
//  * torque rate:          τ_prev − τ̇_max Δt ≤ τ ≤ τ_prev + τ̇_max Δt, τ_prev the previous tick's returned τ
//                          (hardware: kept hard; no rows at the first tick, which has no τ_prev)
#pragma once

#include "../task.hpp"

namespace qposc {

// bounds on the joints' accelerations: A = [0 I], constant
class JointLimitRows : public Constraint {
 public:
  JointLimitRows() { constant = true; }
  void bind(const ModelSizes& m) override;
};

class JointPositionLimit : public JointLimitRows {
 public:
  VectorXd q_min, q_max;  // na
  double horizon = 0.05;
  void update(TickData& d) override;
};

class JointVelocityLimit : public JointLimitRows {
 public:
  VectorXd v_max;  // na
  double horizon = 0.01;
  void update(TickData& d) override;
};

// rows τ itself (A_tau = I, constant), hardware: kept hard by the relaxed QP; bounds set by update
class TorqueRows : public Constraint {
 public:
  TorqueRows();
  void bind(const ModelSizes& m) override;
};

class TorqueLimit : public TorqueRows {
 public:
  VectorXd tau_max;  // na
  void update(TickData& d) override;
};

class TorqueRateLimit : public TorqueRows {
 public:
  VectorXd rate;  // na [N·m/s or N/s]
  void update(TickData& d) override;
};

}  // namespace qposc
