#include "controller.hpp"

#include "clock.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace qposc {

static bool finite(const Eigen::Ref<const VectorXd>& x) { return std::isfinite(x.squaredNorm()); }

static std::string fmt(const char* f, double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}

// as Python prints a float: nan, inf, -inf
static std::string py_float(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  return fmt("%.17g", x);
}

// every task sized for the robot and the stack's λ, before the QP's layout is made from the sizes
static const ModelSizes& bind_tasks(std::vector<std::shared_ptr<Task>>& tasks,
                                    const std::vector<std::shared_ptr<Contact>>& contacts, ModelSizes& sizes) {
  sizes.nlam = 0;
  for (auto& c : contacts) sizes.nlam += c->dim;
  for (auto& t : tasks) t->bind(sizes);
  return sizes;
}

Controller::Controller(std::shared_ptr<Kinematics> kin_, std::shared_ptr<TickData> data_,
                       std::vector<std::shared_ptr<Task>> tasks_, std::vector<std::shared_ptr<Contact>> contacts_,
                       const VectorXd& tau_max_, const ControllerConfig& cfg_, const WristSensor* wrist_)
    : data(std::move(data_)),
      kin(std::move(kin_)),
      tasks(std::move(tasks_)),
      contacts(std::move(contacts_)),
      form(bind_tasks(tasks, contacts, data->sizes), tasks, contacts, cfg_.reduced, cfg_.regularization),
      solver(cfg_.solver),
      cfg(cfg_),
      tau_max(tau_max_) {
  const ModelSizes& sizes = data->sizes;
  if (data->kin != kin.get() || kin->nv() != sizes.nv || kin->nq() != sizes.nq)
    throw std::invalid_argument("the tick data must belong to the model");
  if (tau_max.size() != sizes.na) throw std::invalid_argument("tau_max needs one entry per actuated joint");
  if (cfg.torque_rate.size() != 0 && cfg.torque_rate.size() != sizes.na)
    throw std::invalid_argument("torque_rate needs one entry per actuated joint (or none)");
  if (cfg.torque_rate.size() && !(cfg.torque_rate.array() > 0.0).all())
    throw std::invalid_argument("torque_rate must be > 0");
  if (!(cfg.time_budget > 0.0)) throw std::invalid_argument("time_budget must be > 0 [s]");
  data->dt = cfg.dt;
  if (data->tau_prev.size() != sizes.na) {  // (a controller rebuilt on the same tick data keeps τ_prev)
    data->tau_prev.setZero(sizes.na);
    data->has_tau_prev = false;
  }
  if (wrist_ != nullptr) {
    has_wrist = true;
    wrist = *wrist_;
  }
  for (auto& t : tasks) {
    needs_wrench = needs_wrench || (t->needs() & NEEDS_WRENCH);
    needs_com = needs_com || (t->needs() & NEEDS_COM);
  }
  rows_buf_.resize(std::max(form.m_eq, form.m_in));
  if (form.nlevels > 1) {
    if (cfg.external_solver)
      throw std::invalid_argument("strict priority levels are solved by the compiled tick's ProxSuite only "
                                  "(solver='proxsuite')");
    // every level's Hessian is ⪰ ε I (ε > 0): never unbounded, however few rows a level has
    if (cfg.regularization > 0.0) solver.settings.detect_dual_infeasible = false;
    for (int k = 1; k < form.nlevels; ++k) level_solvers_.emplace_back(new ProxQP(solver.settings));
  }
  prev_v_.setZero(sizes.nv);
  if (!(cfg.observer_gain >= 0.0)) throw std::invalid_argument("observer_gain must be >= 0 [1/s]");
  if (!(cfg.com_offset_filter >= 0.0)) throw std::invalid_argument("com_offset_filter must be >= 0 [s]");
  obs_r_.setZero(sizes.nv);
  lam_prev_.setZero(form.nlam);
}

bool Controller::step(const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& v, double t,
                      const SensorReading* sensors, StepOutput& out) {
  t_start_ = steady_seconds();
  TickData& d = *data;
  check_state(q, v, t);
  if (q.data() != d.q.data()) d.q = q;
  if (v.data() != d.v.data()) d.v = v;
  d.t = t;
  kin->compute(q, v, needs_com);
  // NaN/inf anywhere in q or v reaches h = C(q, v) v + g(q) (IEEE: NaN·0 = NaN), and so does a finite state
  // too large for the dynamics (|v| ≳ 1e154 overflows C(q, v) v): one test of h, the entries named on failure
  if (!finite(kin->h())) {
    std::string bad;
    for (int i = 0; i < q.size(); ++i)
      if (!std::isfinite(q[i])) bad += (bad.empty() ? "" : ", ") + std::string("q[") + std::to_string(i) + "]=" + py_float(q[i]);
    for (int i = 0; i < v.size(); ++i)
      if (!std::isfinite(v[i])) bad += (bad.empty() ? "" : ", ") + std::string("v[") + std::to_string(i) + "]=" + py_float(v[i]);
    if (!bad.empty()) throw std::invalid_argument("state is not finite: " + bad);
    // finite but overflowing: name the largest entries of q and v
    Eigen::Index iq = 0, iv = 0;
    const double mq = q.size() ? q.cwiseAbs().maxCoeff(&iq) : 0.0, mv = v.size() ? v.cwiseAbs().maxCoeff(&iv) : 0.0;
    throw std::invalid_argument("state overflows the dynamics (h(q, v) is not finite): largest entries q[" +
                                std::to_string(iq) + "]=" + py_float(q[iq]) + ", v[" + std::to_string(iv) +
                                "]=" + py_float(v[iv]));
  }
  has_t = true;
  last_t = t;
  next_t = t + cfg.dt;
  // a missing reading (sensors=None) counts as a dropout for a task that uses the wrench
  if (sensors != nullptr)
    read_sensors(*sensors);
  else if (needs_wrench && d.wrench.valid)
    ++d.wrench.stale;
  if (sensors != nullptr && sensors->has_contact_wrench && cfg.com_offset_filter > 0.0 && needs_com)
    estimate_com_offset(sensors->contact_wrench);
  form.update_contacts(*kin);
  if (cfg.observer_gain > 0.0) observe();  // every tick, the holds' included: h − r from here on
  const double t1 = steady_seconds();
  out.t_model = t1 - t_start_;
  out.t_assembly = out.t_solve = 0.0;
  out.iterations = 0;
  out.solver_status.clear();
  const MeasuredWrench& w = d.wrench;
  if (needs_wrench && w.stale && (!w.valid || w.stale > cfg.stale_ticks)) {
    // no usable F/T reading: the force tasks cannot be computed on fresh data
    hold(!w.valid ? "hold: no valid F/T reading yet"
                  : "hold: F/T reading stale for " + std::to_string(w.stale) + " ticks (wrench_timeout " +
                        fmt("%g", cfg.wrench_timeout) + " s)",
         out);
    out.solver_status = "sensor";
    return true;
  }
  try {
    for (auto& task : tasks) task->update(d);
  } catch (const NonFiniteRows& e) {  // a user's task wrote NaN / inf: no QP with it, the safe hold
    out.t_assembly = steady_seconds() - t1;
    hold(std::string("hold: ") + e.what(), out);
    return true;
  }
  form.assemble(*kin);
  const double t2 = steady_seconds();
  out.t_assembly = t2 - t1;
  if (cfg.external_solver) {
    out.status = Status::UNSOLVED;
    return false;
  }
  // the solve (and its cold retry) get 70 % of the tick's budget; the failure policy the rest
  const double solve_limit = kSolveShare * cfg.time_budget - (t2 - t_start_);
  const bool ok = solver.solve(form.H, form.g, form.A, form.b, form.C, form.l, form.u, solve_limit);
  out.t_solve = steady_seconds() - t2;
  out.solver_status = solver.status();
  out.iterations = solver.iterations();
  out.levels = 0;
  out.level_failure.clear();
  if (!ok) return refuse("QP not solved (status " + solver.status() + ")", out);
  if (form.nlevels > 1 && residual_of(solver.x(), form.A, form.b) <= cfg.residual_tol) {
    out.level_times.assign(1, steady_seconds() - t2);
    const VectorXd& x = solve_levels(solver.x(), out);
    out.t_solve = steady_seconds() - t2;
    return accept(x, out);
  }
  out.levels = 1;
  return accept(solver.x(), out);
}

// constraint residual max(‖A x − b‖∞, max(l − C x, C x − u, 0)) of x for the equalities (A, b) and the tick's
// inequalities
double Controller::residual_of(const VectorXd& x, const RowMatrixXd& A, const VectorXd& b) {
  if (!finite(x)) return std::numeric_limits<double>::infinity();
  double r = 0.0;
  if (A.rows()) {
    if (rows_buf_.size() < A.rows()) rows_buf_.resize(A.rows());
    auto Ax = rows_buf_.head(A.rows());
    Ax.noalias() = A * x;
    r = (Ax - b).cwiseAbs().maxCoeff();
  }
  if (form.m_in) {
    auto c = rows_buf_.head(form.m_in);
    c.noalias() = form.C * x;
    const double ri = (c - form.u).cwiseMax(form.l - c).maxCoeff();
    if (!(ri <= r)) r = ri;
  }
  return r;
}

// Strict priorities (lexicographic least squares): x1 solves the first level's QP. Level k (k ≥ 2) then solves
//
//     min ½ xᵀ H_k x + g_kᵀ x   s.t.  the tick's equalities and inequalities,  A_i x = A_i x_{k−1}  (every task
//                                     row A_i of the levels above),
//
// (a least-squares optimum over a convex set is unique in A_i x, so keeping A_i x keeps each level above at its
// optimum). It is solved in the null space of those equalities: x = x_{k−1} + N_k z, N_k an orthonormal basis of
// the directions the tick's equalities (dynamics, contacts, hard tasks) and the rows above leave free
// (rank-revealing QR, nested: N_k = N_{k−1} null(R_{k−1} N_{k−1})), so the equalities hold by construction and
// z = 0 is feasible (x_{k−1} is: the inequality bounds are widened to include it, by at most residual_tol):
//
//     min ½ zᵀ (N_kᵀ H_k N_k + ε I) z + (N_kᵀ (H_k x_{k−1} + g_k))ᵀ z   s.t.   l − C x_{k−1} ≤ C N_k z ≤ u − C x_{k−1}.
//
// ε ‖z‖² (the formulation's regularisation) keeps the smallest change in the directions level k does not use.
// Physics (dynamics, contacts, friction cones, torque limits) and hard tasks hold at every level. A level with
// no free direction left is skipped; one whose solve fails, or whose solution breaks an inequality by more than
// residual_tol, gives way: the last level solved is the answer (out.levels, out.level_failure). Each level has
// its own warm-started ProxSuite solver; all share the tick's solve budget.
const VectorXd& Controller::solve_levels(const VectorXd& x1, StepOutput& out) {
  const int n = form.n;
  const double eps = form.regularization;
  level_x_ = x1;
  out.levels = 1;
  // the directions the tick's equalities leave free
  if (form.m_eq) {
    level_qr_.setThreshold(1e-10);
    level_qr_.compute(form.A.transpose());
    const int r0 = static_cast<int>(level_qr_.rank());
    level_N_.setZero(n, n - r0);  // the last n − r0 columns of the QR's Q
    level_N_.bottomRows(n - r0).setIdentity();
    level_N_.applyOnTheLeft(level_qr_.householderQ());
  } else {
    level_N_.setIdentity(n, n);
  }
  form.rows_times(0, level_N_, level_RN_);  // the first level's rows on them
  for (int k = 1; k < form.nlevels; ++k) {
    const double t_level = steady_seconds();
    struct Stamp {  // the level's time, however it ends
      StepOutput& o;
      double t0;
      ~Stamp() { o.level_times.push_back(steady_seconds() - t0); }
    } stamp{out, t_level};
    // the free directions of level k: those of level k − 1 that level k − 1's rows (R N) leave free
    const int d_prev = static_cast<int>(level_N_.cols());
    int d = 0;
    if (d_prev > 0) {
      level_qr_.setThreshold(1e-10);
      level_qr_.compute(level_RN_.transpose());
      d = d_prev - static_cast<int>(level_qr_.rank());
    }
    if (d == 0) {  // x is fixed: nothing is left for this level and the ones below
      out.levels = form.nlevels;
      break;
    }
    level_W_.setZero(d_prev, d);  // the last d columns of the QR's Q
    level_W_.bottomRows(d).setIdentity();
    level_W_.applyOnTheLeft(level_qr_.householderQ());
    level_Nk_.noalias() = level_N_ * level_W_;
    level_N_.swap(level_Nk_);
    const MatrixXd& N = level_N_;  // n × d
    // the inequality rows on N: by rows at the first level below the top, then C N_k = (C N_{k−1}) W
    if (k == 1) {
      form.rows_times(-1, N, level_CN_);
    } else {
      level_CNk_.noalias() = level_CN_ * level_W_;
      level_CN_.swap(level_CNk_);
    }
    // level k's cost on z: ½ ‖s ∘ (R (x + N z) − r)‖² + ½ ε ‖x + N z‖²
    const RowMatrixXd& R = form.R_lvl[k];
    const VectorXd& sw = form.s_lvl[k];
    form.rows_times(k, N, level_RN_);  // (also what the next level's null space needs)
    level_SRN_ = sw.asDiagonal() * level_RN_;
    level_Hz_.noalias() = level_SRN_.transpose() * level_SRN_;
    level_Hz_.diagonal().array() += eps;
    level_res_ = form.r_lvl[k];
    level_res_.noalias() -= R * level_x_;
    level_res_ = -(sw.array() * level_res_.array()).matrix();  // s ∘ (R x − r)
    level_gz_.noalias() = level_SRN_.transpose() * level_res_;
    level_gz_.noalias() += eps * (N.transpose() * level_x_);
    level_cx_.noalias() = form.C * level_x_;
    level_lz_ = (form.l - level_cx_).cwiseMin(0.0);
    level_uz_ = (form.u - level_cx_).cwiseMax(0.0);
    ProxQP& s = *level_solvers_[k - 1];
    const double limit = kSolveShare * cfg.time_budget - (steady_seconds() - t_start_);
    level_A0_.resize(0, d);
    level_b0_.resize(0);
    const bool ok = s.solve(level_Hz_, level_gz_, level_A0_, level_b0_, level_CN_, level_lz_, level_uz_, limit);
    out.iterations += s.iterations();
    const std::string who = "level " + std::to_string(form.level_values[k]) + " (" + form.level_tasks[k] + ")";
    if (!ok) {
      out.level_failure = who + " gave way: QP not solved (status " + s.status() + ")";
      break;
    }
    level_xk_ = level_x_;
    level_xk_.noalias() += N * s.x();
    const double res = residual_of(level_xk_, form.A, form.b);
    if (!(res <= cfg.residual_tol)) {
      out.level_failure = who + " gave way: " + fmt("constraint residual %.3g", res) +
                          fmt(" > residual_tol %g", cfg.residual_tol);
      break;
    }
    level_x_.swap(level_xk_);
    out.levels = k + 1;
  }
  return level_x_;
}

bool Controller::refuse(const std::string& reason, StepOutput& out) {
  out.status = Status::FAILED;
  out.fallback = reason;
  out.residual = std::numeric_limits<double>::quiet_NaN();
  finish(out);
  return false;
}

bool Controller::accept(const VectorXd& x, StepOutput& out) {
  if (x.size() != form.n) throw std::invalid_argument("a solution needs " + std::to_string(form.n) + " entries");
  if (!finite(x)) return refuse("QP solution is not finite", out);
  const double r = residual_of(x, form.A, form.b);
  out.residual = r;
  if (!(r <= cfg.residual_tol))
    return refuse(fmt("constraint residual %.3g", r) + fmt(" > residual_tol %g", cfg.residual_tol), out);
  out.fallback.clear();
  out.status = Status::SOLVED;
  use(x, out);
  return true;
}

void Controller::accept_relaxed(const VectorXd& x, double residual, const std::string& fallback, StepOutput& out) {
  if (x.size() != form.n) throw std::invalid_argument("a solution needs " + std::to_string(form.n) + " entries");
  out.residual = residual;
  out.fallback = fallback;
  out.status = Status::RELAXED;
  use(x, out);
}

// τ, q̈, λ of an accepted solution, the clamp, the tasks' errors and the contacts' λ
void Controller::use(const VectorXd& x, StepOutput& out) {
  const ModelSizes& s = data->sizes;
  out.tau.resize(s.na);
  out.qdd.resize(s.nv);
  out.lam.resize(form.nlam);
  form.extract(x, *kin, out.qdd, out.tau, out.lam);
  if (!finite(out.tau)) {
    hold("hold: torque is not finite", out);
    return;
  }
  out.clipped = clamp_torque(out) > cfg.residual_tol;
  for (auto& c : contacts) c->last_lambda = out.lam.segment(c->lam0, c->dim);
  finish(out);
}

// τ clamped to τ_prev ± torque_rate·dt (with a rate limit and a previous tick), then to ±τ_max; out.torque_ratio =
// max |τ_k| / τ_max,k before the clamp; returns the largest change, and in rate_change the largest the rate
// band made beyond the clamp to ±τ_max alone
double Controller::clamp_torque(StepOutput& out, double* rate_change) const {
  double clip = 0.0, ratio = 0.0, by_rate = 0.0;
  const bool rate = cfg.torque_rate.size() != 0 && data->has_tau_prev;
  for (int k = 0; k < tau_max.size(); ++k) {
    ratio = std::max(ratio, std::abs(out.tau[k]) / tau_max[k]);
    double c = out.tau[k];
    if (rate) {
      const double step = cfg.torque_rate[k] * cfg.dt, prev = data->tau_prev[k];
      c = std::min(prev + step, std::max(prev - step, c));
    }
    c = std::min(tau_max[k], std::max(-tau_max[k], c));
    if (rate) by_rate = std::max(by_rate, std::abs(c - std::min(tau_max[k], std::max(-tau_max[k], out.tau[k]))));
    clip = std::max(clip, std::abs(c - out.tau[k]));
    out.tau[k] = c;
  }
  out.torque_ratio = ratio;
  if (rate_change != nullptr) *rate_change = by_rate;
  return clip;
}

void Controller::check_state(const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>&, double t) const {
  if (!std::isfinite(t)) throw std::invalid_argument("t must be finite [s], got " + py_float(t));
  if (has_t && t < last_t)
    throw std::invalid_argument("t must not decrease: got t=" + py_float(t) + " after t=" + py_float(last_t) +
                                " (Controller.reset() starts a new run)");
  if (data->sizes.nq_base == 7) {
    const double n = q.segment<4>(3).norm();
    if (!(std::abs(n - 1.0) <= cfg.quaternion_tol))
      throw std::invalid_argument("q[3:7], the base orientation quaternion (x, y, z, w), must be a unit quaternion "
                                  "(| |q[3:7]| - 1 | <= " + fmt("%g", cfg.quaternion_tol) + "), got norm " + py_float(n));
  }
}

double Controller::time_left() const { return t_start_ + cfg.time_budget - steady_seconds(); }

// The generalised-momentum disturbance observer (De Luca & Mattone 2003; Haddadin et al. 2017, §3):
//
//     p = M v,   ṗ = Sᵀτ + Jᵀλ + Ṁ v − h + τ_d   (h = C v + g + joint damping; Ṁ v − h = Cᵀv − g − D v)
//     r = K_O ( p − p(0) − ∫ (Sᵀτ + Jᵀλ + Ṁ v − h + r) dt ),   ṙ = K_O (τ_d − r)
//
// so r follows the unmodelled generalised force τ_d (model errors, friction, pushes) through a first-order
// low-pass of time constant 1/K_O. τ and λ are those of the previous tick (they acted over it): τ the torque
// returned, λ the contact wrenches the QP planned — except at the wrist of a robot with an F/T sensor, where
// the measured wrench is used (and the pinned contacts of the force tasks, its model, are left out), so that
// a measured interaction force is not taken for a disturbance. Rectangle rule at the current state. The QP
// then uses h − r: the actuated part of r is compensated by τ, its floating-base part by the contact forces.
void Controller::observe() {
  const ModelSizes& s = data->sizes;
  const MatrixXd& M = kin->M();
  const VectorXd& v = data->v;
  if (!obs_started_) {
    obs_p0_ = M * v;
    obs_int_.setZero(s.nv);
    obs_r_.setZero(s.nv);
    obs_started_ = true;
  } else {
    kin->mdot_v(obs_mdv_);
    obs_beta_ = obs_mdv_ - kin->h();
    if (data->has_tau_prev) obs_beta_.tail(s.na) += data->tau_prev;
    const bool measured = has_wrist && data->wrench.valid;
    for (auto& c : contacts) {
      if (measured && c->pinned) continue;
      obs_beta_.noalias() += c->J.transpose() * lam_prev_.segment(c->lam0, c->dim);
    }
    if (measured) {  // environment on robot: −(the wrench the robot applies), at the tool frame origin
      kin->jacobian(wrist.tool_fid, J_tool_);
      obs_beta_.noalias() -= J_tool_.transpose() * data->wrench.value;
    }
    obs_int_ += (obs_beta_ + obs_r_) * cfg.dt;
    obs_r_ = cfg.observer_gain * (M * v - obs_p0_ - obs_int_);
  }
  kin->shift_h(obs_r_);
}

// The centre of mass the measured contact wrench gives, against the model's (a CoM offset the joint
// encoders cannot see: with the feet on the ground the total contact wrench, not the joint torques, carries
// where the weight acts). The external wrench [f; n_O] on the robot (world axes, about the world origin:
// the support contacts' measured wrench plus, with a wrist F/T sensor, the measured interaction wrench)
// balances gravity and the centroidal momentum rate: n_O = c × f + k̇_G. Quasi-statically (k̇_G ≈ 0; the
// horizontal CoM acceleration is in f) the CoM lies on the line of action of f at the model CoM's height z:
//
//     c_x = (z f_x − n_y) / f_z,   c_y = (n_x + z f_y) / f_z,
//
// and the offset δ = c − c_model (x, y; z is not observable this way) follows it through a first-order
// low-pass of time constant T = com_offset_filter, updated only while the contacts carry at least half the
// model's weight (f_z ≥ m g / 2; else δ is held). The CoM task then regulates c_model + δ. It is exact for
// a mass error too (the line of action does not depend on the mass); what it cannot see: the CoM height,
// and k̇_G (its error averages out over T while the robot balances).
void Controller::estimate_com_offset(const Vector6d& w_contacts) {
  Vector6d w = w_contacts;
  if (has_wrist && data->wrench.valid && !data->wrench.stale) {  // robot on environment at the tool frame origin
    Matrix3d R;
    Vector3d p;
    kin->placement(wrist.tool_fid, R, p);
    const Vector3d f = -data->wrench.value.head<3>();
    w.head<3>() += f;
    w.tail<3>() += -data->wrench.value.tail<3>() + p.cross(f);
  }
  const double fz = w(2);
  if (!(fz >= 0.5 * kin->weight())) return;
  const Vector3d& c = kin->com();
  const double cx = (c.z() * w(0) - w(4)) / fz, cy = (w(3) + c.z() * w(1)) / fz;
  const double a = std::min(1.0, cfg.dt / cfg.com_offset_filter);
  Vector3d& off = data->com_offset;
  off.x() += a * (cx - c.x() - off.x());
  off.y() += a * (cy - c.y() - off.y());
}

void Controller::continue_from(const Controller& o) {
  next_t = o.next_t;
  has_t = o.has_t;
  last_t = o.last_t;
  prev_v_ = o.prev_v_;
  has_prev_v_ = o.has_prev_v_;
  if (o.obs_started_ && o.obs_r_.size() == obs_r_.size() && cfg.observer_gain > 0.0) {
    obs_p0_ = o.obs_p0_;
    obs_int_ = o.obs_int_;
    obs_r_ = o.obs_r_;
    obs_started_ = true;
  }
  if (o.lam_prev_.size() == lam_prev_.size()) lam_prev_ = o.lam_prev_;
}

void Controller::reset() {
  has_t = false;
  last_t = next_t = 0.0;
  data->has_tau_prev = false;
  has_prev_v_ = false;
  data->wrench = MeasuredWrench();
  data->com_offset.setZero();
  obs_started_ = false;
  obs_r_.setZero();
  lam_prev_.setZero();
}

void Controller::hold(const std::string& reason, StepOutput& out) {
  // τ = clip((h − M K_hold v)_a, −τ_max, τ_max): gravity, Coriolis and damping compensation, joint damping
  const ModelSizes& s = data->sizes;
  const VectorXd Kv = cfg.hold_damping * data->v;
  out.tau = kin->h().tail(s.na);
  out.tau.noalias() -= kin->M().bottomRows(s.na) * Kv;
  std::string why = reason;
  if (!finite(out.tau)) {  // (h is finite here: the step refused the state otherwise) a last guard
    out.tau.setZero(s.na);
    why += " (hold torque not finite: zero torque)";
  }
  // the hold's own clamp to ±τ_max is its definition; a change the rate limit made is said
  double d_rate = 0.0;
  clamp_torque(out, &d_rate);
  if (d_rate > cfg.residual_tol) why += fmt(" (rate-limited: %.3g N·m from the hold torque)", d_rate);
  out.qdd.setZero(s.nv);
  out.lam.setZero(form.nlam);
  out.status = Status::HOLD;
  out.fallback = why;
  out.clipped = false;
  out.residual = std::numeric_limits<double>::quiet_NaN();
  finish(out);
}

void Controller::finish(StepOutput& out) {
  out.errors.clear();
  for (auto& t : tasks)
    if (!t->is_constraint()) out.errors.push_back(t->error);
  prev_v_ = data->v;
  has_prev_v_ = true;
  if (out.tau.size() == data->sizes.na) {
    data->tau_prev = out.tau;
    data->has_tau_prev = true;
  }
  if (cfg.observer_gain > 0.0 && out.lam.size() == lam_prev_.size()) lam_prev_ = out.lam;
  out.t_total = steady_seconds() - t_start_;
}

void Controller::read_sensors(const SensorReading& s) {
  MeasuredWrench& w = data->wrench;
  if (s.kind == SensorReading::FT) {
    if (!has_wrist)
      throw std::invalid_argument("robot '" + cfg.robot_name + "' has no force/torque sensor (ft_sensor_link)");
    if (!std::isfinite(s.force.squaredNorm() + s.torque.squaredNorm())) {  // a dropout: keep the last reading
      ++w.stale;
      return;
    }
    if (has_prev_v_) qdd_est_ = (data->v - prev_v_) / cfg.dt;  // q̈ ≈ (v_k − v_{k−1}) / Δt
    w.value = kin->payload_compensated_wrench(wrist.sensor_fid, wrist.tool_fid, wrist.payload, s.force, s.torque,
                                              has_prev_v_ ? &qdd_est_ : nullptr);
    w.valid = true;
    w.stale = 0;
  } else if (s.kind == SensorReading::WRENCH) {
    if (finite(s.wrench)) {
      w.value = s.wrench;
      w.valid = true;
      w.stale = 0;
    } else {
      ++w.stale;
    }
  }
}

}  // namespace qposc
