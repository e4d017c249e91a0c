#include "force.hpp"

#include "../model.hpp"

#include <algorithm>
#include <stdexcept>

namespace qposc {

ForceTask::ForceTask(std::shared_ptr<Contact> pinned_contact) : contact(std::move(pinned_contact)) {
  dim = 4;
  contact->pinned = true;
}

void ForceTask::reset() {
  integral = 0.0;
  state = FORCE_CONTACT;
  limited = has_search_start = has_hold = has_f_prev = has_vel_prev = false;
  search_start = f_prev = vel_prev = 0.0;
  hold.setZero();
  command = force = 0.0;
}

std::string ForceTask::status() const {
  switch (state) {
    case FORCE_SEARCHING: return "searching";
    case FORCE_NO_CONTACT: return "no_contact";
    default: return "contact";
  }
}

void ForceTask::bind(const ModelSizes& m) {
  size_rows(m.nv, 1);
  MatrixXd B = MatrixXd::Zero(4, 3);
  B.bottomRows<3>().setIdentity();
  lam = {LambdaBlock{contact, B}};
}

void ForceTask::update(TickData& d) {
  Kinematics& k = *d.kin;
  Matrix3d R;
  Vector3d p;
  k.placement(fid, R, p);
  k.jacobian(fid, J6_);
  compute_from(d, J6_, J6_ * d.v, p, k.drift(fid));
}

void ForceTask::compute_from(const TickData& d, const Matrix6Xd& J6, const Vector6d& twist, const Vector3d& x,
                             const Vector6d& drift) {
  if (!d.wrench.valid)
    throw std::invalid_argument(name + ": force control needs the measured wrench (pass the F/T sensors to step)");
  const Vector3d& n = direction;
  const double vel = n.dot(twist.head<3>());
  const Vector3d f_vec = d.wrench.value.head<3>();
  const double f = n.dot(f_vec);
  force = f;
  const double e_f = f_d - f;
  error(0) = e_f;
  double a = 0.0, ff = 0.0;
  if (law == LAW_EXPLICIT) {
    explicit_law(d, x, vel, f, e_f, a, ff);
  } else {  // environment model f = k_e x: d·ẍ = (f̈_d + k_vf ė_f + k_pf e_f) / k_e
    double fdot;
    if (derivative_velocity)
      fdot = k_e * vel;
    else
      fdot = has_f_prev ? (f - f_prev) / d.dt : 0.0;
    f_prev = f;
    has_f_prev = true;
    const double edot = fdot_d - fdot;
    a = (fddot_d + kvf * edot + kpf * e_f) / k_e;
    ff = law == LAW_FE ? f : f_d;
    command = ff;
  }
  A.row(0) = n.transpose() * J6.topRows<3>();
  b(0) = a - n.dot(drift.head<3>());
  // λ (environment on robot): −ff along d, and the measured tangential force fed forward
  if (compensate_tangential)
    b.segment<3>(1) = (f - ff) * n - f_vec;
  else
    b.segment<3>(1) = -ff * n;
}

void ForceTask::explicit_law(const TickData& d, const Vector3d& x, double vel, double f, double e_f, double& a,
                             double& ff) {
  const Vector3d& n = direction;
  const double dt = d.dt;
  ff = f;
  if (state == FORCE_NO_CONTACT) {  // hold where the search stopped; command no force (only what is measured)
    command = ff;
    a = kHoldStiffness * n.dot(hold - x) - kHoldDamping * vel;
    return;
  }
  const bool touching = f >= contact_threshold;
  if (touching) {
    has_search_start = false;
  } else if (!has_search_start) {
    search_start = n.dot(x);
    has_search_start = true;
  }
  const double travelled = has_search_start ? n.dot(x) - search_start : 0.0;
  if (!touching && travelled > search_distance) {  // nothing to push against: stop the search
    state = FORCE_NO_CONTACT;
    hold = x;
    has_hold = true;
    integral = 0.0;
    command = ff;
    a = -kHoldDamping * vel;
    return;
  }
  const double v_reg = kSpeedMargin * speed_limit;
  // speed expected two ticks ahead (one of sensing, one of actuation) at the current acceleration
  const double acc = has_vel_prev ? (vel - vel_prev) / dt : 0.0;
  vel_prev = vel;
  has_vel_prev = true;
  const double v_ahead = vel + 2.0 * dt * std::max(acc, 0.0);
  limited = limited ? v_ahead > kSpeedRelease * speed_limit : v_ahead > v_reg;
  state = touching ? FORCE_CONTACT : FORCE_SEARCHING;
  if (limited) {  // runaway protection: regulate the speed, assume only the measured force
    command = f;
    a = k_speed * (v_reg - vel);
    return;
  }
  // no integration while searching (nothing to wind up against), nor on a stale reading (F/T dropout)
  if (touching && d.wrench.stale == 0) integral += e_f * dt;
  integral = std::clamp(integral, -integral_limit, integral_limit);  // anti-windup
  ff = f_d + kp * e_f + ki * integral;
  command = ff;
  a = -damping * vel;
}

// ------------------------------------------------------------------------------------------ λ reference
ContactForceTask::ContactForceTask(std::shared_ptr<Contact> c, const VectorXd& scale)
    : contact(std::move(c)), scale_(scale) {
  dim = contact->dim;
  if (scale_.size() != dim) throw std::invalid_argument("ContactForceTask: scale needs one entry per λ component");
  constant = true;
  reference.setZero(dim);
}

void ContactForceTask::bind(const ModelSizes&) {
  A.resize(0, 0);
  b.setZero(dim);
  error.setZero(dim);
  lam = {LambdaBlock{contact, MatrixXd(scale_.asDiagonal())}};
}

void ContactForceTask::update(TickData&) {
  b = scale_.cwiseProduct(reference);
  error = reference - contact->last_lambda;  // against the last solved tick's λ
}

}  // namespace qposc
