// Python bindings of the compiled tick (module osc._core). Built by setup.py; optional at run time.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "active_set_guess.hpp"
#include "core.hpp"

#include <cmath>
#include <cstring>
#include <ctime>
#include <stdexcept>

namespace py = pybind11;
using namespace qposc;
using RefV = Eigen::Ref<const VectorXd>;

// a new 1-D float64 array, straight through numpy's C API (pybind11's array_t constructor costs
// several times more, and the tick returns a handful of these)
static py::array_t<double> new_vec(Eigen::Index n) {
  const auto& api = py::detail::npy_api::get();
  const Py_intptr_t dims[1] = {static_cast<Py_intptr_t>(n)};
  PyObject* descr = api.PyArray_DescrFromType_(py::detail::npy_api::NPY_DOUBLE_);  // new reference, stolen below
  PyObject* arr = api.PyArray_NewFromDescr_(api.PyArray_Type_, descr, 1, dims, nullptr, nullptr, 0, nullptr);
  if (arr == nullptr) throw py::error_already_set();
  return py::reinterpret_steal<py::array_t<double>>(arr);
}

// ---- the per-tick entry points read their arrays through numpy's C API: no conversion, no copy
// of the Python object; anything but a float64 array of the expected length is refused (the
// Python caller then runs its checked path, which converts or names the bad value).

// the last out.size() entries of ``o`` if it is a float64 numpy array of shape (n,) (any strides);
// n2 ≥ 0: or (n2,). ``out`` keeps its size (a joint vector read from a whole q or v takes the tail).
template <class V>
static bool read_tail(PyObject* o, Eigen::Index n, V& out, Eigen::Index n2 = -1) {
  const auto& api = py::detail::npy_api::get();
  if (!api.PyArray_Check_(o)) return false;
  const auto* a = py::detail::array_proxy(o);
  if (a->nd != 1 || (a->dimensions[0] != n && a->dimensions[0] != n2)) return false;
  const auto* d = py::detail::array_descriptor_proxy(a->descr);
  if (d->type_num != py::detail::npy_api::NPY_DOUBLE_ || d->byteorder == '>') return false;
  const Eigen::Index m = out.size();
  const Py_intptr_t st = a->strides[0];
  const char* p = a->data + (a->dimensions[0] - m) * st;
  if (st == sizeof(double)) {
    std::memcpy(out.data(), p, m * sizeof(double));
  } else {
    for (Eigen::Index k = 0; k < m; ++k) out[k] = *reinterpret_cast<const double*>(p + k * st);
  }
  return true;
}
// the entries of ``o`` if it is a float64 numpy array of shape (n,) (any strides)
template <class V>
static bool read_f64(PyObject* o, Eigen::Index n, V& out) {
  out.resize(n);
  return read_tail(o, n, out);
}
// a vector of read_tail, or zeros for None
template <class V>
static bool read_or_zero(PyObject* o, Eigen::Index n, V& out, Eigen::Index n2 = -1) {
  if (o != Py_None) return read_tail(o, n, out, n2);
  out.setZero();
  return true;
}
// three 3-vectors of a reference setter (velocity, acceleration may be None), all finite
static bool finite3(py::handle a, py::handle b, py::handle c, Vector3d& A, Vector3d& B, Vector3d& C) {
  if (!read_tail(a.ptr(), 3, A) || !read_or_zero(b.ptr(), 3, B) || !read_or_zero(c.ptr(), 3, C)) return false;
  return std::isfinite(A.squaredNorm() + B.squaredNorm() + C.squaredNorm());
}
// a new float64 array holding x
template <class V>
static py::object fresh(const V& x) {
  py::array_t<double> a = new_vec(x.size());
  Eigen::Map<VectorXd>(a.mutable_data(), x.size()) = x;
  return std::move(a);
}
// the interned Python string of an attribute name: ATTR("name") makes it once per call site (the
// setters below run every tick)
static PyObject* intern(const char* name) {
  PyObject* s = PyUnicode_InternFromString(name);  // kept for the life of the module
  if (s == nullptr) throw py::error_already_set();
  return s;
}
#define ATTR(name) ([]() { static PyObject* const s_ = intern(name); return s_; }())
// obj.name = value
static void set_attr(py::handle obj, PyObject* name, py::handle value) {
  if (PyObject_SetAttr(obj.ptr(), name, value.ptr()) != 0) throw py::error_already_set();
}
// obj.name[off : off + x.size()] = x, in place (obj.name: a writeable, contiguous float64 array)
static void write_into(py::handle obj, PyObject* name, Eigen::Index off, const Vector3d& x) {
  py::object arr = py::reinterpret_steal<py::object>(PyObject_GetAttr(obj.ptr(), name));
  if (!arr) throw py::error_already_set();
  const auto& api = py::detail::npy_api::get();
  auto* a = py::detail::array_proxy(arr.ptr());
  if (!api.PyArray_Check_(arr.ptr()) || a->nd != 1 || a->dimensions[0] < off + x.size() ||
      py::detail::array_descriptor_proxy(a->descr)->type_num != py::detail::npy_api::NPY_DOUBLE_ ||
      !(a->flags & py::detail::npy_api::NPY_ARRAY_C_CONTIGUOUS_) ||
      !(a->flags & py::detail::npy_api::NPY_ARRAY_WRITEABLE_))
    throw std::runtime_error(std::string("qposc core: ") + PyUnicode_AsUTF8(name) + " is not a writeable float64 vector");
  Eigen::Map<VectorXd>(reinterpret_cast<double*>(a->data) + off, x.size()) = x;
}

// The Tick seen from Python: it also holds the Python objects its step updates (each task's
// ``error``, each contact's ``last_lambda``) so that the Controller does not loop over them.
struct PyTick : Tick {
  using Tick::Tick;
  py::object error_tasks = py::list();  // the tasks whose errors the step returns, in item order
  py::object error_names = py::list();  // their names (the keys of StepResult.task_errors)
  py::object contacts = py::list();     // the contacts, in λ order
  py::object ctrl = py::none();         // a weak reference to the Controller (its tasks outlive it),
  py::object rd = py::none();           // its RobotData and osc.controller.StepResult
  py::object result_type = py::none();
  double dt = 0.0;
  // the Python objects above, for the garbage collector (they refer back to this tick's owner)
  int traverse(visitproc visit, void* arg) const {
    for (const py::object* o : {&error_tasks, &error_names, &contacts, &ctrl, &rd, &result_type})
      Py_VISIT(o->ptr());
    return 0;
  }
  void clear() {
    error_tasks = error_names = contacts = py::list();
    ctrl = rd = result_type = py::none();
  }
};

// the clock of Python's time.perf_counter (CLOCK_MONOTONIC on Linux), in seconds
static double perf_counter() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// fast reference setters: they take the task object and update its Python copies too (fresh
// arrays, as the Python setters make; the posture and force-reference tasks instead set their
// ``_refs_in_core`` and read theirs back from here, see tasks/base.py CoreMirror). They return
// False, changing nothing, unless every value is a float64 numpy array of the right length
// (velocity / acceleration: or None, zeros), finite and (posture) inside the joint limits: the
// Python setter then runs its checked path, which converts the value or raises the error that
// names it.
// obj.<x> , obj.<v>, obj.<a> = fresh copies of X, V, A
static void set_refs3(py::handle obj, PyObject* x, PyObject* v, PyObject* a, const Vector3d& X, const Vector3d& V,
                      const Vector3d& A) {
  set_attr(obj, x, fresh(X));
  set_attr(obj, v, fresh(V));
  set_attr(obj, a, fresh(A));
}
static bool frame_position_impl(Tick& tk, int i, py::handle obj, py::handle p, py::handle v, py::handle a) {
  Vector3d P, V, A;
  if (!finite3(p, v, a, P, V, A)) return false;
  Item& it = tk.item(i);
  it.p_ref = P;
  it.offset.head<3>() = A + it.kd.head<3>().cwiseProduct(V);
  set_attr(obj, ATTR("_p_ref"), fresh(P));
  write_into(obj, ATTR("_vel_ref"), 0, V);
  write_into(obj, ATTR("_acc_ref"), 0, A);
  set_attr(obj, ATTR("_offset_stale"), Py_True);
  return true;
}
static bool posture_reference_impl(Tick& tk, int i, py::handle obj, py::handle q, py::handle v, py::handle a) {
  Item& it = tk.item(i);
  const int na = tk.na();
  static thread_local VectorXd qj, vj, aj;  // the joints' part (a floating base's part is ignored)
  qj.resize(na);
  vj.resize(na);
  aj.resize(na);
  if (!read_tail(q.ptr(), na, qj, tk.nq()) || !read_or_zero(v.ptr(), na, vj, tk.nv()) ||
      !read_or_zero(a.ptr(), na, aj, tk.nv()))
    return false;
  if (!std::isfinite(qj.squaredNorm() + vj.squaredNorm() + aj.squaredNorm())) return false;
  if (it.q_lo.size() != na || (qj.array() < it.q_lo.array()).any() || (qj.array() > it.q_hi.array()).any())
    return false;
  it.q_ref = qj;
  it.pv_ref = vj;
  it.pa_ref = aj;
  it.offset = aj + it.kd.cwiseProduct(vj);
  set_attr(obj, ATTR("_refs_in_core"), Py_True);  // the task reads q_ref, v_ref, a_ref back on first use
  return true;
}
static bool com_reference_impl(Tick& tk, int i, py::handle obj, py::handle c, py::handle v, py::handle a) {
  Vector3d C, V, A;
  if (!finite3(c, v, a, C, V, A)) return false;
  Item& it = tk.item(i);
  it.c_ref = C;
  it.cv_ref = V;
  it.ca_ref = A;
  set_refs3(obj, ATTR("c_ref"), ATTR("v_ref"), ATTR("a_ref"), C, V, A);
  return true;
}
static bool force_reference_impl(Tick& tk, int i, py::handle obj, py::handle w) {
  Item& it = tk.item(i);
  static thread_local VectorXd W;
  if (!read_f64(w.ptr(), it.dim, W) || !std::isfinite(W.squaredNorm())) return false;
  it.w_ref = W;
  it.b_const = it.scale.cwiseProduct(W);
  set_attr(obj, ATTR("_refs_in_core"), Py_True);  // the task reads reference, b back on first use
  return true;
}
static bool hybrid_position_impl(Tick& tk, int i, py::handle obj, py::handle x, py::handle v, py::handle a) {
  Vector3d X, V, A;
  if (!finite3(x, v, a, X, V, A)) return false;
  Item& it = tk.item(i);
  it.p_ref = X;
  it.v6_ref.head<3>() = V;
  it.a6_ref.head<3>() = A;
  set_refs3(obj, ATTR("_x_ref"), ATTR("_v_ref"), ATTR("_a_ref"), X, V, A);
  write_into(obj, ATTR("_v6_ref"), 0, V);
  write_into(obj, ATTR("_a6_ref"), 0, A);
  return true;
}

// One whole tick of Controller.step: None if the tick is not accepted (see core.hpp; the Python path
// then runs it), else (tau, StepResult). It also does the controller's per-tick bookkeeping: each
// bound task's ``error`` and each contact's ``last_lambda`` (bind_python), the controller's
// ``_next_t``, ``_rd_pending``, ``_prev_v`` and, with sensors, its RobotData's ``sensors``,
// ``wrench_stale``, ``wrench`` (bind_controller). t0: the perf_counter() reading at the start of
// Controller.step (StepResult.t_total runs from it).
// Sensor mode: 0 none; 1 raw F/T (force, torque; prev_v or None for the payload's acceleration);
// 2 a wrench [f; m] given as force (6,). stale: ticks since the last valid reading before this one.
static py::object run_impl(PyTick& tk, py::handle q_in, py::handle v_in, double t, double t0, int mode,
                           py::handle force, py::handle torque, py::handle prev_v, int stale, py::handle sensors) {
  const int na = tk.na(), nv = tk.nv(), nlam = tk.nlam();
  static thread_local VectorXd q, v;
  const py::object refused = py::none();
  if (!read_f64(q_in.ptr(), tk.nq(), q) || !read_f64(v_in.ptr(), nv, v)) return refused;
#if PY_VERSION_HEX >= 0x030D0000
  PyObject* c = nullptr;
  if (PyWeakref_GetRef(tk.ctrl.ptr(), &c) < 0) throw py::error_already_set();
  const py::object ctrl = py::reinterpret_steal<py::object>(c == nullptr ? Py_NewRef(Py_None) : c);
#else
  const py::object ctrl = py::reinterpret_borrow<py::object>(PyWeakref_GetObject(tk.ctrl.ptr()));
#endif
  if (ctrl.is_none()) throw std::runtime_error("qposc core: the controller of this tick is gone");
  SensorInput in;
  static thread_local VectorXd pv;
  if (mode == 1 || mode == 2) {  // wrong types or shapes: the Python path names them
    if (mode == 1 && !tk.estimator.on) return refused;
    // float64 arrays of the right length (anything else: the Python path converts or names it)
    static thread_local VectorXd f, m;
    if (!read_f64(force.ptr(), mode == 1 ? 3 : 6, f)) return refused;
    in.force = f.head<3>();
    if (mode == 2) {
      in.torque = f.tail<3>();
    } else if (!torque.is_none()) {
      if (!read_f64(torque.ptr(), 3, m)) return refused;
      in.torque = m;
    }
    if (mode == 1 && !prev_v.is_none() && read_f64(prev_v.ptr(), nv, pv)) in.prev_v = &pv;
  }
  in.mode = mode;
  in.stale = stale;
  py::array_t<double> tau = new_vec(na), qdd = new_vec(nv), lam = new_vec(nlam);
  Eigen::Map<VectorXd> mtau(tau.mutable_data(), na), mqdd(qdd.mutable_data(), nv),
      mlam(lam.mutable_data(), nlam);
  VectorXd& err = tk.error_buffer();
  TickOutput r = tk.step(q, v, t, mtau, mqdd, mlam, err, &in);
  if (r.code != 0) return refused;
  // each task's error (task.error and the dict of StepResult.task_errors), each contact's λ
  const std::vector<int>& ed = tk.error_dims();
  py::dict errs;
  int off = 0;
  for (size_t k = 0; k < ed.size(); ++k) {
    py::array_t<double> e = new_vec(ed[k]);
    Eigen::Map<VectorXd>(e.mutable_data(), ed[k]) = err.segment(off, ed[k]);
    off += ed[k];
    py::handle task = PyList_GET_ITEM(tk.error_tasks.ptr(), k);
    set_attr(task, ATTR("error"), e);
    if (PyDict_SetItem(errs.ptr(), PyList_GET_ITEM(tk.error_names.ptr(), k), e.ptr()) != 0)
      throw py::error_already_set();
  }
  const std::vector<int>& cd = tk.contact_dims();
  off = 0;
  for (size_t k = 0; k < cd.size(); ++k) {
    py::array_t<double> l = new_vec(cd[k]);
    Eigen::Map<VectorXd>(l.mutable_data(), cd[k]) = mlam.segment(off, cd[k]);
    off += cd[k];
    set_attr(PyList_GET_ITEM(tk.contacts.ptr(), k), ATTR("last_lambda"), l);
  }
  // the controller's state (Controller.step)
  set_attr(ctrl, ATTR("_next_t"), py::float_(t + tk.dt));
  set_attr(ctrl, ATTR("_rd_pending"), py::make_tuple(q_in, v_in, t));
  set_attr(ctrl, ATTR("_prev_v"), v_in);
  if (!sensors.is_none()) {
    set_attr(tk.rd, ATTR("sensors"), sensors);
    set_attr(tk.rd, ATTR("wrench_stale"), py::int_(in.stale_out));
    if (in.fresh) {
      py::array_t<double> wa = new_vec(6);
      Eigen::Map<Vector6d>(wa.mutable_data()) = tk.wrench();
      set_attr(tk.rd, ATTR("wrench"), wa);
    }
  }
  // StepResult(tau, qdd, lam, task_errors, solved, status, iterations, fallback, t_model,
  //            t_assembly, t_solve, t_total, relaxed, clipped, residual)
  const double total = perf_counter() - t0;
  static PyObject* solved_status = PyUnicode_InternFromString("PROXQP_SOLVED");
  py::tuple fields = py::make_tuple(tau, qdd, lam, errs, true, py::handle(solved_status), r.iterations,
                                    py::none(), total - r.t_assembly - r.t_solve - r.t_extract,
                                    r.t_assembly, r.t_solve, total, false, r.clipped, r.residual);
  py::tuple args = py::make_tuple(fields);
  PyObject* res = PyTuple_Type.tp_new(reinterpret_cast<PyTypeObject*>(tk.result_type.ptr()), args.ptr(),
                                      nullptr);
  if (res == nullptr) throw py::error_already_set();
  return py::make_tuple(tau, py::reinterpret_steal<py::object>(res));
}

// ---- the per-tick methods, as METH_FASTCALL methods of the Tick type: pybind11's dispatcher costs
// ≈ 0.3–0.5 µs a call with this many arguments, a tenth of a Panda tick. Python sees ordinary methods.
static PyObject* fast_error() {
  try {
    throw;
  } catch (py::error_already_set& e) {
    e.restore();
  } catch (const std::invalid_argument& e) {  // as pybind11 translates them
    PyErr_SetString(PyExc_ValueError, e.what());
  } catch (const std::out_of_range& e) {
    PyErr_SetString(PyExc_IndexError, e.what());
  } catch (const std::exception& e) {
    PyErr_SetString(PyExc_RuntimeError, e.what());
  }
  return nullptr;
}
static bool fast_args(const char* name, Py_ssize_t nargs, Py_ssize_t expected) {
  if (nargs == expected) return true;
  PyErr_Format(PyExc_TypeError, "%s() takes %zd arguments (%zd given)", name, expected, nargs);
  return false;
}
static int as_int(PyObject* o) {
  const long x = PyLong_AsLong(o);
  if (x == -1 && PyErr_Occurred()) throw py::error_already_set();
  return static_cast<int>(x);
}
static double as_double(PyObject* o) {
  const double x = PyFloat_AsDouble(o);
  if (x == -1.0 && PyErr_Occurred()) throw py::error_already_set();
  return x;
}
static PyObject* as_bool(bool b) { return Py_NewRef(b ? Py_True : Py_False); }

static PyObject* fast_run(PyObject* self, PyObject* const* a, Py_ssize_t n) {
  if (!fast_args("run", n, 10)) return nullptr;
  try {
    PyTick& tk = py::cast<PyTick&>(py::handle(self));
    return run_impl(tk, a[0], a[1], as_double(a[2]), as_double(a[3]), as_int(a[4]), a[5], a[6], a[7], as_int(a[8]),
                    a[9]).release().ptr();
  } catch (...) {
    return fast_error();
  }
}
#define QPOSC_FAST_SETTER(NAME, NARGS, CALL)                         \
  static PyObject* fast_##NAME(PyObject* self, PyObject* const* a, Py_ssize_t n) { \
    if (!fast_args(#NAME, n, NARGS)) return nullptr;                 \
    try {                                                            \
      Tick& tk = py::cast<Tick&>(py::handle(self));                  \
      return as_bool(CALL);                                          \
    } catch (...) {                                                  \
      return fast_error();                                           \
    }                                                                \
  }
QPOSC_FAST_SETTER(frame_position, 5, frame_position_impl(tk, as_int(a[0]), a[1], a[2], a[3], a[4]))
QPOSC_FAST_SETTER(posture_reference, 5, posture_reference_impl(tk, as_int(a[0]), a[1], a[2], a[3], a[4]))
QPOSC_FAST_SETTER(com_reference, 5, com_reference_impl(tk, as_int(a[0]), a[1], a[2], a[3], a[4]))
QPOSC_FAST_SETTER(force_reference, 3, force_reference_impl(tk, as_int(a[0]), a[1], a[2]))
QPOSC_FAST_SETTER(hybrid_position, 5, hybrid_position_impl(tk, as_int(a[0]), a[1], a[2], a[3], a[4]))
#undef QPOSC_FAST_SETTER

static PyMethodDef fast_methods[] = {
    {"run", reinterpret_cast<PyCFunction>(reinterpret_cast<void (*)()>(fast_run)), METH_FASTCALL,
     "run(q, v, t, t0, mode, force, torque, prev_v, stale, sensors): one tick of Controller.step, or None"},
    {"frame_position", reinterpret_cast<PyCFunction>(reinterpret_cast<void (*)()>(fast_frame_position)),
     METH_FASTCALL, "frame_position(i, task, p, v, a) -> bool"},
    {"posture_reference", reinterpret_cast<PyCFunction>(reinterpret_cast<void (*)()>(fast_posture_reference)),
     METH_FASTCALL, "posture_reference(i, task, q, v, a) -> bool"},
    {"com_reference", reinterpret_cast<PyCFunction>(reinterpret_cast<void (*)()>(fast_com_reference)),
     METH_FASTCALL, "com_reference(i, task, c, v, a) -> bool"},
    {"force_reference", reinterpret_cast<PyCFunction>(reinterpret_cast<void (*)()>(fast_force_reference)),
     METH_FASTCALL, "force_reference(i, task, wrench) -> bool"},
    {"hybrid_position", reinterpret_cast<PyCFunction>(reinterpret_cast<void (*)()>(fast_hybrid_position)),
     METH_FASTCALL, "hybrid_position(i, task, x, v, a) -> bool"},
    {nullptr, nullptr, 0, nullptr}};

// add the fast methods to the Tick type
static void add_fast_methods(py::handle type) {
  auto* tp = reinterpret_cast<PyTypeObject*>(type.ptr());
  for (PyMethodDef* d = fast_methods; d->ml_name != nullptr; ++d) {
    py::object descr = py::reinterpret_steal<py::object>(PyDescr_NewMethod(tp, d));
    if (!descr) throw py::error_already_set();
    if (PyObject_SetAttrString(type.ptr(), d->ml_name, descr.ptr()) != 0) throw py::error_already_set();
  }
}

PYBIND11_MODULE(_core, m) {
  m.doc() = "qposc compiled tick (see osc/core.py)";

  py::class_<JointSpec>(m, "JointSpec")
      .def(py::init<>())
      .def_readwrite("type", &JointSpec::type)
      .def_readwrite("axis", &JointSpec::axis)
      .def_readwrite("parent", &JointSpec::parent)
      .def_readwrite("R", &JointSpec::R)
      .def_readwrite("p", &JointSpec::p)
      .def_readwrite("mass", &JointSpec::mass)
      .def_readwrite("lever", &JointSpec::lever)
      .def_readwrite("inertia", &JointSpec::inertia)
      .def_readwrite("name", &JointSpec::name);

  py::class_<FrameSpec>(m, "FrameSpec")
      .def(py::init<>())
      .def_readwrite("name", &FrameSpec::name)
      .def_readwrite("parent_joint", &FrameSpec::parent_joint)
      .def_readwrite("parent_frame", &FrameSpec::parent_frame)
      .def_readwrite("R", &FrameSpec::R)
      .def_readwrite("p", &FrameSpec::p)
      .def_readwrite("type", &FrameSpec::type);

  py::class_<Kinematics, std::shared_ptr<Kinematics>>(m, "Kinematics")
      .def(py::init<const std::vector<JointSpec>&, const std::vector<FrameSpec>&, const VectorXd&, const VectorXd&,
                    const Vector3d&>())
      .def_property_readonly("nq", &Kinematics::nq)
      .def_property_readonly("nv", &Kinematics::nv)
      .def_property_readonly("nframes", &Kinematics::nframes)
      .def("compute", &Kinematics::compute, py::arg("q"), py::arg("v"), py::arg("com_terms") = true)
      .def_property_readonly("M", &Kinematics::M)
      .def_property_readonly("h", &Kinematics::h)
      .def("placement",
           [](Kinematics& k, int fid) {
             Matrix3d R;
             Vector3d p;
             k.placement(fid, R, p);
             return py::make_tuple(R, p);
           })
      .def("jacobian",
           [](Kinematics& k, int fid) {
             Matrix6Xd J(6, k.nv());
             k.jacobian(fid, J);
             return MatrixXd(J);
           })
      .def("drift", &Kinematics::drift)
      .def("com", &Kinematics::com)
      .def("com_velocity", &Kinematics::com_velocity)
      .def("com_jacobian", [](const Kinematics& k) { return MatrixXd(k.com_jacobian()); })
      .def("com_drift", &Kinematics::com_drift)
      .def("centroidal_matrix", &Kinematics::centroidal_matrix)
      .def("centroidal_momentum", &Kinematics::centroidal_momentum)
      .def("centroidal_drift", &Kinematics::centroidal_drift);

  py::class_<ContactSpec>(m, "ContactSpec")
      .def(py::init<>())
      .def_readwrite("fid", &ContactSpec::fid)
      .def_readwrite("dim", &ContactSpec::dim)
      .def_readwrite("lam0", &ContactSpec::lam0)
      .def_readwrite("radius", &ContactSpec::radius)
      .def_readwrite("rNx", &ContactSpec::rNx)
      .def_readwrite("normal", &ContactSpec::normal)
      .def_readwrite("t0", &ContactSpec::t0)
      .def_readwrite("a0", &ContactSpec::a0)
      .def_readwrite("slope", &ContactSpec::slope)
      .def_readwrite("ramp_force", &ContactSpec::ramp_force)
      .def_readwrite("f_min", &ContactSpec::f_min)
      .def_readwrite("f_max", &ContactSpec::f_max);

  py::class_<ForceLawState>(m, "ForceLawState")
      .def(py::init<>())
      .def_readwrite("law", &ForceLawState::law)
      .def_readwrite("d", &ForceLawState::d)
      .def_readwrite("f_d", &ForceLawState::f_d)
      .def_readwrite("fdot_d", &ForceLawState::fdot_d)
      .def_readwrite("fddot_d", &ForceLawState::fddot_d)
      .def_readwrite("kp", &ForceLawState::kp)
      .def_readwrite("ki", &ForceLawState::ki)
      .def_readwrite("damping", &ForceLawState::damping)
      .def_readwrite("integral_limit", &ForceLawState::integral_limit)
      .def_readwrite("speed_limit", &ForceLawState::speed_limit)
      .def_readwrite("k_speed", &ForceLawState::k_speed)
      .def_readwrite("search_distance", &ForceLawState::search_distance)
      .def_readwrite("contact_threshold", &ForceLawState::contact_threshold)
      .def_readwrite("k_e", &ForceLawState::k_e)
      .def_readwrite("kpf", &ForceLawState::kpf)
      .def_readwrite("kvf", &ForceLawState::kvf)
      .def_readwrite("dt", &ForceLawState::dt)
      .def_readwrite("derivative_velocity", &ForceLawState::derivative_velocity)
      .def_readwrite("compensate_tangential", &ForceLawState::compensate_tangential);

  py::class_<Item>(m, "Item")
      .def(py::init<>())
      .def_readwrite("kind", &Item::kind)
      .def_readwrite("role", &Item::role)
      .def_readwrite("dim", &Item::dim)
      .def_readwrite("row", &Item::row)
      .def_readwrite("weight", &Item::weight)
      .def_readwrite("fid", &Item::fid)
      .def_readwrite("r0", &Item::r0)
      .def_readwrite("contact", &Item::contact)
      .def_readwrite("axes", &Item::axes)
      .def_readwrite("kp", &Item::kp)
      .def_readwrite("kd", &Item::kd)
      .def_readwrite("offset", &Item::offset)
      .def_readwrite("p_ref", &Item::p_ref)
      .def_readwrite("R_ref", &Item::R_ref)
      .def_readwrite("c_ref", &Item::c_ref)
      .def_readwrite("cv_ref", &Item::cv_ref)
      .def_readwrite("ca_ref", &Item::ca_ref)
      .def_readwrite("q_ref", &Item::q_ref)
      .def_readwrite("q_lo", &Item::q_lo)
      .def_readwrite("q_hi", &Item::q_hi)
      .def_readwrite("h_ref", &Item::h_ref)
      .def_readwrite("dh_ref", &Item::dh_ref)
      .def_readwrite("b_const", &Item::b_const)
      .def_readwrite("scale", &Item::scale)
      .def_readwrite("lim_a", &Item::lim_a)
      .def_readwrite("lim_b", &Item::lim_b)
      .def_readwrite("horizon", &Item::horizon)
      .def_readwrite("G", &Item::G)
      .def_readwrite("normal_row", &Item::normal_row)
      .def_readwrite("has_ref", &Item::has_ref)
      .def_readwrite("fl", &Item::fl)
      .def_readwrite("B", &Item::B)
      .def_readwrite("err_dim", &Item::err_dim)
      .def_readwrite("n_motion", &Item::n_motion)
      .def_readwrite("P", &Item::P)
      .def_readwrite("kp_m", &Item::kp_m)
      .def_readwrite("kd6", &Item::kd6)
      .def_readwrite("v6_ref", &Item::v6_ref)
      .def_readwrite("a6_ref", &Item::a6_ref)
      .def_readwrite("hold_orientation", &Item::hold_orientation)
      .def_readwrite("D", &Item::D)
      .def_readwrite("stiffness", &Item::stiffness)
      .def_readwrite("damping", &Item::damping)
      .def_readwrite("inertia", &Item::inertia)
      .def_readwrite("damping_ratio", &Item::damping_ratio);

  // the active-set guess for the Python path's ProxQPSolver (osc/active_set_guess.py is its reference)
  py::class_<ActiveSetGuess>(m, "ActiveSetGuess")
      .def(py::init([](int n, int m_eq, int m_in) {
        auto g = std::make_unique<ActiveSetGuess>();
        g->resize(n, m_eq, m_in);
        return g;
      }))
      .def("solve",
           [](ActiveSetGuess& guess, const Eigen::Ref<const RowMatrixXd>& H, const RefV& g,
              const Eigen::Ref<const RowMatrixXd>& A, const RefV& b, const Eigen::Ref<const RowMatrixXd>& C,
              const RefV& l, const RefV& u, const RefV& z_prev, double tol) -> py::object {
             const int n = guess.n(), me = guess.m_eq(), mi = guess.m_in();
             if (H.rows() != n || H.cols() != n || g.size() != n || A.rows() != me || A.cols() != n ||
                 b.size() != me || C.rows() != mi || C.cols() != n || l.size() != mi || u.size() != mi ||
                 z_prev.size() != mi)
               throw std::invalid_argument("qposc core: ActiveSetGuess.solve: the QP's sizes differ from the guess's");
             VectorXd x, y, z;
             if (!guess.solve(H, g, A, b, C, l, u, VectorXd(z_prev), tol, x, y, z)) return py::none();
             return py::make_tuple(fresh(x), fresh(y), fresh(z));
           });

  py::class_<SolverSettings>(m, "SolverSettings")
      .def(py::init<>())
      .def_readwrite("eps_abs", &SolverSettings::eps_abs)
      .def_readwrite("max_iter", &SolverSettings::max_iter)
      .def_readwrite("max_iter_in", &SolverSettings::max_iter_in)
      .def_readwrite("rho", &SolverSettings::rho)
      .def_readwrite("warm_start", &SolverSettings::warm_start)
      .def_readwrite("update_preconditioner", &SolverSettings::update_preconditioner)
      .def_readwrite("eps_infeasible", &SolverSettings::eps_infeasible)
      .def_readwrite("active_set_guess", &SolverSettings::active_set_guess);

  py::class_<Tick> tick_base(m, "TickBase");
  py::class_<PyTick, Tick>(m, "Tick", py::custom_type_setup([](PyHeapTypeObject* heap_type) {
                             auto* type = &heap_type->ht_type;
                             type->tp_flags |= Py_TPFLAGS_HAVE_GC;
                             type->tp_traverse = [](PyObject* self, visitproc visit, void* arg) {
                               Py_VISIT(Py_TYPE(self));
                               if (!py::detail::is_holder_constructed(self)) return 0;
                               return py::cast<PyTick&>(py::handle(self)).traverse(visit, arg);
                             };
                             type->tp_clear = [](PyObject* self) {
                               if (py::detail::is_holder_constructed(self)) py::cast<PyTick&>(py::handle(self)).clear();
                               return 0;
                             };
                           }))
      .def(py::init<std::shared_ptr<Kinematics>, int, std::vector<ContactSpec>, std::vector<Item>, int, int, double,
                    const VectorXd&, double, const SolverSettings&>())
      .def("bind_python",
           [](PyTick& tk, py::list tasks, py::list names, py::list contacts) {
             if (static_cast<int>(tasks.size()) != static_cast<int>(tk.error_dims().size()) ||
                 names.size() != tasks.size() ||
                 static_cast<int>(contacts.size()) != static_cast<int>(tk.contact_dims().size()))
               throw std::invalid_argument("qposc core: bind_python needs one task per error and one contact per λ block");
             tk.error_tasks = tasks;
             tk.error_names = names;
             tk.contacts = contacts;
           })
      .def("bind_controller",
           [](PyTick& tk, py::object ctrl, py::object rd, py::object result_type, double dt) {
             tk.ctrl = py::weakref(ctrl);
             tk.rd = std::move(rd);
             tk.result_type = std::move(result_type);
             tk.dt = dt;
           })
      .def_property_readonly("error_tasks", [](const PyTick& tk) { return tk.error_tasks; });
  add_fast_methods(m.attr("Tick"));

  tick_base
      .def_readwrite("stale_ticks", &Tick::stale_ticks)
      .def("set_estimator",
           [](Tick& tk, int sensor_fid, int tool_fid, double mass, const Vector3d& com, const Matrix3d& inertia,
              double dt) {
             Estimator& e = tk.estimator;
             e.on = true;
             e.sensor_fid = sensor_fid;
             e.tool_fid = tool_fid;
             e.mass = mass;
             e.com = com;
             e.inertia = inertia;
             e.dt = dt;
           })
      .def("set_wrench", [](Tick& tk, const Vector6d& w, int stale) { tk.set_wrench(w, stale); })
      .def("get_force_state",
           [](Tick& tk, int i) {
             const ForceLawState& s = tk.item(i).fl;
             return py::make_tuple(s.integral, s.status, s.limited, s.has_search_start, s.search_start, s.has_hold,
                                   s.hold, s.has_f_prev, s.f_prev, s.has_vel_prev, s.vel_prev, s.command, s.force);
           })
      .def("set_force_state",
           [](Tick& tk, int i, double integral, int status, bool limited, bool has_search_start, double search_start,
              bool has_hold, const Vector3d& hold, bool has_f_prev, double f_prev, bool has_vel_prev, double vel_prev,
              double command, double force) {
             ForceLawState& s = tk.item(i).fl;
             s.integral = integral;
             s.status = status;
             s.limited = limited;
             s.has_search_start = has_search_start;
             s.search_start = search_start;
             s.has_hold = has_hold;
             s.hold = hold;
             s.has_f_prev = has_f_prev;
             s.f_prev = f_prev;
             s.has_vel_prev = has_vel_prev;
             s.vel_prev = vel_prev;
             s.command = command;
             s.force = force;
           })
      .def("set_force_reference",
           [](Tick& tk, int i, double f_d, double fdot, double fddot) {
             ForceLawState& s = tk.item(i).fl;
             s.f_d = f_d;
             s.fdot_d = fdot;
             s.fddot_d = fddot;
           })
      .def("set_hybrid",
           [](Tick& tk, int i, const Vector3d& x, const Vector6d& v6, const Vector6d& a6, const Matrix3d& R) {
             Item& it = tk.item(i);
             it.p_ref = x;
             it.v6_ref = v6;
             it.a6_ref = a6;
             it.R_ref = R;
           })
      .def("last_status", [](const Tick& tk) { return tk.last_status(); })
      // fast reference setters (return False, changing nothing, if a value is not finite / outside the
      // joint limits: the Python setter then runs its checked path and raises the error that names it)
      .def("posture_refs",
           [](Tick& tk, int i) {
             const Item& it = tk.item(i);
             return py::make_tuple(fresh(it.q_ref), fresh(it.pv_ref), fresh(it.pa_ref));
           })
      .def("force_ref",
           [](Tick& tk, int i) {
             const Item& it = tk.item(i);
             return py::make_tuple(fresh(it.w_ref), fresh(it.b_const));
           })
      .def("set_weight", [](Tick& tk, int i, double w) { tk.item(i).weight = w; tk.refresh_constants(); })
      .def("set_gains",
           [](Tick& tk, int i, const RefV& kp, const RefV& kd) {
             Item& it = tk.item(i);
             if (kp.size() != it.dim || kd.size() != it.dim) throw std::invalid_argument("qposc core: gain size");
             it.kp = kp;
             it.kd = kd;
           })
      .def("set_frame",
           [](Tick& tk, int i, const RefV& offset, const Vector3d& p, const Matrix3d& R) {
             Item& it = tk.item(i);
             it.offset = offset;
             it.p_ref = p;
             it.R_ref = R;
           })
      .def("set_frame_position",
           [](Tick& tk, int i, const RefV& offset, const Vector3d& p) {
             Item& it = tk.item(i);
             it.offset = offset;
             it.p_ref = p;
           })
      .def("set_posture",
           [](Tick& tk, int i, const RefV& offset, const RefV& q_ref) {
             Item& it = tk.item(i);
             it.offset = offset;
             it.q_ref = q_ref;
           })
      .def("set_com",
           [](Tick& tk, int i, const Vector3d& c, const Vector3d& v, const Vector3d& a) {
             Item& it = tk.item(i);
             it.c_ref = c;
             it.cv_ref = v;
             it.ca_ref = a;
           })
      .def("set_momentum",
           [](Tick& tk, int i, const RefV& h, const RefV& dh, const RefV& kd) {
             Item& it = tk.item(i);
             if (h.size() != it.dim || dh.size() != it.dim || kd.size() != it.dim)
               throw std::invalid_argument("qposc core: momentum reference size");
             it.h_ref = h;
             it.dh_ref = dh;
             it.kd = kd;
           })
      .def("set_impedance",
           [](Tick& tk, int i, const Vector3d& x, const Vector3d& v, const Vector3d& a) {
             Item& it = tk.item(i);
             it.p_ref = x;
             it.cv_ref = v;
             it.ca_ref = a;
           })
      .def("set_joint_impedance",
           [](Tick& tk, int i, const RefV& q, const RefV& v, const RefV& a) {
             Item& it = tk.item(i);
             if (q.size() != it.dim || v.size() != it.dim || a.size() != it.dim)
               throw std::invalid_argument("qposc core: joint impedance reference size");
             it.q_ref = q;
             it.lim_a = v;
             it.lim_b = a;
           })
      .def("set_force_ref", [](Tick& tk, int i, const RefV& b) { tk.item(i).b_const = b; })
      .def("set_ramp",
           [](Tick& tk, int j, double t0, double a0, double slope, double ramp_force) {
             ContactSpec& c = tk.contact(j);
             c.t0 = t0;
             c.a0 = a0;
             c.slope = slope;
             c.ramp_force = ramp_force;
           })
      .def("set_motion_ref",
           [](Tick& tk, int j, const Matrix3d& R, const Vector3d& p) {
             const int i = tk.contact_motion_item(j);
             if (i < 0) return;
             Item& it = tk.item(i);
             it.R_ref = R;
             it.p_ref = p;
             it.has_ref = true;
           })
      .def("reset_motion_ref",
           [](Tick& tk, int j) {
             const int i = tk.contact_motion_item(j);
             if (i >= 0) tk.item(i).has_ref = false;
           })
      .def("motion_ref",
           [](Tick& tk, int j) -> py::object {
             const int i = tk.contact_motion_item(j);
             if (i < 0 || !tk.item(i).has_ref) return py::none();
             return py::make_tuple(tk.item(i).R_ref, tk.item(i).p_ref);
           })
      .def("item_error", [](Tick& tk, int i) { return VectorXd(tk.item(i).error); })
      .def("qp", [](const Tick& tk) {
        return py::make_tuple(MatrixXd(tk.H()), VectorXd(tk.g()), MatrixXd(tk.A()), VectorXd(tk.b()),
                              MatrixXd(tk.C()), VectorXd(tk.l()), VectorXd(tk.u()));
      })
      .def("torque", &Tick::torque)
      .def("reset_solver", &Tick::reset_solver)
      .def_property_readonly("n", &Tick::n)
      .def_property_readonly("cold_retries", &Tick::cold_retries)
      .def_property_readonly("uses_active_set_guess", &Tick::uses_active_set_guess)
      .def_property_readonly("guess_tries", &Tick::guess_tries)
      .def_property_readonly("guess_hits", &Tick::guess_hits);
}
