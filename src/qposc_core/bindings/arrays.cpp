#include "arrays.hpp"

#include "numpy_api.hpp"

#include <cstring>

namespace qposc::py {

static bool is_double_format(const char* f) {
  if (f == nullptr) return false;
  if (*f == '<' || *f == '=' || *f == '@') ++f;  // little-endian / native (x86, ARM)
  return f[0] == 'd' && f[1] == '\0';
}

Buffer::Buffer(PyObject* o) {
  if (!PyObject_CheckBuffer(o)) return;
  if (PyObject_GetBuffer(o, &view, PyBUF_RECORDS_RO) != 0) {
    PyErr_Clear();
    return;
  }
  if (!is_double_format(view.format)) {
    PyBuffer_Release(&view);
    return;
  }
  ok = true;
}

Buffer::~Buffer() {
  if (ok) PyBuffer_Release(&view);
}

double Buffer::at(Py_ssize_t i) const {
  return *reinterpret_cast<const double*>(static_cast<const char*>(view.buf) + i * view.strides[0]);
}

double Buffer::at(Py_ssize_t i, Py_ssize_t j) const {
  return *reinterpret_cast<const double*>(static_cast<const char*>(view.buf) + i * view.strides[0] +
                                          j * view.strides[1]);
}

nb::object as_float_array(nb::handle o) {
  static nb::object asarray = nb::module_::import_("numpy").attr("asarray");
  static nb::object float64 = nb::module_::import_("numpy").attr("float64");
  return asarray(o, nb::arg("dtype") = float64);
}

std::string shape_text(nb::handle array) {
  return std::string(nb::repr(array.attr("shape")).c_str());
}

bool read_vector(PyObject* o, Eigen::Index n, Eigen::Ref<Eigen::VectorXd> out) {
  const char* data;
  Py_ssize_t stride;
  if (numpy::vector_view(o, n, &data, &stride)) {  // the common case: a float64 numpy array
    if (stride == sizeof(double))
      std::memcpy(out.data(), data, n * sizeof(double));
    else
      for (Eigen::Index k = 0; k < n; ++k) out[k] = *reinterpret_cast<const double*>(data + k * stride);
    return true;
  }
  Buffer b(o);
  if (!b.ok || b.ndim() != 1 || b.shape(0) != n) return false;
  for (Eigen::Index k = 0; k < n; ++k) out[k] = b.at(k);
  return true;
}

bool read_tail(PyObject* o, Eigen::Index n, Eigen::Index n2, Eigen::Ref<Eigen::VectorXd> out) {
  const Eigen::Index m = out.size();
  const char* data;
  Py_ssize_t stride;
  Eigen::Index len = n;
  bool ok = numpy::vector_view(o, n, &data, &stride);
  if (!ok && n2 >= 0 && (ok = numpy::vector_view(o, n2, &data, &stride))) len = n2;
  if (ok) {  // the common case: a float64 numpy array
    const char* p = data + (len - m) * stride;
    for (Eigen::Index k = 0; k < m; ++k) out[k] = *reinterpret_cast<const double*>(p + k * stride);
    return true;
  }
  Buffer b(o);
  if (!b.ok || b.ndim() != 1 || (b.shape(0) != n && b.shape(0) != n2)) return false;
  const Eigen::Index off = b.shape(0) - m;
  for (Eigen::Index k = 0; k < m; ++k) out[k] = b.at(off + k);
  return true;
}

nb::object read_converted(nb::handle o, Eigen::Index n, Eigen::Ref<Eigen::VectorXd> out) {
  if (read_vector(o.ptr(), n, out)) return nb::borrow(o);
  nb::object arr = as_float_array(o);
  return read_vector(arr.ptr(), n, out) ? arr : nb::object();
}

bool read_any_vector(nb::handle o, Eigen::VectorXd& out) {
  {
    Buffer b(o.ptr());
    if (b.ok) {
      if (b.ndim() != 1) return false;
      out.resize(b.shape(0));
      for (Eigen::Index k = 0; k < out.size(); ++k) out[k] = b.at(k);
      return true;
    }
  }
  nb::object arr = as_float_array(o);
  Buffer b(arr.ptr());
  if (!b.ok || b.ndim() != 1) return false;
  out.resize(b.shape(0));
  for (Eigen::Index k = 0; k < out.size(); ++k) out[k] = b.at(k);
  return true;
}

static bool read_matrix_buffer(const Buffer& b, Eigen::Index rows, Eigen::Index cols, Eigen::MatrixXd& out) {
  if (b.ndim() == 2 && b.shape(0) == rows && b.shape(1) == cols) {
    out.resize(rows, cols);
    for (Eigen::Index i = 0; i < rows; ++i)
      for (Eigen::Index j = 0; j < cols; ++j) out(i, j) = b.at(i, j);
    return true;
  }
  if (b.ndim() == 1 && rows == 1 && b.shape(0) == cols) {
    out.resize(1, cols);
    for (Eigen::Index j = 0; j < cols; ++j) out(0, j) = b.at(j);
    return true;
  }
  return false;
}

bool read_matrix(nb::handle o, Eigen::Index rows, Eigen::Index cols, Eigen::MatrixXd& out) {
  const char* data;
  Py_ssize_t s0, s1;
  if (numpy::matrix_view(o.ptr(), rows, cols, &data, &s0, &s1)) {  // the common case: a float64 numpy array
    out.resize(rows, cols);
    for (Eigen::Index i = 0; i < rows; ++i)
      for (Eigen::Index j = 0; j < cols; ++j) out(i, j) = *reinterpret_cast<const double*>(data + i * s0 + j * s1);
    return true;
  }
  {
    Buffer b(o.ptr());
    if (b.ok) return read_matrix_buffer(b, rows, cols, out);
  }
  nb::object arr = as_float_array(o);
  Buffer b(arr.ptr());
  return b.ok && read_matrix_buffer(b, rows, cols, out);
}

nb::object view(const double* data, std::initializer_list<size_t> shape, nb::handle owner, bool col_major) {
  std::vector<size_t> sh(shape);
  std::vector<int64_t> strides(sh.size());
  if (sh.size() == 2 && col_major) {
    strides[0] = 1;
    strides[1] = static_cast<int64_t>(sh[0]);
  } else if (sh.size() == 2) {
    strides[0] = static_cast<int64_t>(sh[1]);
    strides[1] = 1;
  } else {
    strides[0] = 1;
  }
  return nb::ndarray<nb::numpy, const double>(data, sh.size(), sh.data(), owner, strides.data()).cast();
}

nb::object copy_vec(const Eigen::Ref<const Eigen::VectorXd>& x) {
  double* p = nullptr;
  PyObject* a = numpy::new_array(x.size(), &p);
  if (a == nullptr) throw nb::python_error();
  if (x.size()) std::memcpy(p, x.data(), x.size() * sizeof(double));
  return nb::steal(a);
}

nb::object copy_mat(const Eigen::Ref<const Eigen::MatrixXd>& x) {
  double* p = nullptr;
  PyObject* a = numpy::new_array(x.rows(), x.cols(), &p);
  if (a == nullptr) throw nb::python_error();
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(p, x.rows(), x.cols()) = x;
  return nb::steal(a);
}

}  // namespace qposc::py
