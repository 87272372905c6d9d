/* towfmu's compiled hot loop: the master's macro steps as a small program of FMI calls.
 *
 * A C extension module, towfmu.master._hotloop, compiled when the package is installed (setup.py:
 * an optional extension with -ffp-contract=off; an install without a C compiler runs the Python
 * loop). Nothing is compiled or loaded at run time from anywhere else. The module only exports the
 * addresses of the two entry points below (run_address, run_once_address); towfmu/master/hotloop.py
 * calls them through ctypes.PYFUNCTYPE, so the interpreter lock stays held and the pythonfmu FMUs
 * re-enter Python without a lock hand-over.
 * The program (which FMI call on which instance and arrays, and the copies between them) is built
 * by hotloop.py from the coupling plan, the same calls in the same order as the Python loop in
 * algorithms.py, so both give the same numbers bit for bit.
 *
 * Every FMI status is checked after every call: a status above fmi2Warning ends the run at once
 * and is reported (op index, status); nothing more is called on any instance. Before every macro
 * step the stop flag is read (towfmu.interrupts.FLAG: a signal arrived), after it the guards are
 * checked (|value| < limit, NaN fails). After every completed step its number is written to
 * *progress (towfmu.interrupts.PROGRESS), which the step watchdog reads.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stddef.h>

typedef int (*fmi2_get_real_t)(void *, const unsigned int *, size_t, double *);
typedef int (*fmi2_set_real_t)(void *, const unsigned int *, size_t, const double *);
typedef int (*fmi2_do_step_t)(void *, double, double, int);
typedef int (*fmi2_get_state_t)(void *, void **);
typedef int (*fmi2_set_state_t)(void *, void *);

enum {
    OP_GET = 0,       /* fmi2GetReal(c, vr = p1, n, values = p2) */
    OP_SET = 1,       /* fmi2SetReal(c, vr = p1, n, values = p2) */
    OP_STEP = 2,      /* fmi2DoStep(c, t, h, fmi2True) */
    OP_COPY = 3,      /* for i < n: *dst[i] = *src[i]   (dst = (double **)p1, src = (double **)p2) */
    OP_SAVE = 4,      /* for i < n: p2[i] = p1[i] */
    OP_MEAN = 5,      /* for i < n: p1[i] = 0.5 * (p2[i] + p1[i]) */
    OP_GETSTATE = 6,  /* fmi2GetFMUstate(c, (void **)p1) */
    OP_SETSTATE = 7,  /* fmi2SetFMUstate(c, *(void **)p1) */
    OP_FREESTATE = 8, /* fmi2FreeFMUstate(c, (void **)p1); *(void **)p1 = NULL */
    OP_EXTRAPOLATE = 9, /* for i < n: *dst[i] = *dst[i] + h * *src[i]   (as OP_COPY's pointers) */
};

enum { RUN_DONE = 0, RUN_FMI_FAILED = 1, RUN_GUARD = 2, RUN_STOPPED = 3 };

typedef struct {
    void *component;
    void *get_real;
    void *set_real;
    void *do_step;
    void *get_state;
    void *set_state;
    void *free_state;
} tf_instance;

typedef struct {
    long long op;
    long long inst;
    long long n;
    void *p1;
    void *p2;
} tf_op;

/* Runs `nops` ops once at time t with step h; returns the index of the op that failed, or -1. */
static long long run_ops(const tf_instance *insts, const tf_op *ops, long long nops, double t, double h, int *status)
{
    for (long long i = 0; i < nops; i++) {
        const tf_op *o = &ops[i];
        const tf_instance *in = &insts[o->inst];
        int s = 0;
        switch (o->op) {
        case OP_GET:
            s = ((fmi2_get_real_t)in->get_real)(in->component, (const unsigned int *)o->p1, (size_t)o->n,
                                                (double *)o->p2);
            break;
        case OP_SET:
            s = ((fmi2_set_real_t)in->set_real)(in->component, (const unsigned int *)o->p1, (size_t)o->n,
                                                (const double *)o->p2);
            break;
        case OP_STEP:
            s = ((fmi2_do_step_t)in->do_step)(in->component, t, h, 1);
            break;
        case OP_COPY: {
            double **dst = (double **)o->p1, **src = (double **)o->p2;
            for (long long j = 0; j < o->n; j++) *dst[j] = *src[j];
            break;
        }
        case OP_SAVE: {
            const double *from = (const double *)o->p1;
            double *to = (double *)o->p2;
            for (long long j = 0; j < o->n; j++) to[j] = from[j];
            break;
        }
        case OP_MEAN: {
            double *v = (double *)o->p1;
            const double *a = (const double *)o->p2;
            for (long long j = 0; j < o->n; j++) v[j] = 0.5 * (a[j] + v[j]);
            break;
        }
        case OP_GETSTATE:
            s = ((fmi2_get_state_t)in->get_state)(in->component, (void **)o->p1);
            break;
        case OP_SETSTATE:
            s = ((fmi2_set_state_t)in->set_state)(in->component, *(void **)o->p1);
            break;
        case OP_FREESTATE:
            s = ((fmi2_get_state_t)in->free_state)(in->component, (void **)o->p1);
            *(void **)o->p1 = NULL;
            break;
        case OP_EXTRAPOLATE: {
            double **dst = (double **)o->p1, **src = (double **)o->p2;
            for (long long j = 0; j < o->n; j++) *dst[j] = *dst[j] + h * *src[j];
            break;
        }
        default:
            s = 3; /* an unknown op is a master bug: report it as an error */
        }
        if (s > 1) { /* above fmi2Warning: discard, error, fatal, pending */
            *status = s;
            return i;
        }
    }
    return -1;
}

/* Macro steps k0 + 1 .. k1 (step k goes from t0 + (k - 1) h to t0 + k h, as the Python loop).
 * out[0]: the last step completed; out[1]: RUN_*; out[2]: the failed op; out[3]: its status;
 * out[4]: the violated guard. Guard g is violated when !(fabs(*guard_value[g]) < guard_limit[g]). */
static long long towfmu_run(const tf_instance *insts, const tf_op *ops, long long nops, double *const *guard_value,
                     const double *guard_limit, long long nguards, double t0, double h, long long k0, long long k1,
                     volatile const int *stop, volatile long long *progress, long long *out)
{
    out[1] = RUN_DONE;
    out[2] = out[3] = out[4] = -1;
    for (long long k = k0 + 1; k <= k1; k++) {
        int status = 0;
        if (stop && *stop) {
            out[0] = k - 1;
            out[1] = RUN_STOPPED;
            return out[1];
        }
        double t = t0 + (double)(k - 1) * h;
        long long failed = run_ops(insts, ops, nops, t, h, &status);
        if (failed >= 0) {
            out[0] = k - 1;
            out[1] = RUN_FMI_FAILED;
            out[2] = failed;
            out[3] = status;
            return out[1];
        }
        if (progress) *progress = k;
        for (long long g = 0; g < nguards; g++) {
            if (!(fabs(*guard_value[g]) < guard_limit[g])) {
                out[0] = k;
                out[1] = RUN_GUARD;
                out[4] = g;
                return out[1];
            }
        }
    }
    out[0] = k1;
    return out[1];
}

/* The ops once (the extractor's single steps), at time t: the failed op or -1; *status its status. */
static long long towfmu_run_once(const tf_instance *insts, const tf_op *ops, long long nops, double t, double h, int *status)
{
    *status = 0;
    return run_ops(insts, ops, nops, t, h, status);
}

/* The module: the two entry points' addresses as integers (hotloop.py gives them their C types). */
static struct PyModuleDef hotloop_module = {
    PyModuleDef_HEAD_INIT, "_hotloop", "towfmu's compiled macro-step loop (see towfmu/master/hotloop.py)", -1, NULL,
};

PyMODINIT_FUNC PyInit__hotloop(void)
{
    PyObject *m = PyModule_Create(&hotloop_module);
    if (m == NULL) return NULL;
    if (PyModule_AddObject(m, "run_address", PyLong_FromVoidPtr((void *)&towfmu_run)) < 0 ||
        PyModule_AddObject(m, "run_once_address", PyLong_FromVoidPtr((void *)&towfmu_run_once)) < 0 ||
        PyModule_AddIntConstant(m, "abi", 2) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
