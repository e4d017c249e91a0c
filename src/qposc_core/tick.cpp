// Task rows, QP assembly (the "reduced" formulation of osc/formulation.py), ProxSuite solve and
// extraction. Row order and values follow the Python classes exactly.
#include "core.hpp"

#include <proxsuite/proxqp/dense/dense.hpp>

#include "active_set_guess.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace qposc {

namespace pq = proxsuite::proxqp;

static inline double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double ContactSpec::activation(double t) const {
  // as PointContact.activation: min(1, max(0, a0 + slope (t − t0))) (NaN from ±inf·0 gives 0)
  const double a = a0 + slope * (t - t0);
  return std::min(1.0, std::max(0.0, a));
}

struct Tick::Solver {
  std::unique_ptr<pq::dense::QP<double>> qp;
  ActiveSetGuess guess;
  VectorXd z_prev, x, y, z;  // the last solution's inequality multipliers; the guess
  bool has_prev = false;
};

Tick::Tick(std::shared_ptr<Kinematics> kin, int na, std::vector<ContactSpec> contacts, std::vector<Item> items,
           int m_eq, int m_in, double regularization, const VectorXd& tau_max, double residual_tol,
           const SolverSettings& settings)
    : kin_(std::move(kin)),
      nv_(kin_->nv()),
      na_(na),
      nu_(kin_->nv() - na),
      m_eq_(m_eq),
      m_in_(m_in),
      nq_base_(kin_->nq() - na),
      reg_(regularization),
      contacts_(std::move(contacts)),
      items_(std::move(items)),
      tau_max_(tau_max),
      residual_tol_(residual_tol),
      settings_(settings),
      solver_(new Solver) {
  if (nu_ != 0 && nu_ != 6) throw std::invalid_argument("qposc core: expected 0 or 6 unactuated rows");
  nlam_ = 0;
  for (ContactSpec& c : contacts_) {
    if (c.lam0 != nlam_) throw std::invalid_argument("qposc core: contact λ columns must be consecutive");
    nlam_ += c.dim;
    c.J6.setZero(6, nv_);
    c.J.setZero(c.dim, nv_);
  }
  n_ = nv_ + nlam_;
  solver_->guess.resize(n_, m_eq_, m_in_);
  rows_buf_.resize(std::max(m_eq_, m_in_));
  use_guess_ = uses_active_set_guess();
  com_terms_ = false;
  for (const Item& it : items_) com_terms_ = com_terms_ || it.kind == COM || it.kind == MOMENTUM;
  for (const ContactSpec& c : contacts_) contact_dims_.push_back(c.dim);
  if (tau_max_.size() != na_) throw std::invalid_argument("qposc core: tau_max needs na entries");
  motion_of_contact_.assign(contacts_.size(), -1);
  int m_eq_check = nu_, m_in_check = 0;
  for (size_t i = 0; i < items_.size(); ++i) {
    Item& it = items_[i];
    if (it.contact >= static_cast<int>(contacts_.size())) throw std::invalid_argument("qposc core: bad contact index");
    if (it.kind == MOTION) motion_of_contact_[it.contact] = static_cast<int>(i);
    if (it.err_dim < 0) it.err_dim = it.dim;
    if (it.role != CONSTRAINT) {
      n_errors_ += it.err_dim;
      error_dims_.push_back(it.err_dim);
    }
    const bool shaped = it.kind == IMPEDANCE && it.inertia.size() > 0;
    if (shaped) needs_wrench_ = true;
    if (shaped && (it.contact < 0 || it.B.rows() != it.dim || it.B.cols() != 3))
      throw std::invalid_argument("qposc core: inertia shaping needs its pinned contact's λ block");
    if (it.kind == FORCE || it.kind == HYBRID) {
      needs_wrench_ = true;
      if (it.contact < 0 || it.B.rows() != it.dim || it.B.cols() != contacts_[it.contact].dim)
        throw std::invalid_argument("qposc core: force rows need their pinned contact's λ block");
    }
    it.error.setZero(it.err_dim < 0 ? it.dim : it.err_dim);
    it.b.setZero(it.dim);
    it.A.setZero(it.dim, nv_);
    it.lower.setZero(it.dim);
    it.upper.setZero(it.dim);
    if (it.role == HARD) {
      if (it.row != m_eq_check) throw std::invalid_argument("qposc core: equality rows out of order");
      m_eq_check += it.dim;
    } else if (it.role == CONSTRAINT) {
      if (it.row != m_in_check) throw std::invalid_argument("qposc core: inequality rows out of order");
      m_in_check += it.dim;
    }
    if (it.kind == CONE) {
      it.lower.setConstant(-std::numeric_limits<double>::infinity());
      it.upper.setZero();
    }
  }
  if (m_eq_check != m_eq_ || m_in_check != m_in_) throw std::invalid_argument("qposc core: row counts disagree");
  H_.setZero(n_, n_);
  g_.setZero(n_);
  A_.setZero(m_eq_, n_);
  b_.setZero(m_eq_);
  C_const_.setZero(m_in_, n_);
  l_.setZero(m_in_);
  u_.setZero(m_in_);
  x_.setZero(n_);
  Jc_.setZero(nlam_, nv_);
  J6_.setZero(6, nv_);
  error_buffer_.setZero(n_errors_);
  refresh_constants();
}

Tick::~Tick() = default;

Item& Tick::item(int i) {
  if (i < 0 || i >= static_cast<int>(items_.size())) throw std::out_of_range("qposc core: item index");
  return items_[i];
}

ContactSpec& Tick::contact(int j) {
  if (j < 0 || j >= static_cast<int>(contacts_.size())) throw std::out_of_range("qposc core: contact index");
  return contacts_[j];
}

int Tick::contact_motion_item(int j) const { return motion_of_contact_.at(j); }

void Tick::reset_solver() {
  solver_->qp.reset();
  solver_->has_prev = false;
}

bool Tick::uses_active_set_guess() const {
  // osc/solvers.py ProxQPSolver.uses_active_set_guess
  if (!settings_.warm_start || settings_.active_set_guess == 0) return false;
  return settings_.active_set_guess == 1 || n_ <= kActiveSetGuessAutoMaxN;
}

// the parts of H and C that never change: ε I, posture / force-reference costs, joint limits and cones
void Tick::refresh_constants() {
  H_const_ = reg_ * RowMatrixXd::Identity(n_, n_);
  C_const_.setZero();
  for (Item& it : items_) {
    if (it.role == SOFT && it.kind == POSTURE) {
      H_const_.diagonal().segment(nu_, na_).array() += it.weight;
    } else if (it.role == SOFT && it.kind == FORCE_REF) {
      const int c0 = nv_ + contacts_[it.contact].lam0;
      H_const_.diagonal().segment(c0, it.dim) += it.weight * it.scale.cwiseAbs2();
    } else if (it.role == CONSTRAINT && (it.kind == JPOS_LIMIT || it.kind == JVEL_LIMIT)) {
      for (int k = 0; k < na_; ++k) C_const_(it.row + k, nu_ + k) = 1.0;
    } else if (it.role == CONSTRAINT && it.kind == CONE) {
      const ContactSpec& c = contacts_[it.contact];
      C_const_.block(it.row, nv_ + c.lam0, it.dim, c.dim) = it.G;
    }
  }
}

// tasks/force.py ForceTask.compute_from: row0 (motion along d) and rows row0+1 … row0+3 (λ pinned)
void Tick::force_rows(Item& it, int row0, const Matrix6Xd& J6, const Vector6d& twist, const Vector3d& x,
                      const Vector6d& drift) {
  ForceLawState& s = it.fl;
  const Vector3d& d = s.d;
  const double vel = d.dot(twist.head<3>());
  const Vector3d f_vec = wrench_.head<3>();
  const double f = d.dot(f_vec);
  s.force = f;
  const double e_f = s.f_d - f;
  it.error(it.err_dim - 1) = e_f;
  double a = 0.0, ff = 0.0;
  if (s.law == EXPLICIT) {
    const double dt = s.dt;
    bool done = false;
    if (s.status == NO_CONTACT) {  // hold where the search stopped; command no force
      const double err = d.dot(s.hold - x);
      a = 100.0 * err - 20.0 * vel;
      ff = f;
      done = true;
    }
    if (!done) {
      const bool touching = f >= s.contact_threshold;
      if (touching) {
        s.has_search_start = false;
      } else if (!s.has_search_start) {
        s.search_start = d.dot(x);
        s.has_search_start = true;
      }
      const double travelled = s.has_search_start ? d.dot(x) - s.search_start : 0.0;
      if (!touching && travelled > s.search_distance) {
        s.status = NO_CONTACT;
        s.hold = x;
        s.has_hold = true;
        s.integral = 0.0;
        a = -20.0 * vel;
        ff = f;
        done = true;
      }
      if (!done) {
        const double v_reg = 0.9 * s.speed_limit;
        const double acc = s.has_vel_prev ? (vel - s.vel_prev) / dt : 0.0;
        s.vel_prev = vel;
        s.has_vel_prev = true;
        const double v_ahead = vel + 2.0 * dt * std::max(acc, 0.0);
        if (s.limited)
          s.limited = v_ahead > 0.7 * s.speed_limit;
        else
          s.limited = v_ahead > v_reg;
        s.status = touching ? CONTACT : SEARCHING;
        if (s.limited) {  // runaway protection: regulate the speed, assume only the measured force
          s.command = f;
          a = s.k_speed * (v_reg - vel);
          ff = f;
        } else {
          if (touching && wrench_stale_ == 0) s.integral += e_f * dt;
          const double lim = s.integral_limit;
          if (s.integral > lim)
            s.integral = lim;
          else if (s.integral < -lim)
            s.integral = -lim;
          const double F_cmd = s.f_d + s.kp * e_f + s.ki * s.integral;
          s.command = F_cmd;
          a = -s.damping * vel;
          ff = F_cmd;
        }
      }
    }
  } else {  // environment-model laws "fe" / "fd"
    double fdot;
    if (s.derivative_velocity)
      fdot = s.k_e * vel;
    else
      fdot = s.has_f_prev ? (f - s.f_prev) / s.dt : 0.0;
    s.f_prev = f;
    s.has_f_prev = true;
    const double edot = s.fdot_d - fdot;
    a = (s.fddot_d + s.kvf * edot + s.kpf * e_f) / s.k_e;
    ff = s.law == LAW_FE ? f : s.f_d;
    s.command = ff;
  }
  it.A.row(row0) = d.transpose() * J6.topRows<3>();
  it.b(row0) = a - d.dot(drift.head<3>());
  if (s.compensate_tangential)
    it.b.segment<3>(row0 + 1) = (f - ff) * d - f_vec;
  else
    it.b.segment<3>(row0 + 1) = -ff * d;
}

// the rows of one item for this tick: A (dim × nv, on q̈) and b, or the bounds of a constraint
void Tick::compute_item(Item& it, double t, const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& v) {
  Kinematics& k = *kin_;
  // the frame tasks' placement (R, p) and Jacobian J6 of their frame, read once here
  Matrix3d R;
  Vector3d p;
  Matrix6Xd& J6 = J6_;
  if (it.kind == FRAME || it.kind == FORCE || it.kind == HYBRID || it.kind == IMPEDANCE) {
    k.placement(it.fid, R, p);
    k.jacobian(it.fid, J6);
  }
  switch (it.kind) {
    case FRAME: {  // tasks/frame.py
      const Vector6d d = k.drift(it.fid);
      Vector6d e;
      if (it.r0 < 3) e.head<3>() = it.p_ref - p;
      if (it.r0 + it.dim > 3) e.tail<3>() = Kinematics::log3(it.R_ref * R.transpose());
      it.error = e.segment(it.r0, it.dim);
      it.A = J6.middleRows(it.r0, it.dim);
      // b = K_P e + (a_r + K_D v_r) − J̇ v − K_D (J v)
      it.b = it.kp.cwiseProduct(it.error) + it.offset - d.segment(it.r0, it.dim) - it.kd.cwiseProduct(it.A * v);
      break;
    }
    case POSTURE: {  // tasks/posture.py
      it.error = it.q_ref - q.segment(nq_base_, na_);
      it.b = it.kp.cwiseProduct(it.error) + it.offset - it.kd.cwiseProduct(v.segment(nu_, na_));
      if (it.role == HARD) {
        it.A.setZero();
        for (int j = 0; j < na_; ++j) it.A(j, nu_ + j) = 1.0;
      }
      break;
    }
    case COM: {  // tasks/com.py
      const Vector3d e = it.c_ref - k.com();
      const Vector3d de = it.cv_ref - k.com_velocity();
      const Vector3d acc = it.ca_ref - k.com_drift();
      const Matrix3Xd& Jc = k.com_jacobian();
      for (int r = 0; r < it.dim; ++r) {
        const int ax = it.axes[r];
        it.error(r) = e(ax);
        it.A.row(r) = Jc.row(ax);
        it.b(r) = acc(ax) + it.kp(r) * e(ax) + it.kd(r) * de(ax);
      }
      break;
    }
    case MOMENTUM: {  // tasks/momentum.py
      it.error = it.h_ref - k.centroidal_momentum().segment(it.r0, it.dim);
      it.A = k.centroidal_matrix().middleRows(it.r0, it.dim);
      it.b = it.dh_ref + it.kd.cwiseProduct(it.error) - k.centroidal_drift().segment(it.r0, it.dim);
      break;
    }
    case FORCE: {  // tasks/force.py ForceTask.compute
      const Vector6d twist = J6 * v;
      force_rows(it, 0, J6, twist, p, k.drift(it.fid));
      break;
    }
    case HYBRID: {  // tasks/hybrid.py HybridTask.compute
      const Vector6d drift = k.drift(it.fid);
      const Vector6d twist = J6 * v;
      Vector6d e6 = Vector6d::Zero();
      e6.head<3>() = it.p_ref - p;
      if (it.hold_orientation) e6.tail<3>() = Kinematics::log3(it.R_ref * R.transpose());
      const int m = it.n_motion;
      const VectorXd e = it.P * e6;
      it.A.topRows(m) = it.P * J6;
      const Vector6d w6 = it.kd6.cwiseProduct(it.v6_ref - twist) + it.a6_ref - drift;
      it.b.head(m) = it.kp_m.cwiseProduct(e) + it.P * w6;
      it.error.head(m) = e;
      force_rows(it, m, J6, twist, p, drift);
      break;
    }
    case IMPEDANCE: {  // tasks/impedance.py ImpedanceTask.compute
      const Vector3d& x = p;
      const int kk = static_cast<int>(it.D.cols());
      const MatrixXd JD = it.D.transpose() * J6.topRows<3>();
      const VectorXd e = it.D.transpose() * (x - it.p_ref);
      const VectorXd edot = it.D.transpose() * (J6.topRows<3>() * v - it.cv_ref);
      it.error.head(kk) = -e;  // reference − measured
      const VectorXd a_ref = it.D.transpose() * it.ca_ref;
      VectorXd a;
      const bool shaping = it.inertia.size() > 0;
      if (shaping) {
        const Vector3d F_ext = -wrench_.head<3>();  // environment on robot
        a = a_ref + (it.D.transpose() * F_ext - it.damping.cwiseProduct(edot) - it.stiffness.cwiseProduct(e))
                        .cwiseQuotient(it.inertia);
      } else {
        const MatrixXd Minv_JT = k.M().partialPivLu().solve(JD.transpose());
        const MatrixXd Linv = JD * Minv_JT;  // Λ⁻¹ along the axes
        VectorXd damp;
        if (it.damping.size() == 0) {  // K_D = ζ (Λ^½ K_P^½ + K_P^½ Λ^½)
          Eigen::SelfAdjointEigenSolver<MatrixXd> eig(Linv);
          const VectorXd& w = eig.eigenvalues();
          const double wmax = std::max(w.maxCoeff(), 1e-300);
          VectorXd s(kk);
          for (int j = 0; j < kk; ++j) s(j) = w(j) > 1e-12 * wmax ? 1.0 / std::sqrt(std::max(w(j), 1e-300)) : 0.0;
          const MatrixXd L_half = eig.eigenvectors() * s.asDiagonal() * eig.eigenvectors().transpose();
          const VectorXd kp_half = it.stiffness.cwiseSqrt();
          const MatrixXd KD = it.damping_ratio * (L_half * kp_half.asDiagonal() + kp_half.asDiagonal() * L_half);
          damp = KD * edot;
        } else {
          damp = it.damping.cwiseProduct(edot);
        }
        a = a_ref - Linv * (damp + it.stiffness.cwiseProduct(e));
      }
      const VectorXd drift = it.D.transpose() * k.drift(it.fid).head<3>();
      it.A.topRows(kk) = JD;
      it.b.head(kk) = a - drift;
      if (shaping) it.b.tail<3>() = -wrench_.head<3>();
      break;
    }
    case JOINT_IMPEDANCE: {  // tasks/impedance.py JointImpedanceTask.compute
      const MatrixXd& M = k.M();
      it.error = it.q_ref - q;
      it.A = M;
      it.b = M * it.lim_b + it.kd.cwiseProduct(it.lim_a - v) + it.kp.cwiseProduct(it.error);
      break;
    }
    case FORCE_REF:  // tasks/force.py ContactForceTask: constant rows, b = scale ∘ λ_ref
      it.b = it.b_const;
      it.error.setZero();
      break;
    case TORQUE_LIMIT:
      break;
    case JPOS_LIMIT: {  // tasks/limits.py
      const double T = it.horizon, kk = 2.0 / (T * T);
      const VectorXd drift = q.segment(nq_base_, na_) + v.segment(nu_, na_) * T;
      it.lower = kk * (it.lim_a - drift);
      it.upper = kk * (it.lim_b - drift);
      break;
    }
    case JVEL_LIMIT: {
      const double inv = 1.0 / it.horizon;
      it.lower = (-it.lim_b - v.segment(nu_, na_)) * inv;
      it.upper = (it.lim_b - v.segment(nu_, na_)) * inv;
      break;
    }
    case CONE: {  // tasks/contact.py _ContactRows
      const ContactSpec& c = contacts_[it.contact];
      const double alpha = c.activation(t);
      const int i = it.normal_row;
      it.lower(i) = -std::numeric_limits<double>::infinity();
      it.upper(i) = -c.f_min * alpha;
      it.upper(i + 1) = (alpha >= 1.0 ? c.f_max : c.ramp_force) * alpha;
      break;
    }
    case MOTION: {  // tasks/contact.py _ContactMotion
      const ContactSpec& c = contacts_[it.contact];
      k.placement(c.fid, R, p);
      if (!it.has_ref) {  // hold the placement of the first tick the contact is used
        it.R_ref = R;
        it.p_ref = p;
        it.has_ref = true;
      }
      const Vector6d d6 = k.drift(c.fid);
      if (it.dim == 3) {
        Vector3d e = it.p_ref - p;
        Vector3d drift = d6.head<3>();
        if (c.radius != 0.0) {  // rolling: only the normal position is held
          e = c.normal.dot(e) * c.normal;
          drift += c.rNx * d6.tail<3>();
        }
        it.error = e;
        it.b = it.kp.cwiseProduct(e) - it.kd.cwiseProduct(c.J * v) - drift;
      } else {
        Vector6d e;
        e.head<3>() = it.p_ref - p;
        e.tail<3>() = Kinematics::log3(it.R_ref * R.transpose());
        it.error = e;
        it.b = it.kp.cwiseProduct(e) - it.kd.cwiseProduct(c.J * v) - d6;
      }
      if (c.activation(t) > 0.0) {
        it.A = c.J;
      } else {  // released: 0 = 0
        it.A.setZero();
        it.b.setZero();
      }
      break;
    }
    default:
      throw std::logic_error("qposc core: unknown item kind");
  }
}

void Tick::assemble(double t, const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& v) {
  Kinematics& k = *kin_;
  const MatrixXd& M = k.M();
  const VectorXd& h = k.h();
  for (ContactSpec& c : contacts_) {  // contact Jacobians first: λ columns and motion rows share them
    k.jacobian(c.fid, c.J6);
    if (c.dim == 6) {
      c.J = c.J6;
    } else if (c.radius == 0.0) {
      c.J = c.J6.topRows<3>();
    } else {  // sphere foot: the material point at the contact point, J_lin + r [n]× J_ang
      c.J = c.J6.topRows<3>() + c.rNx * c.J6.bottomRows<3>();
    }
    Jc_.middleRows(c.lam0, c.dim) = c.J;
  }
  H_ = H_const_;
  g_.setZero();
  const int nl = nlam_;
  for (Item& it : items_) {
    compute_item(it, t, q, v);
    if (it.role == SOFT) {
      if (it.kind == POSTURE) {
        g_.segment(nu_, na_).noalias() -= it.weight * it.b;
      } else if (it.kind == FORCE_REF) {
        g_.segment(nv_ + contacts_[it.contact].lam0, it.dim) -= it.weight * it.scale.cwiseProduct(it.b);
      } else {  // rows on q̈: H += w AᵀA, g −= w Aᵀ b
        H_.topLeftCorner(nv_, nv_).noalias() += it.weight * (it.A.transpose() * it.A);
        g_.head(nv_).noalias() -= it.weight * (it.A.transpose() * it.b);
        if (it.contact >= 0 && it.B.size()) {  // rows [A  B] with B on the contact's λ
          const ContactSpec& c = contacts_[it.contact];
          const int c0 = nv_ + c.lam0;
          const MatrixXd AtB = it.weight * (it.A.transpose() * it.B);
          H_.block(0, c0, nv_, c.dim) += AtB;
          H_.block(c0, 0, c.dim, nv_) += AtB.transpose();
          H_.block(c0, c0, c.dim, c.dim).noalias() += it.weight * (it.B.transpose() * it.B);
          g_.segment(c0, c.dim).noalias() -= it.weight * (it.B.transpose() * it.b);
        }
      }
    } else if (it.role == HARD) {
      A_.block(it.row, 0, it.dim, nv_) = it.A;
      if (it.contact >= 0 && it.B.size()) {
        const ContactSpec& c = contacts_[it.contact];
        A_.block(it.row, nv_ + c.lam0, it.dim, c.dim) = it.B;
      }
      b_.segment(it.row, it.dim) = it.b;
    }
  }
  if (nu_) {  // the base rows of the dynamics: M_u q̈ − J_uᵀ λ = −h_u
    A_.topLeftCorner(nu_, nv_) = M.topRows(nu_);
    if (nl) A_.block(0, nv_, nu_, nl) = -Jc_.leftCols(nu_).transpose();
    b_.head(nu_) = -h.head(nu_);
  }
  C_ = C_const_;
  for (Item& it : items_) {
    if (it.role != CONSTRAINT) continue;
    if (it.kind == TORQUE_LIMIT) {  // τ = M_a q̈ + h_a − J_aᵀ λ within ±τ_max
      C_.block(it.row, 0, na_, nv_) = M.bottomRows(na_);
      if (nl) C_.block(it.row, nv_, na_, nl) = -Jc_.rightCols(na_).transpose();
      l_.segment(it.row, na_) = -it.lim_b - h.tail(na_);
      u_.segment(it.row, na_) = it.lim_b - h.tail(na_);
    } else {
      l_.segment(it.row, it.dim) = it.lower;
      u_.segment(it.row, it.dim) = it.upper;
    }
  }
}

void Tick::torque(const Eigen::Ref<const VectorXd>& x, Eigen::Ref<VectorXd> tau) const {
  const MatrixXd& M = kin_->M();
  tau = kin_->h().tail(na_);
  tau.noalias() += M.bottomRows(na_) * x.head(nv_);
  if (nlam_) tau.noalias() -= Jc_.rightCols(na_).transpose() * x.tail(nlam_);
}

static bool finite(const Eigen::Ref<const VectorXd>& x) { return std::isfinite(x.squaredNorm()); }

TickOutput Tick::step(const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& v, double t,
                      Eigen::Ref<VectorXd> tau, Eigen::Ref<VectorXd> qdd, Eigen::Ref<VectorXd> lam,
                      Eigen::Ref<VectorXd> errors, SensorInput* sensor) {
  TickOutput out;
  const double t0 = now();
  kin_->compute(q, v, com_terms_);
  if (!std::isfinite(kin_->h().squaredNorm())) {
    out.status = last_status_ = "state not finite";
    out.code = 5;
    return out;
  }
  if (sensor != nullptr) {  // osc/controller.py _read_wrench: a non-finite reading keeps the last one
    SensorInput& s = *sensor;
    s.fresh = s.mode != 0 && std::isfinite(s.force.squaredNorm() + s.torque.squaredNorm());
    s.stale_out = s.fresh ? 0 : (s.mode != 0 ? s.stale + 1 : s.stale);
    if (s.fresh && s.mode == 1) {
      VectorXd qdd_est;
      if (s.prev_v != nullptr) qdd_est = (v - *s.prev_v) / estimator.dt;
      set_wrench(kin_->payload_compensated_wrench(estimator.sensor_fid, estimator.tool_fid, estimator.mass,
                                                  estimator.com, estimator.inertia, s.force, s.torque,
                                                  s.prev_v != nullptr ? &qdd_est : nullptr),
                 0);
    } else if (s.fresh) {
      Vector6d w;
      w << s.force, s.torque;
      set_wrench(w, 0);
    } else {
      wrench_stale_ = s.stale_out;
    }
    if (needs_wrench_ && s.stale_out && (!has_wrench_ || s.stale_out > stale_ticks)) {
      out.code = 7;
      return out;
    }
  }
  if (needs_wrench_ && !has_wrench_) {
    out.code = 6;
    return out;
  }
  const double t1 = now();
  assemble(t, q, v);
  const double t2 = now();
  // ProxSuite dense, kept alive and warm-started (osc/solvers.py ProxQPSolver)
  auto& qp = solver_->qp;
  const bool has_eq = m_eq_ > 0, has_in = m_in_ > 0;
  using InitialGuess = pq::InitialGuessStatus;
  const InitialGuess warm =
      settings_.warm_start ? InitialGuess::WARM_START_WITH_PREVIOUS_RESULT : InitialGuess::NO_INITIAL_GUESS;
  if (!qp) {
    qp.reset(new pq::dense::QP<double>(n_, m_eq_, m_in_));
    auto& s = qp->settings;
    s.eps_abs = settings_.eps_abs;
    s.eps_rel = 0.0;
    s.max_iter = settings_.max_iter;
    s.max_iter_in = settings_.max_iter_in;
    s.default_rho = settings_.rho;
    s.verbose = false;
    s.compute_timings = false;
    if (settings_.eps_infeasible >= 0) s.eps_primal_inf = s.eps_dual_inf = settings_.eps_infeasible;
    s.initial_guess = warm;
    if (has_eq && has_in)
      qp->init(H_, g_, A_, b_, C_, l_, u_);
    else if (has_eq)
      qp->init(H_, g_, A_, b_, proxsuite::nullopt, proxsuite::nullopt, proxsuite::nullopt);
    else if (has_in)
      qp->init(H_, g_, proxsuite::nullopt, proxsuite::nullopt, C_, l_, u_);
    else
      qp->init(H_, g_, proxsuite::nullopt, proxsuite::nullopt, proxsuite::nullopt, proxsuite::nullopt,
               proxsuite::nullopt);
  } else {
    const bool pre = settings_.update_preconditioner;
    if (has_eq && has_in)
      qp->update(H_, g_, A_, b_, C_, l_, u_, pre);
    else if (has_eq)
      qp->update(H_, g_, A_, b_, proxsuite::nullopt, proxsuite::nullopt, proxsuite::nullopt, pre);
    else if (has_in)
      qp->update(H_, g_, proxsuite::nullopt, proxsuite::nullopt, C_, l_, u_, pre);
    else
      qp->update(H_, g_, proxsuite::nullopt, proxsuite::nullopt, proxsuite::nullopt, proxsuite::nullopt,
                 proxsuite::nullopt, pre);
  }
  // the exact KKT solution on the last tick's active set, if it is the optimum (osc/active_set_guess.py)
  Solver& sv = *solver_;
  bool guessed = false;
  if (sv.has_prev && use_guess_) {
    ++guess_tries_;
    if (sv.guess.solve(H_, g_, A_, b_, C_, l_, u_, sv.z_prev, settings_.eps_abs, sv.x, sv.y, sv.z)) {
      qp->results.x = sv.x;
      if (has_eq) qp->results.y = sv.y;
      if (has_in) qp->results.z.head(m_in_) = sv.z;
      guessed = true;
    }
  }
  qp->solve();
  bool ok = qp->results.info.status == pq::QPSolverOutput::PROXQP_SOLVED;
  if (guessed && ok && qp->results.info.iter == 0) ++guess_hits_;
  auto status_name = [](pq::QPSolverOutput s) -> std::string {
    switch (s) {
      case pq::QPSolverOutput::PROXQP_SOLVED: return "PROXQP_SOLVED";
      case pq::QPSolverOutput::PROXQP_MAX_ITER_REACHED: return "PROXQP_MAX_ITER_REACHED";
      case pq::QPSolverOutput::PROXQP_PRIMAL_INFEASIBLE: return "PROXQP_PRIMAL_INFEASIBLE";
      case pq::QPSolverOutput::PROXQP_DUAL_INFEASIBLE: return "PROXQP_DUAL_INFEASIBLE";
      default: return "PROXQP_STATUS_" + std::to_string(static_cast<int>(s));
    }
  };
  out.status = status_name(qp->results.info.status);
  if (!ok && settings_.warm_start) {  // a warm start far from the answer: retry once cold
    const std::string first = out.status;
    qp->settings.initial_guess = InitialGuess::NO_INITIAL_GUESS;
    qp->solve();
    qp->settings.initial_guess = warm;
    ++cold_retries_;
    ok = qp->results.info.status == pq::QPSolverOutput::PROXQP_SOLVED;
    out.status = ok ? status_name(qp->results.info.status)
                    : first + ", cold retry " + status_name(qp->results.info.status);
  }
  out.iterations = static_cast<int>(qp->results.info.iter);
  sv.has_prev = ok;
  if (ok && has_in) sv.z_prev = qp->results.z.head(m_in_);
  last_status_ = out.status;
  const double t3 = now();
  out.t_model = t1 - t0;
  out.t_assembly = t2 - t1;
  out.t_solve = t3 - t2;
  if (!ok) return out;
  x_ = qp->results.x;
  if (!finite(x_)) {
    out.code = 2;
    return out;
  }
  // constraint residual (osc/safety.py constraint_violation)
  double r = 0.0;
  if (m_eq_) {
    auto Ax = rows_buf_.head(m_eq_);
    Ax.noalias() = A_ * x_;
    r = (Ax - b_).cwiseAbs().maxCoeff();
  }
  if (m_in_) {
    auto c = rows_buf_.head(m_in_);
    c.noalias() = C_ * x_;
    const double ri = (c - u_).cwiseMax(l_ - c).maxCoeff();
    if (!(ri <= r)) r = ri;
  }
  out.residual = r;
  if (!(r <= residual_tol_)) {
    out.code = 3;
    return out;
  }
  qdd = x_.head(nv_);
  if (nlam_) lam = x_.tail(nlam_);
  torque(x_, tau);
  if (!finite(tau)) {
    out.code = 4;
    return out;
  }
  // clamp to ±τ_max (osc/safety.py clamp_torque)
  double clip = 0.0;
  for (int k = 0; k < na_; ++k) {
    const double c = std::min(tau_max_[k], std::max(-tau_max_[k], tau[k]));
    clip = std::max(clip, std::abs(c - tau[k]));
    tau[k] = c;
  }
  out.clipped = clip > residual_tol_;
  int off = 0;
  for (const Item& it : items_) {
    if (it.role == CONSTRAINT) continue;
    errors.segment(off, it.err_dim) = it.error;
    off += it.err_dim;
  }
  out.solved = true;
  out.code = 0;
  out.t_extract = now() - t3;
  return out;
}

}  // namespace qposc
