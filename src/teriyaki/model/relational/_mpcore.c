/* The relational network's message layer, the parts numpy does in several passes over memory.

   Per message-passing iteration, numpy_net.embed computes for every atom r of arity k
       x[r]   = relu(table[codes[r]] + hw_0[args[r,0]] + ... + hw_{k-1}[args[r,k-1]])     (gather_relu)
       m      = x @ w2                                                                     (BLAS, in numpy)
       agg[o] = max over (r, j) with args[r,j] = o of  m[r, j*d:(j+1)*d] + b2[j*d:(j+1)*d] (scatter_max)
   In numpy the gather, the relu, the bias, the concatenation and the sort-based segment max are six passes
   over atoms x 128 floats and a sort per iteration: on blocksworld hard p07 they took ~70 % of a greedy
   step, the matrix product the rest. Here each is one pass, in the same float32 arithmetic in the same order
   (x = table + hw_0, then + hw_1, ...; m + b, then max), so the results are bit-identical to the numpy path
   (tests/test_relational_numpy.py compares them); the matrix product stays in numpy's BLAS.

   Arrays come through the buffer protocol (no numpy headers at build time); the caller (numpy_net.py)
   guarantees shapes, dtypes (float32, int64) and C order, and every index is checked here all the same. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <string.h>

typedef struct {
    Py_buffer view;
    int ok;
} Buf;

static int get(PyObject *obj, Buf *b, int writable, Py_ssize_t itemsize, const char *what) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    b->ok = 0;
    if (PyObject_GetBuffer(obj, &b->view, flags) < 0) return -1;
    b->ok = 1;
    if (b->view.itemsize != itemsize) {
        PyErr_Format(PyExc_TypeError, "_mpcore: %s has items of %zd bytes, expected %zd", what, b->view.itemsize,
                     itemsize);
        return -1;
    }
    return 0;
}

static void release(Buf *b) {
    if (b->ok) PyBuffer_Release(&b->view);
    b->ok = 0;
}

/* gather_relu(out (N,H) f32, table (C,H) f32, codes (N,) i64, hws tuple of k (O,H) f32, args (N,k) i64) */
static PyObject *gather_relu(PyObject *self, PyObject *a) {
    PyObject *o_out, *o_table, *o_codes, *o_hws, *o_args;
    Py_ssize_t H;
    if (!PyArg_ParseTuple(a, "OOOO!On", &o_out, &o_table, &o_codes, &PyTuple_Type, &o_hws, &o_args, &H)) return NULL;
    Py_ssize_t k = PyTuple_GET_SIZE(o_hws);
    if (k < 1 || k > 16 || H < 1) return PyErr_Format(PyExc_ValueError, "_mpcore: bad arity %zd or width %zd", k, H);
    Buf out = {0}, table = {0}, codes = {0}, args = {0}, hws[16];
    memset(hws, 0, sizeof hws);
    PyObject *result = NULL;
    if (get(o_out, &out, 1, 4, "out") || get(o_table, &table, 0, 4, "table") || get(o_codes, &codes, 0, 8, "codes") ||
        get(o_args, &args, 0, 8, "args"))
        goto done;
    for (Py_ssize_t j = 0; j < k; j++)
        if (get(PyTuple_GET_ITEM(o_hws, j), &hws[j], 0, 4, "hw")) goto done;
    Py_ssize_t n = codes.view.len / 8, n_codes = table.view.len / 4 / H;
    if (out.view.len / 4 != n * H || args.view.len / 8 != n * k) {
        PyErr_SetString(PyExc_ValueError, "_mpcore.gather_relu: shapes do not match");
        goto done;
    }
    float *po = out.view.buf;
    const float *pt = table.view.buf;
    const int64_t *pc = codes.view.buf, *pa = args.view.buf;
    for (Py_ssize_t j = 0; j < k; j++) {
        Py_ssize_t rows = hws[j].view.len / 4 / H;
        for (Py_ssize_t r = 0; r < n; r++)
            if (pa[r * k + j] < 0 || pa[r * k + j] >= rows) {
                PyErr_SetString(PyExc_IndexError, "_mpcore.gather_relu: argument index out of range");
                goto done;
            }
    }
    for (Py_ssize_t r = 0; r < n; r++)
        if (pc[r] < 0 || pc[r] >= n_codes) {
            PyErr_SetString(PyExc_IndexError, "_mpcore.gather_relu: code out of range");
            goto done;
        }
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t r = 0; r < n; r++) {
        float *restrict x = po + r * H;
        memcpy(x, pt + pc[r] * H, (size_t)H * sizeof(float));
        for (Py_ssize_t j = 0; j < k; j++) {
            const float *restrict w = (const float *)hws[j].view.buf + pa[r * k + j] * H;
            for (Py_ssize_t c = 0; c < H; c++) x[c] += w[c];
        }
        for (Py_ssize_t c = 0; c < H; c++) x[c] = x[c] > 0.0f ? x[c] : 0.0f;
    }
    Py_END_ALLOW_THREADS
    result = Py_None;
    Py_INCREF(result);
done:
    release(&out), release(&table), release(&codes), release(&args);
    for (Py_ssize_t j = 0; j < k; j++) release(&hws[j]);
    return result;
}

/* scatter_max(agg (O,d) f32, m (N,k*d) f32, bias (k*d,) f32, args (N,k) i64): agg[args[r,j]] max= m[r,j] + bias[j] */
static PyObject *scatter_max(PyObject *self, PyObject *a) {
    PyObject *o_agg, *o_m, *o_bias, *o_args;
    Py_ssize_t k, d;
    if (!PyArg_ParseTuple(a, "OOOOnn", &o_agg, &o_m, &o_bias, &o_args, &k, &d)) return NULL;
    if (k < 1 || d < 1) return PyErr_Format(PyExc_ValueError, "_mpcore: bad arity %zd or width %zd", k, d);
    Buf agg = {0}, m = {0}, bias = {0}, args = {0};
    PyObject *result = NULL;
    if (get(o_agg, &agg, 1, 4, "agg") || get(o_m, &m, 0, 4, "m") || get(o_bias, &bias, 0, 4, "bias") ||
        get(o_args, &args, 0, 8, "args"))
        goto done;
    Py_ssize_t n = args.view.len / 8 / k, rows = agg.view.len / 4 / d;
    if (m.view.len / 4 != n * k * d || bias.view.len / 4 != k * d) {
        PyErr_SetString(PyExc_ValueError, "_mpcore.scatter_max: shapes do not match");
        goto done;
    }
    const int64_t *pa = args.view.buf;
    for (Py_ssize_t i = 0; i < n * k; i++)
        if (pa[i] < 0 || pa[i] >= rows) {
            PyErr_SetString(PyExc_IndexError, "_mpcore.scatter_max: target index out of range");
            goto done;
        }
    float *pg = agg.view.buf;
    const float *pm = m.view.buf, *pb = bias.view.buf;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t r = 0; r < n; r++)
        for (Py_ssize_t j = 0; j < k; j++) {
            float *restrict g = pg + pa[r * k + j] * d;
            const float *restrict v = pm + (r * k + j) * d, *restrict b = pb + j * d;
            for (Py_ssize_t c = 0; c < d; c++) {
                float x = v[c] + b[c];
                g[c] = x > g[c] ? x : g[c]; /* a store either way, so the loop vectorises */
            }
        }
    Py_END_ALLOW_THREADS
    result = Py_None;
    Py_INCREF(result);
done:
    release(&agg), release(&m), release(&bias), release(&args);
    return result;
}

static PyMethodDef methods[] = {
    {"gather_relu", gather_relu, METH_VARARGS, "out = relu(table[codes] + sum_j hws[j][args[:, j]]), in place"},
    {"scatter_max", scatter_max, METH_VARARGS, "agg[args[r, j]] = max(agg[args[r, j]], m[r, j] + bias[j]), in place"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_mpcore", "message-passing kernels", -1, methods};

PyMODINIT_FUNC PyInit__mpcore(void) { return PyModule_Create(&module); }
