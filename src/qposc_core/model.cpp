// The pinocchio side of the compiled core (the only translation unit that includes pinocchio).
#include "model.hpp"

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/compute-all-terms.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>

#include <stdexcept>

namespace qposc {

namespace pin = pinocchio;

struct Kinematics::Impl {
  pin::Model model;
  pin::Data data;
  VectorXd damping;
  bool has_damping = false;
  VectorXd h;
  VectorXd q, v;      // the state of the last pass (for the CoM terms computed on demand)
  VectorXd zero_nv;   // q̈ = 0 (the lean pass's forward kinematics)
  bool com_terms = false;
  bool com_drift_done = false;
  bool dhg_done = false;
  Vector3d acom = Vector3d::Zero();
  Vector6d hg = Vector6d::Zero(), dhg = Vector6d::Zero();
  pin::Data::Matrix6x J6;
  double mass = 0.0;
  std::unique_ptr<pin::Data> obs;  // the disturbance observer's own data (its Coriolis matrix)
};

static pin::JointModel make_joint(const JointSpec& s) {
  switch (s.type) {
    case RX: return pin::JointModelRX();
    case RY: return pin::JointModelRY();
    case RZ: return pin::JointModelRZ();
    case PX: return pin::JointModelPX();
    case PY: return pin::JointModelPY();
    case PZ: return pin::JointModelPZ();
    case FREE_FLYER: return pin::JointModelFreeFlyer();
    case REVOLUTE_UNALIGNED: return pin::JointModelRevoluteUnaligned(s.axis);
    case PRISMATIC_UNALIGNED: return pin::JointModelPrismaticUnaligned(s.axis);
    case RUBX: return pin::JointModelRUBX();
    case RUBY: return pin::JointModelRUBY();
    case RUBZ: return pin::JointModelRUBZ();
  }
  throw std::invalid_argument("unsupported joint type code " + std::to_string(s.type) + " for joint " + s.name);
}

Kinematics::Kinematics(const std::vector<JointSpec>& joints, const std::vector<FrameSpec>& frames,
                       const VectorXd& damping, const VectorXd& armature, const Vector3d& gravity)
    : impl_(new Impl) {
  pin::Model& m = impl_->model;
  for (const JointSpec& s : joints) {
    const pin::JointIndex id = m.addJoint(s.parent, make_joint(s), pin::SE3(s.R, s.p), s.name);
    m.appendBodyToJoint(id, pin::Inertia(s.mass, s.lever, pin::Symmetric3(s.inertia)), pin::SE3::Identity());
  }
  // frames in the Python model's order, so that frame ids agree (frame 0, "universe", exists)
  for (size_t i = 1; i < frames.size(); ++i) {
    const FrameSpec& f = frames[i];
    const pin::FrameIndex id = m.addFrame(pin::Frame(f.name, f.parent_joint, f.parent_frame, pin::SE3(f.R, f.p),
                                                     static_cast<pin::FrameType>(f.type)),
                                          false);
    if (static_cast<size_t>(id) != i)
      throw std::invalid_argument("frame " + f.name + " got id " + std::to_string(id) + ", expected " +
                                  std::to_string(i) + " (duplicate frame name and type?)");
  }
  if (damping.size() != m.nv || armature.size() != m.nv)
    throw std::invalid_argument("damping and armature need nv entries");
  m.armature = armature;
  m.gravity.linear(gravity);
  Impl& k = *impl_;
  k.damping = damping;
  k.has_damping = damping.size() > 0 && damping.cwiseAbs().maxCoeff() > 0.0;
  k.data = pin::Data(m);
  k.zero_nv = VectorXd::Zero(m.nv);
  k.q = pin::neutral(m);
  k.v = VectorXd::Zero(m.nv);
  k.h = VectorXd::Zero(m.nv);
  k.J6.setZero(6, m.nv);
  k.mass = pin::computeTotalMass(m);
}

Kinematics::~Kinematics() = default;
int Kinematics::nq() const { return impl_->model.nq; }
int Kinematics::nv() const { return impl_->model.nv; }
int Kinematics::nframes() const { return static_cast<int>(impl_->model.nframes); }
double Kinematics::weight() const { return impl_->mass * impl_->model.gravity.linear().norm(); }

void Kinematics::compute(const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& v, bool com_terms) {
  Impl& k = *impl_;
  k.q = q;
  k.v = v;
  if (com_terms) {
    pin::computeAllTerms(k.model, k.data, q, v);
    k.hg = k.data.hg.toVector();
  } else {
    // the same placements, velocities, zero-q̈ accelerations, Jacobians, M and nle as computeAllTerms,
    // without its CoM, CoM Jacobian, centroidal map and energies (≈ 13 % of the pass on the Panda)
    pin::forwardKinematics(k.model, k.data, q, v, k.zero_nv);
    pin::computeJointJacobians(k.model, k.data);
    pin::crba(k.model, k.data, q, pin::Convention::WORLD);
    pin::nonLinearEffects(k.model, k.data, q, v);
  }
  k.com_terms = com_terms;
  k.data.M.triangularView<Eigen::StrictlyLower>() = k.data.M.transpose();
  k.h = k.data.nle;
  if (k.has_damping) k.h += k.damping.cwiseProduct(v);
  k.com_drift_done = false;
  k.dhg_done = false;
}

void Kinematics::ensure_com_terms() {
  Impl& k = *impl_;
  if (k.com_terms) return;
  // a lean pass ran and something asks for the CoM: the whole pass at the same state (same M, h, frames)
  pin::computeAllTerms(k.model, k.data, k.q, k.v);
  k.data.M.triangularView<Eigen::StrictlyLower>() = k.data.M.transpose();
  k.hg = k.data.hg.toVector();
  k.com_terms = true;
}

void Kinematics::mdot_v(VectorXd& out) {
  Impl& k = *impl_;
  if (!k.obs) k.obs.reset(new pin::Data(k.model));
  pin::computeCoriolisMatrix(k.model, *k.obs, k.q, k.v);  // C with Ṁ = C + Cᵀ
  out.noalias() = k.obs->C * k.v;
  out.noalias() += k.obs->C.transpose() * k.v;
}

void Kinematics::shift_h(const VectorXd& r) { impl_->h -= r; }

const MatrixXd& Kinematics::M() const { return impl_->data.M; }
const VectorXd& Kinematics::h() const { return impl_->h; }

void Kinematics::placement(int fid, Matrix3d& R, Vector3d& p) {
  const pin::SE3& oMf = pin::updateFramePlacement(impl_->model, impl_->data, static_cast<pin::FrameIndex>(fid));
  R = oMf.rotation();
  p = oMf.translation();
}

void Kinematics::jacobian(int fid, Matrix6Xd& J) {
  J.setZero(6, impl_->model.nv);
  pin::getFrameJacobian(impl_->model, impl_->data, static_cast<pin::FrameIndex>(fid), pin::LOCAL_WORLD_ALIGNED, J);
}

Vector6d Kinematics::drift(int fid) {
  return pin::getFrameClassicalAcceleration(impl_->model, impl_->data, static_cast<pin::FrameIndex>(fid),
                                            pin::LOCAL_WORLD_ALIGNED)
      .toVector();
}

Vector6d Kinematics::velocity(int fid) {
  return pin::getFrameVelocity(impl_->model, impl_->data, static_cast<pin::FrameIndex>(fid), pin::LOCAL_WORLD_ALIGNED)
      .toVector();
}

const Vector3d& Kinematics::com() {
  ensure_com_terms();
  return impl_->data.com[0];
}
const Vector3d& Kinematics::com_velocity() {
  ensure_com_terms();
  return impl_->data.vcom[0];
}
const Matrix3Xd& Kinematics::com_jacobian() {
  ensure_com_terms();
  return impl_->data.Jcom;
}
const Vector3d& Kinematics::com_drift() {
  ensure_com_terms();
  Impl& k = *impl_;
  if (!k.com_drift_done) {  // from this pass's zero-q̈ accelerations
    pin::centerOfMass(k.model, k.data, pin::ACCELERATION, false);
    k.acom = k.data.acom[0];
    k.com_drift_done = true;
  }
  return k.acom;
}
const Matrix6Xd& Kinematics::centroidal_matrix() {
  ensure_com_terms();
  return impl_->data.Ag;
}
const Vector6d& Kinematics::centroidal_momentum() {
  ensure_com_terms();
  return impl_->hg;
}
const Vector6d& Kinematics::centroidal_drift() {
  ensure_com_terms();
  Impl& k = *impl_;
  if (!k.dhg_done) {
    k.dhg = pin::computeCentroidalMomentumTimeVariation(k.model, k.data).toVector();
    k.dhg_done = true;
  }
  return k.dhg;
}

Vector3d Kinematics::log3(const Matrix3d& R) { return pin::log3(R); }

Vector6d Kinematics::payload_compensated_wrench(int sensor_fid, int tool_fid, const Payload& payload,
                                                const Vector3d& force, const Vector3d& torque,
                                                const VectorXd* qdd_est) {
  Impl& k = *impl_;
  const auto sid = static_cast<pin::FrameIndex>(sensor_fid);
  const pin::SE3 oMs = pin::updateFramePlacement(k.model, k.data, sid);
  pin::Force w(force, torque);
  if (payload.mass > 0.0) {  // w_s = F_sensor − Y (a − a_g) − v ×* (Y v), sensor frame
    const pin::Inertia Y(payload.mass, payload.com, pin::Symmetric3(payload.inertia));
    const pin::Motion vs = pin::getFrameVelocity(k.model, k.data, sid, pin::LOCAL);
    pin::Motion as = pin::getFrameAcceleration(k.model, k.data, sid, pin::LOCAL);  // spatial, at q̈ = 0
    if (qdd_est != nullptr) {
      k.J6.setZero();
      pin::getFrameJacobian(k.model, k.data, sid, pin::LOCAL, k.J6);
      as = as + pin::Motion(Vector6d(k.J6 * *qdd_est));
    }
    const pin::Motion ag(Vector3d(oMs.rotation().transpose() * k.model.gravity.linear()), Vector3d::Zero());
    w = w - Y * (as - ag) - vs.cross(Y * vs);
  }
  // world axes about the tool origin: the frame (I, p_tool) sees oMs as (I, −p) oMs
  const Vector3d p = pin::updateFramePlacement(k.model, k.data, static_cast<pin::FrameIndex>(tool_fid)).translation();
  return pin::SE3(Matrix3d::Identity(), -p).act(oMs.act(w)).toVector();
}

}  // namespace qposc
