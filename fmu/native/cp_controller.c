/*
 * cpwalk native FMU model "CapturePointController" (CPT / CPS), FMI 2.0 co-simulation.
 *
 * Split between generated and hand-written code:
 *  - every equation is CasADi-generated C (cpw_functions.c, from the same symbolic Functions
 *    the Python package evaluates):
 *      ideal_zmp           eq. (12) with (cp_start, cp_end, duration): ideal ZMP per phase
 *      cp_solution         eq. (13): the reference CP xi_ref(t) = p + e^{omega tau}(xi_0 - p)
 *      cps_dT              CPS schedule dT = max(t_phase - tau, dT_min)
 *      cp_controller_step  eq. (7) CP, eq. (12) control law, Sec. III-D projection (Fig. 9)
 *  - this file is bookkeeping only, a line-by-line transcription of cpmodel.gait.GaitPlan
 *    (footholds, end-of-step CPs by offset or backward recursion, support polygons = foot
 *    rectangle or convex hull of both feet, phase lookup with TIME_EPS, swing-foot blend) and
 *    of cpmodel.controllers.CapturePointController.targets/step (which target and which dT
 *    at time t). The same IEEE operations in the same order as the Python code, so the
 *    results agree to round-off.
 *
 * The plan is built once when initialization ends (one allocation); fmi2DoStep allocates
 * nothing.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cpw_functions.h"
#include "fmi2_cosim.h"

#define TIME_EPS 1e-9      /* [s] cpmodel.gait.TIME_EPS */
#define MAX_VERTICES 8     /* cpmodel.polygon.MAX_VERTICES */
#define POLY_EPS 1e-12     /* cpmodel.polygon._EPS */
#define MAX_STEPS 100000   /* native limit on n_steps (memory: ~300 bytes per step) */
#define SUPPORT_DOUBLE 0
#define SUPPORT_LEFT 1
#define SUPPORT_RIGHT 2

/* Python's max(a, b) / min(a, b) for floats (first argument wins ties, NaN propagates as
 * in CPython's builtins) */
#define PYMAX(a, b) ((b) > (a) ? (b) : (a))
#define PYMIN(a, b) ((b) < (a) ? (b) : (a))

typedef struct {
    int n; /* number of phases (n_steps + 2) */
    int mode, cpt_reference;
    double omega, dT, dT_min, swing_height;
    double *block; /* the one allocation holding the per-phase arrays */
    double *t0, *dur, *nv;
    double *cp0, *eos, *zmp;       /* (2 per phase) */
    double *fls, *fle, *frs, *fre; /* feet at phase start/end (2 per phase) */
    double *verts;                 /* padded polygon, 2 x MAX_VERTICES column-major */
    int *support;
    /* CasADi work arrays */
    const casadi_real *arg[CPW_SZ_ARG];
    casadi_real *res[CPW_SZ_RES];
    casadi_int iw[CPW_SZ_IW + 1];
    casadi_real w[CPW_SZ_W + 1];
} ctrl_t;

const size_t cpw_model_private_bytes = sizeof(ctrl_t);
const size_t cpw_model_state_bytes = 0; /* stateless: the phase follows from the time */

static const int INPUTS[6] = {VR_com_x, VR_com_y, VR_com_vx, VR_com_vy, VR_zmp_x, VR_zmp_y};

/* ====================================================================== polygons */

static double cross3(const double *o, const double *a, const double *b) {
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}

/* cpmodel.polygon.rectangle (yaw = 0): CCW from the rear right corner */
static void rectangle(const double *c, double length, double width, double *out) {
    double hx = 0.5 * length, hy = 0.5 * width;
    const double local[4][2] = {{-hx, -hy}, {hx, -hy}, {hx, hy}, {-hx, hy}};
    int j;
    for (j = 0; j < 4; ++j) {
        out[2 * j] = local[j][0] + c[0];
        out[2 * j + 1] = local[j][1] + c[1];
    }
}

static int lex_less(const double *a, const double *b) {
    return a[0] < b[0] || (a[0] == b[0] && a[1] < b[1]);
}

/* cpmodel.polygon.normalize_polygon for a CCW convex input: drop repeated and collinear
 * vertices (same tolerances, same deletion order). In place; returns the vertex count. */
static int normalize(double *p, int k) {
    double scale = 1.0, tol, q[2 * 2 * MAX_VERTICES];
    int i, j, m = 0, changed;
    for (i = 0; i < 2 * k; ++i) scale = PYMAX(scale, fabs(p[i]));
    for (i = 0; i < k; ++i) {
        int prev = (i + k - 1) % k;
        double dx = p[2 * i] - p[2 * prev], dy = p[2 * i + 1] - p[2 * prev + 1];
        if (sqrt(dx * dx + dy * dy) > 1e-12 * scale) {
            q[2 * m] = p[2 * i];
            q[2 * m + 1] = p[2 * i + 1];
            ++m;
        }
    }
    tol = POLY_EPS * scale * scale;
    changed = 1;
    while (changed && m >= 3) {
        changed = 0;
        for (i = 0; i < m; ++i) {
            int prev = (i + m - 1) % m, next = (i + 1) % m;
            if (fabs(cross3(q + 2 * prev, q + 2 * i, q + 2 * next)) <= tol) {
                for (j = i; j < m - 1; ++j) {
                    q[2 * j] = q[2 * j + 2];
                    q[2 * j + 1] = q[2 * j + 3];
                }
                --m;
                changed = 1;
                break;
            }
        }
    }
    memcpy(p, q, sizeof(double) * 2 * (size_t)m);
    return m;
}

/* cpmodel.polygon.convex_hull of the two foot rectangles (Andrew's monotone chain) */
static int double_hull(const double *lf, const double *rf, double length, double width,
                       double *out) {
    double pts[16], tmp[2], hull[2 * 2 * MAX_VERTICES];
    int n = 8, i, j, m, h = 0, lower_n, base;
    rectangle(lf, length, width, pts);
    rectangle(rf, length, width, pts + 8);
    for (i = 1; i < n; ++i) /* sort rows lexicographically (np.unique + lexsort) */
        for (j = i; j > 0 && lex_less(pts + 2 * j, pts + 2 * (j - 1)); --j) {
            memcpy(tmp, pts + 2 * j, sizeof tmp);
            memcpy(pts + 2 * j, pts + 2 * (j - 1), sizeof tmp);
            memcpy(pts + 2 * (j - 1), tmp, sizeof tmp);
        }
    for (i = 1, m = 1; i < n; ++i) /* drop exact duplicates */
        if (pts[2 * i] != pts[2 * (m - 1)] || pts[2 * i + 1] != pts[2 * (m - 1) + 1]) {
            pts[2 * m] = pts[2 * i];
            pts[2 * m + 1] = pts[2 * i + 1];
            ++m;
        }
    /* lower half */
    for (i = 0; i < m; ++i) {
        while (h >= 2 && cross3(hull + 2 * (h - 2), hull + 2 * (h - 1), pts + 2 * i) <= POLY_EPS)
            --h;
        hull[2 * h] = pts[2 * i];
        hull[2 * h + 1] = pts[2 * i + 1];
        ++h;
    }
    lower_n = h - 1; /* lower[:-1] */
    /* upper half on the reversed points, appended after lower[:-1] */
    base = lower_n;
    h = 0;
    for (i = m - 1; i >= 0; --i) {
        double *u = hull + 2 * base;
        while (h >= 2 && cross3(u + 2 * (h - 2), u + 2 * (h - 1), pts + 2 * i) <= POLY_EPS) --h;
        u[2 * h] = pts[2 * i];
        u[2 * h + 1] = pts[2 * i + 1];
        ++h;
    }
    m = lower_n + h - 1; /* + upper[:-1] */
    memcpy(out, hull, sizeof(double) * 2 * (size_t)m);
    return normalize(out, m);
}

/* cpmodel.polygon._margin: signed distance of p to a CCW polygon (> 0 inside) */
static double margin(const double *p, const double *poly, int k) {
    double dmax = -INFINITY, dist = INFINITY;
    int i, inside = 1;
    for (i = 0; i < k; ++i) {
        const double *a = poly + 2 * i, *b = poly + 2 * ((i + 1) % k);
        double e0 = b[0] - a[0], e1 = b[1] - a[1];
        double len = sqrt(e0 * e0 + e1 * e1);
        double d = (p[0] - a[0]) * (e1 / len) + (p[1] - a[1]) * (-e0 / len);
        double t = ((p[0] - a[0]) * e0 + (p[1] - a[1]) * e1) / (len * len);
        double cx, cy;
        if (!(d <= 0.0)) inside = 0;
        dmax = PYMAX(dmax, d);
        t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
        cx = p[0] - (a[0] + t * e0);
        cy = p[1] - (a[1] + t * e1);
        dist = PYMIN(dist, sqrt(cx * cx + cy * cy));
    }
    return inside ? -dmax : -dist;
}

/* ====================================================================== generated calls */

static void ideal_zmp_eval(ctrl_t *m, const double *c0, const double *c1, double T, double *out) {
    m->arg[0] = c0;
    m->arg[1] = c1;
    m->arg[2] = &m->omega;
    m->arg[3] = &T;
    m->res[0] = out;
    ideal_zmp(m->arg, m->res, m->iw, m->w, 0);
}

/* _cp_ref_at(k, tau): eq. (13) in phase k; the final (standing) phase is constant */
static void cp_ref_at(ctrl_t *m, int k, double tau, double *out) {
    if (k == m->n - 1) {
        out[0] = m->cp0[2 * k];
        out[1] = m->cp0[2 * k + 1];
        return;
    }
    m->arg[0] = m->cp0 + 2 * k;
    m->arg[1] = m->zmp + 2 * k;
    m->arg[2] = &m->omega;
    m->arg[3] = &tau;
    m->res[0] = out;
    cp_solution(m->arg, m->res, m->iw, m->w, 0);
}

static int phase_of(const ctrl_t *m, double t) {
    /* bisect.bisect_right(t_starts, t + TIME_EPS) - 1, clipped to the phases */
    double x = t + TIME_EPS;
    int lo = 0, hi = m->n, k;
    while (lo < hi) {
        int mid = (lo + hi) / 2;
        if (x < m->t0[mid])
            hi = mid;
        else
            lo = mid + 1;
    }
    k = lo - 1;
    return k < 0 ? 0 : (k > m->n - 1 ? m->n - 1 : k);
}

static double clipped_tau(const ctrl_t *m, int k, double t) {
    double tau = PYMAX(t - m->t0[k], 0.0);
    return PYMIN(tau, m->dur[k]);
}

/* ====================================================================== plan */

static void release_plan(cpw_instance *c) {
    ctrl_t *m = (ctrl_t *)c->model;
    cpw_free(c, m->block);
    cpw_free(c, m->support);
    m->block = NULL;
    m->support = NULL;
    m->n = 0;
}

void cpw_model_release(cpw_instance *c) { release_plan(c); }

/* GaitParameters.__post_init__ + fmu._slave_common.gait_parameters + the controller's own
 * checks, in the same order and with the same messages */
static int validate(const cpw_instance *c, char *err, size_t n) {
    static const char *const FINITE[] = {"step_length", "step_width", "step_time",
                                         "foot_length", "foot_width", "com_height",
                                         "gravity", "initial_ds_time", "final_ds_time",
                                         "swing_height"};
    static const int FINITE_VR[] = {VR_step_length, VR_step_width, VR_step_time,
                                    VR_foot_length, VR_foot_width, VR_com_height,
                                    VR_gravity, VR_initial_ds_time, VR_final_ds_time,
                                    VR_swing_height};
    static const char *const POSITIVE[] = {"step_width", "step_time", "foot_length",
                                           "foot_width", "com_height", "gravity",
                                           "initial_ds_time", "final_ds_time", "dT", "dT_min"};
    static const int POSITIVE_VR[] = {VR_step_width, VR_step_time, VR_foot_length,
                                      VR_foot_width, VR_com_height, VR_gravity,
                                      VR_initial_ds_time, VR_final_ds_time, VR_dT, VR_dT_min};
    static const char *const POSITIVE_UNIT[] = {"m", "s", "m", "m", "m", "m/s^2",
                                                "s", "s", "s", "s"};
    static const char *const DURATIONS[] = {"step_time", "initial_ds_time", "final_ds_time"};
    static const int DURATIONS_VR[] = {VR_step_time, VR_initial_ds_time, VR_final_ds_time};
    const double *r = c->r;
    char allowed[96];
    size_t k;
    if (c->i[VR_eos_method] != 0 && c->i[VR_eos_method] != 1) {
        cpw_param_error_int(err, n, "eos_method", c->i[VR_eos_method],
                            "0 (offset) or 1 (recursion)");
        return 1;
    }
    if (c->i[VR_n_steps] < 0) {
        cpw_param_error_int(err, n, "n_steps", c->i[VR_n_steps], ">= 0");
        return 1;
    }
    if (c->i[VR_n_steps] > MAX_STEPS) {
        cpw_param_error_int(err, n, "n_steps", c->i[VR_n_steps], "<= 100000 (native FMU limit)");
        return 1;
    }
    for (k = 0; k < sizeof FINITE_VR / sizeof FINITE_VR[0]; ++k)
        if (cpw_check_finite(r[FINITE_VR[k]], FINITE[k], err, n)) return 1;
    for (k = 0; k < sizeof POSITIVE_VR / sizeof POSITIVE_VR[0]; ++k)
        if (cpw_check_positive(r[POSITIVE_VR[k]], POSITIVE[k], POSITIVE_UNIT[k], err, n))
            return 1;
    if (!(r[VR_swing_height] >= 0.0)) {
        cpw_param_error(err, n, "swing_height", r[VR_swing_height], ">= 0 m", NULL);
        return 1;
    }
    if (r[VR_step_width] <= r[VR_foot_width]) {
        snprintf(allowed, sizeof allowed, "> foot_width = %g m", r[VR_foot_width]);
        cpw_param_error(err, n, "step_width", r[VR_step_width], allowed, "the feet would overlap");
        return 1;
    }
    if (fabs(r[VR_step_length]) >= 1.5) {
        cpw_param_error(err, n, "step_length", r[VR_step_length], "in (-1.5, 1.5) m", NULL);
        return 1;
    }
    for (k = 0; k < 3; ++k)
        if (r[DURATIONS_VR[k]] <= r[VR_dT_min]) {
            snprintf(allowed, sizeof allowed, "> dT_min = %g s", r[VR_dT_min]);
            cpw_param_error(err, n, DURATIONS[k], r[DURATIONS_VR[k]], allowed,
                            "CPS needs time to saturate dT");
            return 1;
        }
    return 0;
}

/* repr() of the GaitParameters of the FMU's parameters, shortened as cpmodel.errors._short
 * does (77 characters + "...") */
static void gait_repr(const cpw_instance *c, char *out, size_t n) {
    static const int VRS[] = {VR_step_length, VR_step_width, VR_step_time, VR_foot_length,
                              VR_foot_width, VR_com_height, VR_gravity, VR_initial_ds_time,
                              VR_final_ds_time, VR_dT, VR_dT_min, VR_swing_height};
    static const char *const NAMES[] = {"step_length", "step_width", "step_time",
                                        "foot_length", "foot_width", "com_height", "gravity",
                                        "initial_ds_time", "final_ds_time", "dT", "dT_min",
                                        "swing_height"};
    char text[1024], v[48];
    size_t k, len;
    snprintf(text, sizeof text, "GaitParameters(n_steps=%d", c->i[VR_n_steps]);
    for (k = 0; k < sizeof VRS / sizeof VRS[0]; ++k) {
        len = strlen(text);
        snprintf(text + len, sizeof text - len, ", %s=%s", NAMES[k],
                 cpw_repr(c->r[VRS[k]], v, sizeof v));
    }
    len = strlen(text);
    snprintf(text + len, sizeof text - len,
             ", first_swing='right', eos_method='%s', cp_offset=(0.01, 0.01), "
             "zmp_anchor_offset=(0.0, 0.0))", c->i[VR_eos_method] ? "recursion" : "offset");
    if (strlen(text) > 80) strcpy(text + 77, "...");
    snprintf(out, n, "%s", text);
}

int cpw_model_build(cpw_instance *c, char *err, size_t nerr) {
    ctrl_t *m = (ctrl_t *)c->model;
    const double *r = c->r;
    int n_steps, n, i, swing_right = 1, worst = -1;
    double half, L, w, lf[2], rf[2], com0[2], rest[2], worst_margin = INFINITY;
    double *feet; /* feet[i] = (lf_x, lf_y, rf_x, rf_y) before phase i+1, i = 0..n_steps */
    int *stance_left;
    double *eos, *stance;
    static const double CP_OFFSET[2] = {0.01, 0.01};        /* GaitParameters default */
    static const double ZMP_ANCHOR_OFFSET[2] = {0.0, 0.0};  /* GaitParameters default */

    release_plan(c);
    if (validate(c, err, nerr)) return 1;
    if (c->i[VR_mode] != 0 && c->i[VR_mode] != 1) {
        cpw_param_error_int(err, nerr, "mode", c->i[VR_mode], "0 (CPT) or 1 (CPS)");
        return 1;
    }
    if (c->i[VR_cpt_reference] != 0 && c->i[VR_cpt_reference] != 1) {
        cpw_param_error_int(err, nerr, "cpt_reference", c->i[VR_cpt_reference],
                            "0 (next phase) or 1 (extrapolate)");
        return 1;
    }
    n_steps = c->i[VR_n_steps];
    n = n_steps + 2;
    m->n = n;
    m->mode = c->i[VR_mode];
    m->cpt_reference = c->i[VR_cpt_reference];
    m->omega = sqrt(r[VR_gravity] / r[VR_com_height]);
    m->dT = r[VR_dT];
    m->dT_min = r[VR_dT_min];
    m->swing_height = r[VR_swing_height];
    w = m->omega;
    L = r[VR_step_length];

    /* per phase: t0, dur, nv (3) + cp0, eos, zmp, fls, fle, frs, fre (14) + verts (16);
     * scratch: feet (4 (n_steps + 1)), eos (2 (n_steps + 1)), stance (2 n_steps) */
    m->block = (double *)cpw_calloc(c, (size_t)n * 33 + (size_t)(n_steps + 1) * 6 +
                                           (size_t)n_steps * 2 + 2, sizeof(double));
    m->support = (int *)cpw_calloc(c, (size_t)n + (size_t)n_steps + 1, sizeof(int));
    if (m->block == NULL || m->support == NULL) {
        release_plan(c);
        snprintf(err, nerr, "`n_steps` = %d needs more memory than the importer provides",
                 n_steps);
        return 1;
    }
    m->t0 = m->block;
    m->dur = m->t0 + n;
    m->nv = m->dur + n;
    m->cp0 = m->nv + n;
    m->eos = m->cp0 + 2 * n;
    m->zmp = m->eos + 2 * n;
    m->fls = m->zmp + 2 * n;
    m->fle = m->fls + 2 * n;
    m->frs = m->fle + 2 * n;
    m->fre = m->frs + 2 * n;
    m->verts = m->fre + 2 * n;
    feet = m->verts + 2 * MAX_VERTICES * n;
    eos = feet + 4 * (n_steps + 1);
    stance = eos + 2 * (n_steps + 1);
    stance_left = m->support + n;

    /* footholds (GaitPlan.from_parameters) */
    half = 0.5 * r[VR_step_width];
    lf[0] = 0.0, lf[1] = half;
    rf[0] = 0.0, rf[1] = -half;
    com0[0] = 0.5 * (lf[0] + rf[0]);
    com0[1] = 0.5 * (lf[1] + rf[1]);
    feet[0] = lf[0], feet[1] = lf[1], feet[2] = rf[0], feet[3] = rf[1];
    for (i = 1; i <= n_steps; ++i) { /* first_swing = "right" */
        double *prev = feet + 4 * (i - 1), *cur = feet + 4 * i;
        memcpy(cur, prev, 4 * sizeof(double));
        if (swing_right) {
            cur[2] = (double)i * L;
            cur[3] = -half;
            stance_left[i - 1] = 1;
        } else {
            cur[0] = (double)i * L;
            cur[1] = half;
            stance_left[i - 1] = 0;
        }
        swing_right = !swing_right;
    }
    rest[0] = 0.5 * (feet[4 * n_steps] + feet[4 * n_steps + 2]);
    rest[1] = 0.5 * (feet[4 * n_steps + 1] + feet[4 * n_steps + 3]);
    for (i = 1; i <= n_steps; ++i) { /* stance ankle of step i */
        const double *f = feet + 4 * (i - 1) + (stance_left[i - 1] ? 0 : 2);
        stance[2 * (i - 1)] = f[0];
        stance[2 * (i - 1) + 1] = f[1];
    }

    /* end-of-step CPs */
    if (n_steps == 0) {
        eos[0] = rest[0], eos[1] = rest[1];
    } else if (c->i[VR_eos_method] == 0) { /* offset */
        for (i = 0; i < n_steps; ++i) {
            double inward = stance_left[i] ? -1.0 : 1.0;
            eos[2 * i] = stance[2 * i] + CP_OFFSET[0];
            eos[2 * i + 1] = stance[2 * i + 1] + inward * CP_OFFSET[1];
        }
        eos[2 * n_steps] = rest[0], eos[2 * n_steps + 1] = rest[1];
    } else { /* backward recursion to the ZMP anchors */
        double decay = exp(-w * r[VR_step_time]);
        eos[2 * n_steps] = rest[0], eos[2 * n_steps + 1] = rest[1];
        for (i = n_steps; i >= 1; --i) {
            double inward = stance_left[i - 1] ? -1.0 : 1.0;
            double ax = stance[2 * (i - 1)] + ZMP_ANCHOR_OFFSET[0];
            double ay = stance[2 * (i - 1) + 1] + inward * ZMP_ANCHOR_OFFSET[1];
            eos[2 * (i - 1)] = ax + decay * (eos[2 * i] - ax);
            eos[2 * (i - 1) + 1] = ay + decay * (eos[2 * i + 1] - ay);
        }
    }

    /* phases */
    {
        double t = 0.0, poly[2 * 2 * MAX_VERTICES];
        for (i = 0; i < n; ++i) {
            const double *fs, *fe, *c0, *c1;
            int k, j;
            if (i == 0) {
                m->support[i] = SUPPORT_DOUBLE;
                m->dur[i] = r[VR_initial_ds_time];
                fs = fe = feet;
                k = double_hull(fs, fs + 2, r[VR_foot_length], r[VR_foot_width], poly);
                c0 = com0;
                c1 = eos;
            } else if (i <= n_steps) {
                m->support[i] = stance_left[i - 1] ? SUPPORT_LEFT : SUPPORT_RIGHT;
                m->dur[i] = r[VR_step_time];
                fs = feet + 4 * (i - 1);
                fe = feet + 4 * i;
                rectangle(stance + 2 * (i - 1), r[VR_foot_length], r[VR_foot_width], poly);
                k = 4;
                c0 = eos + 2 * (i - 1);
                c1 = eos + 2 * i;
            } else {
                m->support[i] = SUPPORT_DOUBLE;
                m->dur[i] = r[VR_final_ds_time];
                fs = fe = feet + 4 * n_steps;
                k = double_hull(fs, fs + 2, r[VR_foot_length], r[VR_foot_width], poly);
                c0 = c1 = rest;
            }
            m->t0[i] = t;
            t += m->dur[i];
            m->cp0[2 * i] = c0[0], m->cp0[2 * i + 1] = c0[1];
            m->eos[2 * i] = c1[0], m->eos[2 * i + 1] = c1[1];
            if (i <= n_steps) {
                ideal_zmp_eval(m, c0, c1, m->dur[i], m->zmp + 2 * i);
            } else {
                m->zmp[2 * i] = rest[0], m->zmp[2 * i + 1] = rest[1];
            }
            m->fls[2 * i] = fs[0], m->fls[2 * i + 1] = fs[1];
            m->frs[2 * i] = fs[2], m->frs[2 * i + 1] = fs[3];
            m->fle[2 * i] = fe[0], m->fle[2 * i + 1] = fe[1];
            m->fre[2 * i] = fe[2], m->fre[2 * i + 1] = fe[3];
            /* pad_polygon: repeat the last vertex */
            for (j = 0; j < MAX_VERTICES; ++j) {
                int src = j < k ? j : k - 1;
                m->verts[2 * MAX_VERTICES * i + 2 * j] = poly[2 * src];
                m->verts[2 * MAX_VERTICES * i + 2 * j + 1] = poly[2 * src + 1];
            }
            m->nv[i] = (double)k;
            {
                double mg = margin(m->zmp + 2 * i, poly, k);
                if (mg < worst_margin) worst_margin = mg, worst = i;
            }
        }
    }
    if (worst_margin < 0.0) { /* require_feasible */
        char zx[48], zy[48], params[96];
        gait_repr(c, params, sizeof params);
        snprintf(err, nerr,
                 "`params` must be a plan whose ideal ZMP stays inside the support polygons, "
                 "got %s (phase %d ideal ZMP [%s, %s] is %.4f m outside)",
                 params, worst, cpw_repr(m->zmp[2 * worst], zx, sizeof zx),
                 cpw_repr(m->zmp[2 * worst + 1], zy, sizeof zy), -worst_margin);
        release_plan(c);
        return 1;
    }
    return 0;
}

/* ====================================================================== stepping */

static int compute(cpw_instance *c, double t) {
    ctrl_t *m = (ctrl_t *)c->model;
    double com[2], vel[2], cp_des[2], cp_ref[2], dT, out_cp[2], p_d[2], p_p[2], pcase;
    double s, lift, h, fl[3], fr[3], vals[17];
    char v[48];
    int k, j;
    const double *a, *b;
    if (!isfinite(t)) {
        cpw_log_error(c, "%s: the communication time must be finite, got %s; step refused",
                      CPW_MODEL_NAME, cpw_repr(t, v, sizeof v));
        return 1;
    }
    if (cpw_reject_nonfinite(c, t, INPUTS, 6)) return 1;
    com[0] = c->r[VR_com_x], com[1] = c->r[VR_com_y];
    vel[0] = c->r[VR_com_vx], vel[1] = c->r[VR_com_vy];

    /* targets (CapturePointController.targets) */
    k = phase_of(m, t);
    cp_ref_at(m, k, clipped_tau(m, k, t), cp_ref);
    if (m->mode == 0) { /* CPT */
        dT = m->dT;
        if (m->cpt_reference == 0) { /* NEXT_PHASE: xi_ref(t + dT) of the plan */
            double t2 = t + m->dT;
            int k2 = phase_of(m, t2);
            cp_ref_at(m, k2, clipped_tau(m, k2, t2), cp_des);
        } else { /* EXTRAPOLATE the current phase's exponential */
            cp_ref_at(m, k, PYMAX(t - m->t0[k], 0.0) + m->dT, cp_des);
        }
    } else { /* CPS */
        cp_des[0] = m->eos[2 * k], cp_des[1] = m->eos[2 * k + 1];
        if (k == m->n - 1) { /* final standing phase: no deadline, keep dT_min */
            dT = m->dT_min;
        } else {
            double tau = PYMAX(t - m->t0[k], 0.0);
            m->arg[0] = &tau;
            m->arg[1] = m->dur + k;
            m->arg[2] = &m->dT_min;
            m->res[0] = &dT;
            cps_dT(m->arg, m->res, m->iw, m->w, 0);
        }
    }

    /* eqs. (7), (12), projection */
    m->arg[0] = com;
    m->arg[1] = vel;
    m->arg[2] = cp_des;
    m->arg[3] = &dT;
    m->arg[4] = &m->omega;
    m->arg[5] = m->verts + 2 * MAX_VERTICES * k;
    m->arg[6] = m->nv + k;
    m->res[0] = out_cp;
    m->res[1] = p_d;
    m->res[2] = p_p;
    m->res[3] = &pcase;
    cp_controller_step(m->arg, m->res, m->iw, m->w, 0);

    /* planned feet (GaitPlan.feet_at) */
    s = PYMAX((t - m->t0[k]) / m->dur[k], 0.0);
    s = PYMIN(s, 1.0);
    h = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    lift = m->swing_height * 64.0 * pow(s, 3.0) * pow(1.0 - s, 3.0);
    a = m->fls + 2 * k, b = m->fle + 2 * k;
    fl[0] = a[0] + h * (b[0] - a[0]);
    fl[1] = a[1] + h * (b[1] - a[1]);
    fl[2] = m->support[k] == SUPPORT_RIGHT ? lift : 0.0;
    a = m->frs + 2 * k, b = m->fre + 2 * k;
    fr[0] = a[0] + h * (b[0] - a[0]);
    fr[1] = a[1] + h * (b[1] - a[1]);
    fr[2] = m->support[k] == SUPPORT_LEFT ? lift : 0.0;

    vals[0] = p_p[0], vals[1] = p_p[1], vals[2] = p_d[0], vals[3] = p_d[1];
    vals[4] = out_cp[0], vals[5] = out_cp[1], vals[6] = cp_des[0], vals[7] = cp_des[1];
    vals[8] = cp_ref[0], vals[9] = cp_ref[1], vals[10] = dT;
    for (j = 0; j < 3; ++j) vals[11 + j] = fl[j], vals[14 + j] = fr[j];
    for (j = 0; j < 17; ++j)
        if (!isfinite(vals[j])) {
            cpw_log_error(c, "%s: the step at t = %s s produced non-finite outputs; step "
                          "refused, outputs kept", CPW_MODEL_NAME, cpw_repr(t, v, sizeof v));
            return 1;
        }
    c->r[VR_zmp_cmd_x] = vals[0], c->r[VR_zmp_cmd_y] = vals[1];
    c->r[VR_zmp_des_x] = vals[2], c->r[VR_zmp_des_y] = vals[3];
    c->r[VR_cp_x] = vals[4], c->r[VR_cp_y] = vals[5];
    c->r[VR_cp_des_x] = vals[6], c->r[VR_cp_des_y] = vals[7];
    c->r[VR_cp_ref_x] = vals[8], c->r[VR_cp_ref_y] = vals[9];
    c->r[VR_dT_now] = vals[10];
    c->r[VR_foot_left_x] = fl[0], c->r[VR_foot_left_y] = fl[1], c->r[VR_foot_left_z] = fl[2];
    c->r[VR_foot_right_x] = fr[0], c->r[VR_foot_right_y] = fr[1], c->r[VR_foot_right_z] = fr[2];
    c->i[VR_support] = m->support[k];
    c->i[VR_step_index] = k;
    c->i[VR_walking_done] = k == m->n - 1;
    c->i[VR_projection_case] = (int)lround(pcase);
    c->time = t;
    return 0;
}

int cpw_model_publish_initial(cpw_instance *c) { return compute(c, c->start_time); }

int cpw_model_step(cpw_instance *c, double t, double h) {
    (void)h; /* a sampled-data controller: outputs from the inputs at t, held over the step */
    return compute(c, t);
}

void cpw_model_save(const cpw_instance *c, void *blob) {
    (void)c;
    (void)blob;
}

void cpw_model_restore(cpw_instance *c, const void *blob) {
    (void)c;
    (void)blob;
}
