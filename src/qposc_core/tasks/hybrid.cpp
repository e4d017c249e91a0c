#include "hybrid.hpp"

#include "../model.hpp"

#include <stdexcept>

namespace qposc {

HybridTask::HybridTask(std::shared_ptr<ForceTask> f, const Matrix3d& R_, int axis, bool hold)
    : force(std::move(f)), R(R_), force_axis(axis), hold_orientation(hold) {
  if (axis < 0 || axis > 2) throw std::invalid_argument("force_axis must be 0, 1 or 2");
  n_motion = 2 + (hold ? 3 : 0);
  dim = n_motion + force->dim;
  kp.setZero(2);
  kd.setZero(2);
}

Eigen::Matrix<double, 3, 2> HybridTask::free_axes() const {
  Eigen::Matrix<double, 3, 2> F;
  int c = 0;
  for (int k = 0; k < 3; ++k)
    if (k != force_axis) F.col(c++) = R.col(k);
  return F;
}

void HybridTask::bind(const ModelSizes& m) {
  force->bind(m);
  size_rows(m.nv, n_motion + 1);
  MatrixXd B = MatrixXd::Zero(dim, 3);
  B.bottomRows(force->dim) = force->lam[0].B;
  lam = {LambdaBlock{force->contact, B}};
}

void HybridTask::update(TickData& d) {
  Kinematics& k = *d.kin;
  Matrix3d Rf;
  Vector3d p;
  k.placement(fid, Rf, p);
  k.jacobian(fid, J6_);
  const Vector6d drift = k.drift(fid);
  const Vector6d twist = J6_ * d.v;
  const Eigen::Matrix<double, 3, 2> F = free_axes();
  // position rows: Fᵀ J_lin q̈ = Fᵀ (a_r + K_D (v_r − ẋ) − J̇ v) + K_P Fᵀ (x_r − x); the free axes share one K_D
  const Eigen::Vector2d e = F.transpose() * (p_ref - p);
  A.topRows<2>() = F.transpose() * J6_.topRows<3>();
  b.head<2>() = kp.cwiseProduct(e) +
                F.transpose() * (kd(0) * (v_ref - twist.head<3>()) + a_ref - drift.head<3>());
  error.head<2>() = e;
  if (hold_orientation) {  // as an OrientationTask with a zero reference rate
    const Vector3d er = Kinematics::log3(R_ref * Rf.transpose());
    A.middleRows<3>(2) = J6_.bottomRows<3>();
    b.segment<3>(2) = orientation_kp.cwiseProduct(er) - orientation_kd.cwiseProduct(twist.tail<3>()) - drift.tail<3>();
    error.segment<3>(2) = er;
  }
  force->compute_from(d, J6_, twist, p, drift);
  A.bottomRows(force->dim) = force->A;
  b.tail(force->dim) = force->b;
  error(n_motion) = force->error(0);
}

}  // namespace qposc
