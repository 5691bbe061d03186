/* Compiled stepping loop of cpwalk's co-simulation master (fmu/master.py).
 *
 * The FMUs are loaded, instantiated and initialised by fmpy (FMU2Slave, FMU3Slave); this loop
 * only performs the macro steps through the FMUs' own function pointers, with the same
 * ordering, connections, drivers and recording as the Python loop of the master:
 *   gauss-seidel: controllers (all set inputs, all doStep, all get outputs), then plants
 *                 (all set inputs, record, all doStep, all get outputs);
 *   jacobi:       all set inputs, record, all doStep, all get outputs.
 * The outputs of an instance the master needs (connected or recorded; fmu/master.py chooses
 * them) are read once after its doStep into its cache; inputs are
 * gathered from the caches of their sources or from the driver table (time-only inputs
 * sampled by the master beforehand). The recording is column-major (n_rec columns of n_steps).
 * The first FMI status > fmi2Warning stops the loop and
 * is reported in err[] = {step, instance, call, status}.
 *
 * Perturbed inputs (fmu/master.py CoSimulation.perturb): a connected input may be delayed by
 * d macro steps (its value at step k is the value gathered at step k - d, or `init` before
 * that; the gathered values are kept in a history row of n_steps) and a Real input may get a
 * driver column added (measurement noise), after the delay.
 *
 * FMI 2.0 and FMI 3.0 instances mix freely (kind 0 / 1 per instance): an FMI 3.0 instance's
 * pointers are fmi3DoStep, fmi3Get/SetFloat64, fmi3Get/SetInt32, fmi3Get/SetBoolean, called
 * with their FMI 3.0 signatures (nValues, the doStep out-arguments); its Boolean values pass
 * through a byte buffer (fmi3Boolean is a C bool), the caches hold every Integer and Boolean
 * as int whatever the version. Both versions number their statuses alike (OK 0 .. Error 3).
 *
 * Timing (fmu/master.py CoSimulation.run(time_steps=True)): if step_ns is not NULL, each
 * doStep call is timed with CLOCK_MONOTONIC and its duration [ns] written to
 * step_ns[i * n_steps + k] (instance i, step k); nothing else is timed.
 */
#define _POSIX_C_SOURCE 199309L /* clock_gettime */
#include <stdbool.h>
#include <stddef.h>
#include <time.h>

typedef int (*do_step_t)(void *, double, double, int);
typedef int (*get_real_t)(void *, const unsigned *, size_t, double *);
typedef int (*set_real_t)(void *, const unsigned *, size_t, const double *);
typedef int (*get_int_t)(void *, const unsigned *, size_t, int *);
typedef int (*set_int_t)(void *, const unsigned *, size_t, const int *);
typedef int (*do_step3_t)(void *, double, double, bool, bool *, bool *, bool *, double *);
typedef int (*get_real3_t)(void *, const unsigned *, size_t, double *, size_t);
typedef int (*set_real3_t)(void *, const unsigned *, size_t, const double *, size_t);
typedef int (*get_int3_t)(void *, const unsigned *, size_t, int *, size_t);
typedef int (*set_int3_t)(void *, const unsigned *, size_t, const int *, size_t);
typedef int (*get_bool3_t)(void *, const unsigned *, size_t, bool *, size_t);
typedef int (*set_bool3_t)(void *, const unsigned *, size_t, const bool *, size_t);

enum { T_REAL = 0, T_INT = 1, T_BOOL = 2 };

/* the perturbed inputs: entry e is input pos[e] of type type[e] of instance inst[e] */
typedef struct {
    int n;
    const int *inst, *type, *pos;
    const int *off;      /* driver column added (Real), or -1 */
    const int *delay;    /* macro steps of delay (0: none) */
    const double *init;  /* the value before the first delayed one arrives */
    double *hist;        /* n x n_steps: the gathered values */
    int n_steps;
} cs_pert;
enum { C_DOSTEP = 0, C_GET = 1, C_SET = 2 };

typedef struct {
    void *component;
    void *fn[7];          /* doStep, getReal, setReal, getInteger, setInteger, getBoolean, setBoolean */
    int role;             /* 0 controller, 1 plant */
    int n_out[3];
    unsigned *out_vr[3];
    void *out_val[3];     /* double* (Real), int* (Integer, Boolean) */
    int n_in[3];
    unsigned *in_vr[3];
    void *in_val[3];
    int *in_src[3];       /* source instance, or -1: driver column */
    int *in_pos[3];       /* index in the source's out_val[t], or the driver column */
    int kind;             /* 0 FMI 2.0, 1 FMI 3.0 */
    bool *bbuf;           /* FMI 3.0: max(n_out, n_in) Booleans */
} cs_inst;

/* FMI 3.0 doStep outcomes this fixed-step master cannot continue from, reported as statuses
 * past the standard's (fmu/master.py FMI3_STOP names them) */
#define ST_TERMINATE 7 /* terminateSimulation requested */
#define ST_EARLY 8     /* earlyReturn (an early return was not allowed) */

static int do_step(cs_inst *in, double t, double h) {
    bool event = false, terminate = false, early = false;
    double last = t;
    int s;
    if (in->kind == 0) return ((do_step_t)in->fn[0])(in->component, t, h, 1);
    s = ((do_step3_t)in->fn[0])(in->component, t, h, true, &event, &terminate, &early, &last);
    if (s <= 1 && terminate) return ST_TERMINATE;
    if (s <= 1 && early) return ST_EARLY;
    return s;
}

static int get_vals(cs_inst *in, int t, const unsigned *vr, int n, void *val) {
    size_t m = (size_t)n;
    int s, j;
    if (in->kind == 0) {
        if (t == T_REAL) return ((get_real_t)in->fn[1])(in->component, vr, m, (double *)val);
        return ((get_int_t)in->fn[t == T_INT ? 3 : 5])(in->component, vr, m, (int *)val);
    }
    if (t == T_REAL) return ((get_real3_t)in->fn[1])(in->component, vr, m, (double *)val, m);
    if (t == T_INT) return ((get_int3_t)in->fn[3])(in->component, vr, m, (int *)val, m);
    s = ((get_bool3_t)in->fn[5])(in->component, vr, m, in->bbuf, m);
    for (j = 0; j < n; ++j) ((int *)val)[j] = in->bbuf[j] ? 1 : 0;
    return s;
}

static int set_vals(cs_inst *in, int t, const unsigned *vr, int n, const void *val) {
    size_t m = (size_t)n;
    int j;
    if (in->kind == 0) {
        if (t == T_REAL) return ((set_real_t)in->fn[2])(in->component, vr, m, (const double *)val);
        return ((set_int_t)in->fn[t == T_INT ? 4 : 6])(in->component, vr, m, (const int *)val);
    }
    if (t == T_REAL) return ((set_real3_t)in->fn[2])(in->component, vr, m, (const double *)val, m);
    if (t == T_INT) return ((set_int3_t)in->fn[4])(in->component, vr, m, (const int *)val, m);
    for (j = 0; j < n; ++j) in->bbuf[j] = ((const int *)val)[j] != 0;
    return ((set_bool3_t)in->fn[6])(in->component, vr, m, in->bbuf, m);
}

static int get_outputs(cs_inst *in) {
    int s = 0;
    for (int t = 0; t < 3 && s <= 1; ++t)
        if (in->n_out[t]) s = get_vals(in, t, in->out_vr[t], in->n_out[t], in->out_val[t]);
    return s;
}

/* the perturbations of instance i's inputs of type t at step k (see the top) */
static void perturb(const cs_pert *pt, int i, int t, cs_inst *in, int k, const double *drv) {
    for (int e = 0; e < pt->n; ++e) {
        if (pt->inst[e] != i || pt->type[e] != t) continue;
        int j = pt->pos[e], d = pt->delay[e];
        double v = t == T_REAL ? ((double *)in->in_val[t])[j] : (double)((int *)in->in_val[t])[j];
        double *h = pt->hist + (size_t)e * (size_t)pt->n_steps;
        h[k] = v;
        if (d > 0) v = k >= d ? h[k - d] : pt->init[e];
        if (t == T_REAL) {
            if (pt->off[e] >= 0) v += drv[pt->off[e]];
            ((double *)in->in_val[t])[j] = v;
        } else {
            ((int *)in->in_val[t])[j] = (int)v;
        }
    }
}

static int set_inputs(cs_inst *all, int i, const double *drv, const cs_pert *pt, int k) {
    cs_inst *in = &all[i];
    int s = 0;
    for (int t = 0; t < 3; ++t) {
        int n = in->n_in[t];
        if (!n) continue;
        for (int j = 0; j < n; ++j) {
            int src = in->in_src[t][j], pos = in->in_pos[t][j];
            if (t == T_REAL) {
                double v = src < 0 ? drv[pos] : ((double *)all[src].out_val[T_REAL])[pos];
                ((double *)in->in_val[T_REAL])[j] = v;
            } else {
                int v = src < 0 ? (int)drv[pos] : ((int *)all[src].out_val[t])[pos];
                ((int *)in->in_val[t])[j] = v;
            }
        }
        if (pt->n) perturb(pt, i, t, in, k, drv);
        s = set_vals(in, t, in->in_vr[t], n, in->in_val[t]);
        if (s > 1) return s;
    }
    return s;
}

/* rec_kind: 0 output cache, 1 input buffer (last value written), 2 driver column; column c
 * of the recording is data[c * n_steps ..] (column-major: each column one contiguous array
 * for the host), row k at col[k * n_steps] */
static void record(cs_inst *all, int n_rec, const int *ri, const int *rt, const int *rk,
                   const int *rp, const double *drv, double *col, size_t n_steps) {
    for (int c = 0; c < n_rec; ++c) {
        double *out = col + (size_t)c * n_steps;
        if (rk[c] == 2) {
            *out = drv[rp[c]];
            continue;
        }
        cs_inst *in = &all[ri[c]];
        void *base = rk[c] ? in->in_val[rt[c]] : in->out_val[rt[c]];
        *out = rt[c] == T_REAL ? ((double *)base)[rp[c]] : (double)((int *)base)[rp[c]];
    }
}

/* doStep of instance i at step k, timed into step_ns if it is not NULL (see the top) */
static int timed_step(cs_inst *all, int i, int k, double t, double h, double *step_ns,
                      int n_steps) {
    struct timespec a, b;
    int s;
    if (!step_ns) return do_step(&all[i], t, h);
    clock_gettime(CLOCK_MONOTONIC, &a);
    s = do_step(&all[i], t, h);
    clock_gettime(CLOCK_MONOTONIC, &b);
    step_ns[(size_t)i * (size_t)n_steps + (size_t)k] =
        1e9 * (double)(b.tv_sec - a.tv_sec) + (double)(b.tv_nsec - a.tv_nsec);
    return s;
}

#define FAIL(k, i, call, s) do { err[0] = (k); err[1] = (i); err[2] = (call); err[3] = (s); return 1; } while (0)

int cosim_run(cs_inst *inst, int n_inst, int n_steps, double h, int jacobi,
              const double *drivers, int n_drv, int n_rec, const int *rec_inst,
              const int *rec_type, const int *rec_kind, const int *rec_pos, double *data,
              const cs_pert *pert, int *err, double *step_ns) {
    int s;
    for (int i = 0; i < n_inst; ++i)
        if ((s = get_outputs(&inst[i])) > 1) FAIL(-1, i, C_GET, s);
    for (int k = 0; k < n_steps; ++k) {
        double t = k * h;
        const double *drv = drivers + (size_t)k * (size_t)(n_drv ? n_drv : 1);
        double *row = data + k; /* row k of the column-major recording */
        if (!jacobi) {
            /* controllers (pass 0), then plants (pass 1); within a pass, as in the Python loop:
               all inputs from the caches, (record), all doStep, all outputs */
            for (int pass = 0; pass < 2; ++pass) {
                for (int i = 0; i < n_inst; ++i)
                    if (inst[i].role == pass && (s = set_inputs(inst, i, drv, pert, k)) > 1)
                        FAIL(k, i, C_SET, s);
                if (pass == 1)
                    record(inst, n_rec, rec_inst, rec_type, rec_kind, rec_pos, drv, row,
                           (size_t)n_steps);
                for (int i = 0; i < n_inst; ++i)
                    if (inst[i].role == pass &&
                        (s = timed_step(inst, i, k, t, h, step_ns, n_steps)) > 1)
                        FAIL(k, i, C_DOSTEP, s);
                for (int i = 0; i < n_inst; ++i)
                    if (inst[i].role == pass && (s = get_outputs(&inst[i])) > 1)
                        FAIL(k, i, C_GET, s);
            }
        } else {
            for (int i = 0; i < n_inst; ++i)
                if ((s = set_inputs(inst, i, drv, pert, k)) > 1) FAIL(k, i, C_SET, s);
            record(inst, n_rec, rec_inst, rec_type, rec_kind, rec_pos, drv, row, (size_t)n_steps);
            for (int i = 0; i < n_inst; ++i)
                if ((s = timed_step(inst, i, k, t, h, step_ns, n_steps)) > 1) FAIL(k, i, C_DOSTEP, s);
            for (int i = 0; i < n_inst; ++i)
                if ((s = get_outputs(&inst[i])) > 1) FAIL(k, i, C_GET, s);
        }
    }
    return 0;
}
