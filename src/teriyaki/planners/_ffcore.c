/* The FF heuristic's inner loop in C: h_add by a generalised Dijkstra over unary relaxed operators, then
 * the relaxed plan by best supporters. Same definitions, same tie-breaking and same results as the numpy
 * version in relaxed.py (a property test checks it on all ten IPC domains); ~20x faster per state because
 * it touches only the operators whose preconditions become reachable, stops as soon as every goal atom's
 * cost is final, pops costs from buckets (h_add costs are integers), and never allocates per state.
 *
 * FFCore(n_atoms, pre_starts, pre_atoms, add_starts, add_atoms, owner, goal[, weight]): int32 buffers, CSR
 * form (operator i's preconditions are pre_atoms[pre_starts[i]:pre_starts[i+1]], one start past the end);
 * weight: each operator's cost in h_add and in the relaxed plan (default 1 each; lama's cost + 1 where a task
 * has action costs, 0 for an axiom rule). Weights are non-negative, so costs still pop in increasing order.
 * h counts each owner (ground action) once, however many of its operators (conditional effects) the plan uses.
 * evaluate(state: bytes, little-endian bit set over atoms) -> (h or -1 for a relaxed dead end,
 *                                                               list of owner ids of helpful operators)
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    PyObject_HEAD
    int32_t n_atoms, n_ops, n_goals;
    int32_t *op_npre, *op_add_start, *op_add, *owner, *goal, *weight;
    int32_t *pre_of_start, *pre_of;        /* atom -> operators that need it */
    int32_t *op_pre_start, *op_pre;        /* operator -> its preconditions (for extraction) */
    int32_t *zero_pre_ops, n_zero_pre;     /* operators without preconditions */
    /* per-evaluation scratch, allocated once */
    int64_t *cost, *op_cost;
    int32_t *unsat, *supporter, *mark_atom, *mark_op, *stack;
    int32_t *mark_owner, n_owners;         /* owner -> generation it was counted in (each action once) */
    uint8_t *is_goal;
    int64_t *heap_key;
    int32_t *heap_atom;
    int64_t heap_cap;
    /* costs below N_BUCKETS go to a bucket queue (O(1) push and pop: h_add costs are integers and are popped
     * in increasing order); larger ones to the heap, which is only used once the buckets are exhausted */
    int32_t *bucket_head, *pool_atom, *pool_next;
    int64_t pool_cap, pool_size, max_bucket, cursor;
    int32_t generation;
} FFCore;

static const int64_t INF = INT64_MAX / 4;
#define N_BUCKETS 65536

static int32_t *copy_buffer(PyObject *obj, Py_ssize_t *len) {
    Py_buffer view;
    if (PyObject_GetBuffer(obj, &view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return NULL;
    if (view.itemsize != 4) {
        PyBuffer_Release(&view);
        PyErr_SetString(PyExc_TypeError, "FFCore: int32 buffers expected");
        return NULL;
    }
    *len = view.len / 4;
    int32_t *out = malloc((size_t)(*len > 0 ? *len : 1) * sizeof(int32_t));
    if (!out) {
        PyBuffer_Release(&view);
        PyErr_NoMemory();
        return NULL;
    }
    memcpy(out, view.buf, (size_t)view.len);
    PyBuffer_Release(&view);
    return out;
}

static void ffcore_dealloc(FFCore *self) {
    void *ptrs[] = {self->op_npre, self->op_add_start, self->op_add, self->owner, self->goal, self->weight,
                    self->pre_of_start,
                    self->pre_of, self->op_pre_start, self->op_pre, self->zero_pre_ops, self->cost, self->op_cost,
                    self->unsat, self->supporter, self->mark_atom, self->mark_op, self->mark_owner, self->stack,
                    self->is_goal,
                    self->heap_key, self->heap_atom, self->bucket_head, self->pool_atom, self->pool_next};
    for (size_t i = 0; i < sizeof(ptrs) / sizeof(ptrs[0]); i++) free(ptrs[i]);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static int ffcore_init(FFCore *self, PyObject *args, PyObject *kw) {
    int n_atoms;
    PyObject *o_pre_starts, *o_pre_atoms, *o_add_starts, *o_add_atoms, *o_owner, *o_goal, *o_weight = NULL;
    if (!PyArg_ParseTuple(args, "iOOOOOO|O", &n_atoms, &o_pre_starts, &o_pre_atoms, &o_add_starts, &o_add_atoms,
                          &o_owner, &o_goal, &o_weight))
        return -1;
    Py_ssize_t n_ps, n_pa, n_as, n_aa, n_ow, n_g;
    int32_t *pre_starts = copy_buffer(o_pre_starts, &n_ps);
    if (!pre_starts) return -1;
    self->op_pre = copy_buffer(o_pre_atoms, &n_pa);
    self->op_add_start = copy_buffer(o_add_starts, &n_as);
    self->op_add = copy_buffer(o_add_atoms, &n_aa);
    self->owner = copy_buffer(o_owner, &n_ow);
    self->goal = copy_buffer(o_goal, &n_g);
    if (!self->op_pre || !self->op_add_start || !self->op_add || !self->owner || !self->goal) {
        free(pre_starts);
        return -1;
    }
    int32_t n_ops = (int32_t)n_ps - 1;
    if (n_ops < 0 || n_as != n_ps || n_ow != n_ops) {
        free(pre_starts);
        PyErr_SetString(PyExc_ValueError, "FFCore: inconsistent operator arrays");
        return -1;
    }
    if (o_weight != NULL && o_weight != Py_None) {
        Py_ssize_t n_w;
        self->weight = copy_buffer(o_weight, &n_w);
        if (!self->weight) {
            free(pre_starts);
            return -1;
        }
        int bad = n_w != n_ops;
        for (Py_ssize_t i = 0; i < n_w && !bad; i++) bad = self->weight[i] < 0;
        if (bad) {
            free(pre_starts);
            PyErr_SetString(PyExc_ValueError, "FFCore: one non-negative weight per operator expected");
            return -1;
        }
    } else {
        self->weight = malloc((size_t)(n_ops > 0 ? n_ops : 1) * sizeof(int32_t));
        if (!self->weight) {
            free(pre_starts);
            PyErr_NoMemory();
            return -1;
        }
        for (int32_t i = 0; i < n_ops; i++) self->weight[i] = 1;
    }
    for (Py_ssize_t i = 0; i < n_pa; i++)
        if (self->op_pre[i] < 0 || self->op_pre[i] >= n_atoms) goto bad_atom;
    for (Py_ssize_t i = 0; i < n_aa; i++)
        if (self->op_add[i] < 0 || self->op_add[i] >= n_atoms) goto bad_atom;
    for (Py_ssize_t i = 0; i < n_g; i++)
        if (self->goal[i] < 0 || self->goal[i] >= n_atoms) goto bad_atom;
    self->op_pre_start = pre_starts;
    self->n_atoms = n_atoms;
    self->n_ops = n_ops;
    self->n_goals = (int32_t)n_g;
    self->op_npre = calloc((size_t)n_ops + 1, sizeof(int32_t));
    self->pre_of_start = calloc((size_t)n_atoms + 1, sizeof(int32_t));
    self->pre_of = malloc((size_t)(n_pa > 0 ? n_pa : 1) * sizeof(int32_t));
    self->zero_pre_ops = malloc((size_t)(n_ops > 0 ? n_ops : 1) * sizeof(int32_t));
    self->cost = malloc((size_t)(n_atoms + 1) * sizeof(int64_t));
    self->op_cost = malloc((size_t)(n_ops + 1) * sizeof(int64_t));
    self->unsat = malloc((size_t)(n_ops + 1) * sizeof(int32_t));
    self->supporter = malloc((size_t)(n_atoms + 1) * sizeof(int32_t));
    self->mark_atom = calloc((size_t)n_atoms + 1, sizeof(int32_t));
    self->mark_op = calloc((size_t)n_ops + 1, sizeof(int32_t));
    self->stack = malloc((size_t)(n_atoms + n_g + 1) * sizeof(int32_t));
    self->n_owners = 0;
    for (int32_t op = 0; op < n_ops; op++)
        if (self->owner[op] >= self->n_owners) self->n_owners = self->owner[op] + 1;
    self->mark_owner = calloc((size_t)self->n_owners + 1, sizeof(int32_t));
    self->is_goal = calloc((size_t)n_atoms + 1, 1);
    self->heap_cap = (int64_t)n_atoms + 16;
    self->heap_key = malloc((size_t)self->heap_cap * sizeof(int64_t));
    self->heap_atom = malloc((size_t)self->heap_cap * sizeof(int32_t));
    self->bucket_head = malloc(N_BUCKETS * sizeof(int32_t));
    self->pool_cap = (int64_t)n_atoms + 16;
    self->pool_atom = malloc((size_t)self->pool_cap * sizeof(int32_t));
    self->pool_next = malloc((size_t)self->pool_cap * sizeof(int32_t));
    if (!self->op_npre || !self->pre_of_start || !self->pre_of || !self->zero_pre_ops || !self->cost ||
        !self->op_cost || !self->unsat || !self->supporter || !self->mark_atom || !self->mark_op || !self->mark_owner ||
        !self->stack ||
        !self->is_goal || !self->heap_key || !self->heap_atom || !self->bucket_head || !self->pool_atom ||
        !self->pool_next) {
        PyErr_NoMemory();
        return -1;
    }
    self->n_zero_pre = 0;
    for (int32_t op = 0; op < n_ops; op++) {
        int32_t k = pre_starts[op + 1] - pre_starts[op];
        self->op_npre[op] = k;
        if (k == 0) self->zero_pre_ops[self->n_zero_pre++] = op;
        for (int32_t j = pre_starts[op]; j < pre_starts[op + 1]; j++) self->pre_of_start[self->op_pre[j] + 1]++;
    }
    for (int32_t a = 0; a < n_atoms; a++) self->pre_of_start[a + 1] += self->pre_of_start[a];
    int32_t *fill = calloc((size_t)n_atoms + 1, sizeof(int32_t));
    if (!fill) {
        PyErr_NoMemory();
        return -1;
    }
    for (int32_t op = 0; op < n_ops; op++)
        for (int32_t j = pre_starts[op]; j < pre_starts[op + 1]; j++) {
            int32_t a = self->op_pre[j];
            self->pre_of[self->pre_of_start[a] + fill[a]++] = op;
        }
    free(fill);
    for (int32_t i = 0; i < self->n_goals; i++) self->is_goal[self->goal[i]] = 1;
    for (int32_t i = 0; i < N_BUCKETS; i++) self->bucket_head[i] = -1;
    self->pool_size = 0;
    self->max_bucket = -1;
    self->cursor = 0;
    self->generation = 0;
    return 0;
bad_atom:
    free(pre_starts);
    PyErr_SetString(PyExc_ValueError, "FFCore: atom index out of range");
    return -1;
}

/* A binary min-heap keyed by (cost, atom); stale entries are skipped when popped. */
static int heap_push(FFCore *s, int64_t *size, int64_t key, int32_t atom) {
    if (*size >= s->heap_cap) {
        int64_t cap = s->heap_cap * 2;
        int64_t *k = realloc(s->heap_key, (size_t)cap * sizeof(int64_t));
        if (!k) return -1;
        s->heap_key = k;
        int32_t *a = realloc(s->heap_atom, (size_t)cap * sizeof(int32_t));
        if (!a) return -1;
        s->heap_atom = a;
        s->heap_cap = cap;
    }
    int64_t i = (*size)++;
    while (i > 0) {
        int64_t p = (i - 1) / 2;
        if (s->heap_key[p] < key || (s->heap_key[p] == key && s->heap_atom[p] <= atom)) break;
        s->heap_key[i] = s->heap_key[p];
        s->heap_atom[i] = s->heap_atom[p];
        i = p;
    }
    s->heap_key[i] = key;
    s->heap_atom[i] = atom;
    return 0;
}

static void heap_pop(FFCore *s, int64_t *size, int64_t *key, int32_t *atom) {
    *key = s->heap_key[0];
    *atom = s->heap_atom[0];
    int64_t n = --(*size);
    int64_t lk = s->heap_key[n];
    int32_t la = s->heap_atom[n];
    int64_t i = 0;
    while (1) {
        int64_t c = 2 * i + 1;
        if (c >= n) break;
        if (c + 1 < n && (s->heap_key[c + 1] < s->heap_key[c] ||
                          (s->heap_key[c + 1] == s->heap_key[c] && s->heap_atom[c + 1] < s->heap_atom[c])))
            c++;
        if (lk < s->heap_key[c] || (lk == s->heap_key[c] && la <= s->heap_atom[c])) break;
        s->heap_key[i] = s->heap_key[c];
        s->heap_atom[i] = s->heap_atom[c];
        i = c;
    }
    s->heap_key[i] = lk;
    s->heap_atom[i] = la;
}

/* The queue: buckets for small costs, the heap beyond (see the struct). */
static int q_push(FFCore *s, int64_t *size, int64_t key, int32_t atom) {
    if (key >= N_BUCKETS) return heap_push(s, size, key, atom);
    if (s->pool_size >= s->pool_cap) {
        int64_t cap = s->pool_cap * 2;
        int32_t *a = realloc(s->pool_atom, (size_t)cap * sizeof(int32_t));
        if (!a) return -1;
        s->pool_atom = a;
        int32_t *n = realloc(s->pool_next, (size_t)cap * sizeof(int32_t));
        if (!n) return -1;
        s->pool_next = n;
        s->pool_cap = cap;
    }
    int64_t e = s->pool_size++;
    s->pool_atom[e] = atom;
    s->pool_next[e] = s->bucket_head[key];
    s->bucket_head[key] = (int32_t)e;
    if (key > s->max_bucket) s->max_bucket = key;
    return 0;
}

/* 0 when empty. Costs come out in increasing order: every push is at least the last popped cost (weights >= 0). */
static int q_pop(FFCore *s, int64_t *size, int64_t *key, int32_t *atom) {
    while (s->cursor <= s->max_bucket && s->bucket_head[s->cursor] < 0) s->cursor++;
    if (s->cursor <= s->max_bucket) {
        int32_t e = s->bucket_head[s->cursor];
        s->bucket_head[s->cursor] = s->pool_next[e];
        *key = s->cursor;
        *atom = s->pool_atom[e];
        return 1;
    }
    if (*size == 0) return 0;
    heap_pop(s, size, key, atom);
    return 1;
}

/* Empty every bucket used by the last evaluation (it may stop with entries left). */
static void q_reset(FFCore *s) {
    for (int64_t k = 0; k <= s->max_bucket && k < N_BUCKETS; k++) s->bucket_head[k] = -1;
    s->pool_size = 0;
    s->max_bucket = -1;
    s->cursor = 0;
}

/* An operator whose last precondition just became final: relax its add effects. Among achievers of equal
 * cost the lowest operator index supports the atom (relaxed.py's tie-breaking). */
static int fire(FFCore *s, int64_t *size, int32_t op) {
    int64_t c = s->op_cost[op] + s->weight[op];
    for (int32_t j = s->op_add_start[op]; j < s->op_add_start[op + 1]; j++) {
        int32_t a = s->op_add[j];
        if (c < s->cost[a]) {
            s->cost[a] = c;
            s->supporter[a] = op;
            if (q_push(s, size, c, a) < 0) return -1;
        } else if (c == s->cost[a] && op < s->supporter[a] && s->cost[a] > 0) {
            s->supporter[a] = op;
        }
    }
    return 0;
}

static PyObject *ffcore_evaluate(FFCore *s, PyObject *arg) {
    Py_buffer view;
    if (PyObject_GetBuffer(arg, &view, PyBUF_SIMPLE) < 0) return NULL;
    const uint8_t *bits = view.buf;
    Py_ssize_t nbytes = view.len;
    int32_t n = s->n_atoms;
    int64_t size = 0;
    int32_t goals_left;
    q_reset(s);
    for (int32_t a = 0; a < n; a++) {
        s->cost[a] = INF;
        s->supporter[a] = -1;
    }
    for (int32_t op = 0; op < s->n_ops; op++) {
        s->unsat[op] = s->op_npre[op];
        s->op_cost[op] = 0;
    }
    for (Py_ssize_t byte = 0; byte < nbytes; byte++) {
        uint8_t b = bits[byte];
        while (b) {
            int bit = __builtin_ctz(b);
            b &= (uint8_t)(b - 1);
            int32_t a = (int32_t)(byte * 8 + bit);
            if (a < n) {
                s->cost[a] = 0;
                if (q_push(s, &size, 0, a) < 0) goto nomem;
            }
        }
    }
    PyBuffer_Release(&view);
    goals_left = s->n_goals; /* distinct: relaxed.py passes them deduplicated */
    for (int32_t i = 0; i < s->n_zero_pre; i++)
        if (fire(s, &size, s->zero_pre_ops[i]) < 0) goto nomem_nobuf;
    s->generation++;
    int32_t gen = s->generation;
    while (goals_left > 0) {
        int64_t key;
        int32_t a;
        if (!q_pop(s, &size, &key, &a)) break;
        if (key != s->cost[a] || s->mark_atom[a] == -gen) continue; /* stale, or already final */
        s->mark_atom[a] = -gen;                                       /* final */
        if (s->is_goal[a]) goals_left--;
        for (int32_t j = s->pre_of_start[a]; j < s->pre_of_start[a + 1]; j++) {
            int32_t op = s->pre_of[j];
            s->op_cost[op] += key;
            if (--s->unsat[op] == 0 && fire(s, &size, op) < 0) goto nomem_nobuf;
        }
    }
    if (goals_left > 0) return Py_BuildValue("(i[])", -1);
    /* relaxed plan: the goals' best supporters, then theirs, each operator once */
    int64_t marked = 0;
    int32_t top = 0;
    PyObject *helpful = PyList_New(0);
    if (!helpful) return NULL;
    for (int32_t i = 0; i < s->n_goals; i++) {
        int32_t g = s->goal[i];
        if (s->cost[g] > 0 && s->mark_atom[g] != gen) {
            s->mark_atom[g] = gen;
            s->stack[top++] = g;
        }
    }
    while (top > 0) {
        int32_t g = s->stack[--top];
        int32_t op = s->supporter[g];
        if (s->mark_op[op] == gen) continue;
        s->mark_op[op] = gen;
        int32_t who = s->owner[op]; /* an action with several conditional effects in the plan counts once, as FD */
        if (who < 0 || s->mark_owner[who] != gen) {
            if (who >= 0) s->mark_owner[who] = gen;
            marked += s->weight[op];
        }
        if (s->op_cost[op] == 0) { /* every precondition holds now: a helpful action */
            PyObject *id = PyLong_FromLong(s->owner[op]);
            if (!id || PyList_Append(helpful, id) < 0) {
                Py_XDECREF(id);
                Py_DECREF(helpful);
                return NULL;
            }
            Py_DECREF(id);
        }
        for (int32_t j = s->op_pre_start[op]; j < s->op_pre_start[op + 1]; j++) {
            int32_t p = s->op_pre[j];
            if (s->cost[p] > 0 && s->mark_atom[p] != gen) {
                s->mark_atom[p] = gen;
                s->stack[top++] = p;
            }
        }
    }
    PyObject *out = Py_BuildValue("(LN)", (long long)marked, helpful);
    return out;
nomem:
    PyBuffer_Release(&view);
nomem_nobuf:
    return PyErr_NoMemory();
}

/* Operator op is reached: mark it in out and push its add atoms not reached yet. */
static inline void reach_op(FFCore *s, int32_t op, int32_t gen, uint8_t *out, int32_t *top) {
    out[op] = 1;
    for (int32_t k = s->op_add_start[op]; k < s->op_add_start[op + 1]; k++) {
        int32_t q = s->op_add[k];
        if (s->mark_atom[q] != gen) {
            s->mark_atom[q] = gen;
            s->stack[(*top)++] = q;
        }
    }
}

/* reachable(state_bytes, out): out[op] = 1 for every operator whose preconditions the delete relaxation reaches
 * from the state, else 0 (out: a writable buffer of n_ops bytes). Full propagation, no early stop: the
 * state-equation dead-end test (deadends.py) takes only these operators into its LP. */
static PyObject *ffcore_reachable(FFCore *s, PyObject *args) {
    Py_buffer view, outv;
    if (!PyArg_ParseTuple(args, "y*w*", &view, &outv)) return NULL;
    if (outv.len < s->n_ops) {
        PyBuffer_Release(&view);
        PyBuffer_Release(&outv);
        PyErr_SetString(PyExc_ValueError, "FFCore.reachable: out has fewer bytes than operators");
        return NULL;
    }
    const uint8_t *bits = view.buf;
    uint8_t *out = outv.buf;
    int32_t n = s->n_atoms, top = 0;
    memset(out, 0, (size_t)s->n_ops);
    for (int32_t op = 0; op < s->n_ops; op++) s->unsat[op] = s->op_npre[op];
    int32_t gen = ++s->generation; /* marks: atom reached (evaluate's later generations never collide) */
    for (Py_ssize_t byte = 0; byte < view.len; byte++) {
        uint8_t b = bits[byte];
        while (b) {
            int32_t a = (int32_t)(byte * 8 + __builtin_ctz(b));
            b &= (uint8_t)(b - 1);
            if (a < n && s->mark_atom[a] != gen) {
                s->mark_atom[a] = gen;
                s->stack[top++] = a;
            }
        }
    }
    for (int32_t i = 0; i < s->n_zero_pre; i++) reach_op(s, s->zero_pre_ops[i], gen, out, &top);
    while (top > 0) { /* each atom is pushed once (marked first), so the stack never holds more than n */
        int32_t a = s->stack[--top];
        for (int32_t j = s->pre_of_start[a]; j < s->pre_of_start[a + 1]; j++)
            if (--s->unsat[s->pre_of[j]] == 0) reach_op(s, s->pre_of[j], gen, out, &top);
    }
    PyBuffer_Release(&view);
    PyBuffer_Release(&outv);
    Py_RETURN_NONE;
}

static PyMethodDef ffcore_methods[] = {
    {"evaluate", (PyCFunction)ffcore_evaluate, METH_O,
     "evaluate(state_bytes) -> (relaxed plan length, or -1 for a relaxed dead end; helpful owner ids)"},
    {"reachable", (PyCFunction)ffcore_reachable, METH_VARARGS,
     "reachable(state_bytes, out) -> None; out[op] = 1 where the relaxation reaches op's preconditions"},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject FFCoreType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "teriyaki.planners._ffcore.FFCore",
    .tp_basicsize = sizeof(FFCore),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "The FF heuristic over unary relaxed operators (see relaxed.py)",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)ffcore_init,
    .tp_dealloc = (destructor)ffcore_dealloc,
    .tp_methods = ffcore_methods,
};

static struct PyModuleDef ffcore_module = {PyModuleDef_HEAD_INIT, "_ffcore", "FF heuristic kernel", -1, NULL};

PyMODINIT_FUNC PyInit__ffcore(void) {
    if (PyType_Ready(&FFCoreType) < 0) return NULL;
    PyObject *m = PyModule_Create(&ffcore_module);
    if (!m) return NULL;
    Py_INCREF(&FFCoreType);
    if (PyModule_AddObject(m, "FFCore", (PyObject *)&FFCoreType) < 0) {
        Py_DECREF(&FFCoreType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
