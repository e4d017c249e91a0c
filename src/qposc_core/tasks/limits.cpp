#include "limits.hpp"

namespace qposc {

// rows on the joints' accelerations: A = [0 I] (the joints below a floating base)
static void joint_rows(Task& t, const ModelSizes& m) {
  t.dim = m.na;
  t.A.setZero(m.na, m.nv);
  for (int j = 0; j < m.na; ++j) t.A(j, m.nu + j) = 1.0;
  t.lower.setZero(m.na);
  t.upper.setZero(m.na);
  t.error.resize(0);
}

void JointPositionLimit::bind(const ModelSizes& m) { joint_rows(*this, m); }

void JointPositionLimit::update(TickData& d) {
  const double k = 2.0 / (horizon * horizon);
  const VectorXd drift = d.qj() + d.vj() * horizon;
  lower = k * (q_min - drift);
  upper = k * (q_max - drift);
}

void JointVelocityLimit::bind(const ModelSizes& m) { joint_rows(*this, m); }

void JointVelocityLimit::update(TickData& d) {
  const double inv = 1.0 / horizon;
  lower = (-v_max - d.vj()) * inv;
  upper = (v_max - d.vj()) * inv;
}

TorqueLimit::TorqueLimit() {
  constant = true;
  tau_identity = true;
  relaxable = false;
}

void TorqueLimit::bind(const ModelSizes& m) {
  dim = m.na;
  A.resize(0, 0);
  A_tau.setIdentity(m.na, m.na);
  error.resize(0);
  lower = -tau_max;
  upper = tau_max;
}

void TorqueLimit::update(TickData&) {
  lower = -tau_max;
  upper = tau_max;
}

}  // namespace qposc
