/* The Python glue of coopgen's C backend: each function of a system's contract as a callable that
 * takes numpy arrays (or anything numpy converts) and returns numpy arrays, with no Python code in
 * between. Included after the generated table ENTRIES (N_ENTRIES of them) and MODULE_NAME.
 *
 * A call returns None whenever it cannot answer -- an argument of the wrong size or type, or a
 * nonzero code from the C (a non-finite input, a singular H, ...) -- and the caller then runs its
 * checked path, which says what is wrong. An input is one value (shape (k,) or (k, 1)) or a stack
 * (shape (N, k)); with any stack the function runs once per row in one C loop, one values shared by
 * every row, and returns stacked results (N, ...). */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>

#define EXT_PASTE(a, b) a##b
#define EXT_INIT(name) EXT_PASTE(PyInit_, name)
#define EXT_STRING(name) EXT_QUOTE(name)
#define EXT_QUOTE(name) #name
#define EXT_RELEASE_ROWS 256 /* stacks at least this long run without the GIL */

typedef struct {
    PyObject_HEAD
    vectorcallfunc vectorcall;
    const struct entry *e;
    PyObject *defaults[EXT_MAX_ARGS]; /* the array used for a None input, or NULL */
} Kernel;

/* 1: one value, 2: a stack of *rows, 0: not usable here. *held: a converted copy to release. */
static int load(PyObject *x, long len, PyObject **held, const double **data, npy_intp *rows)
{
    PyArrayObject *a;
    if (PyArray_CheckExact(x) && PyArray_TYPE((PyArrayObject *)x) == NPY_DOUBLE &&
        PyArray_IS_C_CONTIGUOUS((PyArrayObject *)x) && PyArray_ISALIGNED((PyArrayObject *)x)) {
        a = (PyArrayObject *)x;
    } else {
        /* numpy would read "1" or True as 1.0: only integers and reals are numbers here, the
         * rest goes to the checked path, which names them */
        PyArrayObject *natural = (PyArrayObject *)PyArray_FROM_O(x);
        if (natural == NULL) {
            PyErr_Clear();
            return 0;
        }
        if (!PyArray_ISINTEGER(natural) && !PyArray_ISFLOAT(natural)) {
            Py_DECREF(natural);
            return 0;
        }
        a = (PyArrayObject *)PyArray_FROMANY((PyObject *)natural, NPY_DOUBLE, 1, 2, NPY_ARRAY_IN_ARRAY);
        Py_DECREF(natural);
        if (a == NULL) {
            PyErr_Clear();
            return 0;
        }
        *held = (PyObject *)a;
    }
    *data = (const double *)PyArray_DATA(a);
    if (PyArray_NDIM(a) == 1) {
        return PyArray_DIM(a, 0) == len ? 1 : 0;
    }
    if (PyArray_NDIM(a) == 2 && PyArray_DIM(a, 1) == len) {
        *rows = PyArray_DIM(a, 0);
        return 2;
    }
    return (PyArray_NDIM(a) == 2 && PyArray_DIM(a, 0) == len && PyArray_DIM(a, 1) == 1) ? 1 : 0;
}

static PyObject *new_output(const struct entry *e, int k, npy_intp rows)
{
    npy_intp dims[3];
    int nd = 0, i;
    if (rows >= 0) {
        dims[nd++] = rows;
    }
    for (i = 0; i < e->out_ndim[k]; ++i) {
        dims[nd++] = (npy_intp)e->out_shape[k][i];
    }
    return PyArray_SimpleNew(nd, dims, NPY_DOUBLE);
}

/* runs the function over `rows` rows (one call when rows < 0); 0 or the first nonzero C code */
static int run(const struct entry *e, const double **in, const long *step, double **out, const long *out_len,
               npy_intp rows)
{
    const double *row_in[EXT_MAX_ARGS];
    double *row_out[EXT_MAX_ARGS];
    npy_intp r, count = rows < 0 ? 1 : rows;
    int i, code = 0;
    for (r = 0; r < count && code == 0; ++r) {
        for (i = 0; i < e->n_in; ++i) {
            row_in[i] = in[i] + step[i] * r;
        }
        for (i = 0; i < e->n_out; ++i) {
            row_out[i] = out[i] + out_len[i] * r;
        }
        code = e->call(row_in, row_out);
    }
    return code;
}

static PyObject *kernel_call(PyObject *self, PyObject *const *args, size_t nargsf, PyObject *kwnames)
{
    Kernel *k = (Kernel *)self;
    const struct entry *e = k->e;
    Py_ssize_t nargs = PyVectorcall_NARGS(nargsf);
    PyObject *held[EXT_MAX_ARGS] = {NULL}, *outs[EXT_MAX_ARGS] = {NULL}, *result = NULL;
    const double *in[EXT_MAX_ARGS];
    double *out[EXT_MAX_ARGS];
    long step[EXT_MAX_ARGS], out_len[EXT_MAX_ARGS];
    npy_intp rows = -1;
    int i, j, code, usable = nargs == e->n_in && kwnames == NULL;
    for (i = 0; usable && i < e->n_in; ++i) {
        PyObject *x = args[i] == Py_None ? k->defaults[i] : args[i];
        npy_intp n = -1;
        int kind = x == NULL ? 0 : load(x, e->in_len[i], &held[i], &in[i], &n);
        step[i] = kind == 2 ? e->in_len[i] : 0;
        if (kind == 2 && rows >= 0 && n != rows) {
            kind = 0; /* stacks of different lengths */
        }
        if (kind == 2) {
            rows = n;
        }
        usable = kind != 0;
    }
    for (j = 0; usable && j < e->n_out; ++j) {
        outs[j] = new_output(e, j, rows);
        if (outs[j] == NULL) {
            goto done; /* out of memory: a real error */
        }
        out[j] = (double *)PyArray_DATA((PyArrayObject *)outs[j]);
        out_len[j] = e->out_ndim[j] == 1 ? e->out_shape[j][0] : e->out_shape[j][0] * e->out_shape[j][1];
    }
    if (usable) {
        if (rows >= EXT_RELEASE_ROWS) {
            Py_BEGIN_ALLOW_THREADS;
            code = run(e, in, step, out, out_len, rows);
            Py_END_ALLOW_THREADS;
        } else {
            code = run(e, in, step, out, out_len, rows);
        }
        usable = code == 0;
    }
    if (!usable) {
        result = Py_NewRef(Py_None);
    } else if (e->n_out == 1) {
        result = Py_NewRef(outs[0]);
    } else {
        result = PyTuple_New(e->n_out);
        for (j = 0; result != NULL && j < e->n_out; ++j) {
            PyTuple_SET_ITEM(result, j, Py_NewRef(outs[j]));
        }
    }
done:
    for (i = 0; i < EXT_MAX_ARGS; ++i) {
        Py_XDECREF(held[i]);
        Py_XDECREF(outs[i]);
    }
    return result;
}

static void kernel_dealloc(PyObject *self)
{
    Kernel *k = (Kernel *)self;
    int i;
    for (i = 0; i < EXT_MAX_ARGS; ++i) {
        Py_XDECREF(k->defaults[i]);
    }
    Py_TYPE(self)->tp_free(self);
}

static PyObject *kernel_name(PyObject *self, void *closure)
{
    (void)closure;
    return PyUnicode_FromString(((Kernel *)self)->e->name);
}

static PyGetSetDef kernel_getset[] = {{"name", kernel_name, NULL, "the contract's name", NULL},
                                      {NULL, NULL, NULL, NULL, NULL}};

static PyTypeObject KernelType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = EXT_STRING(MODULE_NAME) ".Kernel",
    .tp_basicsize = sizeof(Kernel),
    .tp_dealloc = kernel_dealloc,
    .tp_vectorcall_offset = offsetof(Kernel, vectorcall),
    .tp_call = PyVectorcall_Call,
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_VECTORCALL,
    .tp_doc = "one function of the system's contract: numpy arrays in, numpy arrays (or None) out",
    .tp_getset = kernel_getset,
};

/* kernel(name, defaults): the callable of contract function `name`; defaults[i] (an array or
 * None) is used where input i is None */
static PyObject *make_kernel(PyObject *module, PyObject *args)
{
    const char *name;
    PyObject *defaults;
    Kernel *k;
    int i, j;
    (void)module;
    if (!PyArg_ParseTuple(args, "sO!", &name, &PyTuple_Type, &defaults)) {
        return NULL;
    }
    for (i = 0; i < N_ENTRIES; ++i) {
        if (strcmp(ENTRIES[i].name, name) == 0) {
            break;
        }
    }
    if (i == N_ENTRIES || PyTuple_GET_SIZE(defaults) != ENTRIES[i].n_in) {
        PyErr_Format(PyExc_ValueError, "no function %s with %zd inputs", name, PyTuple_GET_SIZE(defaults));
        return NULL;
    }
    k = PyObject_New(Kernel, &KernelType);
    if (k == NULL) {
        return NULL;
    }
    k->vectorcall = kernel_call;
    k->e = &ENTRIES[i];
    for (j = 0; j < EXT_MAX_ARGS; ++j) {
        PyObject *d = j < ENTRIES[i].n_in ? PyTuple_GET_ITEM(defaults, j) : Py_None;
        k->defaults[j] = d == Py_None ? NULL : Py_NewRef(d);
    }
    return (PyObject *)k;
}

static PyObject *names(PyObject *module, PyObject *unused)
{
    PyObject *out = PyList_New(N_ENTRIES);
    int i;
    (void)module;
    (void)unused;
    for (i = 0; out != NULL && i < N_ENTRIES; ++i) {
        PyList_SET_ITEM(out, i, PyUnicode_FromString(ENTRIES[i].name));
    }
    return out;
}

static PyMethodDef methods[] = {
    {"kernel", make_kernel, METH_VARARGS, "kernel(name, defaults): one function of the contract"},
    {"names", names, METH_NOARGS, "the functions this module has"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT, EXT_STRING(MODULE_NAME), "coopgen: a system's generated C", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC EXT_INIT(MODULE_NAME)(void)
{
    PyObject *m;
    import_array();
    if (PyType_Ready(&KernelType) < 0) {
        return NULL;
    }
    m = PyModule_Create(&module_def);
    return m;
}
