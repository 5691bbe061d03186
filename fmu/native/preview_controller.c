/*
 * cpwalk native FMU model "PreviewController" (Kajita 2003 preview control + COM/ZMP
 * stabiliser), FMI 2.0 and 3.0 co-simulation.
 *
 * The controller is the discrete-time system of cpmodel.preview_system, generated as C by
 * CasADi (cpw_functions.c):
 *   preview_horizon, preview_gains   (at initialization) the horizon in samples and Kajita's
 *                    gains Gi, Gx, Gd from com_height, gravity, the pattern sample time and
 *                    the horizon: a fixed number of SDA doublings for the DARE, then the
 *                    preview recursion; with the relative Riccati residual, checked here
 *   preview_default_stabilizer  the stabiliser gains (poles at -2 omega)
 *   preview_reference  the first pattern sample of every phase's reference segment;
 *                    footstep_zmp (cpmodel.cp_system) the segment's reference ZMP
 *   preview_pattern_init / preview_pattern_advance_<n>  the pattern at rest / one 5 ms
 *                    sample, the latter for each window length n of CPW_PV_WINDOWS
 *                    (cpmodel.preview_system.pattern_window_sizes): a sample runs the
 *                    shortest window that holds the horizon (the gains past it are 0, so
 *                    the longer windows' sums only add exact zeros)
 *   preview_sample   the pattern sample of a time and the time since it
 *   preview_output   one control period: the cart-table solution between samples, the
 *                    stabiliser, the CPs and the clamp to the support polygon
 * The plan (phase, feet, cp_ref, support, step_index, walking_done, the support polygon) is
 * the CapturePointController's plan state, run as in cp_controller.c, which this file
 * includes (its model interface renamed cp_*): the Python PreviewController steps a CPT
 * CapturePointController for the same outputs. The parameter vector p gets the table
 * defaults for the CP law's parameters this model does not have (CPW_P_KIND 2).
 *
 * This file is FMI bookkeeping only: it looks up the reference of a pattern sample in the
 * table of segments (k_break, zmp) built when initialization ends, fills the preview window,
 * keeps the pattern state (sample k, cart-table state 3 x 2, error sum, jerk, jerk offset:
 * the layout of cpmodel.preview.PreviewState) next to the plan state, and writes outputs.
 * No equation and no validation rule is written here.
 *
 * doStep(t, h) runs one control period at t: the pattern advances to the sample of t
 * (the pattern only runs forward), the plan runs its period (cp_controller.c's compute),
 * then the law. A refused step changes neither state nor outputs.
 */
#include "cpw_core.h"

#define cpw_model_private_bytes cp_model_private_bytes
#define cpw_model_state_bytes cp_model_state_bytes
#define cpw_model_release cp_model_release
#define cpw_model_build cp_model_build
#define cpw_model_publish_initial cp_model_publish_initial
#define cpw_model_step cp_model_step
#define cpw_model_save cp_model_save
#define cpw_model_restore cp_model_restore
#define CPW_NO_WARM_UP /* the preview model does not run cp_controller */
#include "cp_controller.c"
#undef cpw_model_private_bytes
#undef cpw_model_state_bytes
#undef cpw_model_release
#undef cpw_model_build
#undef cpw_model_publish_initial
#undef cpw_model_step
#undef cpw_model_save
#undef cpw_model_restore

#define N_MAX CPW_PV_N_MAX

/* the pattern state: the layout of cpmodel.preview.PreviewState.to_array */
typedef struct {
    double k;         /* sample index */
    double x[6];      /* cart-table state, 3 x 2 column-major: c, c', c'' of x, then of y */
    double s[2];      /* error sum */
    double u[2];      /* held jerk */
    double offset[2]; /* jerk offset of the start at rest */
} pattern_t;

typedef int (*casadi_fn_t)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *,
                           int);

typedef struct {
    ctrl_t cp;               /* the plan (cp_controller.c): first, so it is c->model's head */
    pattern_t pat;           /* the pattern state */
    double gi, gx[3], gd[N_MAX], kx, kv, residual;
    double *breaks;          /* per phase: first pattern sample, reference x, y (cpw_calloc) */
    int n_seg;
    int n_preview;           /* the horizon in samples (gd is 0 from here on) */
    int n_window;            /* the window length of `advance` (>= n_preview) */
    casadi_fn_t advance;     /* preview_pattern_advance_<n_window> */
    double window_from;      /* the first sample in `window` (-1: none; see advance_window) */
    double window[2 * N_MAX]; /* previewed references, n_window x 2 column-major */
    double first[2 * N_MAX];
} prev_t;

const size_t cpw_model_private_bytes = sizeof(prev_t);
const size_t cpw_model_state_bytes = sizeof(double) * CPW_STATE_SIZE + sizeof(pattern_t);

static const double DT = CPW_PV_DT;

void cpw_model_release(cpw_instance *c) {
    prev_t *m = (prev_t *)c->model;
    cp_model_release(c);
    if (m != NULL && m->breaks != NULL) cpw_free(c, m->breaks);
    if (m != NULL) m->breaks = NULL, m->n_seg = 0;
}

/* the reference ZMP of pattern sample i: the segment of the last break <= i (the first
 * segment before it), as cpmodel.preview.PreviewPatternGenerator looks it up */
static const double *reference(const prev_t *m, double i) {
    int j = 0;
    while (j + 1 < m->n_seg && m->breaks[3 * (j + 1)] <= i) ++j;
    return m->breaks + 3 * j + 1;
}

/* references of samples from .. from + count - 1 into buf (n x 2, column-major), zeros in
 * rows count .. n - 1 (rows whose gains are 0) */
static void fill_window(const prev_t *m, double from, double *buf, int n, int count) {
    int j = 0, r;
    for (r = 0; r < count; ++r) {
        double i = from + r;
        while (j + 1 < m->n_seg && m->breaks[3 * (j + 1)] <= i) ++j;
        buf[r] = m->breaks[3 * j + 1];
        buf[n + r] = m->breaks[3 * j + 2];
    }
    for (; r < n; ++r) buf[r] = buf[n + r] = 0.0;
}

/* the window of samples from .. (n_window x 2, n_preview rows filled): the window of the
 * sample before shifted by one row and its last row looked up (the same numbers as
 * fill_window, which fills it when it holds anything else) */
static void advance_window(prev_t *m, double from) {
    const int n = m->n_window, count = m->n_preview;
    double *buf = m->window;
    if (from == m->window_from + 1.0 && count > 0) {
        const double *r = reference(m, from + (count - 1));
        memmove(buf, buf + 1, sizeof(double) * (size_t)(count - 1));
        memmove(buf + n, buf + n + 1, sizeof(double) * (size_t)(count - 1));
        buf[count - 1] = r[0], buf[n + count - 1] = r[1];
    } else {
        fill_window(m, from, buf, n, count);
    }
    m->window_from = from;
}

static void call(ctrl_t *m, casadi_fn_t f) { f(m->arg, m->res, m->iw, m->w, 0); }

int cpw_model_build(cpw_instance *c, char *err, size_t nerr) {
    prev_t *m = (prev_t *)c->model;
    ctrl_t *cp = &m->cp;
    static const double W[3] = CPW_PV_WEIGHTS;
    static const int WINDOWS[CPW_PV_N_WINDOWS] = CPW_PV_WINDOWS;
    static const casadi_fn_t ADVANCE[CPW_PV_N_WINDOWS] = CPW_PV_WINDOW_FUNCTIONS;
    double n_preview, zmp[2], kb, horizon = c->r[VR_preview_horizon];
    char v[48];
    int j, q;
    cpw_model_release(c); /* a rebuild: the tables of an earlier build */
    /* the parameter table's checks, the plan table and its feasibility (cp_controller.c) */
    if (cp_model_build(c, err, nerr)) return 1;
    /* the gains */
    cp->arg[0] = &horizon, cp->arg[1] = &DT;
    cp->res[0] = &n_preview;
    call(cp, preview_horizon);
    /* the shortest window that holds the horizon (the parameter range keeps it <= N_MAX) */
    m->n_preview = (int)n_preview;
    for (q = 0; q + 1 < CPW_PV_N_WINDOWS && WINDOWS[q] < m->n_preview; ++q) continue;
    m->n_window = WINDOWS[q], m->advance = ADVANCE[q];
    m->window_from = -1.0;
    if (m->n_preview > m->n_window) m->n_preview = m->n_window;
    cp->arg[0] = &c->r[VR_com_height], cp->arg[1] = &c->r[VR_gravity], cp->arg[2] = &DT;
    cp->arg[3] = &n_preview, cp->arg[4] = &W[0], cp->arg[5] = &W[1], cp->arg[6] = &W[2];
    cp->res[0] = &m->gi, cp->res[1] = m->gx, cp->res[2] = m->gd, cp->res[3] = NULL;
    cp->res[4] = &m->residual;
    call(cp, preview_gains);
    {
        int finite = isfinite(m->gi) && isfinite(m->residual);
        for (q = 0; q < 3; ++q) finite = finite && isfinite(m->gx[q]);
        for (q = 0; q < N_MAX; ++q) finite = finite && isfinite(m->gd[q]);
        if (!finite || !(m->residual <= CPW_PV_RESIDUAL_MAX)) {
            char zc[48], g[48];
            snprintf(err, nerr, "`com_height` = %s m and `gravity` = %s m/s^2 give no preview "
                     "gains: the relative Riccati residual of the DARE solution is %s (at "
                     "most %g accepted)", cpw_repr(c->r[VR_com_height], zc, sizeof zc),
                     cpw_repr(c->r[VR_gravity], g, sizeof g),
                     cpw_repr(m->residual, v, sizeof v), CPW_PV_RESIDUAL_MAX);
            cpw_model_release(c);
            return 1;
        }
    }
    cp->arg[0] = &c->r[VR_com_height], cp->arg[1] = &c->r[VR_gravity];
    cp->res[0] = &m->kx, cp->res[1] = &m->kv;
    call(cp, preview_default_stabilizer);
    /* the reference segments: phase j's start sample and footstep ZMP, from the plan state
     * at the start of every phase (cp_plan_init, then cp_plan_advance) */
    m->breaks = (double *)cpw_calloc(c, (size_t)cp->n_rows * 3, sizeof(double));
    if (m->breaks == NULL) {
        snprintf(err, nerr, "out of memory for the preview reference (%d phases)", cp->n_rows);
        cpw_model_release(c);
        return 1;
    }
    m->n_seg = cp->n_rows;
    plan_init(cp, cp->x);
    for (j = 0; j < cp->n_rows; ++j) {
        cp->arg[0] = &cp->x[CPW_X_T_START], cp->arg[1] = &DT;
        cp->res[0] = &kb;
        call(cp, preview_reference);
        cp->arg[0] = &cp->x[CPW_X_SUPPORT], cp->arg[1] = &cp->x[CPW_X_FEET];
        cp->arg[2] = cp->p;
        cp->res[0] = zmp;
        call(cp, footstep_zmp);
        m->breaks[3 * j] = kb, m->breaks[3 * j + 1] = zmp[0], m->breaks[3 * j + 2] = zmp[1];
        if (j + 1 < cp->n_rows) {
            plan_advance(cp, cp->x, cp->xn);
            memcpy(cp->x, cp->xn, sizeof cp->x);
        }
    }
    plan_init(cp, cp->x); /* back to the start */
    return 0;
}

/* the pattern at rest at the plan's start (PreviewPatternGenerator.reset) */
static void pattern_init(cpw_instance *c, pattern_t *pat) {
    prev_t *m = (prev_t *)c->model;
    ctrl_t *cp = &m->cp;
    double com0[2];
    plan_init(cp, cp->x); /* the plan's start: com0 is its initial CP (GaitPlan.com_start) */
    com0[0] = cp->x[CPW_X_CP_START], com0[1] = cp->x[CPW_X_CP_START + 1];
    fill_window(m, 0.0, m->first, N_MAX, N_MAX);
    fill_window(m, 1.0, m->window, N_MAX, N_MAX);
    m->window_from = -1.0; /* laid out for the init, not for advance_window */
    cp->arg[0] = com0, cp->arg[1] = m->first, cp->arg[2] = m->window, cp->arg[3] = m->gd;
    cp->arg[4] = &m->gi, cp->arg[5] = m->gx, cp->arg[6] = &c->r[VR_com_height];
    cp->arg[7] = &c->r[VR_gravity], cp->arg[8] = &DT;
    cp->res[0] = pat->x, cp->res[1] = pat->s, cp->res[2] = pat->u, cp->res[3] = pat->offset;
    call(cp, preview_pattern_init);
    pat->k = 0.0;
}

/* one pattern sample, k -> k + 1, in place */
static void pattern_advance(cpw_instance *c, pattern_t *pat) {
    prev_t *m = (prev_t *)c->model;
    ctrl_t *cp = &m->cp;
    double x[6], s[2], u[2], ref[2];
    const double *r = reference(m, pat->k + 1.0);
    ref[0] = r[0], ref[1] = r[1];
    advance_window(m, pat->k + 2.0);
    cp->arg[0] = pat->x, cp->arg[1] = pat->s, cp->arg[2] = pat->u, cp->arg[3] = pat->offset;
    cp->arg[4] = ref, cp->arg[5] = m->window, cp->arg[6] = m->gd, cp->arg[7] = &m->gi;
    cp->arg[8] = m->gx, cp->arg[9] = &c->r[VR_com_height], cp->arg[10] = &c->r[VR_gravity];
    cp->arg[11] = &DT;
    cp->res[0] = x, cp->res[1] = s, cp->res[2] = u;
    call(cp, m->advance);
    memcpy(pat->x, x, sizeof x), memcpy(pat->s, s, sizeof s), memcpy(pat->u, u, sizeof u);
    pat->k += 1.0;
}

static int preview_compute(cpw_instance *c, double t) {
    prev_t *m = (prev_t *)c->model;
    ctrl_t *cp = &m->cp;
    pattern_t pat = m->pat;
    double sample, tau, com[2], vel[2];
    double com_ref[2], vel_ref[2], zmp_ref[2], p_d[2], cp_m[2], cp_des[2], p_c[2], pcase;
    double x_saved[CPW_STATE_SIZE], r_saved[CPW_N_VARS];
    int i_saved[CPW_N_VARS], j;
    char v[48], w[48];
    if (!isfinite(t)) {
        cpw_log_error(c, "%s: the communication time must be finite, got %s; step refused",
                      CPW_MODEL_NAME, cpw_repr(t, v, sizeof v));
        return 1;
    }
    cp->arg[0] = &t, cp->arg[1] = &DT;
    cp->res[0] = &sample, cp->res[1] = &tau;
    call(cp, preview_sample);
    if (sample < pat.k) {
        cpw_log_error(c, "%s: the pattern was stepped at t = %s s, before its current sample "
                      "(t = %s s): it only runs forward; step refused", CPW_MODEL_NAME,
                      cpw_repr(t, v, sizeof v), cpw_repr(pat.k * DT, w, sizeof w));
        return 1;
    }
    while (pat.k < sample) pattern_advance(c, &pat);
    /* the plan's period (cp_controller.c; it refuses non-finite inputs and a skipped phase) */
    memcpy(x_saved, cp->x, sizeof x_saved);
    memcpy(r_saved, c->r, sizeof r_saved);
    memcpy(i_saved, c->i, sizeof i_saved);
    if (compute(c, t)) return 1;
    com[0] = c->r[VR_com_x], com[1] = c->r[VR_com_y];
    vel[0] = c->r[VR_com_vx], vel[1] = c->r[VR_com_vy];
    cp->arg[0] = pat.x, cp->arg[1] = pat.u, cp->arg[2] = &tau, cp->arg[3] = com;
    cp->arg[4] = vel, cp->arg[5] = &c->r[VR_com_height], cp->arg[6] = &c->r[VR_gravity];
    cp->arg[7] = &m->kx, cp->arg[8] = &m->kv, cp->arg[9] = &cp->x[CPW_X_VERTICES];
    cp->arg[10] = &cp->x[CPW_X_N_VERTICES];
    cp->res[0] = com_ref, cp->res[1] = vel_ref, cp->res[2] = zmp_ref, cp->res[3] = p_d;
    cp->res[4] = cp_m, cp->res[5] = cp_des, cp->res[6] = p_c, cp->res[7] = &pcase;
    call(cp, preview_output);
    {
        const double vals[] = {p_c[0], p_c[1], p_d[0], p_d[1], cp_m[0], cp_m[1], cp_des[0],
                               cp_des[1]};
        for (j = 0; j < (int)(sizeof vals / sizeof vals[0]); ++j)
            if (!isfinite(vals[j])) {
                memcpy(cp->x, x_saved, sizeof x_saved);
                memcpy(c->r, r_saved, sizeof r_saved);
                memcpy(c->i, i_saved, sizeof i_saved);
                cpw_log_error(c, "%s: the step at t = %s s produced non-finite outputs; step "
                              "refused, outputs and state kept", CPW_MODEL_NAME,
                              cpw_repr(t, v, sizeof v));
                return 1;
            }
    }
    m->pat = pat;
    c->r[VR_zmp_cmd_x] = p_c[0], c->r[VR_zmp_cmd_y] = p_c[1];
    c->r[VR_zmp_des_x] = p_d[0], c->r[VR_zmp_des_y] = p_d[1];
    c->r[VR_cp_x] = cp_m[0], c->r[VR_cp_y] = cp_m[1];
    c->r[VR_cp_des_x] = cp_des[0], c->r[VR_cp_des_y] = cp_des[1];
    c->r[VR_dT_now] = 0.0;
    c->i[VR_projection_case] = (int)lround(pcase);
    return 0;
}

int cpw_model_publish_initial(cpw_instance *c) {
    prev_t *m = (prev_t *)c->model;
    pattern_init(c, &m->pat);
    /* the plan seeks a start time past the first phase (cp_controller.c: the rule of
     * cp_advance_due) and computes its outputs there; the preview's period at the same time
     * then finds the plan in that phase and overwrites the law's outputs */
    if (cp_model_publish_initial(c)) return 1;
    return preview_compute(c, c->start_time);
}

int cpw_model_step(cpw_instance *c, double t, double h) {
    (void)h; /* a sampled-data controller: outputs from the inputs at t, held over the step */
    return preview_compute(c, t);
}

void cpw_model_save(const cpw_instance *c, void *blob) {
    const prev_t *m = (const prev_t *)c->model;
    memcpy(blob, m->cp.x, sizeof(double) * CPW_STATE_SIZE);
    memcpy((char *)blob + sizeof(double) * CPW_STATE_SIZE, &m->pat, sizeof(pattern_t));
}

void cpw_model_restore(cpw_instance *c, const void *blob) {
    prev_t *m = (prev_t *)c->model;
    memcpy(m->cp.x, blob, sizeof(double) * CPW_STATE_SIZE);
    memcpy(&m->pat, (const char *)blob + sizeof(double) * CPW_STATE_SIZE, sizeof(pattern_t));
}
