// Contacts: the λ columns of the QP, their friction cone and their motion rows (tasks/contact.py).
//
// λ is the wrench the environment applies to the robot, world axes, about the contact point
// ([force] for a point contact, [force; torque] for a sole). The dynamics read
// M q̈ + h = Sᵀ τ + Σ J_cᵀ λ_c with J_c the contact point's Jacobian: the frame origin's rows, or for a
// rolling sphere foot of radius r (frame at the centre c, contact point c − r n) the material point's
// J_lin + r [n]× J_ang.
#pragma once

#include "task.hpp"

namespace qposc {

class Contact {
 public:
  std::string name;
  int fid = -1;
  int dim = 3;                            // 3: point contact, 6: sole
  Matrix3d basis = Matrix3d::Identity();  // columns (t1, t2, n): tangents and outward normal (sole: x_s, y_s, n)
  double radius = 0.0;                    // sphere foot radius (0: the frame origin is the contact point)
  double mu = 0.5;
  int facets = 4;
  double f_min = 0.0, f_max = 1000.0;     // bounds of the normal force n·λ [N]
  double half_length = 0.0, half_width = 0.0;  // sole half extents along x_s, y_s [m] (dim 6)
  bool pinned = false;  // λ is set by the task owning the contact (no cone, no motion rows)
  // activation ramp α(t) = clip(a0 + slope (t − t0), 0, 1); the normal force bound is α f_ramp
  double t0 = 0.0, a0 = 1.0, slope = 0.0, ramp_force = 1000.0;
  // the placement the rigid motion rows hold (taken at the first tick the contact is used)
  bool has_ref = false;
  Matrix3d R_ref = Matrix3d::Identity();
  Vector3d p_ref = Vector3d::Zero();
  // λ at the last solved tick
  VectorXd last_lambda = VectorXd::Zero(3);

  // per tick (the formulation's λ columns and the motion rows share the Jacobian)
  int lam0 = 0;  // first λ column of this contact within the λ block (set by the controller)
  MatrixXd J;    // dim × nv
  Matrix6Xd J6;
  void update_jacobian(Kinematics& kin);

  double activation(double t) const;
  Vector3d normal() const { return basis.col(2); }
  Matrix3d rNx() const;  // r [n]×
  // J̇ v of the contact point's rows (the frame's drift, plus r n × ω̇ at q̈ = 0 for a sphere foot)
  VectorUpTo6d point_drift(Kinematics& kin) const;
  // world position of the contact point (the frame origin, or c − r n for a sphere foot)
  Vector3d point(Kinematics& kin) const;
  // rows G with G λ ≤ (0 …, −f_min, f_max): friction pyramid, normal bounds (and CoP / yaw bounds)
  MatrixXd cone_rows() const;
  int normal_row() const { return facets; }
  double normal_force(const VectorXd& lam) const { return normal().dot(lam.head<3>()); }

  // switching (tasks/contact.py activate / deactivate)
  void activate(double t, double duration, double force);
  void deactivate(double t, double duration);
};

// Friction pyramid, unilateral normal bounds (and a sole's CoP and yaw bounds) on one contact's λ.
class ContactCone : public Constraint {
 public:
  explicit ContactCone(std::shared_ptr<Contact> c);
  std::shared_ptr<Contact> contact;
  void bind(const ModelSizes& m) override;
  void update(TickData& d) override;

 private:
  double mu_ = -1.0;  // the friction coefficient the rows were made for (μ may change between ticks)
  Matrix3d basis_ = Matrix3d::Zero();  // and the contact basis (a sole's axes turn with a walk's heading)
  bool off_ = false;  // the rows are those of a contact switched off (λ = 0 row by row)
};

// Rigid contact rows J q̈ + J̇ v = K_P e − K_D J v towards the placement held since activation (hard);
// released (0 = 0) once the contact's force has ramped to zero. A rolling sphere foot holds only the
// normal position (rolling moves the centre legitimately).
class ContactMotion : public Task {
 public:
  explicit ContactMotion(std::shared_ptr<Contact> c);
  std::shared_ptr<Contact> contact;
  VectorXd kp, kd;
  void bind(const ModelSizes& m) override;
  void update(TickData& d) override;
};

}  // namespace qposc
