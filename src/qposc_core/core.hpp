// qposc compiled tick: the per-tick work of osc.Controller for the common task families,
// in one call (pinocchio pass, task rows, QP assembly, ProxSuite solve, extraction).
//
// The Python classes in tasks/ and osc/formulation.py are the reference; this code follows
// them line by line (same rows, same row order, same QP), and tests/test_core.py checks the
// two against each other. Nothing here includes pinocchio or ProxSuite: kinematics.cpp and
// tick.cpp do, so that the three translation units compile in parallel.
#pragma once

#include <Eigen/Dense>

#include <memory>
#include <string>
#include <vector>

namespace qposc {

using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;
using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6Xd = Eigen::Matrix<double, 6, Eigen::Dynamic>;
using Matrix3Xd = Eigen::Matrix<double, 3, Eigen::Dynamic>;
// ProxSuite's dense API takes row-major matrices: the QP is assembled in that layout (no copy per tick)
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// joint types understood by Kinematics (osc/core.py maps pinocchio's short names to them)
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

// One pinocchio model and data: the tick's computeAllTerms and the frame quantities read from it
// (LOCAL_WORLD_ALIGNED: [linear; angular], world axes, at the frame origin), as osc/robot_data.py.
class Kinematics {
 public:
  Kinematics(const std::vector<JointSpec>& joints, const std::vector<FrameSpec>& frames, const VectorXd& damping,
             const VectorXd& armature, const Vector3d& gravity);
  ~Kinematics();
  int nq() const;
  int nv() const;
  int nframes() const;
  // M made symmetric; h = nle + damping ∘ v.
  // The pinocchio pass of a tick; com_terms: also the CoM, its Jacobian and the centroidal momentum
  // map (computeAllTerms), which only CoM and momentum tasks read
  void compute(const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& v, bool com_terms = true);
  const MatrixXd& M() const;
  const VectorXd& h() const;
  void placement(int fid, Matrix3d& R, Vector3d& p);
  void jacobian(int fid, Matrix6Xd& J);
  Vector6d drift(int fid);  // classical acceleration of the frame origin at q̈ = 0
  const Vector3d& com() const;
  const Vector3d& com_velocity() const;
  const Matrix3Xd& com_jacobian() const;
  Vector3d com_drift();  // centre-of-mass acceleration at q̈ = 0 (once per tick)
  const Matrix6Xd& centroidal_matrix() const;  // A_G (6 × nv): h_G = A_G v = [m ċ; k_G]
  const Vector6d& centroidal_momentum() const;
  const Vector6d& centroidal_drift();  // Ȧ_G v (once per tick)
  static Vector3d log3(const Matrix3d& R);
  // the wrench the robot applies to the environment, world axes at the tool frame origin, from a
  // wrist F/T reading in the sensor frame with the payload beyond it compensated (osc/sensing.py)
  Vector6d payload_compensated_wrench(int sensor_fid, int tool_fid, double mass, const Vector3d& com,
                                      const Matrix3d& inertia, const Vector3d& force, const Vector3d& torque,
                                      const VectorXd* qdd_est);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// item kinds (osc/core.py builds them from the Python tasks)
enum Kind {
  FRAME = 0, POSTURE, COM, FORCE_REF, TORQUE_LIMIT, JPOS_LIMIT, JVEL_LIMIT, CONE, MOTION, MOMENTUM, FORCE, HYBRID,
  IMPEDANCE, JOINT_IMPEDANCE
};
enum ForceLaw { EXPLICIT = 0, LAW_FE, LAW_FD };
enum ForceStatus { CONTACT = 0, SEARCHING, NO_CONTACT };

// tasks/force.py ForceTask: parameters and the state of its law (integrator, contact search)
struct ForceLawState {
  int law = EXPLICIT;
  Vector3d d = -Vector3d::UnitZ();
  double f_d = 0, fdot_d = 0, fddot_d = 0;
  double kp = 0, ki = 0, damping = 0, integral_limit = 0, speed_limit = 0, k_speed = 0, search_distance = 0,
         contact_threshold = 0, k_e = 0, kpf = 0, kvf = 0, dt = 1e-3;
  bool derivative_velocity = true, compensate_tangential = true;
  // state
  double integral = 0;
  int status = CONTACT;
  bool limited = false;
  bool has_search_start = false;
  double search_start = 0;
  bool has_hold = false;
  Vector3d hold = Vector3d::Zero();
  bool has_f_prev = false;
  double f_prev = 0;
  bool has_vel_prev = false;
  double vel_prev = 0;
  double command = 0, force = 0;
};
enum Role { SOFT = 0, HARD, CONSTRAINT };

struct ContactSpec {
  int fid = -1;
  int dim = 3;
  int lam0 = 0;  // first λ column (relative to the λ block)
  double radius = 0.0;
  Matrix3d rNx = Matrix3d::Zero();  // r [n]×
  Vector3d normal = Vector3d::UnitZ();
  // activation ramp α(t) = clip(a0 + slope (t − t0), 0, 1) and the force it scales
  double t0 = 0.0, a0 = 1.0, slope = 0.0, ramp_force = 1000.0, f_min = 0.0, f_max = 1000.0;
  // per tick
  Matrix6Xd J6;
  MatrixXd J;  // dim × nv
  double activation(double t) const;
};

struct Item {
  int kind = FRAME;
  int role = SOFT;
  int dim = 0;
  int row = 0;  // first row in its block (equalities: after the dynamics rows)
  double weight = 1.0;
  int fid = -1;
  int r0 = 0;  // FRAME: first of the 6 [lin; ang] rows kept
  int contact = -1;
  std::vector<int> axes;  // COM
  VectorXd kp, kd, offset;
  Vector3d p_ref = Vector3d::Zero();
  Matrix3d R_ref = Matrix3d::Identity();
  Vector3d c_ref = Vector3d::Zero(), cv_ref = Vector3d::Zero(), ca_ref = Vector3d::Zero();
  VectorXd q_ref;
  VectorXd q_lo, q_hi;  // POSTURE: the joint bounds the fast reference setter checks q_ref against
  VectorXd pv_ref, pa_ref;  // POSTURE: v_ref, a_ref of the last fast reference (read back by Python)
  VectorXd w_ref;           // FORCE_REF: λ_ref of the last fast reference (read back by Python)
  VectorXd h_ref, dh_ref;  // MOMENTUM (rows r0 … r0 + dim of [linear; angular])
  // FORCE / HYBRID: the law, rows on the pinned contact's λ (B, dim × 3), error size
  ForceLawState fl;
  MatrixXd B;
  int err_dim = -1;  // −1: dim
  // HYBRID: motion rows P (n_motion × 6) on [linear; angular], gains, references
  int n_motion = 0;
  MatrixXd P;
  VectorXd kp_m;
  Vector6d kd6 = Vector6d::Zero(), v6_ref = Vector6d::Zero(), a6_ref = Vector6d::Zero();
  bool hold_orientation = false;
  // IMPEDANCE (tasks/impedance.py): axes D (3 × k), K_P, K_D (empty: from damping_ratio), M_d (empty:
  // no inertia shaping); references in p_ref, cv_ref, ca_ref
  MatrixXd D;
  VectorXd stiffness, damping, inertia;
  double damping_ratio = 1.0;
  // JOINT_IMPEDANCE: q_ref, and v_ref / a_ref in lim_a / lim_b
  VectorXd b_const;  // FORCE_REF: scale ∘ λ_ref
  VectorXd scale;    // FORCE_REF
  VectorXd lim_a, lim_b;  // limits: bounds (torque ±τ_max, q_min/q_max, v_max)
  double horizon = 0.0;
  MatrixXd G;  // CONE rows on the contact's λ
  int normal_row = 0;
  bool has_ref = false;  // MOTION: placement held since the contact was (re)activated
  // per tick
  VectorXd error, b, lower, upper;
  MatrixXd A;  // dim × nv rows on q̈
};

struct SolverSettings {
  double eps_abs = 1e-7;
  int max_iter = 1000;
  int max_iter_in = 200;
  double rho = 1e-8;
  bool warm_start = true;
  bool update_preconditioner = false;
  double eps_infeasible = -1.0;  // < 0: ProxSuite's default
  int active_set_guess = -1;     // -1: auto (QPs of at most kActiveSetGuessAutoMaxN variables), 0 off, 1 on
};

// osc/solvers.py ProxQPSolver.GUESS_AUTO_MAX_N
constexpr int kActiveSetGuessAutoMaxN = 20;

struct TickOutput {
  // 0: solved and accepted; 1: solver failed; 2: solution not finite; 3: residual too large;
  // 4: torque not finite; 5: state not finite; 6: a force task has no wrench reading yet;
  // 7: the F/T reading is stale beyond the timeout (the Python path holds)
  int code = 1;
  bool solved = false;
  std::string status;
  int iterations = 0;
  double residual = 0.0;
  bool clipped = false;
  double t_model = 0.0, t_assembly = 0.0, t_solve = 0.0, t_extract = 0.0;
};

// what the F/T sensor gave this tick (osc/controller.py _read_wrench)
struct SensorInput {
  int mode = 0;  // 0: no reading; 1: raw F/T (payload compensated here); 2: wrench given
  Vector3d force = Vector3d::Zero(), torque = Vector3d::Zero();  // mode 2: the wrench's [f; m]
  const VectorXd* prev_v = nullptr;  // for q̈ ≈ (v − v_prev)/dt in the compensation
  int stale = 0;  // ticks since the last valid reading, before this one
  // out: ticks since the last valid reading after this one, and whether this one was valid
  int stale_out = 0;
  bool fresh = false;
};

struct Estimator {
  bool on = false;
  int sensor_fid = -1, tool_fid = -1;
  double mass = 0.0, dt = 1e-3;
  Vector3d com = Vector3d::Zero();
  Matrix3d inertia = Matrix3d::Zero();
};

class Tick {
 public:
  Tick(std::shared_ptr<Kinematics> kin, int na, std::vector<ContactSpec> contacts, std::vector<Item> items,
       int m_eq, int m_in, double regularization, const VectorXd& tau_max, double residual_tol,
       const SolverSettings& settings);
  ~Tick();
  // the whole tick; fills tau, qdd, lam, errors (concatenated in item order, tasks only)
  TickOutput step(const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& v, double t,
                  Eigen::Ref<VectorXd> tau, Eigen::Ref<VectorXd> qdd, Eigen::Ref<VectorXd> lam,
                  Eigen::Ref<VectorXd> errors, SensorInput* sensor = nullptr);
  Estimator estimator;
  int stale_ticks = 100;  // wrench_timeout / dt
  // parameters (set by the Python tasks when they change)
  Item& item(int i);
  ContactSpec& contact(int j);
  int contact_motion_item(int j) const;
  void refresh_constants();  // after a weight / scale change of a constant soft row
  // the QP of the last tick, for the Python failure policy and for tests
  const RowMatrixXd& H() const { return H_; }
  const VectorXd& g() const { return g_; }
  const RowMatrixXd& A() const { return A_; }
  const VectorXd& b() const { return b_; }
  const RowMatrixXd& C() const { return C_; }
  const VectorXd& l() const { return l_; }
  const VectorXd& u() const { return u_; }
  const VectorXd& x() const { return x_; }
  int n() const { return n_; }
  int nq() const { return kin_->nq(); }
  int nv() const { return nv_; }
  int na() const { return na_; }
  int nlam() const { return nlam_; }
  int n_errors() const { return n_errors_; }
  const std::string& last_status() const { return last_status_; }
  const std::vector<int>& error_dims() const { return error_dims_; }  // tasks, in item order
  const std::vector<int>& contact_dims() const { return contact_dims_; }
  VectorXd& error_buffer() { return error_buffer_; }
  int cold_retries() const { return cold_retries_; }
  // the active-set guess (active_set_guess.hpp): in use, ticks it was computed, ticks ProxSuite
  // accepted it at iteration 0
  bool uses_active_set_guess() const;
  int guess_tries() const { return guess_tries_; }
  int guess_hits() const { return guess_hits_; }
  void reset_solver();
  // the measured wrench for the force laws: [f; m] robot on environment, world axes at the tool
  // frame origin, and how many ticks it is old (0: fresh)
  void set_wrench(const Vector6d& w, int stale) {
    wrench_ = w;
    has_wrench_ = true;
    wrench_stale_ = stale;
  }
  void set_wrench_stale(int stale) { wrench_stale_ = stale; }
  const Vector6d& wrench() const { return wrench_; }
  bool has_wrench() const { return has_wrench_; }
  Kinematics& kinematics() { return *kin_; }
  // τ = M_a q̈ + h_a − J_aᵀ λ at the last tick's state, for a solution found elsewhere
  void torque(const Eigen::Ref<const VectorXd>& x, Eigen::Ref<VectorXd> tau) const;

 private:
  void compute_item(Item& it, double t, const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& v);
  void force_rows(Item& it, int row0, const Matrix6Xd& J6, const Vector6d& twist, const Vector3d& x,
                  const Vector6d& drift);
  void assemble(double t, const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& v);
  std::shared_ptr<Kinematics> kin_;
  int nv_, na_, nu_, nlam_, n_, m_eq_, m_in_;
  int nq_base_;
  double reg_;
  std::vector<ContactSpec> contacts_;
  std::vector<Item> items_;
  std::vector<int> motion_of_contact_;
  VectorXd tau_max_;
  double residual_tol_;
  SolverSettings settings_;
  RowMatrixXd H_const_, H_, A_, C_, C_const_;
  MatrixXd Jc_;
  Matrix6Xd J6_;  // scratch: the frame Jacobian of the item being computed
  VectorXd g_, b_, l_, u_, x_;
  VectorXd rows_buf_;  // scratch: A x or C x of the residual check
  struct Solver;
  std::unique_ptr<Solver> solver_;
  int cold_retries_ = 0;
  bool use_guess_ = false;
  bool com_terms_ = true;  // some item reads the CoM or centroidal terms (Kinematics::compute)
  int guess_tries_ = 0, guess_hits_ = 0;
  int n_errors_ = 0;
  std::vector<int> error_dims_, contact_dims_;
  VectorXd error_buffer_;
  Vector6d wrench_ = Vector6d::Zero();
  bool has_wrench_ = false;
  int wrench_stale_ = 0;
  bool needs_wrench_ = false;
  std::string last_status_;
};

}  // namespace qposc
