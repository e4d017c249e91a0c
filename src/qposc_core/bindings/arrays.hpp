// Reading Python arrays without copying the Python object, and making numpy arrays from C++ memory.
//
// The per-tick entry points read float64 arrays through the buffer protocol (any strides); anything
// else (lists, other dtypes) is converted once with numpy.asarray(x, dtype=float), so that the caller's
// checked path or the error message sees the same values numpy would.
#pragma once

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <Eigen/Dense>

#include <string>
#include <vector>

namespace qposc::py {

namespace nb = nanobind;

// the shape of a float64 buffer, or false (not a buffer of doubles)
struct Buffer {
  Py_buffer view{};
  bool ok = false;
  explicit Buffer(PyObject* o);
  ~Buffer();
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  int ndim() const { return view.ndim; }
  Py_ssize_t shape(int i) const { return view.shape[i]; }
  double at(Py_ssize_t i) const;                // 1-D
  double at(Py_ssize_t i, Py_ssize_t j) const;  // 2-D
};

// numpy.asarray(o, dtype=float)
nb::object as_float_array(nb::handle o);
// "(3,)", "(2, 7)" — the shape of a numpy array as numpy prints it
std::string shape_text(nb::handle array);

// the entries of o if it is a float64 buffer of shape (n,) (any strides): the fast path of the setters
bool read_vector(PyObject* o, Eigen::Index n, Eigen::Ref<Eigen::VectorXd> out);
// the last out.size() entries of a float64 buffer of shape (n,) or (n2,) (a joint vector from a whole q)
bool read_tail(PyObject* o, Eigen::Index n, Eigen::Index n2, Eigen::Ref<Eigen::VectorXd> out);
// o read into out if it is a vector of shape (n,), converted with numpy.asarray(o, dtype=float) when it is not
// a float64 buffer: the array read (o itself or its conversion), or an invalid object for another shape
nb::object read_converted(nb::handle o, Eigen::Index n, Eigen::Ref<Eigen::VectorXd> out);
// o as a float64 vector of any length (converted if needed); false if it is not one-dimensional
bool read_any_vector(nb::handle o, Eigen::VectorXd& out);
// o as a float64 (rows × cols) matrix; a (cols,) vector is accepted for rows == 1. false: wrong shape
bool read_matrix(nb::handle o, Eigen::Index rows, Eigen::Index cols, Eigen::MatrixXd& out);

// a read-only numpy view of C++ memory kept alive by owner
nb::object view(const double* data, std::initializer_list<size_t> shape, nb::handle owner, bool col_major = true);
// a numpy array owning a copy of x
nb::object copy_vec(const Eigen::Ref<const Eigen::VectorXd>& x);
nb::object copy_mat(const Eigen::Ref<const Eigen::MatrixXd>& x);

// an interned attribute name, made once per call site
#define QPOSC_NAME(s) ([]() -> PyObject* { static PyObject* const n_ = PyUnicode_InternFromString(s); return n_; }())

}  // namespace qposc::py
