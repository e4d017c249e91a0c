#include "limits.hpp"

#include <limits>

namespace qposc {

void JointLimitRows::bind(const ModelSizes& m) {
  select_joints(m);
  lower.setZero(m.na);
  upper.setZero(m.na);
  error.resize(0);
}

void JointPositionLimit::update(TickData& d) {
  const double k = 2.0 / (horizon * horizon);
  // q + v T: the position in `horizon` at the current velocity (per entry, no temporary vector)
  lower = k * (q_min - (d.qj() + d.vj() * horizon));
  upper = k * (q_max - (d.qj() + d.vj() * horizon));
}

void JointVelocityLimit::update(TickData& d) {
  const double inv = 1.0 / horizon;
  lower = (-v_max - d.vj()) * inv;
  upper = (v_max - d.vj()) * inv;
}

TorqueRows::TorqueRows() {
  constant = true;
  tau_identity = true;
  relaxable = false;
}

void TorqueRows::bind(const ModelSizes& m) {
  dim = m.na;
  A.resize(0, 0);
  A_tau.setIdentity(m.na, m.na);
  error.resize(0);
  lower.setConstant(m.na, -std::numeric_limits<double>::infinity());
  upper.setConstant(m.na, std::numeric_limits<double>::infinity());
}

void TorqueLimit::update(TickData&) {
  lower = -tau_max;
  upper = tau_max;
}

void TorqueRateLimit::update(TickData& d) {
  if (!d.has_tau_prev) {
    lower.setConstant(-std::numeric_limits<double>::infinity());
    upper.setConstant(std::numeric_limits<double>::infinity());
    return;
  }
  lower = d.tau_prev - rate * d.dt;
  upper = d.tau_prev + rate * d.dt;
}

}  // namespace qposc
