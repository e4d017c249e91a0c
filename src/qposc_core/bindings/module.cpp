// osc._core: the compiled core (src/qposc_core) seen from Python. osc/controller.py, osc/solvers.py and
// tasks/*.py are its public face; nothing here writes attributes of Python objects.
#include "../active_set_guess.hpp"
#include "common.hpp"
#include "numpy_api.hpp"
#include "py_task.hpp"

#include <nanobind/stl/optional.h>

#include <cmath>

namespace qposc::py {

TickData& tick_data(nb::handle rd) {
  RobotData* r = nullptr;
  if (!nb::try_cast<RobotData*>(rd, r) || r == nullptr)
    throw nb::type_error("expected an osc.RobotData");
  return *r->data;
}

// ---------------------------------------------------------------------------------------------- results
// A tick's result (osc.StepResult): the arrays are views of its own memory, made on first access.
struct StepResult {
  StepOutput out;
  nb::object names;  // the error tasks' names (keys of task_errors)
  nb::object tau_, qdd_, lam_, errors_;
  void invalidate() { tau_ = qdd_ = lam_ = errors_ = nb::object(); }
};

// a numpy copy of x, made once (the arrays own their memory: no reference back to the result, no cycle)
static nb::object cached(const VectorXd& x, nb::object& cache) {
  if (!cache.is_valid()) cache = copy_vec(x);
  return cache;
}

// ---------------------------------------------------------------------------------------------- controller
struct Tick {
  std::unique_ptr<Controller> core;
  nb::object rd_obj;
  RobotData* rd = nullptr;
  nb::list names;          // the tasks' (not constraints') names: the keys of StepResult.task_errors
  nb::object completion;  // a weak method of the Python controller: completes FAILED / UNSOLVED ticks
};

// q or v as given (a float64 array of shape (n,)), or converted: read into out; the array rd keeps
static nb::object state_array(nb::handle x, Eigen::Index n, VectorXd& out, const char* label, const std::string& robot) {
  nb::object arr = read_converted(x, n, out);
  if (!arr.is_valid())
    throw nb::value_error((std::string(label) + " must have shape (" + std::to_string(n) + ",) for robot '" + robot +
                           "', got " + shape_text(as_float_array(x)))
                              .c_str());
  return arr;
}

// the sensors mapping of Controller.step: {"ft_force", "ft_torque"} (raw wrist reading) or {"wrench"}
static SensorReading parse_sensors(const Tick& tk, nb::handle sensors) {
  SensorReading s;
  auto get = [&](PyObject* key) -> nb::object {  // key: an interned name
    if (PyDict_Check(sensors.ptr())) {
      PyObject* v = PyDict_GetItem(sensors.ptr(), key);  // borrowed
      return v == nullptr ? nb::object() : nb::borrow(v);
    }
    if (!PySequence_Contains(sensors.ptr(), key)) return nb::object();
    return sensors[nb::handle(key)];
  };
  if (nb::object c = get(QPOSC_NAME("contact_wrench")); c.is_valid()) {
    if (!read_converted(c, 6, s.contact_wrench).is_valid())
      throw nb::value_error(
          ("sensors['contact_wrench'] must have shape (6,), got " + shape_text(as_float_array(c))).c_str());
    s.has_contact_wrench = std::isfinite(s.contact_wrench.squaredNorm());  // a dropout: the estimate is held
  }
  if (nb::object f = get(QPOSC_NAME("ft_force")); f.is_valid()) {
    nb::object m = get(QPOSC_NAME("ft_torque"));
    const bool ok_f = read_converted(f, 3, s.force).is_valid();
    const bool ok_m = !m.is_valid() || read_converted(m, 3, s.torque).is_valid();
    if (!ok_f || !ok_m)
      throw nb::value_error(("sensors['ft_force'] and ['ft_torque'] must have shape (3,), got " +
                             shape_text(as_float_array(f)) + ", " +
                             (m.is_valid() ? shape_text(as_float_array(m)) : std::string("(3,)")))
                                .c_str());
    s.kind = SensorReading::FT;
    return s;
  }
  if (nb::object w = get(QPOSC_NAME("wrench")); w.is_valid()) {
    if (!read_converted(w, 6, s.wrench).is_valid())
      throw nb::value_error(("sensors['wrench'] must have shape (6,), got " + shape_text(as_float_array(w))).c_str());
    s.kind = SensorReading::WRENCH;
    return s;
  }
  if (tk.core->needs_wrench) {
    nb::object keys = nb::module_::import_("builtins").attr("sorted")(sensors);
    PyErr_SetString(PyExc_KeyError,
                    ("sensors has no 'ft_force' (+ 'ft_torque') or 'wrench' entry, got keys " +
                     nb::cast<std::string>(nb::repr(keys)) + "; a task of this controller uses the measured wrench")
                        .c_str());
    throw nb::python_error();
  }
  return s;
}

// One tick of Controller.step: (tau, StepResult); a tick the checks refused (or another solver must solve)
// is completed by the Python controller's failure policy (its completion callback).
static nb::object step(Tick& tk, nb::handle q, nb::handle v, nb::handle sensors, nb::handle t) {
  TickData& d = *tk.core->data;
  // the state straight into the tick's buffers (a bad shape raises before the tick starts)
  const std::string& robot = tk.core->cfg.robot_name;
  nb::object q_obj = state_array(q, d.sizes.nq, d.q, "q", robot);
  nb::object v_obj = state_array(v, d.sizes.nv, d.v, "v", robot);
  const double tt = t.is_none() ? tk.core->next_t : nb::cast<double>(t);
  SensorReading reading;
  const bool has_sensors = !sensors.is_none();
  if (has_sensors) reading = parse_sensors(tk, sensors);
  RobotData& rd = *tk.rd;
  rd.q = std::move(q_obj);
  rd.v = std::move(v_obj);
  rd.sensors = nb::borrow(sensors);
  ++rd.tick;
  auto* res = new StepResult();
  nb::object res_obj = nb::cast(res, nb::rv_policy::take_ownership);
  res->names = tk.names;
  if (tk.core->step(d.q, d.v, tt, has_sensors ? &reading : nullptr, res->out))
    return nb::make_tuple(cached(res->out.tau, res->tau_), res_obj);
  nb::object complete = tk.completion.is_valid() ? tk.completion() : nb::none();
  if (complete.is_none()) throw std::runtime_error("this tick's controller is gone");
  return complete(res_obj);
}

// a frame id of rd's model, or an IndexError
static int checked_frame(const RobotData& r, int fid) {
  if (fid < 0 || fid >= r.kin->nframes())
    throw nb::index_error(
        ("frame id " + std::to_string(fid) + " is not in [0, " + std::to_string(r.kin->nframes()) + ")").c_str());
  return fid;
}

// ---------------------------------------------------------------------------------------------- module
NB_MODULE(_core, m) {
  m.doc() = "qposc's compiled core: tasks, QP formulation, ProxSuite solve, controller tick (osc/controller.py)";
  if (!numpy::load()) throw nb::python_error();

  // -------------------------------------------------------------- model
  nb::class_<JointSpec>(m, "JointSpec")
      .def(nb::init<>())
      .def_rw("type", &JointSpec::type)
      .def_rw("axis", &JointSpec::axis)
      .def_rw("parent", &JointSpec::parent)
      .def_rw("R", &JointSpec::R)
      .def_rw("p", &JointSpec::p)
      .def_rw("mass", &JointSpec::mass)
      .def_rw("lever", &JointSpec::lever)
      .def_rw("inertia", &JointSpec::inertia)
      .def_rw("name", &JointSpec::name);
  nb::class_<FrameSpec>(m, "FrameSpec")
      .def(nb::init<>())
      .def_rw("name", &FrameSpec::name)
      .def_rw("parent_joint", &FrameSpec::parent_joint)
      .def_rw("parent_frame", &FrameSpec::parent_frame)
      .def_rw("R", &FrameSpec::R)
      .def_rw("p", &FrameSpec::p)
      .def_rw("type", &FrameSpec::type);
  nb::class_<Kinematics>(m, "Kinematics")
      .def(nb::init<const std::vector<JointSpec>&, const std::vector<FrameSpec>&, const VectorXd&, const VectorXd&,
                    const Vector3d&>(),
           nb::arg("joints"), nb::arg("frames"), nb::arg("damping"), nb::arg("armature"), nb::arg("gravity"))
      .def_prop_ro("nq", &Kinematics::nq)
      .def_prop_ro("nv", &Kinematics::nv)
      .def_prop_ro("nframes", &Kinematics::nframes);
  nb::class_<Payload>(m, "Payload")
      .def(nb::init<>())
      .def_rw("mass", &Payload::mass)
      .def_rw("com", &Payload::com)
      .def_rw("inertia", &Payload::inertia);

  // -------------------------------------------------------------- robot data
  nb::class_<RobotData>(m, "RobotData",
                        "The state and pinocchio pass of a tick, read by every task (see osc/robot_data.py).")
      .def(
          "__init__",
          [](RobotData* self, std::shared_ptr<Kinematics> kin, const ModelSizes& sizes, nb::object robot, double dt) {
            new (self) RobotData();
            self->kin = kin;
            self->data = std::make_shared<TickData>();
            self->data->kin = kin.get();
            self->data->sizes = sizes;
            self->data->dt = dt;
            self->data->q.setZero(sizes.nq);
            self->data->v.setZero(sizes.nv);
            self->robot = robot;
            self->q = self->v = self->sensors = nb::none();
          },
          nb::arg("kinematics"), nb::arg("sizes"), nb::arg("robot"), nb::arg("dt"))
      .def(
          "_pass",
          [](RobotData& r, const VectorXd& q, const VectorXd& v, double t, bool com_terms) {
            r.data->q = q;
            r.data->v = v;
            r.data->t = t;
            r.kin->compute(q, v, com_terms);
            ++r.tick;
          },
          "The pinocchio pass at (q, v) (osc.RobotData.update).")
      .def_prop_rw("q", [](RobotData& r) { return r.q; }, [](RobotData& r, nb::object x) { r.q = x; },
                   nb::for_setter(nb::arg("value").none()))
      .def_prop_rw("v", [](RobotData& r) { return r.v; }, [](RobotData& r, nb::object x) { r.v = x; },
                   nb::for_setter(nb::arg("value").none()))
      .def_prop_rw("sensors", [](RobotData& r) { return r.sensors; }, [](RobotData& r, nb::object x) { r.sensors = x; },
                   nb::for_setter(nb::arg("value").none()))
      .def_prop_ro("robot", [](RobotData& r) { return r.robot; })
      .def_prop_ro("tick", [](RobotData& r) { return r.tick; })
      .def_prop_ro("t", [](RobotData& r) { return r.data->t; })
      .def_prop_ro("dt", [](RobotData& r) { return r.data->dt; })
      .def_prop_ro("nq", [](RobotData& r) { return r.data->sizes.nq; })
      .def_prop_ro("nv", [](RobotData& r) { return r.data->sizes.nv; })
      .def_prop_ro("na", [](RobotData& r) { return r.data->sizes.na; })
      .def_prop_ro("M", [](RobotData& r) {
        const auto n = static_cast<size_t>(r.data->sizes.nv);
        return view(r.kin->M().data(), {n, n}, nb::find(&r));
      })
      .def_prop_ro("h", [](RobotData& r) {
        return view(r.kin->h().data(), {static_cast<size_t>(r.data->sizes.nv)}, nb::find(&r));
      })
      .def_prop_ro("wrench",
                   [](RobotData& r) -> nb::object {
                     return r.data->wrench.valid ? copy_vec(VectorXd(r.data->wrench.value)) : nb::none();
                   })
      .def_prop_ro("wrench_stale", [](RobotData& r) { return r.data->wrench.stale; })
      .def("_placement",
           [](RobotData& r, int fid) {
             Matrix3d R;
             Vector3d p;
             r.kin->placement(checked_frame(r, fid), R, p);
             return nb::make_tuple(R, p);
           })
      .def(
          "frame_jacobian",
          [](RobotData& r, int fid) {
            Matrix6Xd J;
            r.kin->jacobian(checked_frame(r, fid), J);
            return copy_mat(J);
          },
          nb::arg("frame_id"), "6 × nv J with [v; ω] = J v in world axes at the frame origin.")
      .def(
          "frame_drift", [](RobotData& r, int fid) { return copy_vec(r.kin->drift(checked_frame(r, fid))); },
          nb::arg("frame_id"), "J̇ v (6): the classical acceleration of the frame origin at q̈ = 0, world axes.")
      .def(
          "frame_velocity", [](RobotData& r, int fid) { return copy_vec(r.kin->velocity(checked_frame(r, fid))); },
          nb::arg("frame_id"), "Twist [v; ω] of the frame, world axes at its origin.")
      .def("com", [](RobotData& r) { return copy_vec(VectorXd(r.kin->com())); }, "Centre of mass c [m], world.")
      .def("com_velocity", [](RobotData& r) { return copy_vec(VectorXd(r.kin->com_velocity())); }, "ċ = J_com v.")
      .def("com_jacobian", [](RobotData& r) { return copy_mat(MatrixXd(r.kin->com_jacobian())); },
           "3 × nv J_com with ċ = J_com v.")
      .def("com_drift", [](RobotData& r) { return copy_vec(VectorXd(r.kin->com_drift())); },
           "J̇_com v: the CoM acceleration at q̈ = 0.")
      .def("centroidal_matrix", [](RobotData& r) { return copy_mat(MatrixXd(r.kin->centroidal_matrix())); },
           "6 × nv A_G: h_G = A_G v = [m ċ; k_G] (angular momentum about the CoM), world axes.")
      .def("centroidal_momentum", [](RobotData& r) { return copy_vec(VectorXd(r.kin->centroidal_momentum())); })
      .def("centroidal_drift", [](RobotData& r) { return copy_vec(VectorXd(r.kin->centroidal_drift())); },
           "Ȧ_G v: the rate of centroidal momentum at q̈ = 0.")
      .def("_cached_pin_data",
           [](RobotData& r) -> nb::object { return r.pin_data_tick == r.tick ? r.pin_data : nb::none(); })
      .def("_cache_pin_data", [](RobotData& r, nb::object d) {
        r.pin_data = d;
        r.pin_data_tick = r.tick;
      });

  // -------------------------------------------------------------- solver
  nb::class_<SolverSettings>(m, "SolverSettings")
      .def(nb::init<>())
      .def_rw("eps_abs", &SolverSettings::eps_abs)
      .def_rw("max_iter", &SolverSettings::max_iter)
      .def_rw("max_iter_in", &SolverSettings::max_iter_in)
      .def_rw("rho", &SolverSettings::rho)
      .def_rw("warm_start", &SolverSettings::warm_start)
      .def_rw("update_preconditioner", &SolverSettings::update_preconditioner)
      .def_rw("eps_infeasible", &SolverSettings::eps_infeasible)
      .def_rw("active_set_guess", &SolverSettings::active_set_guess)
      .def_rw("confirm_with_proxsuite", &SolverSettings::confirm_with_proxsuite)
      .def_rw("active_set_updates", &SolverSettings::active_set_updates);
  m.attr("ACTIVE_SET_GUESS_AUTO_MAX_N") = kActiveSetGuessAutoMaxN;
  m.def("uses_active_set_guess", &uses_active_set_guess, nb::arg("settings"), nb::arg("n"),
        "Whether a QP of n variables is solved from the active-set guess first under these settings.");

  using CRef = const Eigen::Ref<const RowMatrixXd>&;
  using VRef = const Eigen::Ref<const VectorXd>&;
  nb::class_<ProxQP>(m, "ProxQP", "ProxSuite's dense solver kept alive, warm-started (see solver.hpp).")
      .def(nb::init<const SolverSettings&>(), nb::arg("settings"))
      .def_rw("settings", &ProxQP::settings)
      .def(
          "solve",
          [](ProxQP& s, CRef H, VRef g, CRef A, VRef b, CRef C, VRef l, VRef u, double time_limit) {
            return s.solve(H, g, A, b, C, l, u, time_limit);
          },
          nb::arg("H"), nb::arg("g"), nb::arg("A"), nb::arg("b"), nb::arg("C"), nb::arg("l"), nb::arg("u"),
          nb::arg("time_limit") = std::numeric_limits<double>::infinity())
      .def_rw("sec_per_iter", &ProxQP::sec_per_iter)
      .def("reset", &ProxQP::reset)
      .def_prop_ro("x", [](ProxQP& s) { return VectorXd(s.x()); })
      .def_prop_ro("status", &ProxQP::status)
      .def_prop_ro("iterations", &ProxQP::iterations)
      .def_ro("cold_retries", &ProxQP::cold_retries)
      .def_ro("gap_resolves", &ProxQP::gap_resolves)
      .def_ro("guess_updates", &ProxQP::guess_updates)
      .def_ro("guess_tries", &ProxQP::guess_tries)
      .def_ro("guess_hits", &ProxQP::guess_hits);

  nb::class_<ActiveSetGuess>(m, "ActiveSetGuess", "The exact KKT solution on a working set (active_set_guess.hpp).")
      .def(
          "__init__",
          [](ActiveSetGuess* g, int n, int m_eq, int m_in) {
            new (g) ActiveSetGuess();
            g->resize(n, m_eq, m_in);
          },
          nb::arg("n"), nb::arg("m_eq"), nb::arg("m_in"))
      .def(
          "solve",
          [](ActiveSetGuess& guess, CRef H, VRef g, CRef A, VRef b, CRef C, VRef l, VRef u, VRef z_prev,
             double tol, int max_updates) -> nb::object {
            const int n = guess.n(), me = guess.m_eq(), mi = guess.m_in();
            if (H.rows() != n || H.cols() != n || g.size() != n || A.rows() != me || (me && A.cols() != n) ||
                b.size() != me || C.rows() != mi || (mi && C.cols() != n) || l.size() != mi || u.size() != mi ||
                z_prev.size() != mi)
              throw nb::value_error("ActiveSetGuess.solve: the QP's sizes differ from the guess's");
            VectorXd x, y, z;
            const RowMatrixXd Hm = H, Am = A, Cm = C;
            const VectorXd gv = g, bv = b, lv = l, uv = u;
            if (max_updates < 0) throw nb::value_error("ActiveSetGuess.solve: max_updates must be >= 0");
            if (!guess.solve(Hm, gv, Am, bv, Cm, lv, uv, VectorXd(z_prev), tol, x, y, z, max_updates))
              return nb::none();
            return nb::make_tuple(x, y, z);
          },
          nb::arg("H"), nb::arg("g"), nb::arg("A"), nb::arg("b"), nb::arg("C"), nb::arg("l"), nb::arg("u"),
          nb::arg("z_prev"), nb::arg("tol"), nb::arg("max_updates") = 0)
      .def_prop_ro("last_updates", &ActiveSetGuess::last_updates,
                   "The working-set changes of the last successful solve.");

  // -------------------------------------------------------------- tasks and contacts
  bind_tasks(m);
  bind_controller(m);
}

void bind_controller(nb::module_& m) {
  nb::enum_<Status>(m, "Status", "The outcome of a tick.")
      .value("SOLVED", Status::SOLVED, "the QP solution, accepted")
      .value("RELAXED", Status::RELAXED, "the relaxed QP's solution (some hard row gave way)")
      .value("HOLD", Status::HOLD, "the safe hold torque")
      .value("FAILED", Status::FAILED, "refused by the checks; the failure policy runs next (internal)")
      .value("UNSOLVED", Status::UNSOLVED, "assembled, solved by another solver next (internal)");

  nb::class_<WristSensor>(m, "WristSensor")
      .def(nb::init<>())
      .def_rw("sensor_fid", &WristSensor::sensor_fid)
      .def_rw("tool_fid", &WristSensor::tool_fid)
      .def_rw("payload", &WristSensor::payload);
  nb::class_<ControllerConfig>(m, "ControllerConfig")
      .def(nb::init<>())
      .def_rw("reduced", &ControllerConfig::reduced)
      .def_rw("regularization", &ControllerConfig::regularization)
      .def_rw("residual_tol", &ControllerConfig::residual_tol)
      .def_rw("dt", &ControllerConfig::dt)
      .def_rw("hold_damping", &ControllerConfig::hold_damping)
      .def_rw("wrench_timeout", &ControllerConfig::wrench_timeout)
      .def_rw("stale_ticks", &ControllerConfig::stale_ticks)
      .def_rw("robot_name", &ControllerConfig::robot_name)
      .def_rw("torque_rate", &ControllerConfig::torque_rate)
      .def_rw("time_budget", &ControllerConfig::time_budget)
      .def_rw("quaternion_tol", &ControllerConfig::quaternion_tol)
      .def_rw("observer_gain", &ControllerConfig::observer_gain)
      .def_rw("com_offset_filter", &ControllerConfig::com_offset_filter)
      .def_rw("external_solver", &ControllerConfig::external_solver)
      .def_rw("solver", &ControllerConfig::solver);

  nb::class_<StepResult>(m, "StepResult", R"(Everything one tick produced (times in seconds).

Attributes:
    tau: joint torques sent to the actuators (na).
    qdd: joint accelerations the QP planned (nv; zero for the hold).
    lam: contact wrenches in the controller's contact order (environment on robot).
    task_errors: each task's error (reference − measured) by task name.
    status: Status.SOLVED, Status.RELAXED or Status.HOLD.
    solved: status is SOLVED. relaxed: status is RELAXED.
    solver_status: the solver's own status text; iterations: its iterations.
    fallback: None, or which fallback produced tau and why ("relaxed: <reason>", "hold: <reason>").
    clipped: tau was clamped to the torque limits by more than residual_tol.
    torque_ratio: max_k |tau_k| / tau_max_k of the torque the QP (or the hold) gave, before the clamp
        (above 1: the clamp changed it; a stack with TorqueLimit keeps it at most 1 itself).
    residual: constraint residual of the accepted solution (NaN for the hold).
    levels: strict priority levels solved (all of them unless one gave way; 0 for a fallback or another
        solver); level_failure: None, or which level gave way and why (the levels above it are kept).
    t_model, t_assembly, t_solve, t_total: the pinocchio pass (with the input checks), the task rows and
        QP assembly, the solver, and the whole tick.)")
      .def_prop_ro("tau", [](StepResult& r) { return cached(r.out.tau, r.tau_); })
      .def_prop_ro("qdd", [](StepResult& r) { return cached(r.out.qdd, r.qdd_); })
      .def_prop_ro("lam", [](StepResult& r) { return cached(r.out.lam, r.lam_); })
      .def_prop_ro("task_errors",
                   [](StepResult& r) {
                     if (!r.errors_.is_valid()) {
                       nb::dict d;
                       const size_t n = r.out.errors.size();
                       for (size_t k = 0; k < n; ++k)
                         d[nb::handle(PyList_GET_ITEM(r.names.ptr(), k))] = copy_vec(r.out.errors[k]);
                       r.errors_ = d;
                     }
                     return r.errors_;
                   })
      .def_prop_ro("status", [](StepResult& r) { return r.out.status; })
      .def_prop_ro("solved", [](StepResult& r) { return r.out.status == Status::SOLVED; })
      .def_prop_ro("relaxed", [](StepResult& r) { return r.out.status == Status::RELAXED; })
      .def_prop_ro("solver_status", [](StepResult& r) { return r.out.solver_status; })
      .def_prop_ro("iterations", [](StepResult& r) { return r.out.iterations; })
      .def_prop_ro("fallback",
                   [](StepResult& r) -> nb::object {
                     return r.out.fallback.empty() ? nb::none() : nb::object(nb::str(r.out.fallback.c_str()));
                   })
      .def_prop_ro("clipped", [](StepResult& r) { return r.out.clipped; })
      .def_prop_ro("torque_ratio", [](StepResult& r) { return r.out.torque_ratio; })
      .def_prop_ro("residual", [](StepResult& r) { return r.out.residual; })
      .def_prop_ro("levels", [](StepResult& r) { return r.out.levels; })
      .def_prop_ro("level_times", [](StepResult& r) { return r.out.level_times; })
      .def_prop_ro("level_failure",
                   [](StepResult& r) -> nb::object {
                     return r.out.level_failure.empty() ? nb::none()
                                                        : nb::object(nb::str(r.out.level_failure.c_str()));
                   })
      .def_prop_ro("t_model", [](StepResult& r) { return r.out.t_model; })
      .def_prop_ro("t_assembly", [](StepResult& r) { return r.out.t_assembly; })
      .def_prop_ro("t_solve", [](StepResult& r) { return r.out.t_solve; })
      .def_prop_ro("t_total", [](StepResult& r) { return r.out.t_total; })
      .def("__repr__", [](StepResult& r) {
        static const char* names[] = {"SOLVED", "RELAXED", "HOLD", "FAILED", "UNSOLVED"};
        std::string s = std::string("StepResult(status=") + names[static_cast<int>(r.out.status)] +
                        ", solver_status='" + r.out.solver_status + "', iterations=" + std::to_string(r.out.iterations);
        if (!r.out.fallback.empty()) s += ", fallback='" + r.out.fallback + "'";
        return s + ")";
      });

  nb::class_<Tick>(m, "Tick", "A controller's compiled tick (osc.Controller builds and calls it).")
      .def(
          "__init__",
          [](Tick* self, nb::object rd_obj, std::vector<std::shared_ptr<Task>> tasks,
             std::vector<std::shared_ptr<Contact>> contacts, const VectorXd& tau_max, const ControllerConfig& cfg,
             std::optional<WristSensor> wrist) {
            new (self) Tick();
            RobotData* rd = nb::cast<RobotData*>(rd_obj);
            for (auto& t : tasks)
              if (auto* p = dynamic_cast<PyTask*>(t.get())) p->rd = rd_obj;
            self->core = std::make_unique<Controller>(rd->kin, rd->data, std::move(tasks), std::move(contacts), tau_max,
                                                      cfg, wrist ? &*wrist : nullptr);
            self->rd_obj = rd_obj;
            self->rd = rd;
            for (auto& t : self->core->tasks)  // in the order of StepOutput::errors
              if (!t->is_constraint()) self->names.append(nb::str(t->name.c_str()));
          },
          nb::arg("rd"), nb::arg("tasks"), nb::arg("contacts"), nb::arg("tau_max"),
          nb::arg("config"), nb::arg("wrist").none())
      .def("step", &step, nb::arg("q"), nb::arg("v"), nb::arg("sensors").none() = nb::none(),
           nb::arg("t").none() = nb::none(),
           "step(q, v, sensors=None, t=None) -> (tau, StepResult): one tick of osc.Controller.step (its docstring).")
      .def(
          "set_completion", [](Tick& tk, nb::object weak_method) { tk.completion = weak_method; },
          "The controller's weak method completing ticks left FAILED or UNSOLVED (the failure policy).")
      .def(
          "accept",
          [](Tick& tk, StepResult& r, const VectorXd& x) {
            r.invalidate();
            return tk.core->accept(x, r.out);
          },
          nb::arg("result"), nb::arg("x"))
      .def(
          "accept_relaxed",
          [](Tick& tk, StepResult& r, const VectorXd& x, double residual, const std::string& fallback) {
            r.invalidate();
            tk.core->accept_relaxed(x, residual, fallback, r.out);
          },
          nb::arg("result"), nb::arg("x"), nb::arg("residual"), nb::arg("fallback"))
      .def(
          "hold",
          [](Tick& tk, StepResult& r, const std::string& reason) {
            r.invalidate();
            tk.core->hold(reason, r.out);
          },
          nb::arg("result"), nb::arg("reason"))
      .def(
          "set_solve_info",
          [](Tick&, StepResult& r, const std::string& status, int iterations, double t_solve) {
            r.out.solver_status = status;
            r.out.iterations = iterations;
            r.out.t_solve = t_solve;
          },
          "Record another solver's status, iterations and time in a result.")
      .def(
          "qp",
          [](Tick& tk) {
            const Formulation& f = tk.core->form;
            nb::handle self = nb::find(&tk);
            auto mat = [&](const RowMatrixXd& M) {
              return view(M.data(), {static_cast<size_t>(M.rows()), static_cast<size_t>(M.cols())}, self, false);
            };
            auto vec = [&](const VectorXd& x) { return view(x.data(), {static_cast<size_t>(x.size())}, self); };
            return nb::make_tuple(mat(f.H), vec(f.g), mat(f.A), vec(f.b), mat(f.C), vec(f.l), vec(f.u));
          },
          "The last tick's QP (H, g, A, b, C, l, u): read-only views, valid until the next tick.")
      .def("time_left", [](Tick& tk) { return tk.core->time_left(); },
           "[s] what is left of the current tick's time budget (negative when spent).")
      .def("reset", [](Tick& tk) { tk.core->reset(); }, "Forget the previous tick (time, τ_prev, velocity, wrench).")
      .def(
          "continue_from", [](Tick& tk, const Tick& old) { tk.core->continue_from(*old.core); }, nb::arg("old"),
          "Go on from another tick of the same robot data (a re-layout): its time and last velocity.")
      .def_prop_ro("tau_prev",
                   [](Tick& tk) -> nb::object {
                     return tk.core->data->has_tau_prev ? copy_vec(tk.core->data->tau_prev) : nb::none();
                   })
      .def_prop_ro("disturbance", [](Tick& tk) { return copy_vec(tk.core->disturbance()); },
                   "The disturbance observer's estimate r (nv) [N·m or N]: the unmodelled generalised force.")
      .def_prop_ro("com_offset", [](Tick& tk) { return copy_vec(VectorXd(tk.core->data->com_offset)); },
                   "The estimated offset of the true CoM from the model's (3,) [m], world axes.")
      .def_prop_ro("last_t", [](Tick& tk) -> nb::object {
        return tk.core->has_t ? nb::object(nb::float_(tk.core->last_t)) : nb::none();
      })
      .def("relaxable_rows",
           [](Tick& tk) { return nb::make_tuple(tk.core->form.eq_relaxable, tk.core->form.in_relaxable); })
      .def_prop_ro("qp_size",
                   [](Tick& tk) {
                     const Formulation& f = tk.core->form;
                     nb::dict d;
                     d["variables"] = f.n;
                     d["equalities"] = f.m_eq;
                     d["inequalities"] = f.m_in;
                     d["cost_rows"] = f.m_cost;
                     d["contact_wrench"] = f.nlam;
                     return d;
                   })
      .def_prop_rw("next_t", [](Tick& tk) { return tk.core->next_t; }, [](Tick& tk, double t) { tk.core->next_t = t; })
      .def_prop_ro("needs_wrench", [](Tick& tk) { return tk.core->needs_wrench; })
      .def_prop_ro("solver", [](Tick& tk) -> ProxQP& { return tk.core->solver; }, nb::rv_policy::reference_internal);
}

}  // namespace qposc::py
