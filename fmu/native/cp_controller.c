/*
 * cpwalk native FMU model "CapturePointController" (CPT / CPS), FMI 2.0 and 3.0 co-simulation.
 *
 * The controller is the discrete-time system (x+, y) = F(x, u, p) of cpmodel.cp_system,
 * generated as C by CasADi (cpw_functions.c):
 *   straight_plan_phase  (j, p) -> record: row j of the straight plan's table
 *   cp_plan_init     (records, p) -> x0: the plan state at the start (window of phases,
 *                    end-of-step CPs, ideal ZMPs, support polygon)
 *   cp_plan_advance  (x, next_record, p) -> x': the plan window shifted by one phase (used
 *                    here only to check the whole plan's feasibility when initialization ends)
 *   cp_controller    (x, t, com, com_vel, p, next_record) -> (x', outputs): one control
 *                    period
 *   cp_state_hold    (x, t, p) -> 1 if the period neither advances the plan nor adjusts a
 *                    step: cp_controller's x' is then x, and its outputs are
 *   cp_control_output (x, t, com, com_vel, p) -> outputs, which a plain period calls alone
 *                    (no copy of the state; the same numbers, tested bit for bit)
 *   cp_touchdown_due (x, t, contact, p) -> (due, duration), cp_retime (x, duration, p) -> x':
 *                    with contact_timing on, the touchdown rule of the step timing (inputs
 *                    contact_left/right) and, when due, the state with the new duration, applied
 *                    before the period (cp_touchdown of cpmodel.cp_system; CapturePointController
 *                    only, not the preview model)
 * This file is FMI bookkeeping only: it validates the parameters with the code generated from
 * the parameter table (cpw_params.c), gathers the parameter vector p from the variables
 * (generated index table CPW_P_*), keeps x (the FMU's dynamic state, saved and restored with
 * the FMU state), calls the generated Functions and writes their outputs to the variables.
 * The plan is a table of phase records (cpmodel.cp_system: the host feeds row
 * min(k + CPW_WINDOW, n_rows - 1) as next_record), filled when initialization ends from the
 * generated straight_plan_phase, or, when the String parameter `footsteps` holds a footstep
 * plan (JSON), by the strict parser cpw_footsteps.c (data input: it copies the plan's numbers
 * into the table) and checked step by step with the generated footstep_rules (this file only
 * reports the first negative margin). No equation, no plan arithmetic and no validation rule
 * is written here.
 *
 * preview_controller.c (the native PreviewController) includes this file, with its cpw_model_*
 * interface renamed, for the same plan: nothing here may assume the CP law's parameters exist
 * as variables (they are read from p, which holds the table defaults for a model without them).
 *
 * Worst-case period (issue 10: <= 10 µs per fmi2DoStep): when initialization ends, warm_up
 * runs every kind of period once on scratch memory (no state, output or variable changes), so
 * the first step, the first adjusted period and the first double support do not pay for the
 * first execution of their code; and on Linux each period prefetches CPW_KEEP_WARM_LINES
 * cache lines of this library's code segment in turn (keep_warm), so that the code of the
 * rare periods stays in the last-level cache while the plant runs between the calls. Neither
 * changes a number (the generated Functions are pure).
 *
 * doStep(t, h) runs one control period at t (the outputs are computed from the inputs at
 * t and held over the step): the control period is the communication step, whatever h is;
 * the plan advances at most one phase per period, so a step whose t is past the end of the
 * next phase too (h longer than a phase) is refused with an error status.
 */
#if !defined(CPW_NO_WARM_UP) && defined(__linux__)
#define _GNU_SOURCE /* dl_iterate_phdr: the FMU's own code segment (keep_warm) */
#include <link.h>
#define CPW_KEEP_WARM 1
#endif
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cpw_footsteps.h"
#include "cpw_functions.h"
#include "cpw_params.h"
#include "cpw_core.h"

typedef struct {
    double p[CPW_P_COUNT];     /* parameter vector of cp_controller */
    double x[CPW_STATE_SIZE];  /* controller state */
    double xn[CPW_STATE_SIZE]; /* next state (written by the generated code) */
    double xt[CPW_STATE_SIZE]; /* the state after the touchdown rule (contact_timing) */
    double *rows;              /* the plan table: n_rows x CPW_RECORD_SIZE (cpw_calloc) */
    int n_rows;
    const casadi_real *arg[CPW_SZ_ARG];
    casadi_real *res[CPW_SZ_RES];
    casadi_int iw[CPW_SZ_IW + 1];
    casadi_real w[CPW_SZ_W + 1];
    const char *text_lo, *text_hi, *text_pos; /* keep_warm: this library's code segment */
} ctrl_t;

const size_t cpw_model_private_bytes = sizeof(ctrl_t);
const size_t cpw_model_state_bytes = sizeof(double) * CPW_STATE_SIZE;

static const int INPUTS[6] = {VR_com_x, VR_com_y, VR_com_vx, VR_com_vy, VR_zmp_x, VR_zmp_y};

void cpw_model_release(cpw_instance *c) {
    ctrl_t *m = (ctrl_t *)c->model;
    if (m != NULL && m->rows != NULL) cpw_free(c, m->rows);
    if (m != NULL) m->rows = NULL, m->n_rows = 0;
}

/* row min(k + CPW_WINDOW, n_rows - 1) of the table (cpmodel.cp_system.plan_row_index) */
static const double *plan_row(const ctrl_t *m, double k) {
    int r = (int)k + CPW_WINDOW;
    return m->rows + (size_t)CPW_RECORD_SIZE * (size_t)(r < m->n_rows ? r : m->n_rows - 1);
}

/* p from the variables, in the order of cpmodel.cp_system.PARAMETER_NAMES */
static void gather_parameters(const cpw_instance *c, double *p) {
    static const int KIND[CPW_P_COUNT] = CPW_P_KIND;
    static const int VR[CPW_P_COUNT] = CPW_P_VR;
    static const double DEFAULT[CPW_P_COUNT] = CPW_P_DEFAULT;
    int k;
    for (k = 0; k < CPW_P_COUNT; ++k)
        p[k] = KIND[k] == 0 ? c->r[VR[k]] : (KIND[k] == 1 ? (double)c->i[VR[k]] : DEFAULT[k]);
}

static void plan_init(ctrl_t *m, double *x) {
    double window[CPW_WINDOW * CPW_RECORD_SIZE];
    int j, r;
    for (j = 0; j < CPW_WINDOW; ++j) {
        r = j < m->n_rows ? j : m->n_rows - 1;
        memcpy(window + CPW_RECORD_SIZE * j, m->rows + (size_t)CPW_RECORD_SIZE * r,
               sizeof(double) * CPW_RECORD_SIZE);
    }
    m->arg[0] = window;
    m->arg[1] = m->p;
    m->res[0] = x;
    cp_plan_init(m->arg, m->res, m->iw, m->w, 0);
}

static void plan_advance(ctrl_t *m, const double *x, double *x_next) {
    m->arg[0] = x;
    m->arg[1] = plan_row(m, x[0]);
    m->arg[2] = m->p;
    m->res[0] = x_next;
    cp_plan_advance(m->arg, m->res, m->iw, m->w, 0);
}

/* the footstep plan of the `footsteps` text: parse (count, then fill), then the generated
 * rules per single-support row j (stance = the support foot at j, swing before = the swing
 * foot at j - 1, after = at j); messages name the step as cpmodel.footsteps does */
static int footstep_table(cpw_instance *c, ctrl_t *m, const char *text, char *err,
                          size_t nerr) {
    static const int LIMIT_VRS[] = CPW_FS_LIMIT_VRS;
    static const char *const RULES[CPW_FS_N_RULES] = CPW_FS_RULE_NAMES;
    cpw_footstep_defaults d;
    double limits[sizeof LIMIT_VRS / sizeof LIMIT_VRS[0]], out[6 + CPW_FS_N_RULES];
    double swing_left, step_time;
    const double *row, *prev, *stance, *before, *after;
    int j, k, step = -1, n = 0;
    char msg[CPW_MSG_LEN / 2], v[48];
    d.step_width = c->r[VR_step_width];
    d.step_time = c->r[VR_step_time];
    d.swing_height = c->r[VR_swing_height];
    d.initial_ds_time = c->r[VR_initial_ds_time];
    d.final_ds_time = c->r[VR_final_ds_time];
    if (cpw_footsteps_parse(text, &d, NULL, 0, &n, msg, sizeof msg)) {
        snprintf(err, nerr, "`footsteps`: %s", msg);
        return 1;
    }
    m->rows = (double *)cpw_calloc(c, (size_t)n * CPW_RECORD_SIZE, sizeof(double));
    if (m->rows == NULL) {
        snprintf(err, nerr, "out of memory for the plan table (%d phases)", n);
        return 1;
    }
    m->n_rows = n;
    if (cpw_footsteps_parse(text, &d, m->rows, n, &n, msg, sizeof msg)) {
        snprintf(err, nerr, "`footsteps`: %s", msg);
        return 1;
    }
    /* every phase's duration: the table's range and rules of its duration parameter
     * (generated cpw_check_duration; keys as cpmodel.footsteps.check_plan) */
    for (j = 0, k = -1; j < m->n_rows; ++j) {
        int key;
        row = m->rows + (size_t)CPW_RECORD_SIZE * j;
        if (row[0] > 0.5) ++k;
        key = row[0] > 0.5 ? 0 : (j == m->n_rows - 1 ? 2 : 1);
        if (cpw_check_duration(c, key, row[1], msg, sizeof msg)) {
            char where[64];
            if (key == 0)
                snprintf(where, sizeof where, "steps[%d]", k);
            else if (key == 2)
                snprintf(where, sizeof where, "the final double support");
            else if (j == 0)
                snprintf(where, sizeof where, "the initial double support");
            else
                snprintf(where, sizeof where, "the double support before steps[%d]", k + 1);
            snprintf(err, nerr, "`footsteps`: the duration of phase %d (%s): %s", j, where, msg);
            return 1;
        }
    }
    for (k = 0; k < (int)(sizeof LIMIT_VRS / sizeof LIMIT_VRS[0]); ++k)
        limits[k] = c->r[LIMIT_VRS[k]];
    for (j = 1; j < m->n_rows; ++j) {
        row = m->rows + (size_t)CPW_RECORD_SIZE * j;
        prev = row - CPW_RECORD_SIZE;
        if (row[0] < 0.5) continue; /* double support: no step */
        ++step;
        swing_left = row[0] > 1.5 ? 1.0 : 0.0; /* support 2: the right foot stands */
        stance = swing_left > 0.5 ? row + 5 : row + 2;
        before = swing_left > 0.5 ? prev + 2 : prev + 5;
        after = swing_left > 0.5 ? row + 2 : row + 5;
        step_time = row[1];
        m->arg[0] = stance, m->arg[1] = before, m->arg[2] = after, m->arg[3] = &swing_left;
        m->arg[4] = &step_time, m->arg[5] = limits, m->arg[6] = &c->r[VR_foot_length];
        m->arg[7] = &c->r[VR_foot_width];
        for (k = 0; k < 6; ++k) m->res[k] = out + k;
        m->res[6] = out + 6;
        footstep_rules(m->arg, m->res, m->iw, m->w, 0);
        for (k = 0; k < CPW_FS_N_RULES; ++k)
            if (!(out[6 + k] >= 0.0)) {
                snprintf(err, nerr, "`footsteps`: steps[%d] violates the rule %s (margin %s; "
                         "%s foot to (%g, %g, %g))", step, RULES[k],
                         cpw_repr(out[6 + k], v, sizeof v), swing_left > 0.5 ? "left" : "right",
                         after[0], after[1], after[2]);
                return 1;
            }
    }
    return 0;
}

/* the straight plan's table, rows 0 .. n_steps + 1 (generated straight_plan_phase) */
static int straight_table(cpw_instance *c, ctrl_t *m) {
    int j;
    double phase;
    m->n_rows = c->i[VR_n_steps] + 2;
    m->rows = (double *)cpw_calloc(c, (size_t)m->n_rows * CPW_RECORD_SIZE, sizeof(double));
    if (m->rows == NULL) return 1;
    for (j = 0; j < m->n_rows; ++j) {
        phase = (double)j;
        m->arg[0] = &phase;
        m->arg[1] = m->p;
        m->res[0] = m->rows + (size_t)CPW_RECORD_SIZE * j;
        straight_plan_phase(m->arg, m->res, m->iw, m->w, 0);
    }
    return 0;
}

/* repr() of the GaitParameters of the parameter vector m->p (the FMU's parameters; a field
 * the model has no parameter for holds its default), shortened as cpmodel.errors._short does
 * (77 characters + "...") */
static void gait_repr(const ctrl_t *m, char *out, size_t n) {
    static const int IX[] = {CPW_P_IX_step_length, CPW_P_IX_step_width, CPW_P_IX_step_time,
                             CPW_P_IX_foot_length, CPW_P_IX_foot_width, CPW_P_IX_com_height,
                             CPW_P_IX_gravity, CPW_P_IX_initial_ds_time,
                             CPW_P_IX_final_ds_time, CPW_P_IX_dT, CPW_P_IX_dT_min,
                             CPW_P_IX_swing_height};
    static const char *const NAMES[] = {"step_length", "step_width", "step_time",
                                        "foot_length", "foot_width", "com_height", "gravity",
                                        "initial_ds_time", "final_ds_time", "dT", "dT_min",
                                        "swing_height"};
    char text[1024], v[48];
    size_t k, len;
    snprintf(text, sizeof text, "GaitParameters(n_steps=%d", (int)m->p[CPW_P_IX_n_steps]);
    for (k = 0; k < sizeof IX / sizeof IX[0]; ++k) {
        len = strlen(text);
        snprintf(text + len, sizeof text - len, ", %s=%s", NAMES[k],
                 cpw_repr(m->p[IX[k]], v, sizeof v));
    }
    len = strlen(text);
    /* (the rest is past the 80 characters the message keeps) */
    snprintf(text + len, sizeof text - len, ", ...)");
    if (strlen(text) > 80) strcpy(text + 77, "...");
    snprintf(out, n, "%s", text);
}

#ifdef CPW_KEEP_WARM
/* Cache lines of this library's code that each period touches (prefetch), in turn: the
 * whole code segment (about 4300 lines of 64 bytes) once every ~110 periods, so that the code
 * of the rare periods (a phase change, the first adjusted period) stays in the last-level
 * cache while the plant runs in between, instead of being fetched from main memory. */
#define CPW_KEEP_WARM_LINES 40

static int text_segment(struct dl_phdr_info *info, size_t size, void *data) {
    ctrl_t *m = (ctrl_t *)data;
    const char *self = (const char *)(size_t)&text_segment;
    int i;
    (void)size;
    for (i = 0; i < info->dlpi_phnum; ++i) {
        const ElfW(Phdr) *ph = &info->dlpi_phdr[i];
        const char *lo = (const char *)(info->dlpi_addr + ph->p_vaddr), *hi = lo + ph->p_memsz;
        if (ph->p_type == PT_LOAD && (ph->p_flags & PF_X) && self >= lo && self < hi) {
            m->text_lo = m->text_pos = lo, m->text_hi = hi;
            return 1;
        }
    }
    return 0;
}

static void keep_warm(ctrl_t *m) {
    int i;
    if (m->text_lo == NULL) return;
    for (i = 0; i < CPW_KEEP_WARM_LINES; ++i) {
        __builtin_prefetch(m->text_pos, 0, 2);
        m->text_pos += 64;
        if (m->text_pos >= m->text_hi) m->text_pos = m->text_lo;
    }
}
#endif

#ifndef CPW_NO_WARM_UP
/* A dry run of the period's code when initialization ends, on scratch memory (the state,
 * the outputs and the variables are not touched): in every phase of the plan, a period in
 * its middle with the measured CP on the reference's ZMP and one far outside the support
 * polygon (the projection's outside cases, the step adjuster when it is on), the touchdown
 * rule, and the phase change at its end. So the first real period of each kind (the first
 * step, the first adjusted period, the first double support) does not pay for the first
 * execution of its code (page mapping, instruction and data caches cold): the worst
 * fmi2DoStep of a walk is a period like the others. The generated Functions are pure, so
 * the numbers of every later period are the same with and without it. */
/* the first result into first, the others into out (a called Function writes its own
 * scratch pointers past its outputs into res, so they are set again before each call) */
static void scratch_results(ctrl_t *m, double *first, double *out) {
    int j;
    m->res[0] = first;
    for (j = 1; j < CPW_SZ_RES; ++j) m->res[j] = out;
}

static void warm_up(ctrl_t *m) {
    /* cp_state_hold, cp_control_output and cp_advance_due run in every period from the
     * first one on (cpw_model_publish_initial): only the rarer code is run here */
    double xs[CPW_STATE_SIZE], out[32];
    static const double probe_vel[2][2] = {{0.0, 0.0}, {3.0, -3.0}};
    int k, q;
    memcpy(xs, m->x, sizeof xs);
    for (k = 0; k < m->n_rows; ++k) {
        double t0 = xs[CPW_X_T_START0], t1 = xs[CPW_X_T_START1];
        double t_mid = isfinite(t1) && t1 > t0 ? 0.5 * (t0 + t1) : t0;
        double com[2] = {xs[CPW_X_ZMP], xs[CPW_X_ZMP + 1]};
#ifdef VR_contact_left
        double contact[2] = {1.0, 1.0}, due = 0.0, dur = 0.0;
#endif
        m->arg[0] = xs, m->arg[2] = com, m->arg[4] = m->p, m->arg[5] = plan_row(m, xs[0]);
        for (q = 0; q < 3; ++q) { /* mid phase twice, then the phase change at its end */
            if (q == 2 && !(k + 1 < m->n_rows && isfinite(t1))) break;
            m->arg[1] = q < 2 ? &t_mid : &t1, m->arg[3] = probe_vel[q == 1];
            scratch_results(m, m->xn, out);
            cp_controller(m->arg, m->res, m->iw, m->w, 0);
        }
#ifdef VR_contact_left
        m->arg[1] = &t_mid, m->arg[2] = contact, m->arg[3] = m->p;
        scratch_results(m, &due, out);
        m->res[1] = &dur;
        cp_touchdown_due(m->arg, m->res, m->iw, m->w, 0);
        dur = t1 - t0;
        m->arg[1] = &dur, m->arg[2] = m->p;
        scratch_results(m, m->xt, out);
        cp_retime(m->arg, m->res, m->iw, m->w, 0);
#endif
        if (k + 1 >= m->n_rows || !isfinite(t1)) break;
        plan_advance(m, xs, m->xn);
        memcpy(xs, m->xn, sizeof xs);
    }
}
#endif

int cpw_model_build(cpw_instance *c, char *err, size_t nerr) {
    ctrl_t *m = (ctrl_t *)c->model;
    int k, n_phases, worst = -1;
    double worst_margin = INFINITY, worst_zmp[2] = {0.0, 0.0};
    /* the parameter table's checks and rules (generated: cpw_params.c) */
    if (cpw_validate_parameters(c, err, nerr)) return 1;
    gather_parameters(c, m->p);
    cpw_model_release(c); /* a rebuild: the table of an earlier build */
    if (cpw_string(c, VR_footsteps)[0] != '\0') {
        if (footstep_table(c, m, cpw_string(c, VR_footsteps), err, nerr)) {
            cpw_model_release(c);
            return 1;
        }
    } else if (straight_table(c, m)) {
        snprintf(err, nerr, "out of memory for the plan table (%d phases)", m->n_rows);
        return 1;
    }
    /* feasibility (GaitPlan.from_parameters(require_feasible=True)): the ideal ZMP of every
     * phase inside its support polygon, as the generated plan state reports it */
    plan_init(m, m->x);
    n_phases = m->n_rows;
    for (k = 0; k < n_phases; ++k) {
        double margin = m->x[CPW_X_ZMP_MARGIN];
        int q;
        for (q = 0; q < CPW_STATE_SIZE; ++q)
            if (!isfinite(m->x[q])) {
                snprintf(err, nerr, "the plan cannot be realised: its state at phase %d is not "
                         "finite (a phase too long for omega = sqrt(gravity / com_height))", k);
                return 1;
            }
        if (margin < worst_margin) {
            worst_margin = margin, worst = k;
            worst_zmp[0] = m->x[CPW_X_ZMP], worst_zmp[1] = m->x[CPW_X_ZMP + 1];
        }
        if (k + 1 < n_phases) {
            plan_advance(m, m->x, m->xn);
            memcpy(m->x, m->xn, sizeof m->x);
        }
    }
    if (worst_margin < 0.0) {
        char zx[48], zy[48], params[96];
        gait_repr(m, params, sizeof params);
        snprintf(err, nerr,
                 "`params` must be a plan whose ideal ZMP stays inside the support polygons, "
                 "got %s (phase %d ideal ZMP [%s, %s] is %.4f m outside)", params, worst,
                 cpw_repr(worst_zmp[0], zx, sizeof zx), cpw_repr(worst_zmp[1], zy, sizeof zy),
                 -worst_margin);
        return 1;
    }
    plan_init(m, m->x); /* back to the start */
#ifndef CPW_NO_WARM_UP
    warm_up(m);
#ifdef CPW_KEEP_WARM
    if (m->text_lo == NULL) dl_iterate_phdr(text_segment, m);
    cpw_log_info(c, "%s: warm-up over %d phases; keep-warm over %ld cache lines of code, %d per "
                 "period", CPW_MODEL_NAME, m->n_rows,
                 m->text_lo ? (long)((m->text_hi - m->text_lo + 63) / 64) : 0L,
                 CPW_KEEP_WARM_LINES);
#else
    cpw_log_info(c, "%s: warm-up over %d phases; no keep-warm on this platform", CPW_MODEL_NAME,
                 m->n_rows);
#endif
#endif
    return 0;
}

static int compute(cpw_instance *c, double t) {
    ctrl_t *m = (ctrl_t *)c->model;
    double com[2], vel[2], cp[2], p_d[2], p_p[2], pcase, cp_des[2], cp_ref[2], dT;
    double fl[4], fr[4], support, step_index, done, foot_next[2], t_step, hold = 0.0;
    double *outs[14];
    const double *x_in;
    char v[48];
    int j;
    if (!isfinite(t)) {
        cpw_log_error(c, "%s: the communication time must be finite, got %s; step refused",
                      CPW_MODEL_NAME, cpw_repr(t, v, sizeof v));
        return 1;
    }
    if (cpw_reject_nonfinite(c, t, INPUTS, 6)) return 1;
    if (!(m->x[0] >= 0.0 && m->x[0] < (double)m->n_rows)) {
        cpw_log_error(c, "%s: the controller state's phase %s is not a phase of the plan "
                      "(0 .. %d); step refused", CPW_MODEL_NAME, cpw_repr(m->x[0], v, sizeof v),
                      m->n_rows - 1);
        return 1;
    }
    com[0] = c->r[VR_com_x], com[1] = c->r[VR_com_y];
    vel[0] = c->r[VR_com_vx], vel[1] = c->r[VR_com_vy];
    x_in = m->x;
#ifdef VR_contact_left
    if (m->p[CPW_P_IX_contact_timing] > 0.5) { /* the touchdown rule first */
        double contact[2] = {c->i[VR_contact_left] ? 1.0 : 0.0,
                             c->i[VR_contact_right] ? 1.0 : 0.0};
        double due = 0.0, duration = 0.0;
        m->arg[0] = m->x, m->arg[1] = &t, m->arg[2] = contact, m->arg[3] = m->p;
        m->res[0] = &due, m->res[1] = &duration;
        cp_touchdown_due(m->arg, m->res, m->iw, m->w, 0);
        if (due != 0.0) { /* into xt: a refused step keeps x */
            m->arg[1] = &duration, m->arg[2] = m->p, m->res[0] = m->xt;
            cp_retime(m->arg, m->res, m->iw, m->w, 0);
            x_in = m->xt;
        }
    }
#endif
    m->arg[0] = x_in, m->arg[1] = &t, m->arg[2] = m->p, m->res[0] = &hold;
    cp_state_hold(m->arg, m->res, m->iw, m->w, 0);
    m->arg[2] = com;
    m->arg[3] = vel;
    m->arg[4] = m->p;
    m->arg[5] = plan_row(m, m->x[0]);
    outs[0] = cp, outs[1] = p_d, outs[2] = p_p, outs[3] = &pcase, outs[4] = cp_des;
    outs[5] = cp_ref, outs[6] = &dT, outs[7] = fl, outs[8] = fr, outs[9] = &support;
    outs[10] = &step_index, outs[11] = &done, outs[12] = foot_next, outs[13] = &t_step;
    if (hold != 0.0) { /* x' = x: the outputs alone, (x, t, com, com_vel, p) */
        for (j = 0; j < 14; ++j) m->res[j] = outs[j];
        cp_control_output(m->arg, m->res, m->iw, m->w, 0);
    } else {
        m->res[0] = m->xn;
        for (j = 0; j < 14; ++j) m->res[1 + j] = outs[j];
        cp_controller(m->arg, m->res, m->iw, m->w, 0);
    }
    if (hold == 0.0) { /* the plan advances one phase per period: t past the next phase too
                        * is refused (a held period was not due for the next phase) */
        double due = 0.0;
        m->arg[0] = m->xn;
        m->arg[1] = &t;
        m->res[0] = &due;
        cp_advance_due(m->arg, m->res, m->iw, m->w, 0);
        if (due != 0.0) {
            cpw_log_error(c, "%s: the controller was stepped at t = %s s, past the end of phase "
                          "%d: the plan advances one phase per control period, so the period "
                          "(the communication step) must not exceed a phase; step refused",
                          CPW_MODEL_NAME, cpw_repr(t, v, sizeof v), (int)m->xn[0]);
            return 1;
        }
    }
    {
        const double vals[] = {p_p[0], p_p[1], p_d[0], p_d[1], cp[0], cp[1], cp_des[0],
                               cp_des[1], cp_ref[0], cp_ref[1], dT, fl[0], fl[1], fl[2],
                               fr[0], fr[1], fr[2]};
        for (j = 0; j < (int)(sizeof vals / sizeof vals[0]); ++j)
            if (!isfinite(vals[j])) {
                cpw_log_error(c, "%s: the step at t = %s s produced non-finite outputs; step "
                              "refused, outputs and state kept", CPW_MODEL_NAME,
                              cpw_repr(t, v, sizeof v));
                return 1;
            }
    }
    if (hold == 0.0) memcpy(m->x, m->xn, sizeof m->x);
    else if (x_in != m->x) memcpy(m->x, x_in, sizeof m->x); /* the touchdown rule's state */
    c->r[VR_zmp_cmd_x] = p_p[0], c->r[VR_zmp_cmd_y] = p_p[1];
    c->r[VR_zmp_des_x] = p_d[0], c->r[VR_zmp_des_y] = p_d[1];
    c->r[VR_cp_x] = cp[0], c->r[VR_cp_y] = cp[1];
    c->r[VR_cp_des_x] = cp_des[0], c->r[VR_cp_des_y] = cp_des[1];
    c->r[VR_cp_ref_x] = cp_ref[0], c->r[VR_cp_ref_y] = cp_ref[1];
    c->r[VR_dT_now] = dT;
    c->r[VR_foot_left_x] = fl[0], c->r[VR_foot_left_y] = fl[1], c->r[VR_foot_left_z] = fl[2];
    c->r[VR_foot_right_x] = fr[0], c->r[VR_foot_right_y] = fr[1], c->r[VR_foot_right_z] = fr[2];
#ifdef VR_foot_left_yaw
    c->r[VR_foot_left_yaw] = fl[3], c->r[VR_foot_right_yaw] = fr[3];
#endif
#ifdef VR_next_foot_x
    c->r[VR_next_foot_x] = foot_next[0], c->r[VR_next_foot_y] = foot_next[1];
    c->r[VR_step_duration] = t_step;
#endif
    c->i[VR_support] = (int)lround(support);
    c->i[VR_step_index] = (int)lround(step_index);
    c->i[VR_walking_done] = done > 0.5;
    c->i[VR_projection_case] = (int)lround(pcase);
    c->time = t;
#ifdef CPW_KEEP_WARM
    keep_warm(m);
#endif
    return 0;
}

int cpw_model_publish_initial(cpw_instance *c) {
    /* a start time past the first phase: advance the plan to it first (the rule of
     * cp_advance_due, at most one pass through the table) */
    ctrl_t *m = (ctrl_t *)c->model;
    double due = 1.0, t = c->start_time;
    int k;
    for (k = 0; k < m->n_rows && due != 0.0; ++k) {
        m->arg[0] = m->x;
        m->arg[1] = &t;
        m->res[0] = &due;
        cp_advance_due(m->arg, m->res, m->iw, m->w, 0);
        if (due != 0.0) {
            plan_advance(m, m->x, m->xn);
            memcpy(m->x, m->xn, sizeof m->x);
        }
    }
    return compute(c, c->start_time);
}

int cpw_model_step(cpw_instance *c, double t, double h) {
    (void)h; /* a sampled-data controller: outputs from the inputs at t, held over the step */
    return compute(c, t);
}

void cpw_model_save(const cpw_instance *c, void *blob) {
    memcpy(blob, ((const ctrl_t *)c->model)->x, cpw_model_state_bytes);
}

void cpw_model_restore(cpw_instance *c, const void *blob) {
    memcpy(((ctrl_t *)c->model)->x, blob, cpw_model_state_bytes);
}
