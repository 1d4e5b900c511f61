/* Initialisation of the nonlinear helicopter FMU (cosim.fmubuild.nonlinear): the trim.
 *
 * At fmi2/fmi3ExitInitializationMode the wrapper calls MODEL_INIT(x, u, p, &h_sub) (see
 * cosim_core.h). It trims the flight model at the parameters' flight condition (speed, track
 * or sideslip, climb) by the method of cosim.heli.trim: Newton's method on the scaled trim
 * equations MODEL_TRIM_RES(z, p) (CasADi-generated from the Python flight model), forward-
 * difference Jacobian, backtracking line search within the control and attitude limits,
 * continued in speed from hover in steps of at most 10 kt. The unknowns are
 * z = [theta_0 theta_1s theta_1c theta_0tr phi theta Omega Q_E chi] (chi the flight direction
 * relative to the nose; fixed to the track unless a sideslip is given). The state is then
 * MODEL_TRIM_X(z, p): the trimmed aircraft, its actuators at the trim controls, at the origin.
 * h_sub is the RK4 substep (s) chosen when the FMU was built, and no longer than
 * MODEL_ACT_LAMBDA_H actuator time constants.
 */
#include <math.h>
#include <string.h>

#include "model_config.h"
#include "cosim_linalg.h"

#define NZ 9
#define TRIM_MAX_ITER 60
/* scaled residual norm: Newton stops below TOL_STOP, and a trim is refused above TOL_ACCEPT
 * (cosim.heli.trim's tolerance) */
#define TOL_STOP 1e-12
#define TOL_ACCEPT 1e-9

static const double trim_dz[NZ] = {1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-5, 1e-1, 1e-6};
static const double control_limit_rad = 0.7853981633974483; /* 45 deg */

static int trim_res(const double *z, const double *p, double *r) {
    const double *arg[MODEL_TRIM_RES_SZ_ARG > 0 ? MODEL_TRIM_RES_SZ_ARG : 1];
    double *res[MODEL_TRIM_RES_SZ_RES > 0 ? MODEL_TRIM_RES_SZ_RES : 1];
    long long int iw[MODEL_TRIM_RES_SZ_IW > 0 ? MODEL_TRIM_RES_SZ_IW : 1];
    double w[MODEL_TRIM_RES_SZ_W > 0 ? MODEL_TRIM_RES_SZ_W : 1];
    int i;
    arg[0] = z;
    arg[1] = p;
    res[0] = r;
    if (MODEL_TRIM_RES(arg, res, iw, w, 0) != 0) return 1;
    for (i = 0; i < NZ; i++)
        if (!isfinite(r[i])) return 1;
    return 0;
}

static double norm2(const double *r) {
    double t = 0.0;
    int i;
    for (i = 0; i < NZ; i++) t += r[i] * r[i];
    return sqrt(t);
}

static int within_limits(const double *z) {
    int i;
    for (i = 0; i < 4; i++)
        if (!(fabs(z[i]) < control_limit_rad)) return 0;
    return z[6] > 5.0 && fabs(z[5]) < 1.2 && fabs(z[4]) < 1.2;
}

/* Newton's method from z; returns 0 when the scaled residual is below TOL_ACCEPT. */
static int trim_newton(double *z, const double *p) {
    double r[NZ], rn[NZ], zp[NZ], zn[NZ], jac[NZ * NZ], step[NZ], nr, a;
    int it, i, j, ok;
    if (trim_res(z, p, r)) return 1;
    nr = norm2(r);
    for (it = 0; it < TRIM_MAX_ITER && nr >= TOL_STOP; it++) {
        for (j = 0; j < NZ; j++) {
            memcpy(zp, z, sizeof zp);
            zp[j] += trim_dz[j];
            if (trim_res(zp, p, rn)) return 1;
            for (i = 0; i < NZ; i++) jac[i * NZ + j] = (rn[i] - r[i]) / trim_dz[j];
        }
        for (i = 0; i < NZ; i++) step[i] = -r[i];
        if (cosim_solve(NZ, 1, jac, step)) break;
        ok = 0;
        for (a = 1.0; a > 1e-3; a *= 0.5) {
            for (i = 0; i < NZ; i++) zn[i] = z[i] + a * step[i];
            if (!within_limits(zn) || trim_res(zn, p, rn)) continue;
            if (norm2(rn) < (1.0 - 1e-4 * a) * nr) { ok = 1; break; }
        }
        if (!ok) break;
        memcpy(z, zn, sizeof zn);
        memcpy(r, rn, sizeof rn);
        nr = norm2(r);
    }
    return nr < TOL_ACCEPT ? 0 : 1;
}

int MODEL_INIT(double *x, const double *u, const double *p, double *h_sub) {
    const double *arg[MODEL_TRIM_X_SZ_ARG > 0 ? MODEL_TRIM_X_SZ_ARG : 1];
    double *res[MODEL_TRIM_X_SZ_RES > 0 ? MODEL_TRIM_X_SZ_RES : 1];
    long long int iw[MODEL_TRIM_X_SZ_IW > 0 ? MODEL_TRIM_X_SZ_IW : 1];
    double w[MODEL_TRIM_X_SZ_W > 0 ? MODEL_TRIM_X_SZ_W : 1];
    double z[NZ], q[MODEL_NP];
    const double speed = p[MODEL_P_SPEED], tau = p[MODEL_P_TAU];
    int k, n;
    (void)u;
    if (!(speed >= 0.0 && speed <= 250.0)) return 1;
    if (p[MODEL_P_SIDESLIP] != 0.0 && p[MODEL_P_TRACK] != 0.0) return 1;
    if (!(fabs(p[MODEL_P_SIDESLIP]) < 90.0) || !(fabs(p[MODEL_P_CLIMB]) < 90.0)) return 1;
    if (!(tau > 0.0)) return 1;
    memcpy(z, model_trim_guess, sizeof(double) * 8);
    z[8] = (p[MODEL_P_SIDESLIP] != 0.0 ? p[MODEL_P_SIDESLIP] : p[MODEL_P_TRACK]) * 0.017453292519943295;
    memcpy(q, p, sizeof q);
    n = speed > 10.0 ? (int)ceil(speed / 10.0) : 1;
    for (k = 1; k <= n; k++) {
        q[MODEL_P_SPEED] = speed * k / n;
        if (trim_newton(z, k == n ? p : q)) return 1;
    }
    arg[0] = z;
    arg[1] = p;
    res[0] = x;
    if (MODEL_TRIM_X(arg, res, iw, w, 0) != 0) return 1;
    *h_sub = MODEL_SUBSTEP_S;
    if (MODEL_ACT_LAMBDA_H * tau < *h_sub) *h_sub = MODEL_ACT_LAMBDA_H * tau;
    return 0;
}
