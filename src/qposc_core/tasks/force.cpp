#include "force.hpp"

#include "../model.hpp"

#include <algorithm>
#include <stdexcept>

namespace qposc {

// a first-order low-pass x ← x + dt/(T + dt) (value − x) of time constant T; its first value (or T ≤ 0) is value
template <class V>
static void low_pass(V& x, bool& started, const V& value, double T, double dt) {
  if (!started || T <= 0.0) {
    x = value;
    started = true;
  } else {
    x += (dt / (T + dt)) * (value - x);
  }
}

ForceTask::ForceTask(std::shared_ptr<Contact> pinned_contact) : contact(std::move(pinned_contact)) {
  dim = 4;
  contact->pinned = true;
}

void ForceTask::reset() {
  integral = 0.0;
  state = FORCE_CONTACT;
  limited = has_search_start = has_f_prev = has_vel_prev = false;
  search_start = f_prev = vel_prev = 0.0;
  hold.setZero();
  tangential.setZero();
  has_tangential = false;
  f_ref = f_lp = settle_time = 0.0;
  has_f_ref = ramping = reached = has_f_lp = in_contact = false;
  search_level = 0.0;
  below_ticks = 0;
  bias.setZero();
  has_bias = false;
  command = force = 0.0;
}

std::string ForceTask::status() const {
  switch (state) {
    case FORCE_SEARCHING: return "searching";
    case FORCE_NO_CONTACT: return "no_contact";
    case FORCE_LIMITED: return "limited";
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
  // the tare (explicit law): at the start of a search — no force felt, the push still rising (its first half) —
  // the reading should be zero; what it shows then (the bias a wrong payload mass or a sensor offset puts in the
  // compensated wrench) is low-passed and taken off, and kept once the search is under way (a soft surface's
  // slowly rising force is not tared away)
  if (law == LAW_EXPLICIT && tare_filter > 0.0 && !in_contact && search_level < 0.5 && state != FORCE_NO_CONTACT &&
      d.wrench.stale == 0)
    low_pass(bias, has_bias, Vector3d(d.wrench.value.head<3>()), tare_filter, d.dt);
  const Vector3d f_vec = d.wrench.value.head<3>() - (has_bias ? bias : Vector3d::Zero());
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
  // λ (environment on robot): −ff along d, and the measured tangential force fed forward through a first-order
  // low-pass. Fed forward raw, a regularised Coulomb friction (viscous below a few mm/s: thousands of N·s/m)
  // read one tick late cancels its own damping: the tool chatters at standstill (the Panda's joint torques
  // alternate by ±1.9 N·m a tick). Filtered with T = 20 ms, the loop gain at the tick rate is dt/T.
  if (compensate_tangential) {
    low_pass(tangential, has_tangential, Vector3d(f_vec - f * n), tangential_filter, d.dt);
    b.segment<3>(1) = -ff * n - tangential;
  } else {
    b.segment<3>(1) = -ff * n;
  }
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
  // contact detection on the force low-passed (kContactFilter) with hysteresis and a release delay: a noisy
  // reading around the threshold would otherwise switch the law (search push ↔ contact ramp) every tick
  low_pass(f_lp, has_f_lp, f, kContactFilter, dt);
  if (f_lp >= contact_threshold) {
    in_contact = true;
    below_ticks = 0;
  } else if (in_contact && f_lp < kContactRelease * contact_threshold) {
    if (++below_ticks >= kReleaseTicks) in_contact = false;
  } else {
    below_ticks = 0;
  }
  const bool touching = in_contact;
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
  // runaway protection only while no force is felt: a force felt releases it as well as a low speed (latched in
  // contact, the speed regulator would drive the tool into the surface at v_reg: k_e v_reg N/s without bound)
  limited = !touching && (limited ? v_ahead > kSpeedRelease * speed_limit : v_ahead > v_reg);
  if (!touching) {  // a fresh start at the next contact: no integral, the ramp from the force then felt
    integral = 0.0;
    has_f_ref = ramping = reached = false;
    settle_time = 0.0;
  }
  state = limited ? FORCE_LIMITED : touching ? FORCE_CONTACT : FORCE_SEARCHING;
  if (limited || touching) search_level = 0.0;
  if (limited) {  // regulate the speed, assume only the measured force
    command = f;
    a = k_speed * (v_reg - vel);
    return;
  }
  // the contact transition: the reference ramps from the force felt at the first contact up to f_d
  if (touching && !has_f_ref) {
    f_ref = std::min(std::max(f, 0.0), f_d);
    has_f_ref = true;
    ramping = ramp_time > 0.0 && f_ref < f_d;
  } else if (ramping) {
    f_ref = std::min(f_d, f_ref + std::abs(f_d) * dt / ramp_time);
    ramping = f_ref < f_d;
  }
  const double f_r = touching && ramping ? f_ref : f_d;
  const double e = f_r - f;
  if (touching && f >= f_d) reached = true;
  // the band holds for ramp_time after the ramp only: a force kept below it by a model error must still be
  // integrated away
  if (touching && !ramping && !reached) {
    settle_time += dt;
    if (settle_time >= ramp_time) reached = true;
  }
  // conditional integration: not while searching (nothing to wind up against), on a stale reading (F/T dropout)
  // or on the ramp; before the force first reaches f_d, only within the band around the reference (the rise of
  // the force would wind it up and overshoot)
  if (touching && d.wrench.stale == 0 && !ramping && (reached || std::abs(e) <= integral_band * std::abs(f_d)))
    integral += e * dt;
  integral = std::clamp(integral, -integral_limit, integral_limit);  // anti-windup
  ff = std::max(0.0, f_r + kp * e + ki * integral);  // the law pushes; it never pulls the tool off the surface
  if (!touching) {
    // the search push rises over ramp_time too: stepped, it accelerates the tool at once (and the runaway
    // protection must then take back the whole push, which a torque-rate limit does only slowly)
    search_level = ramp_time > 0.0 ? std::min(1.0, search_level + dt / ramp_time) : 1.0;
    ff *= search_level;
  }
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
