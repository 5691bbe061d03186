/*
 * cpwalk: the biped's whole-body layer in C on MuJoCo's C API (see cpw_biped.h; the equations
 * are documented in cpmodel.biped.zmp, cpmodel.biped.ik, cpmodel.biped.estimator and
 * cpmodel.biped.plant, which call this file through ctypes).
 */
#define _POSIX_C_SOURCE 199309L /* clock_gettime of the optional profile */
#include "cpw_biped.h"

#include <math.h>
#include <time.h>
#include <stdio.h>
#include <string.h>

#include "cpw_biped_config.h" /* generated: CPW_BIPED_DEFAULTS, CPW_INPUT_START, ... */

/* CasADi-generated (cpw_biped_functions.c): eq. (7) and eq. (12) */
int capture_point(const double **arg, double **res, long long *iw, double *w, int mem);
int cp_control_law(const double **arg, double **res, long long *iw, double *w, int mem);

#define CPW_PI 3.14159265358979323846

/* max |x_i|, NaN if one is NaN (numpy's max) */
static double max_abs(const double *x, int n) {
    double m = 0.0;
    for (int i = 0; i < n; i++) {
        double a = fabs(x[i]);
        if (a != a) return a;
        if (a > m) m = a;
    }
    return m;
}

static int lookup(const mjModel *m, int type, const char *name, char *err, size_t n) {
    int id = mj_name2id(m, type, name);
    if (id < 0) snprintf(err, n, "the MuJoCo model has no '%s' (not the reference biped)", name);
    return id;
}

/* ================================================================== FT-sensor ZMP */
double cpw_foot_cop(const double force[3], const double torque[3], const double rot[9],
                    const double pos[3], double sensor_height, double foot_mass,
                    const double foot_com[3], double gravity, double cop[3]) {
    double g = -gravity * foot_mass; /* m_f R^T (0, 0, -g): row 2 of R times -g m_f */
    double wx = g * rot[6], wy = g * rot[7], wz = g * rot[8];
    double rx = foot_com[0], ry = foot_com[1], rz = foot_com[2];
    double fx = -force[0] - wx, fy = -force[1] - wy, fz = -force[2] - wz;
    double tx = -torque[0] - (ry * wz - rz * wy);
    double ty = -torque[1] - (rz * wx - rx * wz);
    double d = sensor_height;
    if (fabs(fz) < 1e-9) {
        for (int i = 0; i < 3; i++) cop[i] = pos[i] - rot[3 * i + 2] * d;
        return fz;
    }
    double local[3] = {(-ty - fx * d) / fz, (tx - fy * d) / fz, -d};
    for (int i = 0; i < 3; i++)
        cop[i] = pos[i] + (rot[3 * i] * local[0] + rot[3 * i + 1] * local[1] +
                           rot[3 * i + 2] * local[2]);
    return fz;
}

int cpw_combine_cops(const double cop_left[3], const double cop_right[3], double fz_left,
                     double fz_right, double min_normal_force, double zmp[2]) {
    double num[2] = {0.0, 0.0}, den = 0.0;
    const double *cops[2] = {cop_left, cop_right};
    double fz[2] = {fz_left, fz_right};
    for (int k = 0; k < 2; k++) {
        if (fz[k] > min_normal_force) {
            num[0] += fz[k] * cops[k][0];
            num[1] += fz[k] * cops[k][1];
            den += fz[k];
        }
    }
    if (den <= 0.0) {
        zmp[0] = 0.5 * (cop_left[0] + cop_right[0]);
        zmp[1] = 0.5 * (cop_left[1] + cop_right[1]);
        return 0;
    }
    zmp[0] = num[0] / den;
    zmp[1] = num[1] / den;
    return 1;
}

/* ================================================================== ZMP controller */
int cpw_zmp_init(cpw_zmp *z, double omega, double ts, double zmp_feedback, double filter_time) {
    if (!(omega > 0.0) || !(ts > 0.0) || !(filter_time > 0.0) || !(zmp_feedback >= 0.0) ||
        !(zmp_feedback <= CPW_MAX_ZMP_FEEDBACK) || !isfinite(omega) || !isfinite(ts) || !isfinite(filter_time))
        return 1;
    memset(z, 0, sizeof *z);
    z->w2 = pow(omega, 2.0);
    z->alpha = 1.0 - exp(-ts / filter_time);
    z->kz = zmp_feedback;
    z->ts = ts;
    return 0;
}

void cpw_zmp_reset(cpw_zmp *z, const double com[2], const double zmp[2]) {
    for (int i = 0; i < 2; i++) {
        z->com[i] = com[i];
        z->com_vel[i] = 0.0;
        z->zmp_filtered[i] = zmp[i];
    }
}

void cpw_zmp_update(cpw_zmp *z, const double zmp_cmd[2], const double com_measured[2],
                    const double zmp_measured[2]) {
    double h = z->ts;
    for (int i = 0; i < 2; i++) {
        z->zmp_filtered[i] += z->alpha * (zmp_measured[i] - z->zmp_filtered[i]);
        double acc = z->w2 * (com_measured[i] - zmp_cmd[i]);
        if (z->kz != 0.0) acc += z->kz * z->w2 * (z->zmp_filtered[i] - zmp_cmd[i]);
        z->com[i] += z->com_vel[i] * h + 0.5 * h * h * acc;
        z->com_vel[i] += acc * h;
    }
}

/* ================================================================== linear algebra */
/* Solve a x = b (n x n, row-major, both overwritten) by LU with partial pivoting (the first
 * largest pivot, as LAPACK's dgetrf); 1 if a pivot is exactly zero (singular). */
static int lu_solve(double *a, double *b, int n) {
    for (int k = 0; k < n; k++) {
        int p = k;
        double best = fabs(a[k * n + k]);
        for (int i = k + 1; i < n; i++) {
            double v = fabs(a[i * n + k]);
            if (v > best) {
                best = v;
                p = i;
            }
        }
        if (best == 0.0) return 1;
        if (p != k) {
            for (int j = 0; j < n; j++) {
                double t = a[k * n + j];
                a[k * n + j] = a[p * n + j];
                a[p * n + j] = t;
            }
            double t = b[k];
            b[k] = b[p];
            b[p] = t;
        }
        double piv = a[k * n + k];
        for (int i = k + 1; i < n; i++) {
            double l = a[i * n + k] / piv;
            a[i * n + k] = l;
            for (int j = k + 1; j < n; j++) a[i * n + j] -= l * a[k * n + j];
            b[i] -= l * b[k];
        }
    }
    for (int i = n - 1; i >= 0; i--) {
        double s = b[i];
        for (int j = i + 1; j < n; j++) s -= a[i * n + j] * b[j];
        b[i] = s / a[i * n + i];
    }
    return 0;
}

/* ================================================================== whole-body IK */
static const int IK_COLS[15] = {0, 1, 2, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17};

int cpw_ik_init(cpw_ik *ik, const mjModel *m, mjData *d, double damping, char *err, size_t n) {
    memset(ik, 0, sizeof *ik);
    if (m->nq != CPW_NQ || m->nv != CPW_NV || m->nu != CPW_NU || m->njnt != CPW_NU + 1) {
        snprintf(err, n, "the MuJoCo model is not the reference biped (nq %d, nv %d, nu %d)",
                 m->nq, m->nv, m->nu);
        return 1;
    }
    if (!(damping > 0.0) || !isfinite(damping)) {
        snprintf(err, n, "`damping` must be > 0, got %g", damping);
        return 1;
    }
    ik->m = m;
    ik->d = d;
    ik->damping = damping;
    if ((ik->torso = lookup(m, mjOBJ_BODY, "torso", err, n)) < 0) return 1;
    if ((ik->sole[0] = lookup(m, mjOBJ_SITE, "l_sole", err, n)) < 0) return 1;
    if ((ik->sole[1] = lookup(m, mjOBJ_SITE, "r_sole", err, n)) < 0) return 1;
    for (int j = 0; j < CPW_NU; j++) {
        ik->jnt_lo[j] = m->jnt_range[2 * (j + 1)];
        ik->jnt_hi[j] = m->jnt_range[2 * (j + 1) + 1];
    }
    ik->yaw_cs[0] = ik->yaw_cs[2] = 1.0;
    for (int i = 0; i < CPW_NQ; i++) d->qpos[i] = m->qpos0[i];
    return 0;
}

double cpw_torso_yaw(double foot_left_yaw, double foot_right_yaw) {
    return foot_right_yaw + 0.5 * remainder(foot_left_yaw - foot_right_yaw, 2.0 * CPW_PI);
}

static void ik_base_orientation(cpw_ik *ik) {
    double half = 0.5 * ik->torso_yaw;
    ik->d->qpos[3] = cos(half);
    ik->d->qpos[4] = 0.0;
    ik->d->qpos[5] = 0.0;
    ik->d->qpos[6] = sin(half);
}

void cpw_ik_set_qpos(cpw_ik *ik, const double qpos[CPW_NQ]) {
    memcpy(ik->d->qpos, qpos, CPW_NQ * sizeof(double));
    ik_base_orientation(ik);
}

void cpw_ik_set_yaw_targets(cpw_ik *ik, double foot_left_yaw, double foot_right_yaw) {
    ik->yaw_cs[0] = cos(foot_left_yaw);
    ik->yaw_cs[1] = sin(foot_left_yaw);
    ik->yaw_cs[2] = cos(foot_right_yaw);
    ik->yaw_cs[3] = sin(foot_right_yaw);
    ik->torso_yaw = cpw_torso_yaw(foot_left_yaw, foot_right_yaw);
    ik_base_orientation(ik);
}

double cpw_ik_residual(cpw_ik *ik, const double com[3], const double foot_left[3],
                       const double foot_right[3]) {
    const mjModel *m = ik->m;
    mjData *d = ik->d;
    double *jac = ik->jac, *e = ik->err;
    mj_kinematics(m, d);
    mj_comPos(m, d);
    mj_jacSubtreeCom(m, d, jac, ik->torso);
    const double *c = d->subtree_com + 3 * ik->torso;
    for (int i = 0; i < 3; i++) e[i] = com[i] - c[i];
    const double *feet[2] = {foot_left, foot_right};
    int r = 3;
    for (int k = 0; k < 2; k++) {
        int site = ik->sole[k];
        mj_jacSite(m, d, jac + r * CPW_NV, jac + (r + 3) * CPW_NV, site);
        const double *rot = d->site_xmat + 9 * site; /* row-major */
        const double *pos = d->site_xpos + 3 * site;
        double cy = ik->yaw_cs[2 * k], sy = ik->yaw_cs[2 * k + 1];
        for (int i = 0; i < 3; i++) e[r + i] = feet[k][i] - pos[i];
        /* vee(E - E^T) / 2 of E = Rz(yaw) R^T */
        e[r + 3] = 0.5 * (rot[5] - (sy * rot[6] + cy * rot[7]));
        e[r + 4] = 0.5 * ((cy * rot[6] - sy * rot[7]) - rot[2]);
        e[r + 5] = 0.5 * ((sy * rot[0] + cy * rot[1]) - (cy * rot[3] - sy * rot[4]));
        r += 6;
    }
    return max_abs(e, 15);
}

void cpw_ik_newton_step(cpw_ik *ik) {
    double a[15 * 15], dq[15];
    for (int i = 0; i < 15; i++)
        for (int j = 0; j < 15; j++) a[15 * i + j] = ik->jac[CPW_NV * i + IK_COLS[j]];
    memcpy(dq, ik->err, sizeof dq);
    /* square and well-conditioned away from singularities: the plain Newton step */
    int ok = !lu_solve(a, dq, 15) && max_abs(dq, 15) < CPW_MAX_STEP;
    if (!ok) { /* near a singularity (e.g. straight knee): damped, bounded step */
        double ata[15 * 15], atb[15];
        double lam2 = ik->damping * ik->damping;
        for (int i = 0; i < 15; i++) {
            for (int j = 0; j < 15; j++) {
                double s = 0.0;
                for (int k = 0; k < 15; k++)
                    s += ik->jac[CPW_NV * k + IK_COLS[i]] * ik->jac[CPW_NV * k + IK_COLS[j]];
                ata[15 * i + j] = s + (i == j ? lam2 : 0.0);
            }
            double s = 0.0;
            for (int k = 0; k < 15; k++) s += ik->jac[CPW_NV * k + IK_COLS[i]] * ik->err[k];
            atb[i] = s;
        }
        lu_solve(ata, atb, 15); /* symmetric positive definite: never singular */
        for (int i = 0; i < 15; i++)
            dq[i] = atb[i] > CPW_MAX_STEP ? CPW_MAX_STEP
                    : atb[i] < -CPW_MAX_STEP ? -CPW_MAX_STEP : atb[i];
    }
    double *q = ik->d->qpos;
    for (int i = 0; i < 3; i++) q[i] += dq[i];
    for (int j = 0; j < CPW_NU; j++) {
        double v = q[7 + j] + dq[3 + j];
        q[7 + j] = v < ik->jnt_lo[j] ? ik->jnt_lo[j] : v > ik->jnt_hi[j] ? ik->jnt_hi[j] : v;
    }
}

double cpw_ik_solve(cpw_ik *ik, const double com[3], const double foot_left[3],
                    const double foot_right[3], int max_iterations, double tolerance,
                    int *iterations) {
    double res = cpw_ik_residual(ik, com, foot_left, foot_right);
    int it = 0;
    while (res > tolerance && it < max_iterations) {
        cpw_ik_newton_step(ik);
        it++;
        res = cpw_ik_residual(ik, com, foot_left, foot_right);
    }
    if (iterations) *iterations = it;
    return res;
}

/* `iterations` Newton steps from the current configuration (yaw targets set) */
static void ik_iterate(cpw_ik *ik, const double com[3], const double foot_left[3],
                       const double foot_right[3], int iterations) {
    for (int i = 0; i < iterations; i++) {
        cpw_ik_residual(ik, com, foot_left, foot_right);
        cpw_ik_newton_step(ik);
    }
}

void cpw_ik_track(cpw_ik *ik, const double com[3], const double foot_left[3],
                  const double foot_right[3], int iterations, double foot_left_yaw,
                  double foot_right_yaw) {
    cpw_ik_set_yaw_targets(ik, foot_left_yaw, foot_right_yaw);
    ik_iterate(ik, com, foot_left, foot_right, iterations);
}

/* ================================================================== estimator */
int cpw_estimator_init(cpw_estimator *e, const mjModel *m, mjData *d, double gravity,
                       double min_normal_force, char *err, size_t n) {
    memset(e, 0, sizeof *e);
    e->m = m;
    e->d = d;
    e->gravity = gravity;
    e->min_normal_force = min_normal_force;
    if ((e->torso = lookup(m, mjOBJ_BODY, "torso", err, n)) < 0) return 1;
    if ((e->sole[0] = lookup(m, mjOBJ_SITE, "l_sole", err, n)) < 0) return 1;
    if ((e->sole[1] = lookup(m, mjOBJ_SITE, "r_sole", err, n)) < 0) return 1;
    if ((e->ft[0] = lookup(m, mjOBJ_SITE, "l_ft", err, n)) < 0) return 1;
    if ((e->ft[1] = lookup(m, mjOBJ_SITE, "r_ft", err, n)) < 0) return 1;
    int foot = lookup(m, mjOBJ_BODY, "l_foot", err, n);
    if (foot < 0) return 1;
    e->foot_mass = m->body_mass[foot];
    for (int i = 0; i < 3; i++) e->foot_com[i] = m->body_ipos[3 * foot + i]; /* foot frame */
    return 0;
}

/* y = J x for a 3 x nv Jacobian */
static void jac_times(const double *jac, const double *x, double y[3]) {
    for (int i = 0; i < 3; i++) {
        double s = 0.0;
        for (int j = 0; j < CPW_NV; j++) s += jac[CPW_NV * i + j] * x[j];
        y[i] = s;
    }
}

/* the kinematics of the sensed configuration, base at the origin */
static void estimator_pose(cpw_estimator *e, const double imu_quat[4],
                           const double joint_pos[CPW_NU]) {
    mjData *d = e->d;
    for (int i = 0; i < 3; i++) d->qpos[i] = 0.0;
    for (int i = 0; i < 4; i++) d->qpos[3 + i] = imu_quat[i];
    for (int j = 0; j < CPW_NU; j++) d->qpos[7 + j] = joint_pos[j];
    mj_kinematics(e->m, d);
    mj_comPos(e->m, d);
}

void cpw_estimate(cpw_estimator *e, const double wrenches[12], const double imu_quat[4],
                  const double imu_gyro[3], const double joint_pos[CPW_NU],
                  const double joint_vel[CPW_NU], int support, const double anchors[6],
                  double out[CPW_N_MEAS]) {
    const mjModel *m = e->m;
    mjData *d = e->d;
    estimator_pose(e, imu_quat, joint_pos);
    for (int i = 0; i < 3; i++) e->qvel[i] = 0.0;
    for (int i = 0; i < 3; i++) e->qvel[3 + i] = imu_gyro[i];
    for (int j = 0; j < CPW_NU; j++) e->qvel[6 + j] = joint_vel[j];
    mj_jacSubtreeCom(m, d, e->jac_com, e->torso);
    const double *c_kin = d->subtree_com + 3 * e->torso;
    double v_com[3], v_sole[3], shift[3];
    jac_times(e->jac_com, e->qvel, v_com);
    const double *xpos = d->site_xpos;
    if (support == CPW_DOUBLE) {
        const double *s0 = xpos + 3 * e->sole[0], *s1 = xpos + 3 * e->sole[1];
        for (int i = 0; i < 3; i++)
            shift[i] = 0.5 * (((anchors[i] + anchors[3 + i]) - s0[i]) - s1[i]);
        mj_jacSite(m, d, e->jac_sole, NULL, e->sole[0]);
        mj_jacSite(m, d, e->jac_sole2, NULL, e->sole[1]);
        for (int i = 0; i < 3 * CPW_NV; i++) {
            e->jac_sole[i] += e->jac_sole2[i];
            e->jac_sole[i] *= 0.5;
        }
    } else {
        int k = support == CPW_LEFT ? 0 : 1;
        const double *s = xpos + 3 * e->sole[k];
        for (int i = 0; i < 3; i++) shift[i] = anchors[3 * k + i] - s[i];
        mj_jacSite(m, d, e->jac_sole, NULL, e->sole[k]);
    }
    jac_times(e->jac_sole, e->qvel, v_sole);
    for (int i = 0; i < 3; i++) {
        out[i] = c_kin[i] + shift[i];
        out[3 + i] = v_com[i] - v_sole[i];
    }
    /* ZMP: the feet poses follow from the same kinematics and anchoring */
    double cop[2][3], fz[2];
    for (int k = 0; k < 2; k++) {
        double pos[3];
        const double *p = xpos + 3 * e->ft[k];
        for (int i = 0; i < 3; i++) pos[i] = p[i] + shift[i];
        fz[k] = cpw_foot_cop(wrenches + 6 * k, wrenches + 6 * k + 3, d->site_xmat + 9 * e->ft[k],
                             pos, CPW_SENSOR_HEIGHT, e->foot_mass, e->foot_com, e->gravity,
                             cop[k]);
    }
    cpw_combine_cops(cop[0], cop[1], fz[0], fz[1], e->min_normal_force, out + 6);
    out[8] = fz[0];
    out[9] = fz[1];
}

/* ================================================================== the plant */
static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void cpw_biped_profile(cpw_biped *b, int on, double out[CPW_N_PROFILE]) {
    if (out) {
        for (int i = 0; i < CPW_N_PROFILE - 1; i++) out[i] = b->prof_time[i];
        out[CPW_N_PROFILE - 1] = (double)b->prof_periods;
    }
    b->profile = on;
    for (int i = 0; i < CPW_N_PROFILE - 1; i++) b->prof_time[i] = 0.0;
    b->prof_periods = 0;
}

void cpw_biped_default_params(cpw_biped_params *p) {
    static const cpw_biped_params defaults = CPW_BIPED_DEFAULTS;
    *p = defaults;
}

void cpw_biped_configure_model(mjModel *m, double gravity, double physics_timestep) {
    m->opt.gravity[0] = 0.0;
    m->opt.gravity[1] = 0.0;
    m->opt.gravity[2] = -gravity;
    m->opt.timestep = physics_timestep;
}

static void capture_point_of(const cpw_biped *b, const double com[2], const double vel[2],
                             double cp[2]) {
    const double *arg[3] = {com, vel, &b->omega};
    double *res[1] = {cp};
    capture_point(arg, res, NULL, NULL, 0);
}

/* eq. (12) from the measured CP (eq. 7, unbiased estimate) to the stance midpoint */
static void stance_zmp(const cpw_biped *b, double zmp[2]) {
    double cp[2], vel[2] = {b->meas[3], b->meas[4]}, dT = CPW_STANCE_HOLD_DT;
    capture_point_of(b, b->meas, vel, cp);
    const double *arg[4] = {cp, b->stance_mid, &b->omega, &dT};
    double *res[1] = {zmp};
    cp_control_law(arg, res, NULL, NULL, 0);
}


/* ------------------------------------------------------------------ torque control */
/* cpmodel.biped.plant "Torque control": the contact wrench of the commanded ZMP and the torso's
 * orientation, its centre of pressure kept inside the soles, mapped to the stance legs' joint
 * torques; the swing leg's servos keep a share of their gains and get gravity compensation. */

/* p clipped into the sole (site position s, orientation R row-major) shrunk by the margin */
static void clip_to_sole(const double *R, const double s[3], double margin, const double p[2],
                         double out[3]) {
    double r[2] = {p[0] - s[0], p[1] - s[1]};
    double lx = R[0] * r[0] + R[3] * r[1], ly = R[1] * r[0] + R[4] * r[1]; /* R^T r */
    double hx = CPW_SOLE_HALF_LENGTH - margin, hy = CPW_SOLE_HALF_WIDTH - margin;
    lx = lx > hx ? hx : lx < -hx ? -hx : lx;
    ly = ly > hy ? hy : ly < -hy ? -hy : ly;
    out[0] = s[0] + R[0] * lx + R[1] * ly;
    out[1] = s[1] + R[3] * lx + R[4] * ly;
    out[2] = s[2] + R[6] * lx + R[7] * ly;
}

/* the torso's orientation PD: moment about the COM [N m] (world), towards upright with the
 * IK's torso yaw, from the IMU's orientation and rate */
static void torso_moment(const cpw_biped *b, double M[3]) {
    const double *quat = b->d->qpos + 3, *w_body = b->d->qvel + 3;
    double R[9];
    mju_quat2Mat(R, quat);
    double cy = cos(b->ik->torso_yaw), sy = sin(b->ik->torso_yaw);
    const double Rd[9] = {cy, -sy, 0.0, sy, cy, 0.0, 0.0, 0.0, 1.0};
    double E[9]; /* Rd^T R - R^T Rd */
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double s1 = 0.0, s2 = 0.0;
            for (int k = 0; k < 3; k++) {
                s1 += Rd[3 * k + i] * R[3 * k + j];
                s2 += R[3 * k + i] * Rd[3 * k + j];
            }
            E[3 * i + j] = s1 - s2;
        }
    double e_d[3] = {0.5 * E[7], 0.5 * E[2], 0.5 * E[3]}; /* vee, in the desired frame */
    for (int i = 0; i < 3; i++) {
        double e = Rd[3 * i] * e_d[0] + Rd[3 * i + 1] * e_d[1] + Rd[3 * i + 2] * e_d[2];
        double w = R[3 * i] * w_body[0] + R[3 * i + 1] * w_body[1] + R[3 * i + 2] * w_body[2];
        M[i] = -b->p.balance_torso_stiffness * e - b->p.balance_torso_damping * w;
    }
}

/* this period's joint torques b->tau and stance legs b->stance (measure() has run: the
 * estimator's kinematics are those of the sensed configuration) */
static void balance_torques(cpw_biped *b, int support, const double zmp_cmd[2]) {
    const mjModel *m = b->m;
    cpw_estimator *e = &b->est;
    mjData *ed = e->d;
    const cpw_biped_params *p = &b->p;
    const double *c = b->meas, *v = b->meas + 3;
    /* gravity torques of the sensed configuration */
    for (int i = 0; i < CPW_NV; i++) ed->qvel[i] = 0.0;
    mj_comVel(m, ed);
    mj_rne(m, ed, 0, b->bias);
    /* the estimator's frame (base at the origin) shifted to the anchored COM */
    const double *c_kin = ed->subtree_com + 3 * e->torso;
    double shift[3], sole[2][3];
    for (int i = 0; i < 3; i++) shift[i] = c[i] - c_kin[i];
    const double *rot[2];
    for (int k = 0; k < 2; k++) {
        const double *x = ed->site_xpos + 3 * e->sole[k];
        for (int i = 0; i < 3; i++) sole[k][i] = x[i] + shift[i];
        rot[k] = ed->site_xmat + 9 * e->sole[k];
    }
    b->stance[0] = support != CPW_RIGHT;
    b->stance[1] = support != CPW_LEFT;
    int both = b->stance[0] && b->stance[1];
    double ground = both ? 0.5 * (sole[0][2] + sole[1][2]) : b->stance[0] ? sole[0][2] : sole[1][2];
    double h = c[2] - ground;
    if (h < 0.3) h = 0.3;
    /* the wrench: vertical force of the COM height PD, the torso's moment, and the centre of
     * pressure that realises both with the commanded ZMP */
    double fz = b->total_mass * p->gravity + p->balance_height_stiffness * (b->com_z - c[2]) -
                p->balance_height_damping * v[2];
    if (fz < 0.1 * b->total_mass * p->gravity) fz = 0.1 * b->total_mass * p->gravity;
    double M[3];
    torso_moment(b, M);
    double cop[2] = {zmp_cmd[0] - M[1] / fz, zmp_cmd[1] + M[0] / fz};
    double share[2];
    if (both) { /* split by the centre of pressure's position between the soles */
        double dx = sole[0][0] - sole[1][0], dy = sole[0][1] - sole[1][1], l2 = dx * dx + dy * dy;
        double a = l2 > 0.0 ? ((cop[0] - sole[1][0]) * dx + (cop[1] - sole[1][1]) * dy) / l2 : 0.5;
        share[0] = a < 0.0 ? 0.0 : a > 1.0 ? 1.0 : a;
        share[1] = 1.0 - share[0];
    } else {
        share[0] = b->stance[0] ? 1.0 : 0.0;
        share[1] = 1.0 - share[0];
    }
    double cop_k[2][3], real[2] = {0.0, 0.0};
    for (int k = 0; k < 2; k++) {
        clip_to_sole(rot[k], sole[k], p->cop_margin, cop, cop_k[k]);
        real[0] += share[k] * cop_k[k][0];
        real[1] += share[k] * cop_k[k][1];
    }
    /* the horizontal force from the realised centre of pressure: the torso's moment first,
     * the COM's acceleration takes what the soles cannot (M = (cop - c) x f) */
    double f[3] = {((c[0] - real[0]) * fz - M[1]) / h, ((c[1] - real[1]) * fz + M[0]) / h, fz};
    for (int j = 0; j < CPW_NU; j++) b->tau[j] = b->bias[6 + j];
    for (int k = 0; k < 2; k++) {
        if (share[k] == 0.0) continue;
        double fk[3], mk[3], r[3];
        for (int i = 0; i < 3; i++) {
            fk[i] = share[k] * f[i];
            r[i] = cop_k[k][i] - sole[k][i];
        }
        mk[0] = r[1] * fk[2] - r[2] * fk[1];
        mk[1] = r[2] * fk[0] - r[0] * fk[2];
        mk[2] = r[0] * fk[1] - r[1] * fk[0] + share[k] * M[2];
        /* tau = g - J^T w, the ground's wrench w on the sole at the sole's site */
        mj_jacSite(m, ed, b->jac_p, b->jac_r, e->sole[k]);
        for (int j = 0; j < CPW_NU; j++) {
            double s = 0.0;
            for (int i = 0; i < 3; i++)
                s += b->jac_p[CPW_NV * i + 6 + j] * fk[i] + b->jac_r[CPW_NV * i + 6 + j] * mk[i];
            b->tau[j] -= s;
        }
    }
    for (int j = 0; j < CPW_NU; j++) {
        double lim = m->actuator_forcerange[2 * j + 1];
        b->tau[j] = b->tau[j] > lim ? lim : b->tau[j] < -lim ? -lim : b->tau[j];
    }
}

/* the servo gains of this period: none in a torque-controlled stance leg, swing_servo_share
 * in the swing leg; share 1 restores the MJCF's */
static void set_servo_gains(cpw_biped *b, int restore) {
    mjModel *m = (mjModel *)b->m; /* the plant's own model (one per plant) */
    for (int j = 0; j < CPW_NU; j++) {
        double s = restore ? 1.0 : b->stance[j / 6] ? 0.0 : b->p.swing_servo_share;
        m->actuator_gainprm[mjNGAIN * j] = s * b->kp_nominal[j];
        m->actuator_biasprm[mjNBIAS * j + 1] = -s * b->kp_nominal[j];
        m->actuator_biasprm[mjNBIAS * j + 2] = -s * b->kv_nominal[j];
        b->d->qfrc_applied[6 + j] = restore ? 0.0 : b->tau[j];
    }
}

/* one control period of physics (cpmodel.biped.plant.BipedPlant._physics_period) */
static void physics_period(cpw_biped *b, const double push[2]) {
    const mjModel *m = b->m;
    mjData *d = b->d;
    int n = b->substeps;
    const double *q0 = b->q_des_prev, *q1 = b->q_des;
    double *ff0 = b->ff_prev, ff1[CPW_NU];
    for (int j = 0; j < CPW_NU; j++)
        ff1[j] = b->kv_over_kp[j] * (q1[j] - q0[j]) / b->p.control_period;
    d->xfrc_applied[6 * b->torso] = push[0];
    d->xfrc_applied[6 * b->torso + 1] = push[1];
    double *acc = b->wrench;
    for (int i = 0; i < 12; i++) acc[i] = 0.0;
    if (b->torque_on) set_servo_gains(b, 0);
    for (int k = 0; k < n; k++) {
        double s = (double)(k + 1) / n;
        for (int j = 0; j < CPW_NU; j++)
            d->ctrl[j] = q0[j] + s * (q1[j] - q0[j]) + ff0[j] + s * (ff1[j] - ff0[j]);
        if (b->profile) {
            double t0 = now();
            mj_step(m, d);
            b->prof_time[0] += now() - t0;
        } else {
            mj_step(m, d);
        }
        for (int i = 0; i < 12; i++) acc[i] += d->sensordata[b->wrench_adr[i]];
    }
    for (int i = 0; i < 12; i++) acc[i] /= n;
    for (int j = 0; j < CPW_NU; j++) ff0[j] = ff1[j];
    if (b->torque_on) set_servo_gains(b, 1);
    /* The simulation's kinematics (xpos, subtree_com, ...) are not recomputed here: the
     * sensors are qpos/qvel and the period's wrenches, the fall check uses the estimator's
     * kinematics (check_fall); cpw_biped_step refreshes them once at its end for a host that
     * reads them (refresh_kinematics). */
}

/* the stabilizer's sensing: each sole's tilt from the estimate's kinematics (IMU and
 * encoders), the sole normal (R's third column) in the frame of the sole's own yaw */
static void sole_tilts(cpw_biped *b) {
    const cpw_estimator *e = &b->est;
    for (int k = 0; k < 2; k++) {
        const double *r = e->d->site_xmat + 9 * e->sole[k];
        double nx = r[2], ny = r[5], nz = r[8], ax = r[0], ay = r[3];
        double nrm = sqrt(ax * ax + ay * ay), cy = nrm > 0.0 ? ax / nrm : 1.0,
               sy = nrm > 0.0 ? ay / nrm : 0.0;
        b->sole_tilt[k][0] = atan2(cy * nx + sy * ny, nz);     /* pitch: toe down + */
        b->sole_tilt[k][1] = atan2(-(-sy * nx + cy * ny), nz); /* roll: right edge down + */
    }
}

static void measure(cpw_biped *b, int support, const double anchors[6]) {
    mjData *d = b->d;
    cpw_estimate(&b->est, b->wrench, d->qpos + 3, d->qvel + 3, d->qpos + 7, d->qvel + 6,
                 support, anchors, b->meas);
    if (b->p.stabilizer) sole_tilts(b);
    /* touchdown: on above contact_force, off below half of it */
    double on = b->p.contact_force;
    for (int k = 0; k < 2; k++) {
        double fz = b->meas[8 + k];
        b->contact[k] = b->contact[k] ? fz >= 0.5 * on : fz > on;
    }
}

/* MuJoCo's instability warnings: a bad qacc, or |qpos| / |qvel| beyond 1e10 or NaN, after which
 * MuJoCo resets the data to the model's default pose (a finite state that must not pass) */
static int bad_count(const mjData *d) {
    return d->warning[mjWARN_BADQACC].number + d->warning[mjWARN_BADQPOS].number +
           d->warning[mjWARN_BADQVEL].number;
}

static int check_physics(cpw_biped *b, char *err, size_t n) {
    mjData *d = b->d;
    int n_bad = bad_count(d);
    int finite = 1;
    for (int i = 0; i < CPW_NQ; i++) finite &= isfinite(d->qpos[i]) ? 1 : 0;
    if (n_bad != b->bad_qacc || !finite) {
        b->bad_qacc = n_bad;
        snprintf(err, n,
                 "the MuJoCo simulation became unstable at t = %.6g s "
                 "(bad acceleration, position or velocity, or non-finite state)",
                 d->time);
        return 1;
    }
    return 0;
}

/* Angle of a body's z axis to the vertical for its orientation quaternion (w, x, y, z), any
 * norm: R_22 = (w^2 + z^2) - (x^2 + y^2) = cos(tilt) for the unit quaternion, so
 * tilt = 2 atan2(|(x, y)|, |(w, z)|), well conditioned also near 0 (acos(R_22) loses half the
 * digits there). */
double cpw_tilt_of_quat(const double q[4]) {
    return 2.0 * atan2(sqrt(q[1] * q[1] + q[2] * q[2]), sqrt(q[0] * q[0] + q[3] * q[3]));
}

/* The torso is the free-floating root: its orientation is the free joint's quaternion. */
double cpw_biped_torso_tilt(const cpw_biped *b) { return cpw_tilt_of_quat(b->d->qpos + 3); }

/* Fall (simulation status, ground truth): the torso tilt, and the true COM height = the base
 * height plus the COM above the base from the estimator's kinematics of the same (sensed =
 * true) orientation and joint angles, computed this period (measure() runs first). */
static void check_fall(cpw_biped *b) {
    double tilt = cpw_biped_torso_tilt(b);
    double height = b->d->qpos[2] + b->est.d->subtree_com[3 * b->est.torso + 2];
    if (tilt > b->p.fall_tilt || height < b->p.fall_height_ratio * b->p.com_height)
        b->fallen = 1;
}

static int initial_pose(cpw_biped *b, double qpos[CPW_NQ], char *err, size_t n) {
    const mjModel *m = b->m;
    cpw_ik *ik = b->ik;
    double q[CPW_NQ];
    for (int i = 0; i < CPW_NQ; i++) q[i] = m->qpos0[i];
    q[2] = b->p.com_height + 0.05;
    for (int side = 0; side <= 6; side += 6) {
        q[7 + side + 2] = -0.5;
        q[7 + side + 3] = 1.0;
        q[7 + side + 4] = -0.5;
    }
    cpw_ik_set_qpos(ik, q);
    double target[3] = {0.0, 0.0, b->p.com_height};
    cpw_ik_set_yaw_targets(ik, 0.0, 0.0);
    double res = cpw_ik_solve(ik, target, b->anchors0, b->anchors0 + 3, 50, 1e-12, NULL);
    if (!(res < 1e-9)) {
        snprintf(err, n, "initial pose IK did not converge (residual %g)", res);
        return 1;
    }
    memcpy(qpos, ik->d->qpos, sizeof(double) * CPW_NQ);
    return 0;
}

static int settle(cpw_biped *b, char *err, size_t n) {
    const mjModel *m = b->m;
    mjData *d = b->d;
    mj_resetData(m, d);
    if (initial_pose(b, d->qpos, err, n)) return 1;
    for (int j = 0; j < CPW_NU; j++) {
        d->ctrl[j] = d->qpos[7 + j];
        b->q_des[j] = b->q_des_prev[j] = d->ctrl[j];
        b->ff_prev[j] = 0.0;
    }
    double target[3] = {0.0, 0.0, b->p.com_height}, ik_target[3];
    memcpy(ik_target, target, sizeof target);
    int periods = (int)nearbyint(b->p.settle_time / b->p.control_period);
    if (periods < 1) periods = 1;
    const double no_push[2] = {0.0, 0.0};
    for (int rnd = 0; rnd < 4; rnd++) {
        for (int k = 0; k < periods; k++) physics_period(b, no_push);
        if (check_physics(b, err, n)) return 1;
        measure(b, CPW_DOUBLE, b->anchors0);
        if (rnd == 3) break;
        for (int i = 0; i < 3; i++) ik_target[i] += target[i] - b->meas[i];
        cpw_ik_set_yaw_targets(b->ik, 0.0, 0.0);
        cpw_ik_solve(b->ik, ik_target, b->anchors0, b->anchors0 + 3, 20, 1e-12, NULL);
        for (int j = 0; j < CPW_NU; j++) b->q_des[j] = b->q_des_prev[j] = b->ik->d->qpos[7 + j];
    }
    d->time = 0.0;
    b->com_z = ik_target[2];
    cpw_zmp_reset(&b->zmp, ik_target, b->meas + 6);
    b->fallen = 0;
    b->hold = 1;
    return 0;
}

int cpw_biped_init(cpw_biped *b, const mjModel *m, mjData *d, cpw_ik *ik, mjData *est_data,
                   const cpw_biped_params *p, char *err, size_t n) {
    memset(b, 0, sizeof *b);
    b->m = m;
    b->d = d;
    b->ik = ik;
    b->p = *p;
    if (ik->m != m) {
        snprintf(err, n, "the IK solver was initialised for another model (cpw_ik_init)");
        return 1;
    }
    if (cpw_estimator_init(&b->est, m, est_data, p->gravity, p->min_normal_force, err, n))
        return 1;
    b->omega = sqrt(p->gravity / p->com_height);
    if (cpw_zmp_init(&b->zmp, b->omega, p->control_period, p->zmp_feedback, p->zmp_filter_time)) {
        snprintf(err, n, "invalid ZMP controller parameters");
        return 1;
    }
    if ((b->torso = lookup(m, mjOBJ_BODY, "torso", err, n)) < 0) return 1;
    for (int j = 0; j < CPW_NU; j++) { /* MuJoCo's position actuator: bias (0, -kp, -kv) */
        b->kp_nominal[j] = -m->actuator_biasprm[mjNBIAS * j + 1];
        b->kv_nominal[j] = -m->actuator_biasprm[mjNBIAS * j + 2];
        b->kv_over_kp[j] = b->kv_nominal[j] / b->kp_nominal[j];
    }
    b->total_mass = mj_getTotalmass(m);
    b->substeps = (int)nearbyint(p->control_period / p->physics_timestep);
    b->state_mj = mj_stateSize(m, mjSTATE_INTEGRATION);
    static const char *const sensors[4] = {"l_ft_force", "l_ft_torque", "r_ft_force",
                                           "r_ft_torque"};
    for (int k = 0; k < 4; k++) {
        int id = lookup(m, mjOBJ_SENSOR, sensors[k], err, n);
        if (id < 0) return 1;
        for (int i = 0; i < 3; i++) b->wrench_adr[3 * k + i] = m->sensor_adr[id] + i;
    }
    double half = 0.5 * p->stance_width;
    double anchors[6] = {0.0, half, 0.0, 0.0, -half, 0.0};
    memcpy(b->anchors0, anchors, sizeof anchors);
    b->stance_mid[0] = 0.5 * (anchors[0] + anchors[3]);
    b->stance_mid[1] = 0.5 * (anchors[1] + anchors[4]);
    b->bad_qacc = bad_count(d);
    if (settle(b, err, n)) return 2;
    mj_kinematics(m, d); /* the settled state's kinematics, for a host that reads them */
    mj_comPos(m, d);
    return 0;
}

int cpw_biped_check_inputs(const double u[CPW_N_INPUTS], char *err, size_t n) {
    static const char *const names[CPW_N_INPUTS] = CPW_INPUT_NAMES;
    for (int i = 0; i < CPW_N_INPUTS; i++) {
        if (!isfinite(u[i])) {
            snprintf(err, n, "`%s` must be a finite real number, got %g", names[i], u[i]);
            return 1;
        }
    }
    if (u[8] != 0.0 && u[8] != 1.0 && u[8] != 2.0) {
        snprintf(err, n, "`support` must be 0 (double), 1 (left) or 2 (right), got %g", u[8]);
        return 1;
    }
    for (int i = 9; i <= 10; i++) {
        if (fabs(u[i]) > CPW_MAX_PUSH_FORCE) {
            snprintf(err, n, "`%s` must be within +-%g N, got %.17g", names[i],
                     CPW_MAX_PUSH_FORCE, u[i]);
            return 1;
        }
    }
    return 0;
}

/* ------------------------------------------------------------------ stabilizer */
/* foot flattening (cpmodel.biped.plant "Stabilizer"): the loaded feet's measured sole tilt,
 * beyond its dead zone, turns their ankle set points back towards flat */
static void foot_flattening(cpw_biped *b) {
    const cpw_biped_params *p = &b->p;
    double h = p->control_period, mx = p->ankle_max_offset, db = p->foot_tilt_deadband;
    for (int k = 0; k < 2; k++) {
        double *off = b->ankle_offset[k];
        int loaded = b->meas[8 + k] > p->contact_force;
        for (int a = 0; a < 2; a++) {
            double t = loaded ? b->sole_tilt[k][a] : 0.0;
            t = t > db ? t - db : t < -db ? t + db : 0.0;
            double v = off[a] + h * (-p->foot_flattening * t - off[a] / p->ankle_leak_time);
            off[a] = v < -mx ? -mx : v > mx ? mx : v;
        }
        b->q_des[6 * k + 4] += off[0]; /* ankle pitch */
        b->q_des[6 * k + 5] += off[1]; /* ankle roll */
    }
}

int cpw_biped_step(cpw_biped *b, int n_periods, const double u[CPW_N_INPUTS], char *err,
                   size_t n) {
    static const double start[CPW_N_INPUTS] = CPW_INPUT_START;
    if (b->hold) {
        for (int i = 0; i < CPW_N_INPUTS; i++) {
            if (i == 9 || i == 10) continue; /* the pushes are disturbances */
            if (u[i] != start[i]) {
                b->hold = 0;
                break;
            }
        }
    }
    int hold = b->hold;
    double zmp_cmd[2] = {u[0], u[1]};
    const double *anchors = u + 2; /* foot_left_x/y/z, foot_right_x/y/z */
    int support = (int)u[8];
    if (hold) { /* no controller: the plant's own CP law, soles at the initial stance */
        anchors = b->anchors0;
        support = CPW_DOUBLE;
    }
    double target[3];
    int profile = b->profile;
    double t0 = profile ? now() : 0.0, t1 = 0.0, t2 = 0.0;
    for (int k = 0; k < n_periods; k++) {
        memcpy(b->q_des_prev, b->q_des, sizeof b->q_des);
        if (!b->fallen) {
            if (hold) stance_zmp(b, zmp_cmd);
            b->torque_on = b->p.torque_control && !hold;
            if (b->torque_on) {
                /* torque control: the stance legs' torques; the IK, from the sensed COM and
                 * torso orientation, gives the swing leg's set points */
                cpw_ik_set_yaw_targets(b->ik, u[11], u[12]); /* this period's torso yaw */
                balance_torques(b, support, zmp_cmd);
                memcpy(target, b->meas, sizeof target);
                if (profile) t1 = now();
                memcpy(b->ik->d->qpos + 3, b->d->qpos + 3, 4 * sizeof(double));
                ik_iterate(b->ik, target, anchors, anchors + 3, b->p.ik_iterations);
            } else {
                cpw_zmp_update(&b->zmp, zmp_cmd, b->meas, b->meas + 6);
                target[0] = b->zmp.com[0];
                target[1] = b->zmp.com[1];
                target[2] = b->com_z;
                if (profile) t1 = now();
                cpw_ik_track(b->ik, target, anchors, anchors + 3, b->p.ik_iterations, u[11],
                             u[12]);
            }
            if (profile) b->prof_time[1] += now() - t1;
            memcpy(b->q_des, b->ik->d->qpos + 7, sizeof b->q_des);
            if (b->p.stabilizer && !b->torque_on) foot_flattening(b);
        } else {
            b->torque_on = 0;
        }
        physics_period(b, u + 9);
        if (check_physics(b, err, n)) return 1;
        if (profile) t2 = now();
        measure(b, support, anchors);
        if (profile) b->prof_time[2] += now() - t2;
        if (!b->fallen) check_fall(b);
    }
    if (b->refresh_kinematics) {
        mj_kinematics(b->m, b->d);
        mj_comPos(b->m, b->d);
    }
    if (profile) {
        b->prof_time[3] += now() - t0;
        b->prof_periods += n_periods;
    }
    return 0;
}

void cpw_biped_outputs(const cpw_biped *b, double out[CPW_N_OUTPUTS]) {
    double com[2] = {b->meas[0] + b->p.com_bias[0], b->meas[1] + b->p.com_bias[1]};
    double vel[2] = {b->meas[3], b->meas[4]};
    out[0] = com[0];
    out[1] = com[1];
    out[2] = vel[0];
    out[3] = vel[1];
    out[4] = b->meas[6];
    out[5] = b->meas[7];
    capture_point_of(b, com, vel, out + 6);
    out[8] = b->fallen;
    out[9] = b->contact[0];
    out[10] = b->contact[1];
    out[11] = cpw_biped_torso_tilt(b);
}

/* ------------------------------------------------------------------ state */
/* layout (cpmodel.biped.plant.BipedPlant.get_state): MuJoCo's mjSTATE_INTEGRATION, IK qpos,
 * ZMP controller (com, com_vel, zmp_filtered), q_des, q_des_prev, ff_prev, wrench, the
 * stabilizer's ankle offsets (4) and sole tilts (4), meas, com_z, fallen, hold,
 * contact (2) */
int cpw_biped_state_size_of(const mjModel *m) {
    return mj_stateSize(m, mjSTATE_INTEGRATION) + CPW_NQ + 6 + 3 * CPW_NU + 12 + 8 + CPW_N_MEAS +
           5;
}

int cpw_biped_state_size(const cpw_biped *b) { return cpw_biped_state_size_of(b->m); }

void cpw_biped_get_state(const cpw_biped *b, double *s) {
    mj_getState(b->m, b->d, s, mjSTATE_INTEGRATION);
    s += b->state_mj;
    memcpy(s, b->ik->d->qpos, CPW_NQ * sizeof(double));
    s += CPW_NQ;
    memcpy(s, b->zmp.com, 2 * sizeof(double));
    memcpy(s + 2, b->zmp.com_vel, 2 * sizeof(double));
    memcpy(s + 4, b->zmp.zmp_filtered, 2 * sizeof(double));
    s += 6;
    memcpy(s, b->q_des, sizeof b->q_des);
    s += CPW_NU;
    memcpy(s, b->q_des_prev, sizeof b->q_des_prev);
    s += CPW_NU;
    memcpy(s, b->ff_prev, sizeof b->ff_prev);
    s += CPW_NU;
    memcpy(s, b->wrench, sizeof b->wrench);
    s += 12;
    memcpy(s, b->ankle_offset, 4 * sizeof(double));
    memcpy(s + 4, b->sole_tilt, 4 * sizeof(double));
    s += 8;
    memcpy(s, b->meas, sizeof b->meas);
    s += CPW_N_MEAS;
    s[0] = b->com_z;
    s[1] = b->fallen ? 1.0 : 0.0;
    s[2] = b->hold ? 1.0 : 0.0;
    s[3] = b->contact[0] ? 1.0 : 0.0;
    s[4] = b->contact[1] ? 1.0 : 0.0;
}

int cpw_biped_set_state(cpw_biped *b, const double *s) {
    int size = cpw_biped_state_size(b);
    for (int i = 0; i < size; i++)
        if (!isfinite(s[i])) return 1;
    const mjModel *m = b->m;
    mjData *d = b->d;
    mj_setState(m, d, s, mjSTATE_INTEGRATION);
    mj_kinematics(m, d); /* derived quantities for the fall check and the tilt */
    mj_comPos(m, d);
    s += b->state_mj;
    memcpy(b->ik->d->qpos, s, CPW_NQ * sizeof(double));
    s += CPW_NQ;
    memcpy(b->zmp.com, s, 2 * sizeof(double));
    memcpy(b->zmp.com_vel, s + 2, 2 * sizeof(double));
    memcpy(b->zmp.zmp_filtered, s + 4, 2 * sizeof(double));
    s += 6;
    memcpy(b->q_des, s, sizeof b->q_des);
    s += CPW_NU;
    memcpy(b->q_des_prev, s, sizeof b->q_des_prev);
    s += CPW_NU;
    memcpy(b->ff_prev, s, sizeof b->ff_prev);
    s += CPW_NU;
    memcpy(b->wrench, s, sizeof b->wrench);
    s += 12;
    memcpy(b->ankle_offset, s, 4 * sizeof(double));
    memcpy(b->sole_tilt, s + 4, 4 * sizeof(double));
    s += 8;
    memcpy(b->meas, s, sizeof b->meas);
    s += CPW_N_MEAS;
    b->com_z = s[0];
    b->fallen = s[1] > 0.5;
    b->hold = s[2] > 0.5;
    b->contact[0] = s[3] > 0.5;
    b->contact[1] = s[4] > 0.5;
    b->bad_qacc = bad_count(d);
    /* the estimator's kinematics of the restored sensed configuration (torque control reads
     * them before the next period's estimate) */
    estimator_pose(&b->est, d->qpos + 3, d->qpos + 7);
    return 0;
}

void cpw_biped_struct_sizes(size_t out[4]) {
    out[0] = sizeof(cpw_zmp);
    out[1] = sizeof(cpw_ik);
    out[2] = sizeof(cpw_estimator);
    out[3] = sizeof(cpw_biped);
}

void cpw_biped_set_refresh_kinematics(cpw_biped *b, int on) { b->refresh_kinematics = on; }
