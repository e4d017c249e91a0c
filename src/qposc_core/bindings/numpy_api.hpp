// The few NumPy C-API calls the per-tick entry points need, taken from NumPy's API capsule at import
// (no NumPy headers at build time; the table's layout is NumPy's stable ABI, as pybind11 uses it):
// making a float64 array costs ≈ 50 ns this way, ten times less than through a generic array protocol.
#pragma once

#include <Python.h>

#include <cstddef>

namespace qposc::py::numpy {

// load the API (once, at module import); false with a Python error set if NumPy is missing
bool load();
// a new C-contiguous float64 array of shape (n,) or (rows, cols), its data in *data (new reference)
PyObject* new_array(Py_ssize_t n, double** data);
PyObject* new_array(Py_ssize_t rows, Py_ssize_t cols, double** data);
// whether o is a float64 numpy array of one dimension of length n (any strides; native byte order), and
// its data and stride [bytes]
bool vector_view(PyObject* o, Py_ssize_t n, const char** data, Py_ssize_t* stride);
// whether o is a float64 numpy array of shape (rows, cols), and its data and strides [bytes]
bool matrix_view(PyObject* o, Py_ssize_t rows, Py_ssize_t cols, const char** data, Py_ssize_t* s0, Py_ssize_t* s1);

}  // namespace qposc::py::numpy
