// The robot model of the compiled core and its one pinocchio pass per tick.
//
// The model is rebuilt from the Python pinocchio model's parameters (joints, inertias, frames,
// damping, armature, gravity; osc/model.py): it shares no object with the Python pinocchio, so the
// extension does not depend on the pinocchio the user has at run time. model.cpp is the only
// translation unit that includes pinocchio.
#pragma once

#include "types.hpp"

#include <memory>
#include <string>
#include <vector>

namespace qposc {

// joint types understood by Kinematics (osc/model.py maps pinocchio's short names to them)
enum JointType { RX = 0, RY, RZ, PX, PY, PZ, FREE_FLYER, REVOLUTE_UNALIGNED, PRISMATIC_UNALIGNED, RUBX, RUBY, RUBZ };

struct JointSpec {
  int type = RX;
  Vector3d axis = Vector3d::UnitX();  // unaligned joints only
  int parent = 0;
  Matrix3d R = Matrix3d::Identity();  // placement in the parent joint
  Vector3d p = Vector3d::Zero();
  double mass = 0.0;  // body inertia attached to the joint (pinocchio model.inertias)
  Vector3d lever = Vector3d::Zero();
  Matrix3d inertia = Matrix3d::Zero();
  std::string name;
};

struct FrameSpec {
  std::string name;
  int parent_joint = 0;
  int parent_frame = 0;
  Matrix3d R = Matrix3d::Identity();
  Vector3d p = Vector3d::Zero();
  int type = 0;  // pinocchio FrameType value
};

// A rigid payload beyond a wrist force/torque sensor (its mass, centre of mass and inertia about it,
// in the sensor frame).
struct Payload {
  double mass = 0.0;
  Vector3d com = Vector3d::Zero();
  Matrix3d inertia = Matrix3d::Zero();
};

// One pinocchio model and data: the tick's pass and the frame quantities read from it.
class Kinematics {
 public:
  Kinematics(const std::vector<JointSpec>& joints, const std::vector<FrameSpec>& frames, const VectorXd& damping,
             const VectorXd& armature, const Vector3d& gravity);
  ~Kinematics();
  Kinematics(const Kinematics&) = delete;
  Kinematics& operator=(const Kinematics&) = delete;

  int nq() const;
  int nv() const;
  int nframes() const;
  double weight() const;  // total mass × |gravity| [N]

  // The pinocchio pass of a tick: placements, velocities, zero-q̈ accelerations, joint Jacobians, M (made
  // symmetric) and h = nle + damping ∘ v; with com_terms also the CoM, its Jacobian and the centroidal
  // momentum map (computeAllTerms). Without them they are computed on first use (ensure_com_terms).
  void compute(const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& v, bool com_terms);
  const MatrixXd& M() const;
  const VectorXd& h() const;
  // Ṁ v at the last pass's state (pinocchio's Coriolis matrix: Ṁ = C + Cᵀ), for the disturbance observer
  void mdot_v(VectorXd& out);
  // h ← h − r: the generalised force r the disturbance observer estimates, in the dynamics the QP uses
  void shift_h(const VectorXd& r);

  // frame quantities of the last pass (LOCAL_WORLD_ALIGNED)
  void placement(int fid, Matrix3d& R, Vector3d& p);
  void jacobian(int fid, Matrix6Xd& J);       // 6 × nv
  Vector6d drift(int fid);                    // J̇ v: classical acceleration of the frame origin at q̈ = 0
  Vector6d velocity(int fid);                 // twist of the frame

  // centre of mass and centroidal momentum (computed by the pass with com_terms, else on first use)
  const Vector3d& com();
  const Vector3d& com_velocity();
  const Matrix3Xd& com_jacobian();
  const Vector3d& com_drift();                // CoM acceleration at q̈ = 0
  const Matrix6Xd& centroidal_matrix();       // A_G (6 × nv): h_G = A_G v = [m ċ; k_G]
  const Vector6d& centroidal_momentum();
  const Vector6d& centroidal_drift();         // Ȧ_G v

  static Vector3d log3(const Matrix3d& R);

  // The wrench the robot applies to the environment, [f; m] in world axes about the origin of
  // tool_fid, from a wrist F/T reading (force, torque: what the sensor link's parent exerts on the
  // payload, in the sensor frame), the payload's weight and inertial forces removed (Newton–Euler of
  // the payload in the sensor frame: w_s = F − Y (a − a_g) − v ×* (Y v)). qdd_est (or nullptr) is the
  // joint acceleration estimate used for the payload's acceleration.
  Vector6d payload_compensated_wrench(int sensor_fid, int tool_fid, const Payload& payload, const Vector3d& force,
                                      const Vector3d& torque, const VectorXd* qdd_est);

 private:
  void ensure_com_terms();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace qposc
