#include "numpy_api.hpp"

namespace qposc::py::numpy {

namespace {

// indices into NumPy's C-API table (numpy/__multiarray_api.h; unchanged from NumPy 1.7 to 2.x)
constexpr int kArrayType = 2, kDescrFromType = 45, kNewFromDescr = 94;
constexpr int kDouble = 12;            // NPY_DOUBLE

// the leading fields of a PyArrayObject (numpy/ndarraytypes.h, stable ABI)
struct ArrayFields {
  PyObject_HEAD
  char* data;
  int nd;
  Py_intptr_t* dimensions;
  Py_intptr_t* strides;
  PyObject* base;
  PyObject* descr;
  int flags;
};
// the leading fields of a PyArray_Descr
struct DescrFields {
  PyObject_HEAD
  PyTypeObject* typeobj;
  char kind, type, byteorder, flags_or_unused;
  int type_num;
};

PyTypeObject* array_type = nullptr;
PyObject* (*descr_from_type)(int) = nullptr;
PyObject* (*new_from_descr)(PyTypeObject*, PyObject*, int, const Py_intptr_t*, const Py_intptr_t*, void*, int,
                            PyObject*) = nullptr;

}  // namespace

bool load() {
  if (array_type != nullptr) return true;
  PyObject* mod = PyImport_ImportModule("numpy._core._multiarray_umath");  // NumPy 2
  if (mod == nullptr) {
    PyErr_Clear();
    mod = PyImport_ImportModule("numpy.core._multiarray_umath");  // NumPy 1
    if (mod == nullptr) return false;
  }
  PyObject* capsule = PyObject_GetAttrString(mod, "_ARRAY_API");
  Py_DECREF(mod);
  if (capsule == nullptr) return false;
  void** api = static_cast<void**>(PyCapsule_GetPointer(capsule, nullptr));
  Py_DECREF(capsule);
  if (api == nullptr) return false;
  array_type = static_cast<PyTypeObject*>(api[kArrayType]);
  descr_from_type = reinterpret_cast<PyObject* (*)(int)>(api[kDescrFromType]);
  new_from_descr = reinterpret_cast<PyObject* (*)(PyTypeObject*, PyObject*, int, const Py_intptr_t*,
                                                  const Py_intptr_t*, void*, int, PyObject*)>(api[kNewFromDescr]);
  return true;
}

static PyObject* make(int nd, const Py_intptr_t* dims, double** data) {
  PyObject* descr = descr_from_type(kDouble);  // a new reference, stolen by new_from_descr
  if (descr == nullptr) return nullptr;
  PyObject* a = new_from_descr(array_type, descr, nd, dims, nullptr, nullptr, 0, nullptr);
  if (a != nullptr) *data = reinterpret_cast<double*>(reinterpret_cast<ArrayFields*>(a)->data);
  return a;
}

PyObject* new_array(Py_ssize_t n, double** data) {
  const Py_intptr_t dims[1] = {n};
  return make(1, dims, data);
}

PyObject* new_array(Py_ssize_t rows, Py_ssize_t cols, double** data) {
  const Py_intptr_t dims[2] = {rows, cols};
  return make(2, dims, data);
}

bool vector_view(PyObject* o, Py_ssize_t n, const char** data, Py_ssize_t* stride) {
  if (array_type == nullptr || !PyObject_TypeCheck(o, array_type)) return false;
  const ArrayFields* a = reinterpret_cast<const ArrayFields*>(o);
  if (a->nd != 1 || a->dimensions[0] != n) return false;
  const DescrFields* d = reinterpret_cast<const DescrFields*>(a->descr);
  if (d->type_num != kDouble || d->byteorder == '>') return false;
  *data = a->data;
  *stride = a->strides[0];
  return true;
}

bool matrix_view(PyObject* o, Py_ssize_t rows, Py_ssize_t cols, const char** data, Py_ssize_t* s0, Py_ssize_t* s1) {
  if (array_type == nullptr || !PyObject_TypeCheck(o, array_type)) return false;
  const ArrayFields* a = reinterpret_cast<const ArrayFields*>(o);
  if (a->nd != 2 || a->dimensions[0] != rows || a->dimensions[1] != cols) return false;
  const DescrFields* d = reinterpret_cast<const DescrFields*>(a->descr);
  if (d->type_num != kDouble || d->byteorder == '>') return false;
  *data = a->data;
  *s0 = a->strides[0];
  *s1 = a->strides[1];
  return true;
}

}  // namespace qposc::py::numpy
