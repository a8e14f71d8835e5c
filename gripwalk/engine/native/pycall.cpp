// Python parts of one's own in the kernel's loop (issue 32; gripwalk/engine/native/parts.py).
//
// A part's method written in Python (a gripper law's grip_force, forces or breaks, a
// controller's torques) becomes a C function of the signature step.cpp calls a
// compiled part with (GripFn, BreaksFn, TorquesFn): its context holds the method, the
// arrays it is called with (the engine's, the same for the whole run), and where its
// result goes. A call takes the GIL (at no cost where the run holds it: a run on the
// main thread, NativeModel.hold_gil, which this file lets other threads have every
// 5 ms), sets the argument tuple (kept from call to call, with the step's time put in
// place, unless the Python stepper passes a fresh object), calls the method through
// the C API, and copies a float64 (or, for breaks, bool) array of the expected shape
// straight into the output. Anything else the method returns goes to the part's
// `convert` (Python: the Python stepper's casting and its shape check). A body law's
// call has as many rows as spheres touch: its arrays go as their first rows, and it
// returns two arrays (the forces and the anchors). An exception is kept in the part's
// `errors` list and the call returns 1, which stops the run (step.cpp's stop 4). No
// Python frame of gripwalk's own runs between the kernel and the method. Each context
// counts its calls and the time on the clock spent inside the method
// (gw_py_part_time): the part's own share of the run, told apart from the engine's.
//
// Only the stable ABI of CPython 3.11 (Py_LIMITED_API), so that a kernel in a shared
// cache serves any Python from 3.11 on. Built without Python's headers (Python.h not
// found), gw_py_available() is 0 and Python parts run on the Python stepper.
#if defined(__has_include)
#if __has_include(<Python.h>)
#define Py_LIMITED_API 0x030B0000
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define GW_HAVE_PYTHON 1
#endif
#endif

#include <chrono>
#include <cstring>

#define GW_API extern "C" __attribute__((visibility("default")))

#ifdef GW_HAVE_PYTHON
namespace {

// What a Python part's call needs (gw_py_part): the method; its arguments, each a
// fixed object, a maker called anew for each call (a zero-argument callable), or the
// step's time; the output (or two) and its expected shape; convert and after
// (callables or NULL); errors (a list); for a controller, where the step's targets
// are copied; for a body law (rows 1), that the call's count is the number of rows
// of its arguments and outputs.
struct PyPart {
  PyObject* method = nullptr;
  PyObject* fixed = nullptr;   // tuple: the arguments (None where made or the time)
  PyObject* makers = nullptr;  // tuple: None, or the callable making that argument
  int time_slot = -1;
  void* out = nullptr;
  void* second = nullptr;  // a body law's anchors, or NULL: one output
  Py_ssize_t shape[2] = {0, 0};
  int ndim = 0;
  int rows = 0;  // 1: the count of the call is the rows' (a body law)
  int boolean = 0;  // the output: 1 bytes (0 or 1) of a bool array, 0 doubles
  PyObject* convert = nullptr;  // convert(result) -> 0, or 1 (it said why in errors)
  PyObject* after = nullptr;    // after() once the output is written
  PyObject* errors = nullptr;
  double* targets[2] = {nullptr, nullptr};  // the step's angles and rates wanted
  double seconds = 0.0;  // on the clock inside the method, over the calls so far
  long long calls = 0;
  PyObject* args = nullptr;  // the argument tuple, kept across calls where it may be
};

// A run called with the GIL held (NativeModel.hold_gil: a run with Python parts) lets
// other threads have it once every this many seconds, as CPython's own switch
// interval does, so that a thread of the same process is not kept waiting for a run.
constexpr double YIELD_SECONDS = 0.005;
thread_local std::chrono::steady_clock::time_point last_yield = std::chrono::steady_clock::now();

// Keep the exception raised (normalised, with its traceback) in the part's errors.
int keep_exception(const PyPart& p) {
  PyObject *type = nullptr, *value = nullptr, *trace = nullptr;
  PyErr_Fetch(&type, &value, &trace);
  PyErr_NormalizeException(&type, &value, &trace);
  if (value != nullptr) {
    if (trace != nullptr) PyException_SetTraceback(value, trace);
    if (PyList_Append(p.errors, value) != 0) PyErr_Clear();
  }
  Py_XDECREF(type);
  Py_XDECREF(value);
  Py_XDECREF(trace);
  return 1;
}

// Copy `result` into `out` if it is a C-contiguous array of the output's type and
// shape, with `rows` rows (true), else leave it to convert (false).
bool copy_fast(const PyPart& p, PyObject* result, void* out, Py_ssize_t rows) {
  Py_buffer view;
  if (PyObject_GetBuffer(result, &view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) {
    PyErr_Clear();
    return false;
  }
  const char* f = view.format != nullptr ? view.format : "B";
  if (*f == '<' || *f == '=' || *f == '@') ++f;
  bool ok = view.ndim == p.ndim && std::strlen(f) == 1 &&
            (p.boolean ? (*f == '?' && view.itemsize == 1) : (*f == 'd' && view.itemsize == 8));
  for (int d = 0; ok && d < p.ndim; ++d) ok = view.shape[d] == (d == 0 ? rows : p.shape[d]);
  if (ok) std::memcpy(out, view.buf, static_cast<size_t>(view.len));
  PyBuffer_Release(&view);
  return ok;
}

// Both outputs of a body law: a tuple of two arrays, each copied (true).
bool copy_pair(const PyPart& p, PyObject* result, Py_ssize_t rows) {
  if (!PyTuple_Check(result) || PyTuple_Size(result) != 2) return false;
  return copy_fast(p, PyTuple_GetItem(result, 0), p.out, rows) &&
         copy_fast(p, PyTuple_GetItem(result, 1), p.second, rows);
}

// Whether the part's argument tuple may be kept from one call to the next: every
// argument fixed but the time (which goes in place while only the part holds it).
bool reusable(const PyPart& p) {
  if (p.rows) return false;
  const Py_ssize_t n = PyTuple_Size(p.makers);
  for (Py_ssize_t i = 0; i < n; ++i)
    if (i != p.time_slot && PyTuple_GetItem(p.makers, i) != Py_None) return false;
  return true;
}

// The call's argument tuple: the kept one (its time set) where it may be, else new.
PyObject* arguments(PyPart& p, double t, Py_ssize_t rows, int& code) {
  if (p.args != nullptr && Py_REFCNT(p.args) == 1) {
    if (p.time_slot >= 0) {
      PyObject* now = PyFloat_FromDouble(t);
      if (now == nullptr) {
        code = keep_exception(p);
        return nullptr;
      }
      PyTuple_SetItem(p.args, p.time_slot, now);  // steals now, drops the last time
    }
    Py_INCREF(p.args);
    return p.args;
  }
  const Py_ssize_t n = PyTuple_Size(p.fixed);
  PyObject* args = PyTuple_New(n);
  code = args == nullptr ? keep_exception(p) : 0;
  for (Py_ssize_t i = 0; code == 0 && i < n; ++i) {
    PyObject* item;
    PyObject* maker = PyTuple_GetItem(p.makers, i);
    if (i == p.time_slot) {
      item = PyFloat_FromDouble(t);
    } else if (maker != Py_None) {
      item = PyObject_CallNoArgs(maker);
    } else if (p.rows) {  // the first rows of the argument
      item = PySequence_GetSlice(PyTuple_GetItem(p.fixed, i), 0, rows);
    } else {
      item = PyTuple_GetItem(p.fixed, i);
      Py_INCREF(item);
    }
    if (item == nullptr)
      code = keep_exception(p);
    else
      PyTuple_SetItem(args, i, item);  // steals item
  }
  if (code != 0) {
    Py_XDECREF(args);
    return nullptr;
  }
  if (p.args == nullptr && reusable(p)) {
    p.args = args;  // kept for the next calls
    Py_INCREF(args);
  }
  return args;
}

// Let other threads have the GIL if this run holds it (`gil`: it was held on entry)
// and has not let it go for YIELD_SECONDS.
void yield_gil(PyGILState_STATE gil, std::chrono::steady_clock::time_point now) {
  if (gil != PyGILState_LOCKED ||
      std::chrono::duration<double>(now - last_yield).count() < YIELD_SECONDS)
    return;
  PyThreadState* state = PyEval_SaveThread();
  PyEval_RestoreThread(state);
  last_yield = std::chrono::steady_clock::now();
}

int call(PyPart& p, double t, int count) {
  PyGILState_STATE gil = PyGILState_Ensure();
  const Py_ssize_t rows = p.rows ? count : p.shape[0];
  int code = 0;
  PyObject* args = arguments(p, t, rows, code);
  PyObject* result = nullptr;
  auto end = last_yield;
  if (code == 0) {
    const auto start = std::chrono::steady_clock::now();
    result = PyObject_Call(p.method, args, nullptr);
    end = std::chrono::steady_clock::now();
    p.seconds += std::chrono::duration<double>(end - start).count();
    ++p.calls;
  }
  Py_XDECREF(args);
  if (code == 0 && result == nullptr) code = keep_exception(p);
  const bool copied = result != nullptr && (p.second != nullptr ? copy_pair(p, result, rows)
                                                                 : copy_fast(p, result, p.out, rows));
  if (result != nullptr && !copied) {
    PyObject* n = PyLong_FromSsize_t(rows);
    PyObject* said = n == nullptr ? nullptr
                                  : PyObject_CallFunctionObjArgs(p.convert, result, n, nullptr);
    Py_XDECREF(n);
    if (said == nullptr) {
      code = keep_exception(p);
    } else {
      code = PyLong_AsLong(said) != 0 ? 1 : 0;
      Py_DECREF(said);
    }
  }
  Py_XDECREF(result);
  if (code == 0 && p.after != nullptr) {
    PyObject* done = PyObject_CallNoArgs(p.after);
    if (done == nullptr)
      code = keep_exception(p);
    else
      Py_DECREF(done);
  }
  yield_gil(gil, end);
  PyGILState_Release(gil);
  return code;
}

}  // namespace

GW_API int gw_py_available() { return 1; }

// A Python part's context for gw_py_grip, gw_py_breaks, gw_py_torques or
// gw_py_bodies: `method` called with the tuple `fixed`, where `makers` (a tuple as
// long, None or a zero-argument callable) makes an argument anew and `time_slot` (or
// -1) takes the step's time; its result copied to `out` (ndim 1 or 2 of `shape`;
// `boolean`: bytes of a bool array, else doubles) or given to `convert(result,
// rows)`; `after` (or None) called once it is; exceptions appended to the list
// `errors`; `angles_desired` and `rates_desired` (or NULL: not a controller) take the
// step's targets. A body law (`second` not NULL): its arguments' first rows (as many
// as the call's count), and a pair of results, to `out` and `second`. Returns NULL
// on bad arguments. Free it with gw_py_part_free.
GW_API void* gw_py_part(PyObject* method, PyObject* fixed, PyObject* makers, int time_slot,
                        void* out, int ndim, long long rows, long long columns, int boolean,
                        PyObject* convert, PyObject* after, PyObject* errors,
                        double* angles_desired, double* rates_desired, void* second) {
  PyGILState_STATE gil = PyGILState_Ensure();
  PyPart* p = nullptr;
  if (PyTuple_Check(fixed) && PyTuple_Check(makers) && PyList_Check(errors) &&
      PyTuple_Size(fixed) == PyTuple_Size(makers) && out != nullptr && (ndim == 1 || ndim == 2) &&
      PyCallable_Check(method) && PyCallable_Check(convert) &&
      (after == Py_None || PyCallable_Check(after))) {
    p = new PyPart;
    PyObject* held[] = {method, fixed, makers, convert, errors};
    for (PyObject* o : held) Py_INCREF(o);
    p->method = method;
    p->fixed = fixed;
    p->makers = makers;
    p->convert = convert;
    p->errors = errors;
    if (after != Py_None) {
      Py_INCREF(after);
      p->after = after;
    }
    p->time_slot = time_slot;
    p->out = out;
    p->ndim = ndim;
    p->shape[0] = static_cast<Py_ssize_t>(rows);
    p->shape[1] = static_cast<Py_ssize_t>(columns);
    p->boolean = boolean;
    p->targets[0] = angles_desired;
    p->targets[1] = rates_desired;
    p->second = second;
    p->rows = second != nullptr;
  }
  PyGILState_Release(gil);
  return p;
}

// The calls of a Python part's method so far and the seconds on the clock spent in them
// (out[0] calls, out[1] seconds).
GW_API void gw_py_part_time(void* context, double* out) {
  const PyPart* p = static_cast<const PyPart*>(context);
  out[0] = static_cast<double>(p->calls);
  out[1] = p->seconds;
}

GW_API void gw_py_part_free(void* context) {
  if (context == nullptr) return;
  PyGILState_STATE gil = PyGILState_Ensure();
  PyPart* p = static_cast<PyPart*>(context);
  Py_XDECREF(p->method);
  Py_XDECREF(p->fixed);
  Py_XDECREF(p->makers);
  Py_XDECREF(p->convert);
  Py_XDECREF(p->after);
  Py_XDECREF(p->errors);
  Py_XDECREF(p->args);
  delete p;
  PyGILState_Release(gil);
}

// The three signatures of step.cpp's parts; their arrays are the context's already
// (the kernel writes a part's inputs into them), but for a controller's targets.
GW_API int gw_py_grip(void* context, long long, double t, int n, const double*, const double*,
                      const double*, const double*, double*) {
  return call(*static_cast<PyPart*>(context), t, n);
}

GW_API int gw_py_breaks(void* context, long long, double t, int n, const double*, const double*,
                        const double*, unsigned char*) {
  return call(*static_cast<PyPart*>(context), t, n);
}

GW_API int gw_py_bodies(void* context, long long, double t, int m, const double*, const double*,
                        const double*, const double*, const double*, const unsigned char*,
                        double*, double*) {
  return call(*static_cast<PyPart*>(context), t, m);
}

GW_API int gw_py_torques(void* context, long long, double t, int n_act, const double*,
                         const double*, const double* angles_desired, const double* rates_desired,
                         const signed char*, double*) {
  PyPart& p = *static_cast<PyPart*>(context);
  if (p.targets[0] != nullptr) std::memcpy(p.targets[0], angles_desired, sizeof(double) * n_act);
  if (p.targets[1] != nullptr) std::memcpy(p.targets[1], rates_desired, sizeof(double) * n_act);
  return call(p, t, n_act);
}

#else  // no Python headers: no Python parts in the loop

GW_API int gw_py_available() { return 0; }

#endif
