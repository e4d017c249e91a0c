#include "impedance.hpp"

#include "../model.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace qposc {

ImpedanceTask::ImpedanceTask(const MatrixXd& D_, std::shared_ptr<Contact> c) : contact(std::move(c)), D(D_) {
  if (D.rows() != 3 || D.cols() < 1 || D.cols() > 3) throw std::invalid_argument("ImpedanceTask: D must be 3 × k");
  k = static_cast<int>(D.cols());
  dim = k + (contact ? 3 : 0);
  stiffness.setZero(k);
  if (contact) contact->pinned = true;
}

void ImpedanceTask::bind(const ModelSizes& m) {
  size_rows(m.nv, k);
  lam.clear();
  if (contact) {
    MatrixXd B = MatrixXd::Zero(dim, 3);
    B.bottomRows<3>().setIdentity();
    lam.push_back(LambdaBlock{contact, B});
  }
}

void ImpedanceTask::update(TickData& d) {
  Kinematics& kin = *d.kin;
  Matrix3d R;
  Vector3d x;
  kin.placement(fid, R, x);
  kin.jacobian(fid, J6_);
  const MatrixXd JD = D.transpose() * J6_.topRows<3>();
  const VectorXd e = D.transpose() * (x - p_ref);
  const VectorXd edot = D.transpose() * (J6_.topRows<3>() * d.v - v_ref);
  error = -e;  // reference − measured, like every task
  VectorXd a = D.transpose() * a_ref;
  if (shaping()) {
    if (!d.wrench.valid)
      throw std::invalid_argument(name + ": inertia shaping needs the measured wrench (pass the F/T sensors to step)");
    const Vector3d F_ext = -d.wrench.value.head<3>();  // environment on robot
    const VectorXd KD = damping.size() ? damping : VectorXd(2.0 * damping_ratio * (stiffness.cwiseProduct(inertia)).cwiseSqrt());
    a += (D.transpose() * F_ext - KD.cwiseProduct(edot) - stiffness.cwiseProduct(e)).cwiseQuotient(inertia);
    b.tail<3>() = F_ext;
  } else {
    const MatrixXd Linv = JD * kin.M().llt().solve(JD.transpose());  // Λ⁻¹ along the axes
    VectorXd damp;
    if (damping.size() == 0) {  // K_D = ζ (Λ^½ K_P^½ + K_P^½ Λ^½)
      Eigen::SelfAdjointEigenSolver<MatrixXd> eig(Linv);
      const VectorXd& w = eig.eigenvalues();
      const double wmax = std::max(w.maxCoeff(), 1e-300);
      VectorXd s(k);
      for (int j = 0; j < k; ++j) s(j) = w(j) > 1e-12 * wmax ? 1.0 / std::sqrt(std::max(w(j), 1e-300)) : 0.0;
      const MatrixXd L_half = eig.eigenvectors() * s.asDiagonal() * eig.eigenvectors().transpose();
      const VectorXd kp_half = stiffness.cwiseSqrt();
      const MatrixXd KD = damping_ratio * (L_half * kp_half.asDiagonal() + kp_half.asDiagonal() * L_half);
      damp = KD * edot;
    } else {
      damp = damping.cwiseProduct(edot);
    }
    a -= Linv * (damp + stiffness.cwiseProduct(e));
  }
  A.topRows(k) = JD;
  b.head(k) = a - D.transpose() * kin.drift(fid).head<3>();
}

void JointImpedanceTask::bind(const ModelSizes& m) {
  if (m.nu != 0) throw std::invalid_argument("JointImpedanceTask is for fixed-base robots");
  dim = m.nv;
  size_rows(m.nv);
}

void JointImpedanceTask::update(TickData& d) {
  const MatrixXd& M = d.kin->M();
  error = q_ref - d.q;
  A = M;
  b = M * a_ref + damping.cwiseProduct(v_ref - d.v) + stiffness.cwiseProduct(error);
}

}  // namespace qposc
