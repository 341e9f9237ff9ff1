/* The CPython extension of one generated controller (mac.build.build_shared).
 *
 * Compiled with the drivers' names (mac.build.driver_defines: -DMAC_BENCH_NAME=<name> ...),
 * -DMAC_PY_MODULE=<module name> (unique per build: _macx_<name>_<hash>),
 * -DMAC_PY_FLOAT=0|1 (the controller's real type) and linked with the objects of OUTDIR/c/.
 * Hand-written against the C API with METH_FASTCALL (vectorcall): a call checks its arrays
 * (dtype, shape, contiguity: tens of ns) and calls <name>_step in place; see mac/build.py
 * for why not Cython or cffi.
 *
 * One type, Work: a <name>_work struct inside the Python object (one per Controller),
 * initialized by <name>_init on creation and by reset().  Inputs: numpy arrays of the
 * controller's real type, C-contiguous, of the exact shape, are read in place; anything else
 * real (other float widths, ints, lists of numbers) is converted; bool, complex, object and
 * strings are refused, as is any other shape (a (6, 1) array is not a (6,) vector).  Outputs
 * are float64 arrays: a new one, or out= (float64, C-contiguous, writeable, exact shape),
 * written in place and returned.  Errors: ValueError naming the argument and the shape. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <structmember.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>
#include <string.h>

#include "mac_driver.h"

#define NZ_ K(NZ)

#define NCOL_ (RMAX_ + 1)
#define PYINIT2(m) PyInit_##m
#define PYINIT(m) PYINIT2(m)
#define STR2(x) #x
#define STR(x) STR2(x)

#if MAC_PY_FLOAT
#define NPY_REAL NPY_FLOAT
#define REAL_NAME "float32"
#else
#define NPY_REAL NPY_DOUBLE
#define REAL_NAME "float64"
#endif

typedef struct {
    PyObject_HEAD
    WORK w;
    int last_status;
} Work;

/* ------------------------------------------------------------------ argument parsing */

/* Fill vals[0..nmax) from positional args and keywords (NULL where absent); raise TypeError
 * like Python does for a missing, repeated or unknown argument. */
static int parse(const char *fname, PyObject *const *args, Py_ssize_t nargs, PyObject *kwnames,
                 const char *const *names, int nreq, int nmax, PyObject **vals)
{
    int i;
    Py_ssize_t k, nkw = kwnames ? PyTuple_GET_SIZE(kwnames) : 0;
    if (nargs > nmax) {
        PyErr_Format(PyExc_TypeError, "%s() takes at most %d arguments (%zd given)", fname, nmax, nargs);
        return -1;
    }
    for (i = 0; i < nmax; i++)
        vals[i] = i < nargs ? args[i] : NULL;
    for (k = 0; k < nkw; k++) {
        PyObject *key = PyTuple_GET_ITEM(kwnames, k);
        for (i = 0; i < nmax; i++)
            if (PyUnicode_CompareWithASCIIString(key, names[i]) == 0)
                break;
        if (i == nmax) {
            PyErr_Format(PyExc_TypeError, "%s() got an unexpected keyword argument '%U'", fname, key);
            return -1;
        }
        if (vals[i]) {
            PyErr_Format(PyExc_TypeError, "%s() got multiple values for argument '%s'", fname, names[i]);
            return -1;
        }
        vals[i] = args[nargs + k];
    }
    for (i = 0; i < nreq; i++)
        if (!vals[i]) {
            PyErr_Format(PyExc_TypeError, "%s() missing required argument '%s'", fname, names[i]);
            return -1;
        }
    return 0;
}

static PyObject *shape_text(int nd, const npy_intp *dims, int free_first)
{
    PyObject *s = PyUnicode_FromString("("), *t;
    int i;
    for (i = 0; s && i < nd; i++) {
        if (i == 0 && free_first)
            t = PyUnicode_FromFormat("%UN", s);
        else
            t = PyUnicode_FromFormat("%U%s%zd", s, i ? ", " : "", (Py_ssize_t)dims[i]);
        Py_DECREF(s);
        s = t;
    }
    if (!s)
        return NULL;
    t = PyUnicode_FromFormat("%U%s)", s, nd == 1 ? "," : "");
    Py_DECREF(s);
    return t;
}

static int shape_error(const char *name, int nd, const npy_intp *dims, int batch, PyArrayObject *got,
                       const char *what)
{
    PyObject *want = shape_text(nd, dims, batch), *have = shape_text(PyArray_NDIM(got), PyArray_DIMS(got), 0);
    if (want && have)
        PyErr_Format(PyExc_ValueError, "%s: expected shape %U%s, got shape %U", name, want, what, have);
    Py_XDECREF(want);
    Py_XDECREF(have);
    return -1;
}

/* dims[0] < 0 with batch: any N (written back into dims[0]) */
static int shape_ok(PyArrayObject *a, int nd, npy_intp *dims, int batch)
{
    int i;
    if (PyArray_NDIM(a) != nd)
        return 0;
    for (i = 0; i < nd; i++) {
        if (i == 0 && batch && dims[0] < 0)
            continue;
        if (PyArray_DIM(a, i) != dims[i])
            return 0;
    }
    if (batch && dims[0] < 0)
        dims[0] = PyArray_DIM(a, 0);
    return 1;
}

/* A new reference to `o` as an aligned, C-contiguous array of the controller's real type
 * with shape dims (o itself when it is one already: no copy), else NULL with ValueError. */
static PyArrayObject *in_array(PyObject *o, const char *name, int nd, npy_intp *dims, int batch, const char *what)
{
    PyArrayObject *a, *c;
    char kind;
    if (PyArray_Check(o)) {
        a = (PyArrayObject *)o;
        if (PyArray_TYPE(a) == NPY_REAL && PyArray_ISCARRAY_RO(a) && PyArray_ISNOTSWAPPED(a)
                && shape_ok(a, nd, dims, batch)) {
            Py_INCREF(o);
            return a;
        }
        Py_INCREF(o);
    } else {
        a = (PyArrayObject *)PyArray_FromAny(o, NULL, 0, 0, 0, NULL);
        if (!a) {
            PyErr_Clear();
            PyErr_Format(PyExc_ValueError, "%s: expected real numbers (an array or a list of floats), got %.80s",
                         name, Py_TYPE(o)->tp_name);
            return NULL;
        }
    }
    kind = PyArray_DESCR(a)->kind;
    if (kind != 'f' && kind != 'i' && kind != 'u') {
        PyObject *d = PyObject_Str((PyObject *)PyArray_DESCR(a));
        if (d)
            PyErr_Format(PyExc_ValueError, "%s: expected real numbers (" REAL_NAME "; ints and other float "
                         "widths are converted), got dtype %U%s", name, d,
                         kind == 'c' ? " (complex values are refused, not truncated)"
                         : kind == 'b' ? " (bool is refused)" : "");
        Py_XDECREF(d);
        Py_DECREF(a);
        return NULL;
    }
    if (!shape_ok(a, nd, dims, batch)) {
        shape_error(name, nd, dims, batch, a, what);
        Py_DECREF(a);
        return NULL;
    }
    c = (PyArrayObject *)PyArray_FromAny((PyObject *)a, PyArray_DescrFromType(NPY_REAL), 0, 0,
                                         NPY_ARRAY_CARRAY_RO | NPY_ARRAY_FORCECAST, NULL);
    Py_DECREF(a);
    return c;
}

/* A new reference to the output: out itself after checks, or a new float64 array. */
static PyArrayObject *out_array(PyObject *out, int nd, npy_intp *dims)
{
    PyArrayObject *a;
    if (!out || out == Py_None)
        return (PyArrayObject *)PyArray_SimpleNew(nd, dims, NPY_DOUBLE);
    if (!PyArray_Check(out)) {
        PyErr_Format(PyExc_ValueError, "out: expected a float64 numpy array, got %.80s", Py_TYPE(out)->tp_name);
        return NULL;
    }
    a = (PyArrayObject *)out;
    if (PyArray_TYPE(a) != NPY_DOUBLE || !PyArray_ISNOTSWAPPED(a)) {
        PyObject *d = PyObject_Str((PyObject *)PyArray_DESCR(a));
        if (d)
            PyErr_Format(PyExc_ValueError, "out: expected dtype float64, got %U", d);
        Py_XDECREF(d);
        return NULL;
    }
    if (!shape_ok(a, nd, dims, 0)) {
        shape_error("out", nd, dims, 0, a, "");
        return NULL;
    }
    if (!PyArray_ISCARRAY(a)) {
        PyErr_SetString(PyExc_ValueError, "out: expected a C-contiguous, aligned, writeable array");
        return NULL;
    }
    Py_INCREF(out);
    return a;
}

/* out must not share memory with an input (the C outputs must not overlap the inputs) */
static int overlaps(PyArrayObject *out, PyArrayObject *const *ins, int n)
{
    const char *o = PyArray_BYTES(out), *oe = o + PyArray_NBYTES(out);
    int i;
    for (i = 0; i < n; i++) {
        const char *b, *e;
        if (!ins[i])
            continue;
        b = PyArray_BYTES(ins[i]);
        e = b + PyArray_NBYTES(ins[i]);
        if (b < oe && o < e) {
            PyErr_SetString(PyExc_ValueError, "out: shares memory with an input (outputs must not overlap the inputs)");
            return 1;
        }
    }
    return 0;
}

static int get_time(PyObject *o, double *t)
{
    if (PyFloat_CheckExact(o)) {
        *t = PyFloat_AS_DOUBLE(o);
        return 0;
    }
    if (PyArray_Check(o) && PyArray_NDIM((PyArrayObject *)o) == 0) {
        char kind = PyArray_DESCR((PyArrayObject *)o)->kind;
        if (kind != 'f' && kind != 'i' && kind != 'u') {
            PyErr_SetString(PyExc_ValueError, "t: expected a real number (s), got a 0-d array that is not real");
            return -1;
        }
    } else if (PyBool_Check(o) || PyComplex_Check(o) || PyArray_IsScalar(o, ComplexFloating) || PyArray_IsScalar(o, Bool)
            || !(PyFloat_Check(o) || PyLong_Check(o) || PyArray_IsScalar(o, Number))) {
        PyErr_Format(PyExc_ValueError, "t: expected a real number (s), got %.80s", Py_TYPE(o)->tp_name);
        return -1;
    }
    *t = PyFloat_AsDouble(o);
    return (*t == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

#define RP(a) ((const mac_real *)PyArray_DATA(a))

/* ------------------------------------------------------------------ the methods */

static PyObject *finish(Work *self, int status, PyArrayObject *u, const mac_real *ur, npy_intp n)
{
#if MAC_PY_FLOAT
    npy_intp i;
    double *d = (double *)PyArray_DATA(u);
    for (i = 0; i < n; i++)
        d[i] = (double)ur[i];
#else
    (void)ur;
    (void)n;
#endif
    self->last_status = status;
    return (PyObject *)u;
}

#if MAC_DRIVER_HAS_STEP
static PyObject *Work_step(Work *self, PyObject *const *args, Py_ssize_t nargs, PyObject *kwnames)
{
    static const char *const names[] = {"t", "q", "qd", "yd", "yd_dot", "yd_ddot", "out"};
    static const char *const what[] = {"", " (nq joint coordinates)", " (nq joint rates)", " (ny outputs)",
                                       " (ny output rates)", " (ny output accelerations)"};
    PyObject *v[7];
    PyArrayObject *a[5] = {NULL, NULL, NULL, NULL, NULL}, *u = NULL;
    npy_intp dims[5][1] = {{NQ_}, {NQ_}, {NY_}, {NY_}, {NY_}}, du[1] = {NU_};
    double t;
    int i, status;
#if MAC_PY_FLOAT
    mac_real ub[NU_], *up = ub;
#else
    mac_real *up;
#endif
    if (parse("step", args, nargs, kwnames, names, 6, 7, v) || get_time(v[0], &t))
        return NULL;
    for (i = 0; i < 5; i++)
        if (!(a[i] = in_array(v[i + 1], names[i + 1], 1, dims[i], 0, what[i + 1])))
            goto fail;
    if (!(u = out_array(v[6], 1, du)) || overlaps(u, a, 5))
        goto fail;
#if !MAC_PY_FLOAT
    up = (mac_real *)PyArray_DATA(u);
#endif
    status = FN(step)(&self->w, (mac_real)t, RP(a[0]), RP(a[1]), RP(a[2]), RP(a[3]), RP(a[4]), up);
    for (i = 0; i < 5; i++)
        Py_DECREF(a[i]);
    return finish(self, status, u, up, NU_);
fail:
    for (i = 0; i < 5; i++)
        Py_XDECREF(a[i]);
    Py_XDECREF(u);
    return NULL;
}
#endif

static PyArrayObject *meas_array(PyObject *m, int nd, npy_intp *dims)
{
    if (!m || m == Py_None) {
        if (NMEAS_ > 0) {
            PyErr_Format(PyExc_ValueError, "meas: expected %d sensor values; got None", NMEAS_);
            return NULL;
        }
        Py_INCREF(Py_None);
        return (PyArrayObject *)Py_None;
    }
    return in_array(m, "meas", nd, dims, 0, " (the sensor values)");
}

static PyObject *Work_step_x(Work *self, PyObject *const *args, Py_ssize_t nargs, PyObject *kwnames)
{
    static const char *const names[] = {"t", "x", "ref", "meas", "out"};
    PyObject *v[5];
    PyArrayObject *a[3] = {NULL, NULL, NULL}, *u = NULL;
    npy_intp dx[1] = {NX_}, dr[2] = {NY_, NCOL_}, dm[1] = {NMEAS_}, du[1] = {NU_};
    double t;
    int status;
#if MAC_PY_FLOAT
    mac_real ub[NU_], *up = ub;
#else
    mac_real *up;
#endif
    if (parse("step_x", args, nargs, kwnames, names, 3, 5, v) || get_time(v[0], &t))
        return NULL;
    if (!(a[0] = in_array(v[1], "x", 1, dx, 0, " (nx states: state_names)"))
            || !(a[1] = in_array(v[2], "ref", 2, dr, 0, " (a row per output: y, y', ..., y^(" STR(RMAX_) "))"))
            || !(a[2] = meas_array(v[3], 1, dm)))
        goto fail;
    if ((PyObject *)a[2] == Py_None) {
        Py_DECREF(Py_None);
        a[2] = NULL;
    }
    if (!(u = out_array(v[4], 1, du)) || overlaps(u, a, 3))
        goto fail;
#if !MAC_PY_FLOAT
    up = (mac_real *)PyArray_DATA(u);
#endif
    status = FN(step_x)(&self->w, (mac_real)t, RP(a[0]), RP(a[1]), a[2] ? RP(a[2]) : NULL, up);
    Py_DECREF(a[0]);
    Py_DECREF(a[1]);
    Py_XDECREF(a[2]);
    return finish(self, status, u, up, NU_);
fail:
    Py_XDECREF(a[0]);
    Py_XDECREF(a[1]);
    Py_XDECREF(a[2]);
    Py_XDECREF(u);
    return NULL;
}

static PyObject *Work_step_many(Work *self, PyObject *const *args, Py_ssize_t nargs, PyObject *kwnames)
{
    static const char *const names[] = {"t", "X", "REF", "meas", "out"};
    PyObject *v[5], *res = NULL;
    PyArrayObject *a[4] = {NULL, NULL, NULL, NULL}, *u = NULL, *st = NULL;
    npy_intp dx[2] = {-1, NX_}, dr[3], dm[2], dt[1], du[2], n, i;
    double t0 = 0.0;
    int *sp, status = 0;
    mac_real *ub = NULL;
    if (parse("step_many", args, nargs, kwnames, names, 3, 5, v))
        return NULL;
    if (!(a[1] = in_array(v[1], "X", 2, dx, 1, " (a state per row)")))
        return NULL;
    n = dx[0];
    dr[0] = n; dr[1] = NY_; dr[2] = NCOL_;
    dm[0] = n; dm[1] = NMEAS_;
    dt[0] = n;
    du[0] = n; du[1] = NU_;
    if (!(a[2] = in_array(v[2], "REF", 3, dr, 0, " (N = len(X); per state a row per output)"))
            || !(a[3] = meas_array(v[3], 2, dm)))
        goto done;
    if ((PyObject *)a[3] == Py_None) {
        Py_DECREF(Py_None);
        a[3] = NULL;
    }
    if (!(PyFloat_Check(v[0]) || PyLong_Check(v[0]) || PyArray_IsScalar(v[0], Generic)
          || (PyArray_Check(v[0]) && PyArray_NDIM((PyArrayObject *)v[0]) == 0))) {
        if (!(a[0] = in_array(v[0], "t", 1, dt, 0, " (a time per state, or one time)")))
            goto done;
    } else if (get_time(v[0], &t0)) {
        goto done;
    }
    if (!(u = out_array(v[4], 2, du)) || overlaps(u, a, 4))
        goto done;
    if (!(st = (PyArrayObject *)PyArray_SimpleNew(1, dt, NPY_INT)))
        goto done;
#if MAC_PY_FLOAT
    if (n > 0 && !(ub = PyMem_Malloc((size_t)n * NU_ * sizeof(mac_real)))) {
        PyErr_NoMemory();
        goto done;
    }
#else
    ub = (mac_real *)PyArray_DATA(u);
#endif
    sp = (int *)PyArray_DATA(st);
    {
        const mac_real *x = RP(a[1]), *r = RP(a[2]), *m = a[3] ? RP(a[3]) : NULL, *tt = a[0] ? RP(a[0]) : NULL;
        for (i = 0; i < n; i++) {
            sp[i] = status = FN(step_x)(&self->w, tt ? tt[i] : (mac_real)t0, x + i * NX_, r + i * (NY_ * NCOL_),
                                        m ? m + i * NMEAS_ : NULL, ub + i * NU_);
        }
    }
#if MAC_PY_FLOAT
    {
        double *d = (double *)PyArray_DATA(u);
        for (i = 0; i < n * NU_; i++)
            d[i] = (double)ub[i];
    }
#endif
    if (n > 0)
        self->last_status = status;
    res = PyTuple_Pack(2, (PyObject *)u, (PyObject *)st);
done:
#if MAC_PY_FLOAT
    PyMem_Free(ub);
#endif
    for (i = 0; i < 4; i++)
        Py_XDECREF(a[i]);
    Py_XDECREF(u);
    Py_XDECREF(st);
    return res;
}

/* feedback(which, x_or_q, qd=None, out=None): which 0 alpha (nu,), 1 beta (nu, nv), 2 z (nz,),
 * 3 the tuple (alpha, beta, z) (out must be None) */
static PyObject *Work_feedback(Work *self, PyObject *const *args, Py_ssize_t nargs, PyObject *kwnames)
{
    static const char *const names[] = {"which", "q", "qd", "out"};
    PyObject *v[4], *res = NULL;
    PyArrayObject *q = NULL, *qd = NULL, *o[3] = {NULL, NULL, NULL};
    npy_intp dq[1] = {NQ_}, dx[1] = {NX_}, dims[3][2] = {{NU_, 0}, {NU_, NV_}, {NZ_, 0}};
    const int nd[3] = {1, 2, 1};
    mac_real xb[NX_], al[NU_], be[NU_ * NV_], z[NZ_];
    const mac_real *x;
    long which;
    int i, j, k, status;
    if (parse("feedback", args, nargs, kwnames, names, 2, 4, v))
        return NULL;
    which = PyLong_AsLong(v[0]);
    if (which < 0 || which > 3) {
        if (!PyErr_Occurred())
            PyErr_SetString(PyExc_ValueError, "which: 0 (alpha), 1 (beta), 2 (z) or 3 (all)");
        return NULL;
    }
    if (v[2] && v[2] != Py_None) {
        if (NX_ != 2 * NQ_) {
            PyErr_Format(PyExc_TypeError, "the state is %d values, not [q, qd]: pass the state x alone", NX_);
            return NULL;
        }
        if (!(q = in_array(v[1], "q", 1, dq, 0, " (nq joint coordinates)"))
                || !(qd = in_array(v[2], "qd", 1, dq, 0, " (nq joint rates)")))
            goto done;
        memcpy(xb, PyArray_DATA(q), NQ_ * sizeof(mac_real));
        memcpy(xb + NQ_, PyArray_DATA(qd), (NX_ - NQ_) * sizeof(mac_real));
        x = xb;
    } else {
        if (!(q = in_array(v[1], "x", 1, dx, 0, " (nx states: state_names)")))
            goto done;
        x = RP(q);
    }
    if (which == 3 && v[3] && v[3] != Py_None) {
        PyErr_SetString(PyExc_ValueError, "out: not for feedback_x (three outputs)");
        goto done;
    }
    for (k = 0; k < 3; k++)
        if ((which == 3 || which == k) && !(o[k] = out_array(k == (int)which ? v[3] : NULL, nd[k], dims[k])))
            goto done;
    status = FN(feedback_x)(&self->w, x, al, be, z);
    self->last_status = status;
    if (o[0])
        for (i = 0; i < NU_; i++)
            ((double *)PyArray_DATA(o[0]))[i] = (double)al[i];
    if (o[1])  /* beta is column-major NU x NV in C; the array is (nu, nv) row-major */
        for (i = 0; i < NU_; i++)
            for (j = 0; j < NV_; j++)
                ((double *)PyArray_DATA(o[1]))[i * NV_ + j] = (double)be[j * NU_ + i];
    if (o[2])
        for (i = 0; i < NZ_; i++)
            ((double *)PyArray_DATA(o[2]))[i] = (double)z[i];
    if (which == 3)
        res = PyTuple_Pack(3, (PyObject *)o[0], (PyObject *)o[1], (PyObject *)o[2]);
    else {
        res = (PyObject *)o[which];
        Py_INCREF(res);
    }
done:
    Py_XDECREF(q);
    Py_XDECREF(qd);
    for (k = 0; k < 3; k++)
        Py_XDECREF(o[k]);
    return res;
}

static PyObject *Work_reset(Work *self, PyObject *unused)
{
    (void)unused;
    FN(init)(&self->w);
    self->last_status = 0;
    Py_RETURN_NONE;
}

static PyObject *Work_conditioning(Work *self, void *closure)
{
    (void)closure;
    return PyFloat_FromDouble((double)FN(conditioning)(&self->w));
}

static PyObject *Work_address(Work *self, void *closure)
{
    (void)closure;
    return PyLong_FromVoidPtr(&self->w);
}

static PyObject *Work_new(PyTypeObject *type, PyObject *args, PyObject *kw)
{
    Work *self;
    if ((args && PyTuple_GET_SIZE(args)) || (kw && PyDict_GET_SIZE(kw))) {
        PyErr_SetString(PyExc_TypeError, "Work() takes no arguments");
        return NULL;
    }
    self = (Work *)type->tp_alloc(type, 0);
    if (self) {
        FN(init)(&self->w);
        self->last_status = 0;
    }
    return (PyObject *)self;
}

static PyMethodDef Work_methods[] = {
#if MAC_DRIVER_HAS_STEP
    {"step", (PyCFunction)(void (*)(void))Work_step, METH_FASTCALL | METH_KEYWORDS,
     "step(t, q, qd, yd, yd_dot, yd_ddot, out=None) -> tau (nu,)"},
#endif
    {"step_x", (PyCFunction)(void (*)(void))Work_step_x, METH_FASTCALL | METH_KEYWORDS,
     "step_x(t, x, ref, meas=None, out=None) -> u (nu,)"},
    {"step_many", (PyCFunction)(void (*)(void))Work_step_many, METH_FASTCALL | METH_KEYWORDS,
     "step_many(t, X, REF, meas=None, out=None) -> (U (N, nu), status (N,))"},
    {"feedback", (PyCFunction)(void (*)(void))Work_feedback, METH_FASTCALL | METH_KEYWORDS,
     "feedback(which, q, qd=None, out=None): alpha, beta, z or all three"},
    {"reset", (PyCFunction)Work_reset, METH_NOARGS, "re-initialize the work struct"},
    {NULL, NULL, 0, NULL}
};

static PyMemberDef Work_members[] = {
    {"last_status", T_INT, offsetof(Work, last_status), 0, "status bits of the last call"},
    {NULL, 0, 0, 0, NULL}
};

static PyGetSetDef Work_getset[] = {
    {"conditioning", (getter)Work_conditioning, NULL, "the conditioning estimate of the last tick", NULL},
    {"address", (getter)Work_address, NULL, "the address of the work struct (for ctypes checks)", NULL},
    {NULL, NULL, NULL, NULL, NULL}
};

static PyTypeObject WorkType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = STR(MAC_PY_MODULE) ".Work",
    .tp_basicsize = sizeof(Work),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "one work struct of controller " STR(MAC_BENCH_NAME) " and its calls",
    .tp_new = Work_new,
    .tp_methods = Work_methods,
    .tp_members = Work_members,
    .tp_getset = Work_getset,
};

static PyObject *mod_abi(PyObject *m, PyObject *unused)
{
    (void)m;
    (void)unused;
    return PyUnicode_FromString(FN(abi)());
}

static PyObject *mod_work_size(PyObject *m, PyObject *unused)
{
    (void)m;
    (void)unused;
    return PyLong_FromSize_t(FN(work_size)());
}

static PyMethodDef mod_methods[] = {
    {"abi", mod_abi, METH_NOARGS, "the controller's <name>_abi() string"},
    {"work_size", mod_work_size, METH_NOARGS, "sizeof(<name>_work)"},
    {NULL, NULL, 0, NULL}
};

static struct PyModuleDef mod_def = {
    PyModuleDef_HEAD_INIT, STR(MAC_PY_MODULE), "the compiled controller " STR(MAC_BENCH_NAME), -1,
    mod_methods, NULL, NULL, NULL, NULL
};

PyMODINIT_FUNC PYINIT(MAC_PY_MODULE)(void)
{
    PyObject *m;
    import_array();
    if (PyType_Ready(&WorkType) < 0)
        return NULL;
    m = PyModule_Create(&mod_def);
    if (!m)
        return NULL;
    Py_INCREF(&WorkType);
    if (PyModule_AddObject(m, "Work", (PyObject *)&WorkType) < 0
            || PyModule_AddIntConstant(m, "has_step", MAC_DRIVER_HAS_STEP) < 0
            || PyModule_AddStringConstant(m, "name", STR(MAC_BENCH_NAME)) < 0) {
        Py_DECREF(&WorkType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
