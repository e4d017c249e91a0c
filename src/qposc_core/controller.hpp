// One control tick of osc.Controller (osc/controller.py is its Python face):
//
//  1. the one pinocchio pass (Kinematics::compute), a non-finite state refused;
//  2. the wrist F/T reading: payload compensation, dropout ride-through, staleness;
//  3. every task's update (built-in families in C++, a user's Python task through its trampoline);
//  4. the QP assembly (Formulation) and the ProxSuite solve (ProxQP), or a solution given from outside
//     (another solver, the relaxed QP of a failed tick: osc/safety.py);
//  5. the checks — solver success, finite solution, constraint residual ≤ residual_tol — then τ, the
//     clamp to ±τ_max, each task's error and each contact's λ; or, on a failed check, the tick is left
//     to the failure policy (relaxed QP, then the safe hold τ = clip(h − M K_hold v)_a).
#pragma once

#include "formulation.hpp"
#include "model.hpp"
#include "solver.hpp"

#include <memory>
#include <string>
#include <vector>

namespace qposc {

// the outcome of a tick
// SOLVED, RELAXED, HOLD: τ is final. FAILED: a check refused the solution (the reason in fallback), the
// failure policy runs next. UNSOLVED: assembled, the solution comes from another solver (accept()).
enum class Status { SOLVED = 0, RELAXED = 1, HOLD = 2, FAILED = 3, UNSOLVED = 4 };

struct StepOutput {
  Status status = Status::FAILED;  // FAILED: the checks refused the solution (reason in fallback)
  VectorXd tau, qdd, lam;
  std::vector<VectorXd> errors;  // the error of each task (not constraints), in stack order
  std::string solver_status;
  int iterations = 0;
  std::string fallback;  // empty, or which fallback produced τ and why ("relaxed: …", "hold: …")
  bool clipped = false;
  double torque_ratio = 0.0;  // max_k |τ_k| / τ_max,k of the solution's torque, before the clamp
  double residual = 0.0;
  // strict priority levels: how many were solved (0: a fallback or another solver), and which gave way
  int levels = 0;
  std::string level_failure;
  std::vector<double> level_times;  // [s] each level's share of t_solve (strict levels only)
  double t_model = 0.0, t_assembly = 0.0, t_solve = 0.0, t_total = 0.0;
};

// what the sensors gave this tick (the Python layer parses the sensors dict)
struct SensorReading {
  enum Kind { NONE = 0, FT = 1, WRENCH = 2 } kind = NONE;
  Vector3d force = Vector3d::Zero(), torque = Vector3d::Zero();  // FT: raw reading, sensor frame
  Vector6d wrench = Vector6d::Zero();                            // WRENCH: already compensated
  // the total wrench the environment applies on the robot through its support contacts (the feet), [f; n]
  // in world axes about the world origin (foot F/T sensors or force plates), if measured
  bool has_contact_wrench = false;
  Vector6d contact_wrench = Vector6d::Zero();
};

struct WristSensor {
  int sensor_fid = -1, tool_fid = -1;
  Payload payload;
};

struct ControllerConfig {
  bool reduced = true;
  double regularization = 1e-9;
  double residual_tol = 1e-5;
  double dt = 1e-3;
  double hold_damping = 20.0;  // [1/s] joint damping of the safe hold
  double wrench_timeout = 0.1;  // [s] longest F/T dropout ridden through on the last valid reading
  int stale_ticks = 100;        // wrench_timeout / dt
  std::string robot_name;
  // [N·m/s or N/s] the robot interface's torque-rate limit per actuated joint (empty: none): every returned τ
  // stays within τ_prev ± torque_rate·dt of the previous tick's (libfranka's kMaxTorqueRate: 1000 N·m/s)
  VectorXd torque_rate;
  // [s] the longest a tick may take: the solve and its cold retry get kSolveShare of it, the relaxed QP runs
  // only in the time left, then the safe hold (see ProxQP::solve for how a time becomes an iteration cap)
  double time_budget = 5e-3;
  double quaternion_tol = 1e-3;  // | ‖q_base quaternion‖ − 1 | accepted
  // [1/s] K_O of the generalised-momentum disturbance observer (0: none); its estimate r enters the QP's
  // dynamics as h − r (see Controller::observe)
  double observer_gain = 0.0;
  // [s] time constant of the CoM-offset estimate from the measured contact wrench (0: none), see
  // Controller::estimate_com_offset
  double com_offset_filter = 0.0;
  bool external_solver = false;  // the QP is solved outside (osc/solvers.py) and handed to accept()
  SolverSettings solver;
};

class Controller {
 public:
  static constexpr double kSolveShare = 0.7;  // of time_budget: the QP solve and its cold retry

  // data: the tick's inputs the tasks read (shared with the Python RobotData; data->kin is kin)
  Controller(std::shared_ptr<Kinematics> kin, std::shared_ptr<TickData> data, std::vector<std::shared_ptr<Task>> tasks,
             std::vector<std::shared_ptr<Contact>> contacts, const VectorXd& tau_max, const ControllerConfig& cfg,
             const WristSensor* wrist);

  // One tick at (q, v) and controller time t. Fills out and returns true when τ is final; false when the
  // solution must come from another solver (UNSOLVED) or the failure policy (FAILED): then accept(),
  // accept_relaxed() or hold().
  bool step(const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& v, double t,
            const SensorReading* sensors, StepOutput& out);
  // check and use a solution x of this tick's QP from another solver; false (out.status FAILED, the
  // reason in out.fallback) if refused
  bool accept(const VectorXd& x, StepOutput& out);
  // use the solution x of the relaxed QP (osc/safety.py checked its kept rows: residual); fallback says why
  void accept_relaxed(const VectorXd& x, double residual, const std::string& fallback, StepOutput& out);
  // the safe hold torque for this tick
  void hold(const std::string& reason, StepOutput& out);
  // [s] what is left of this tick's time budget (negative when it is spent)
  double time_left() const;
  // forget the previous tick (τ_prev, time, velocity): the next step starts a new run
  void reset();
  // the disturbance observer's estimate r (nv; zero without an observer or before its first tick)
  const VectorXd& disturbance() const { return obs_r_; }
  // go on from another controller's last tick (a re-layout of the same stack: time, velocity; τ_prev and the
  // wrench are in the shared tick data)
  void continue_from(const Controller& other);

  std::shared_ptr<TickData> data;
  std::shared_ptr<Kinematics> kin;
  std::vector<std::shared_ptr<Task>> tasks;
  std::vector<std::shared_ptr<Contact>> contacts;
  Formulation form;
  ProxQP solver;
  ControllerConfig cfg;
  VectorXd tau_max;
  bool has_wrist = false;
  WristSensor wrist;
  bool needs_wrench = false, needs_com = false;
  double next_t = 0.0;
  bool has_t = false;  // a tick has run (t must not go back from last_t)
  double last_t = 0.0;

 private:
  void read_sensors(const SensorReading& s);
  bool refuse(const std::string& reason, StepOutput& out);
  void use(const VectorXd& x, StepOutput& out);
  void finish(StepOutput& out);
  double clamp_torque(StepOutput& out, double* rate_change = nullptr) const;
  void check_state(const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& v, double t) const;
  void observe();
  double residual_of(const VectorXd& x, const RowMatrixXd& A, const VectorXd& b);
  const VectorXd& solve_levels(const VectorXd& x1, StepOutput& out);
  void estimate_com_offset(const Vector6d& contact_wrench);
  // the observer's state: p(0), ∫(β + r) dt, r; the λ of the last tick; Ṁ v and β buffers
  VectorXd obs_p0_, obs_int_, obs_r_, lam_prev_, obs_mdv_, obs_beta_;
  bool obs_started_ = false;
  Matrix6Xd J_tool_;
  VectorXd prev_v_, qdd_est_;
  bool has_prev_v_ = false;
  VectorXd rows_buf_;
  // the strict levels below the first: one solver each, the stacked rows they keep, their equalities
  std::vector<std::unique_ptr<ProxQP>> level_solvers_;
  // (their buffers: the free directions N (n × d), the QR that finds them, the QP in z)
  MatrixXd level_N_, level_Nk_, level_W_, level_RN_, level_SRN_, level_CN_, level_CNk_;
  RowMatrixXd level_Hz_, level_A0_;
  VectorXd level_res_, level_gz_, level_cx_, level_lz_, level_uz_, level_b0_, level_x_, level_xk_;
  Eigen::ColPivHouseholderQR<MatrixXd> level_qr_;
  double t_start_ = 0.0;
};

}  // namespace qposc
