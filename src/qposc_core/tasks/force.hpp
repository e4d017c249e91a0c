// Force control along a direction (tasks/force.py): the explicit law on the measured wrench and the
// environment-model laws, plus a plain reference for a contact's wrench.
//
// Signs: d (unit, world) is the direction the robot pushes along; f = d · f_robot is the measured force
// the robot applies to the environment (MeasuredWrench), positive when pushing. The task owns a pinned
// contact λ at its frame (environment on robot): rows 1 … 3 pin λ to the force the inverse dynamics
// assumes, row 0 sets the acceleration along d.
#pragma once

#include "../contact.hpp"

namespace qposc {

enum ForceLaw { LAW_EXPLICIT = 0, LAW_FE = 1, LAW_FD = 2 };
enum ForceStatus { FORCE_CONTACT = 0, FORCE_SEARCHING = 1, FORCE_NO_CONTACT = 2, FORCE_LIMITED = 3 };

class ForceTask : public Task {
 public:
  explicit ForceTask(std::shared_ptr<Contact> pinned_contact);
  std::shared_ptr<Contact> contact;
  int fid = -1;
  int law = LAW_EXPLICIT;
  Vector3d direction = -Vector3d::UnitZ();
  double f_d = 0.0, fdot_d = 0.0, fddot_d = 0.0;  // reference [N, N/s, N/s²]
  // explicit law: F = f_d + K_P e + K_I ∫e, motion damping, anti-windup, runaway protection, contact search
  double kp = 0.5, ki = 20.0, damping = 50.0, integral_limit = 50.0, speed_limit = 0.1, k_speed = 50.0,
         search_distance = 0.1, contact_threshold = 0.5;
  // contact transition: the reference ramps from the force felt at the first contact to f_d in ramp_time [s];
  // then, until the force first reaches f_d (for at most ramp_time), the integrator runs only within
  // integral_band·|f_d| of the reference
  double ramp_time = 0.2, integral_band = 0.2;
  // environment-model laws: f = k_e x, error dynamics ë_f + k_vf ė_f + k_pf e_f = 0
  double k_e = 0.0, kpf = 400.0, kvf = 30.0;
  bool derivative_velocity = true;    // ḟ = k_e d·ẋ (true) or the difference of the measured force
  bool compensate_tangential = true;  // pin λ's tangential part to the measured tangential force,
  double tangential_filter = 0.02;    // low-passed with this time constant [s] (0: the raw reading)
  double tare_filter = 0.0;           // [s] explicit law: the reading's bias at a search's start (0: no tare)
  // the law's state
  double integral = 0.0;
  int state = FORCE_CONTACT;
  bool limited = false;
  bool has_search_start = false, has_f_prev = false, has_vel_prev = false;
  double search_start = 0.0, f_prev = 0.0, vel_prev = 0.0;
  double f_ref = 0.0;  // the ramped reference [N]
  bool has_f_ref = false, ramping = false, reached = false;
  double f_lp = 0.0;  // the low-passed force of the contact detection [N]
  double search_level = 0.0;  // the search push's rise, 0 → 1 over ramp_time
  double settle_time = 0.0;   // [s] in contact since the ramp ended (the integral band's time)
  bool has_f_lp = false, in_contact = false;
  int below_ticks = 0;
  Vector3d bias = Vector3d::Zero();  // the tared force bias [N] (world axes)
  bool has_bias = false;
  Vector3d hold = Vector3d::Zero();
  Vector3d tangential = Vector3d::Zero();  // the filtered tangential force fed forward [N, robot on environment]
  bool has_tangential = false;
  double command = 0.0, force = 0.0;  // force fed forward as λ at the last tick, measured force along d

  void reset();
  void bind(const ModelSizes& m) override;
  void update(TickData& d) override;
  unsigned needs() const override { return NEEDS_WRENCH; }
  std::string status() const override;
  // this tick's rows from the frame quantities (a HybridTask shares them): A (4 × nv), b, error (1)
  void compute_from(const TickData& d, const Matrix6Xd& J6, const Vector6d& twist, const Vector3d& x,
                    const Vector6d& drift);

  // the explicit law's internal constants
  static constexpr double kHoldStiffness = 100.0;  // [1/s²] position hold after the search stopped
  static constexpr double kHoldDamping = 20.0;     // [1/s]
  static constexpr double kSpeedMargin = 0.9;      // the speed regulator aims at 90 % of the limit
  static constexpr double kSpeedRelease = 0.7;     // and lets go below 70 %
  static constexpr double kContactFilter = 0.003;  // [s] time constant of the contact detection's low-pass
  static constexpr double kContactRelease = 0.5;   // contact ends below 50 % of contact_threshold …
  static constexpr int kReleaseTicks = 10;         // … for this many ticks

 private:
  void explicit_law(const TickData& d, const Vector3d& x, double vel, double f, double e_f, double& a, double& ff);
  Matrix6Xd J6_;
};

// λ of a (free) contact towards a reference: weight ‖S (λ − λ_ref)‖², S = diag(scale).
class ContactForceTask : public Task {
 public:
  ContactForceTask(std::shared_ptr<Contact> contact, const VectorXd& scale);
  std::shared_ptr<Contact> contact;
  VectorXd reference;  // λ_ref (environment on robot, world axes)
  const VectorXd& scale() const { return scale_; }
  void bind(const ModelSizes& m) override;
  void update(TickData& d) override;

 private:
  VectorXd scale_;
};

}  // namespace qposc
