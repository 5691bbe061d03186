/*
 * cpwalk native FMU model "BipedPlant": the MuJoCo biped with its whole-body layer, FMI 2.0
 * and 3.0 co-simulation, Python-free.
 *
 * The physics and the whole-body layer are cpw_biped.c (cpmodel/biped/csrc, the one
 * implementation, shared with the Python plant cpmodel.biped.BipedPlant through ctypes) on
 * MuJoCo's C API (libmujoco.so, shipped next to this binary); the robot is the MJCF of
 * cpmodel.biped (resources/biped.xml of the FMU, loaded with mj_loadXML). This file is the
 * FMI bookkeeping only, with the semantics of the pythonfmu slave
 * fmu/slaves/cpwalk_biped_plant.py:
 *
 *  - parameters (read when initialization ends): com_height, gravity, com_bias_x/y,
 *    foot_length/foot_width (the model's sole), step_width (-> stance_width), stabilizer,
 *    torque_control;
 *    everything else is cpmodel.biped.BipedParameters' default (cpw_biped_default_params).
 *    Their checks and messages are those of BipedParameters / the slave ("`com_height` must
 *    be in [0.7, 0.86] m, got 0.5").
 *  - Building loads the MJCF, configures gravity and the physics step
 *    (cpw_biped_configure_model), makes three MjData (simulation, IK, estimator) and settles
 *    the robot standing (cpw_biped_init, ~0.2 s). The settled state is kept: a rebuild with
 *    equal parameters (after the outputs were read in Initialization Mode, after a reset:
 *    CPW_MODEL_KEEPS_BUILD) restores it instead of settling again.
 *  - doStep(t, h): h a positive multiple of the control period, at most CPW_MODEL_MAX_STEP
 *    (1 s, checked by the core); inputs (cpmodel.biped.BIPED_INPUT_NAMES order) held; checked
 *    (non-finite: cpw_reject_nonfinite, then cpw_biped_check_inputs): a refused step keeps the
 *    outputs. An unstable physics step is an error and every later step is refused until an
 *    FMU state is restored or the instance is reset. A fall is not an error.
 *  - FMU state: the full plant state (cpw_biped_get_state: MuJoCo's mjSTATE_INTEGRATION, IK
 *    warm start, ZMP controller, set points, last sample, flags) and the unstable flag; its
 *    size is the compile-time constant CPW_BIPED_STATE_SIZE generated from the model by
 *    fmu/native_build.py, checked against cpw_biped_state_size when the plant is built.
 *
 * With logging on (at instantiation), the plant's periods are timed and fmi2Terminate /
 * fmi3Terminate logs where a period's time went (MuJoCo steps, IK, estimator, the whole plant
 * period: verification.biped.speed reads it).
 *
 * MuJoCo allocates its model and data with its own allocator (mj_loadXML, mj_makeData), when
 * initialization ends; nothing is allocated in doStep.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <mujoco/mujoco.h>

#include "cpw_biped.h"
#include "cpw_biped_config.h"
#include "cpw_core.h"

#define BROKEN_LEN 512

/* what cpw_model_save writes */
typedef struct {
    double plant[CPW_BIPED_STATE_SIZE];
    int broken;
    char why[BROKEN_LEN];
} biped_state_t;

typedef struct {
    mjModel *m;
    mjData *d, *d_ik, *d_est;
    cpw_ik ik;
    cpw_biped b;
    cpw_biped_params p; /* of the settled plant */
    int settled;        /* b is a settled plant of p; initial holds its state */
    int broken;         /* the physics became unstable: steps refused */
    char why[BROKEN_LEN];
    double u[CPW_N_INPUTS];
    double initial[CPW_BIPED_STATE_SIZE];
    biped_state_t scratch; /* state of cpw_model_save / restore (no allocation) */
} biped_t;

const size_t cpw_model_private_bytes = sizeof(biped_t);
const size_t cpw_model_state_bytes = sizeof(biped_state_t);

static const int INPUT_VRS[CPW_N_INPUTS] = CPW_BIPED_INPUT_VRS;

static void free_mujoco(biped_t *m) {
    if (m->d_est != NULL) mj_deleteData(m->d_est);
    if (m->d_ik != NULL) mj_deleteData(m->d_ik);
    if (m->d != NULL) mj_deleteData(m->d);
    if (m->m != NULL) mj_deleteModel(m->m);
    m->m = NULL;
    m->d = m->d_ik = m->d_est = NULL;
    m->settled = 0;
}

void cpw_model_release(cpw_instance *c) { free_mujoco((biped_t *)c->model); }

/* The 8 FMU parameters -> p (cpw_biped_default_params for the rest); 1 with the message of
 * cpmodel.biped.BipedParameters / the pythonfmu slave if one is invalid. */
static int read_parameters(const cpw_instance *c, cpw_biped_params *p, char *err, size_t n) {
    const double *r = c->r;
    static const int bias_vr[2] = {VR_com_bias_x, VR_com_bias_y};
    static const char *const bias_name[2] = {"com_bias_x", "com_bias_y"};
    static const char *const foot_name[2] = {"foot_length", "foot_width"};
    const double foot_vr[2] = {r[VR_foot_length], r[VR_foot_width]};
    const double foot_model[2] = {CPW_BIPED_FOOT_LENGTH, CPW_BIPED_FOOT_WIDTH};
    double g = r[VR_gravity];
    int k;
    cpw_biped_default_params(p);
    /* the slave checks the bias first, then BipedParameters its fields in order */
    for (k = 0; k < 2; ++k)
        if (cpw_check_in_range(r[bias_vr[k]], bias_name[k], -0.5, 0.5, "m", err, n)) return 1;
    if (cpw_check_in_range(r[VR_com_height], "com_height", CPW_BIPED_COM_HEIGHT_MIN,
                           CPW_BIPED_COM_HEIGHT_MAX, "m", err, n))
        return 1;
    if (cpw_check_finite(g, "gravity", err, n)) return 1;
    if (!(g > 0.0 && g <= 30.0)) {
        cpw_param_error(err, n, "gravity", g, "in (0, 30] m/s^2", NULL);
        return 1;
    }
    for (k = 0; k < 2; ++k) {
        char allowed[32];
        if (cpw_check_positive(foot_vr[k], foot_name[k], "m", err, n)) return 1;
        if (fabs(foot_vr[k] - foot_model[k]) > 1e-9) {
            snprintf(allowed, sizeof allowed, "%g m", foot_model[k]);
            cpw_param_error(err, n, foot_name[k], foot_vr[k], allowed,
                            "the biped's sole geometry is fixed");
            return 1;
        }
    }
    if (!(r[VR_step_width] >= 0.14 && r[VR_step_width] <= 0.40)) {
        cpw_param_error(err, n, "step_width", r[VR_step_width],
                        isfinite(r[VR_step_width]) ? "in [0.14, 0.4] m" : "a finite real number",
                        "the initial stance of the biped");
        return 1;
    }
    p->com_height = r[VR_com_height];
    p->gravity = g;
    p->com_bias[0] = r[VR_com_bias_x];
    p->com_bias[1] = r[VR_com_bias_y];
    p->stance_width = r[VR_step_width];
    p->stabilizer = c->i[VR_stabilizer] != 0;
    p->torque_control = c->i[VR_torque_control] != 0;
    return 0;
}

/* the fields read_parameters sets (the others are the constant defaults) */
static int same_params(const cpw_biped_params *a, const cpw_biped_params *b) {
    return a->com_height == b->com_height && a->gravity == b->gravity &&
           a->com_bias[0] == b->com_bias[0] && a->com_bias[1] == b->com_bias[1] &&
           a->stance_width == b->stance_width && a->stabilizer == b->stabilizer &&
           a->torque_control == b->torque_control;
}

int cpw_model_build(cpw_instance *c, char *err, size_t n) {
    biped_t *m = (biped_t *)c->model;
    cpw_biped_params p;
    char path[4200], mjerr[512];
    const char *dir = cpw_resources(c);
    int rc;
    if (read_parameters(c, &p, err, n)) return 1;
    m->broken = 0;
    m->why[0] = '\0';
    if (m->settled && same_params(&p, &m->p)) {
        /* equal parameters: the settled state of a new plant, without the 0.2 s */
        if (cpw_biped_set_state(&m->b, m->initial)) {
            snprintf(err, n, "the kept settled state is not finite");
            return 2;
        }
        cpw_log_info(c, "BipedPlant: equal parameters, the kept settled state (no settling)");
        return 0;
    }
    free_mujoco(m);
    if (dir == NULL) {
        snprintf(err, n, "no resource location (the importer gave no usable %s); the MJCF "
                 "resources/%s cannot be found", "fmuResourceLocation / resourcePath",
                 CPW_BIPED_RESOURCE);
        return 2;
    }
    snprintf(path, sizeof path, "%s/%s", dir, CPW_BIPED_RESOURCE);
    mjerr[0] = '\0';
    m->m = mj_loadXML(path, NULL, mjerr, (int)sizeof mjerr);
    if (m->m == NULL) {
        snprintf(err, n, "cannot load the MJCF %s: %s", path,
                 mjerr[0] ? mjerr : "unknown MuJoCo error");
        return 2;
    }
    cpw_biped_configure_model(m->m, p.gravity, p.physics_timestep);
    m->d = mj_makeData(m->m);
    m->d_ik = mj_makeData(m->m);
    m->d_est = mj_makeData(m->m);
    if (m->d == NULL || m->d_ik == NULL || m->d_est == NULL) {
        free_mujoco(m);
        snprintf(err, n, "MuJoCo could not allocate its data (mj_makeData)");
        return 2;
    }
    if (cpw_ik_init(&m->ik, m->m, m->d_ik, CPW_IK_DAMPING, err, n)) {
        free_mujoco(m);
        return 2;
    }
    rc = cpw_biped_init(&m->b, m->m, m->d, &m->ik, m->d_est, &p, err, n);
    if (rc != 0) {
        free_mujoco(m);
        return 2;
    }
    if (m->b.state_mj != CPW_BIPED_MJ_STATE_SIZE ||
        cpw_biped_state_size(&m->b) != CPW_BIPED_STATE_SIZE) {
        snprintf(err, n, "the plant state of %s has %d values (MuJoCo %d), this binary was "
                 "generated for %d (MuJoCo %d): resources and binary do not match", path,
                 cpw_biped_state_size(&m->b), m->b.state_mj, CPW_BIPED_STATE_SIZE,
                 CPW_BIPED_MJ_STATE_SIZE);
        free_mujoco(m);
        return 2;
    }
    cpw_biped_get_state(&m->b, m->initial);
    m->p = p;
    m->settled = 1;
    cpw_log_info(c, "BipedPlant: loaded %s and settled the robot standing", path);
    return 0;
}

/* With logging on, the plant's periods are timed (cpw_biped_profile: two clock reads per
 * MuJoCo step and per part, ~0.2 us per period) and the profile is logged at terminate. */
static void start_profile(cpw_instance *c) {
    biped_t *m = (biped_t *)c->model;
    if (m->settled) cpw_biped_profile(&m->b, c->logging_on, NULL);
}

void cpw_model_terminate(cpw_instance *c) {
    biped_t *m = (biped_t *)c->model;
    double prof[CPW_N_PROFILE];
    if (!m->settled) return;
    cpw_biped_profile(&m->b, 0, prof);
    if (prof[4] > 0.0) {
        double k = 1e6 / prof[4];
        cpw_log_info(c, "profile over %.0f control periods (wall clock, per period): MuJoCo "
                     "steps %.3f us, IK %.3f us, estimator %.3f us, whole plant period "
                     "%.3f us", prof[4], prof[0] * k, prof[1] * k, prof[2] * k, prof[3] * k);
    }
}

static void write_outputs(cpw_instance *c) {
    const biped_t *m = (const biped_t *)c->model;
    double y[CPW_N_OUTPUTS];
    cpw_biped_outputs(&m->b, y);
    c->r[VR_com_x] = y[0], c->r[VR_com_y] = y[1];
    c->r[VR_com_vx] = y[2], c->r[VR_com_vy] = y[3];
    c->r[VR_zmp_x] = y[4], c->r[VR_zmp_y] = y[5];
    c->r[VR_cp_x] = y[6], c->r[VR_cp_y] = y[7];
    c->i[VR_fallen] = y[8] != 0.0;
    c->i[VR_contact_left] = y[9] != 0.0;
    c->i[VR_contact_right] = y[10] != 0.0;
    c->r[VR_torso_tilt] = y[11];
}

int cpw_model_publish_initial(cpw_instance *c) {
    write_outputs(c);
    start_profile(c);
    return 0;
}

int cpw_model_step(cpw_instance *c, double t, double h) {
    biped_t *m = (biped_t *)c->model;
    static const int real_vrs[CPW_N_INPUTS - 1] = CPW_BIPED_REAL_INPUT_VRS;
    char tv[48], hv[48], pv[48], msg[CPW_MSG_LEN / 2];
    double ts = m->p.control_period, periods;
    int k, np;
    if (m->broken) {
        cpw_log_error(c, "%s: doStep refused at t = %s s: %s; restore an FMU state or reset",
                      CPW_MODEL_NAME, cpw_repr(t, tv, sizeof tv), m->why);
        return 1;
    }
    if (cpw_reject_nonfinite(c, t, real_vrs, CPW_N_INPUTS - 1)) return 1;
    for (k = 0; k < CPW_N_INPUTS; ++k)
        m->u[k] = cpw_variables[INPUT_VRS[k]].type == CPW_REAL ? c->r[INPUT_VRS[k]]
                                                               : (double)c->i[INPUT_VRS[k]];
    if (cpw_biped_check_inputs(m->u, msg, sizeof msg)) {
        cpw_log_error(c, "%s: input %s at t = %s s; step refused, outputs kept", CPW_MODEL_NAME,
                      msg, cpw_repr(t, tv, sizeof tv));
        return 1;
    }
    periods = nearbyint(h / ts); /* h is finite, > 0 and <= the maximum step (core) */
    if (periods < 1.0 || fabs(h - periods * ts) > 1e-9 * (h > 1.0 ? h : 1.0)) {
        cpw_log_error(c, "%s: communication step size must be a positive multiple of the "
                      "control period %s s, got %s; step refused", CPW_MODEL_NAME,
                      cpw_repr(ts, pv, sizeof pv), cpw_repr(h, hv, sizeof hv));
        return 1;
    }
    np = (int)periods;
    if (cpw_biped_step(&m->b, np, m->u, msg, sizeof msg)) {
        m->broken = 1;
        snprintf(m->why, sizeof m->why, "the physics became unstable: %s", msg);
        cpw_log_error(c, "%s: doStep failed at t = %s s: %s; outputs kept", CPW_MODEL_NAME,
                      cpw_repr(t, tv, sizeof tv), m->why);
        return 1;
    }
    write_outputs(c);
    return 0;
}

void cpw_model_save(const cpw_instance *c, void *blob) {
    biped_t *m = (biped_t *)c->model; /* scratch only: the plant is not changed */
    cpw_biped_get_state(&m->b, m->scratch.plant);
    m->scratch.broken = m->broken;
    memcpy(m->scratch.why, m->why, sizeof m->why);
    memcpy(blob, &m->scratch, sizeof m->scratch);
}

void cpw_model_restore(cpw_instance *c, const void *blob) {
    biped_t *m = (biped_t *)c->model;
    memcpy(&m->scratch, blob, sizeof m->scratch);
    m->broken = m->scratch.broken;
    memcpy(m->why, m->scratch.why, sizeof m->why);
    m->why[sizeof m->why - 1] = '\0';
    if (cpw_biped_set_state(&m->b, m->scratch.plant) && !m->broken) {
        m->broken = 1; /* a non-finite plant state can only be that of a failed step */
        snprintf(m->why, sizeof m->why, "the restored plant state is not finite");
    }
}
