/*
 * cpwalk native FMU model "LipPlant": LIP (eq. 2) + first-order ZMP lag (eq. 24) + COM
 * measurement bias (eq. 16) + push force, FMI 2.0 and 3.0 co-simulation.
 *
 * Per axis, state [x, v, p], inputs [p_cmd, F] held over the step (zero-order hold):
 *     x' = v,  v' = omega^2 (x - p) + F / m,  p' = (p_cmd - p) / T   (T = 0: p = p_cmd).
 *
 * Split between generated and hand-written code:
 *  - CasADi-generated C (cpw_functions.c):
 *      lip_discretization  the exact ZOH discretisation (A_d(h), B_d(h)) of the system above,
 *                          in closed form (cpmodel.plant.build_lip_discretization, the
 *                          same Function the Python plant and the pythonfmu slave evaluate)
 *      lip_plant_step      s_{k+1} = A_d s_k + B_d u_k (cpmodel.plant.build_lip_plant_step)
 *      lip_plant_output    com = x + bias, com_v = v, zmp = p, cp = com + com_v / omega (eq. 7)
 *                          (cpmodel.plant.build_lip_plant_output)
 *  - generated from the parameter table cpmodel/parameters.py (cpw_params.c, by
 *    fmu/param_codegen.py): cpw_validate_parameters, the parameter validation
 *  - this file: the time check, the step-size cache.
 *
 * FMI semantics as the pythonfmu LipPlant: outputs at t_k are those of the state at t_k;
 * doStep(t_k, h) must start at the plant's current time (else an error status) and is exact for any
 * h > 0 (the matrices are recomputed, without allocation, when h changes).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cpw_functions.h"
#include "cpw_params.h"
#include "cpw_core.h"

#define NOMINAL_STEP 0.001 /* [s] fmu/slaves/cpwalk_lip_plant.py NOMINAL_STEP */
#define TIME_TOLERANCE 1e-9 /* fmu._slave_common.TIME_TOLERANCE */

typedef struct {
    double state[6]; /* 3 x 2 column-major: (x, v, p) of the x axis, then of the y axis */
    double time;     /* [s] */
    double h;        /* step size the matrices below are for [s] */
    double Ad[9], Bd[6];
} plant_state_t;

typedef struct {
    plant_state_t s;
    double omega, zmp_lag, mass, bias[2];
    const casadi_real *arg[CPW_SZ_ARG];
    casadi_real *res[CPW_SZ_RES];
    casadi_int iw[CPW_SZ_IW + 1];
    casadi_real w[CPW_SZ_W + 1];
} plant_t;

const size_t cpw_model_private_bytes = sizeof(plant_t);
const size_t cpw_model_state_bytes = sizeof(plant_state_t);

static const int INPUTS[4] = {VR_zmp_cmd_x, VR_zmp_cmd_y, VR_push_force_x, VR_push_force_y};

static void discretize(plant_t *m, double h) {
    m->arg[0] = &m->omega;
    m->arg[1] = &m->zmp_lag;
    m->arg[2] = &h;
    m->arg[3] = &m->mass;
    m->res[0] = m->s.Ad;
    m->res[1] = m->s.Bd;
    lip_discretization(m->arg, m->res, m->iw, m->w, 0);
    m->s.h = h;
}

static void write_outputs(cpw_instance *c) {
    plant_t *m = (plant_t *)c->model;
    double com[2], vel[2], zmp[2], cp[2];
    m->arg[0] = m->s.state;
    m->arg[1] = m->bias;
    m->arg[2] = &m->omega;
    m->res[0] = com;
    m->res[1] = vel;
    m->res[2] = zmp;
    m->res[3] = cp;
    lip_plant_output(m->arg, m->res, m->iw, m->w, 0);
    c->r[VR_com_x] = com[0], c->r[VR_com_y] = com[1];
    c->r[VR_com_vx] = vel[0], c->r[VR_com_vy] = vel[1];
    c->r[VR_zmp_x] = zmp[0], c->r[VR_zmp_y] = zmp[1];
    c->r[VR_cp_x] = cp[0], c->r[VR_cp_y] = cp[1];
}

void cpw_model_release(cpw_instance *c) { (void)c; /* nothing allocated */ }

int cpw_model_build(cpw_instance *c, char *err, size_t n) {
    plant_t *m = (plant_t *)c->model;
    const double *r = c->r;
    /* every range and cross rule: generated from cpmodel/parameters.py (cpw_params.c) */
    if (cpw_validate_parameters(c, err, n)) return 1;
    m->omega = sqrt(r[VR_gravity] / r[VR_com_height]);
    m->zmp_lag = r[VR_zmp_lag];
    m->mass = r[VR_mass];
    m->bias[0] = r[VR_com_bias_x];
    m->bias[1] = r[VR_com_bias_y];
    /* initial state: at the given COM state with the real ZMP under the COM */
    m->s.state[0] = r[VR_com0_x], m->s.state[1] = r[VR_com_vx0], m->s.state[2] = r[VR_com0_x];
    m->s.state[3] = r[VR_com0_y], m->s.state[4] = r[VR_com_vy0], m->s.state[5] = r[VR_com0_y];
    m->s.time = 0.0;
    discretize(m, NOMINAL_STEP);
    return 0;
}

int cpw_model_publish_initial(cpw_instance *c) {
    plant_t *m = (plant_t *)c->model;
    m->s.time = c->start_time;
    write_outputs(c);
    return 0;
}

int cpw_model_step(cpw_instance *c, double t, double h) {
    plant_t *m = (plant_t *)c->model;
    double next[6], pc[2], f[2];
    char tv[48], pv[48];
    int j;
    if (!isfinite(t)) {
        cpw_log_error(c, "%s: the communication time must be finite, got %s; step refused",
                      CPW_MODEL_NAME, cpw_repr(t, tv, sizeof tv));
        return 1;
    }
    if (cpw_reject_nonfinite(c, t, INPUTS, 4)) return 1;
    if (fabs(t - m->s.time) > TIME_TOLERANCE * (1.0 + fabs(t))) {
        cpw_log_error(c, "%s: doStep at t = %s s but the plant is at t = %s s; step refused",
                      CPW_MODEL_NAME, cpw_repr(t, tv, sizeof tv),
                      cpw_repr(m->s.time, pv, sizeof pv));
        return 1;
    }
    if (h != m->s.h) {
        if (!(h > 0.0 && isfinite(h))) {
            cpw_log_error(c, "%s: communication step size must be finite and > 0 s, got %s; "
                          "step refused", CPW_MODEL_NAME, cpw_repr(h, tv, sizeof tv));
            return 1;
        }
        discretize(m, h);
    }
    pc[0] = c->r[VR_zmp_cmd_x], pc[1] = c->r[VR_zmp_cmd_y];
    f[0] = c->r[VR_push_force_x], f[1] = c->r[VR_push_force_y];
    m->arg[0] = m->s.state;
    m->arg[1] = pc;
    m->arg[2] = f;
    m->arg[3] = m->s.Ad;
    m->arg[4] = m->s.Bd;
    m->res[0] = next;
    lip_plant_step(m->arg, m->res, m->iw, m->w, 0);
    for (j = 0; j < 6; ++j)
        if (!isfinite(next[j])) {
            cpw_log_error(c, "%s: the step at t = %s s produced non-finite outputs; step "
                          "refused, outputs kept", CPW_MODEL_NAME,
                          cpw_repr(t, tv, sizeof tv));
            return 1;
        }
    memcpy(m->s.state, next, sizeof next);
    m->s.time = t + h;
    c->time = m->s.time;
    write_outputs(c);
    return 0;
}

void cpw_model_save(const cpw_instance *c, void *blob) {
    memcpy(blob, &((const plant_t *)c->model)->s, sizeof(plant_state_t));
}

void cpw_model_restore(cpw_instance *c, const void *blob) {
    memcpy(&((plant_t *)c->model)->s, blob, sizeof(plant_state_t));
}
