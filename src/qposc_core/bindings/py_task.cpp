#include "py_task.hpp"

#include <cmath>

namespace qposc::py {

PyTask::PyTask(nb::handle owner_, bool constraint) : constraint_(constraint) {
  ref_ = nb::steal(PyWeakref_NewRef(owner_.ptr(), nullptr));
  if (!ref_.is_valid()) throw nb::python_error();
}

nb::object PyTask::owner() const {
  PyObject* o = PyWeakref_GetObject(ref_.ptr());  // borrowed
  if (o == nullptr || o == Py_None) throw std::runtime_error("task '" + name + "': its Python object is gone");
  return nb::borrow(o);
}

// getattr(obj, name, None) with an interned name
static nb::object attr_or_none(nb::handle obj, PyObject* name) {
  PyObject* r = PyObject_GetAttr(obj.ptr(), name);
  if (r == nullptr) {
    if (!PyErr_ExceptionMatches(PyExc_AttributeError)) throw nb::python_error();
    PyErr_Clear();
    return nb::none();
  }
  return nb::steal(r);
}

void PyTask::shape_error(const char* what, nb::handle value, long rows, long cols) const {
  std::string got;
  try {
    got = shape_text(as_float_array(value));
  } catch (nb::python_error&) {
    got = "a value numpy cannot read as an array";
  }
  const std::string want = cols < 0 ? "(" + std::to_string(rows) + ",)"
                                    : "(" + std::to_string(rows) + ", " + std::to_string(cols) + ")";
  throw std::invalid_argument(label_ + ": " + what + " must have shape " + want + ", got " + got);
}

void PyTask::bind(const ModelSizes& m) {
  sizes_ = m;
  nb::object obj = owner();
  label_ = "task '" + name + "' (" + nb::cast<std::string>(nb::handle(Py_TYPE(obj.ptr())).attr("__name__")) + ")";
  const long d = nb::cast<long>(obj.attr("dim"));
  if (d < 0) throw std::invalid_argument(label_ + ": dim must be >= 0, got " + std::to_string(d));
  dim = static_cast<int>(d);
  auto flag = [&](const char* a) { return nb::cast<bool>(obj.attr(a)); };
  constant = flag("constant_jacobian");
  tau_identity = flag("tau_identity");
  relaxable = flag("relaxable");
  nb::object uw = attr_or_none(obj, QPOSC_NAME("uses_wrench"));
  uses_wrench_ = !uw.is_none() && nb::cast<bool>(uw);
  has_A_ = !attr_or_none(obj, QPOSC_NAME("A_qdd")).is_none();
  has_A_tau_ = !attr_or_none(obj, QPOSC_NAME("A_tau")).is_none();
  has_lam_blocks_ = !attr_or_none(obj, QPOSC_NAME("lam_blocks")).is_none();
  has_A_lam_ = !attr_or_none(obj, QPOSC_NAME("A_lam")).is_none();
  if (tau_identity) {
    has_A_ = has_A_tau_ = has_lam_blocks_ = has_A_lam_ = false;
    A.resize(0, 0);
    A_tau.setIdentity(m.na, m.na);
    if (dim != m.na) throw std::invalid_argument(label_ + ": rows on τ alone (tau_identity) need dim = na");
  }
  lam.clear();
  if (has_lam_blocks_) {  // the contacts of the λ blocks are fixed at bind; their blocks are read every tick
    for (nb::handle item : attr_or_none(obj, QPOSC_NAME("lam_blocks"))) {
      nb::object contact = item[0];
      nb::object impl = attr_or_none(contact, QPOSC_NAME("_impl"));
      if (!nb::isinstance<Contact>(impl))
        throw std::invalid_argument(label_ + ": lam_blocks must hold (contact, block) pairs of tasks contacts");
      lam.push_back(LambdaBlock{nb::cast<std::shared_ptr<Contact>>(impl), MatrixXd::Zero(dim, 0)});
    }
  }
  b.setZero(dim);
  lower.setZero(dim);
  upper.setZero(dim);
  read_rows(obj, true);
}

void PyTask::update(TickData&) {
  nb::object obj = owner();
  PyObject* r = PyObject_CallMethodOneArg(obj.ptr(), QPOSC_NAME("compute"), rd.ptr());
  if (r == nullptr) {
    nb::python_error e;
    nb::raise_from(e, PyExc_RuntimeError, "%s: compute(rd) raised an exception", label_.c_str());
  }
  Py_DECREF(r);
  read_rows(obj, false);
}

static bool all_finite(const MatrixXd& M) { return M.size() == 0 || std::isfinite(M.squaredNorm()); }

void PyTask::read_rows(nb::handle obj, bool first) {
  const bool blocks = first || !constant;  // a constant task's blocks are read once, at bind
  const char* bad = nullptr;
  if (blocks && has_A_) {
    nb::object a = attr_or_none(obj, QPOSC_NAME("A_qdd"));
    if (a.is_none() || !read_matrix(a, dim, sizes_.nv, A)) shape_error("A_qdd", a, dim, sizes_.nv);
    if (!all_finite(A)) bad = "A_qdd";
  }
  if (blocks && has_A_tau_) {
    nb::object a = attr_or_none(obj, QPOSC_NAME("A_tau"));
    if (a.is_none() || !read_matrix(a, dim, sizes_.na, A_tau)) shape_error("A_tau", a, dim, sizes_.na);
    if (!all_finite(A_tau)) bad = "A_tau";
  }
  if (blocks && has_A_lam_) {
    nb::object a = attr_or_none(obj, QPOSC_NAME("A_lam"));
    if (a.is_none() || !read_matrix(a, dim, sizes_.nlam, A_lam)) shape_error("A_lam", a, dim, sizes_.nlam);
    if (!all_finite(A_lam)) bad = "A_lam";
  }
  if (blocks && has_lam_blocks_) {
    nb::object list = attr_or_none(obj, QPOSC_NAME("lam_blocks"));
    if (list.is_none() || nb::len(list) != lam.size())
      throw std::invalid_argument(label_ + ": lam_blocks must keep the contacts it had at bind");
    size_t k = 0;
    for (nb::handle item : list) {
      LambdaBlock& L = lam[k++];
      nb::object B = item[1];
      if (!read_matrix(B, dim, L.contact->dim, L.B)) shape_error("a lam_blocks block", B, dim, L.contact->dim);
      if (!all_finite(L.B)) bad = "lam_blocks";
    }
  }
  if (!constraint_) {
    nb::object v = attr_or_none(obj, QPOSC_NAME("b"));
    if (v.is_none() || !read_converted(v, dim, b).is_valid()) shape_error("b", v, dim, -1);
    if (!std::isfinite(b.squaredNorm())) bad = "b";
  } else {
    for (const char* which : {"lower", "upper"}) {
      nb::object v = attr_or_none(obj, which[0] == 'l' ? QPOSC_NAME("lower") : QPOSC_NAME("upper"));
      VectorXd& out = which[0] == 'l' ? lower : upper;
      if (v.is_none() || !read_converted(v, dim, out).is_valid()) shape_error(which, v, dim, -1);
      if (out.hasNaN()) bad = which;
    }
  }
  nb::object e = attr_or_none(obj, QPOSC_NAME("error"));
  if (e.is_none()) {
    error.resize(0);
  } else if (!read_vector(e.ptr(), error.size(), error)) {
    VectorXd x;
    if (!read_any_vector(e, x)) shape_error("error", e, dim, -1);
    error = x;
  }
  if (bad != nullptr) throw NonFiniteRows(label_ + " wrote non-finite rows (" + bad + ")");
}

}  // namespace qposc::py
