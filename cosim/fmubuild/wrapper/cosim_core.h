/* Generic core of the cosim FMUs: state, value references and the fixed-step integrator.
 *
 * The model is the CasADi-generated function MODEL_ODE(x, u, p) -> (dx, y) declared through
 * model_config.h. doStep holds the inputs constant over the communication step h and advances
 * the state by one of two methods, chosen when the FMU is built (MODEL_LTI):
 *
 * - Linear time-invariant models (MODEL_LTI = 1: the build proved symbolically that the
 *   Jacobian of f with respect to x and u depends on neither, nor on time), f = A x + B u + c,
 *   are integrated exactly for the held input (zero-order hold; Franklin, Powell & Workman,
 *   Digital Control of Dynamic Systems, 3rd ed., 1998, sec. 4.3.3, eq. 4.58):
 *
 *       x(t + h) = Phi(h) x(t) + Gamma(h) [u; 1],
 *       expm([[A, B, c], [0, 0, 0]] h) = [[Phi, Gamma], [0, I]]        (Van Loan, 1978)
 *
 *   A, B come from the generated Jacobian MODEL_LIN(x, u, p) -> (df/dx, df/du), c = f(0, 0, p).
 *   The matrix exponential is the diagonal (6, 6) Pade approximant with scaling and squaring
 *   (Golub & Van Loan, Matrix Computations, 4th ed., 2013, alg. 9.3.1), scaled to
 *   ||M h / 2^j||_inf <= 1/2, for which the approximant's relative error is below 4e-16.
 *   Phi and Gamma are computed at the first doStep after (re)initialisation and again only
 *   when h differs from the step they were computed for; they are part of the saved FMU state
 *   together with the parameters they belong to, so get/set FMU state stays consistent.
 *   When the outputs are affine too (MODEL_AFFINE_OUTPUT), y = C x + D u + e with C, D from
 *   MODEL_YLIN and e = g(0, 0, p), kept until a parameter changes.
 *
 * - Any other model (MODEL_LTI = 0) uses the classical fourth-order Runge-Kutta method
 *   (Hairer, Norsett & Wanner, Solving ODEs I, 2nd ed., 1993, sec. II.1) in
 *   n = ceil(h / h_sub) equal substeps, where
 *   h_sub = min(MODEL_SUBSTEP_MAX_S, MODEL_SUBSTEP_MAX_LAMBDA_H / ||df/dx||_inf) is set when
 *   initialisation ends (parameters are fixed from then on). The infinity norm bounds the
 *   spectral radius, so |lambda h| <= MODEL_SUBSTEP_MAX_LAMBDA_H for every mode of a linear
 *   model (for a nonlinear one, at the initial state).
 *
 * Value references: [0, NU) inputs, [NU, NU+NY) outputs, [VR_P0, VR_P0+NP) parameters,
 * [VR_X0, VR_X0+NX) states (read-only locals), VR_END time (the FMI 3 independent variable).
 */
#ifndef COSIM_CORE_H
#define COSIM_CORE_H

#include <math.h>
#include <string.h>

#include "model_config.h"
#include "cosim_linalg.h"

#ifndef MODEL_LTI
#define MODEL_LTI 0
#endif
#ifndef MODEL_AFFINE_OUTPUT
#define MODEL_AFFINE_OUTPUT 0
#endif

#define CORE_DIM(n) ((n) > 0 ? (n) : 1)
/* Order of the augmented matrix [[A, B, c], [0, 0, 0]] of the exact (LTI) step. */
#define CORE_NZ (MODEL_NX + MODEL_NU + 1)
#define VR_U0 0u
#define VR_Y0 ((unsigned)MODEL_NU)
#define VR_P0 ((unsigned)(MODEL_NU + MODEL_NY))
#define VR_X0 ((unsigned)(MODEL_NU + MODEL_NY + MODEL_NP))
#define VR_END ((unsigned)(MODEL_NU + MODEL_NY + MODEL_NP + MODEL_NX))

#if MODEL_LTI
/* What an LTI model computes from its parameters alone (its Jacobians are constant), with the
 * parameters it was computed for. fmi2Reset/fmi3Reset keep it, and it is used again while the
 * parameters are the same to the bit: a run after a reset (a fit makes tens of thousands)
 * then costs no matrix exponential, output Jacobian or substep Jacobian, and computes nothing
 * differently (the same function of the same bits). */
typedef struct {
    double zoh_h;                                     /* phi, gam, zcol hold for this step (0: none) */
    double zoh_p[CORE_DIM(MODEL_NP)];                 /* ... and these parameters */
    double phi[CORE_DIM(MODEL_NX * MODEL_NX)];        /* row-major nx x nx */
    double gam[CORE_DIM(MODEL_NX * (MODEL_NU + 1))];  /* row-major nx x (nu + 1), last column c */
    double zcol[CORE_DIM(MODEL_NX * (MODEL_NX + MODEL_NU + 1))]; /* [Phi Gamma]: column j at j nx, c last */
#if MODEL_AFFINE_OUTPUT
    int out_kept;                                     /* 1: cy, dy, ey hold for out_p */
    double out_p[CORE_DIM(MODEL_NP)];
    double cy[CORE_DIM(MODEL_NY * MODEL_NX)];         /* y = cy x + dy u + ey, row-major */
    double dy[CORE_DIM(MODEL_NY * MODEL_NU)];
    double ey[CORE_DIM(MODEL_NY)];
#endif
#ifndef MODEL_INIT
    int sub_kept;                                     /* 1: h_sub holds for sub_p */
    double sub_p[CORE_DIM(MODEL_NP)];
    double h_sub;
#endif
} CoreKept;

/* Whether parameters a and b are the same to the bit. */
#define CORE_SAME_P(a, b) (memcmp((a), (b), sizeof(double) * (size_t)MODEL_NP) == 0)
#endif

/* Everything that get/set FMU state saves and restores. */
typedef struct {
    unsigned magic;
    double time;
    double h_sub; /* RK4 substep limit, s */
    double x[CORE_DIM(MODEL_NX)];
    double u[CORE_DIM(MODEL_NU)];
    double p[CORE_DIM(MODEL_NP)];
#if MODEL_LTI
    double zoh_h; /* step (s) that k's phi and gam hold for now; 0: look at the next step */
    CoreKept k;
#endif
#if MODEL_LTI && MODEL_AFFINE_OUTPUT
    int out_ok;   /* 1: k's cy, dy, ey hold the current parameters' */
#endif
#if !MODEL_LTI
    /* outputs y of one evaluation at (yx, yu, yp): reading NY outputs after a step costs one
     * model evaluation, not NY (compared by value, so every way the state can change is seen) */
    int y_ok;
    double yx[CORE_DIM(MODEL_NX)], yu[CORE_DIM(MODEL_NU)], yp[CORE_DIM(MODEL_NP)], y[CORE_DIM(MODEL_NY)];
#endif
} CoreState;

#define CORE_MAGIC 0xC051F00Du

typedef enum { KIND_NONE, KIND_INPUT, KIND_OUTPUT, KIND_PARAMETER, KIND_STATE, KIND_TIME } CoreKind;

static CoreKind core_kind(unsigned vr, unsigned *index) {
    if (vr < VR_Y0) { *index = vr - VR_U0; return KIND_INPUT; }
    if (vr < VR_P0) { *index = vr - VR_Y0; return KIND_OUTPUT; }
    if (vr < VR_X0) { *index = vr - VR_P0; return KIND_PARAMETER; }
    if (vr < VR_END) { *index = vr - VR_X0; return KIND_STATE; }
    if (vr == VR_END) { *index = 0; return KIND_TIME; }
    return KIND_NONE;
}

static void core_reset(CoreState *s) {
    int i;
#if MODEL_LTI
    CoreKept kept = s->k; /* zeros (nothing kept) in a new instance */
#endif
    memset(s, 0, sizeof(*s));
#if MODEL_LTI
    s->k = kept;
#endif
    s->magic = CORE_MAGIC;
    for (i = 0; i < MODEL_NX; i++) s->x[i] = model_x_start[i];
    for (i = 0; i < MODEL_NU; i++) s->u[i] = model_u_start[i];
    for (i = 0; i < MODEL_NP; i++) s->p[i] = model_p_start[i];
    s->h_sub = MODEL_SUBSTEP_MAX_S;
}

/* Invalidate what was computed from the parameters (one of them changed). */
static void core_params_changed(CoreState *s) {
#if MODEL_LTI
    s->zoh_h = 0.0;
#endif
#if MODEL_LTI && MODEL_AFFINE_OUTPUT
    s->out_ok = 0;
#endif
    (void)s;
}

#ifndef CORE_INIT_ERROR
#define CORE_INIT_ERROR "the model's Jacobian is not finite at the start values"
#endif

/* Set h_sub from the current parameters and state; returns 0 on success. A model with its own
 * initialisation (model_config.h defines MODEL_INIT, e.g. the nonlinear helicopter's trim)
 * sets the state and the substep itself: MODEL_INIT(x, u, p, &h_sub) returns 0 on success. */
static int core_set_substep(CoreState *s) {
#ifdef MODEL_INIT
    core_params_changed(s);
    return MODEL_INIT(s->x, s->u, s->p, &s->h_sub);
#else
    const double *arg[CORE_DIM(MODEL_JAC_SZ_ARG)];
    double *res[CORE_DIM(MODEL_JAC_SZ_RES)];
    long long int iw[CORE_DIM(MODEL_JAC_SZ_IW)];
    double w[CORE_DIM(MODEL_JAC_SZ_W)];
    double J[CORE_DIM(MODEL_NX * MODEL_NX)], norm = 0.0, row;
    int i, j;
#if MODEL_LTI
    if (s->k.sub_kept && CORE_SAME_P(s->k.sub_p, s->p)) {
        core_params_changed(s);
        s->h_sub = s->k.h_sub;
        return 0;
    }
#endif
    arg[0] = s->x;
    arg[1] = s->u;
    arg[2] = s->p;
    res[0] = J;
    if (MODEL_JAC(arg, res, iw, w, 0) != 0) return 1;
    for (i = 0; i < MODEL_NX; i++) {
        row = 0.0;
        for (j = 0; j < MODEL_NX; j++) row += fabs(J[i + j * MODEL_NX]); /* column-major */
        if (row > norm) norm = row;
    }
    if (!isfinite(norm)) return 1;
    core_params_changed(s); /* initialisation may have changed the parameters */
    s->h_sub = MODEL_SUBSTEP_MAX_S;
    if (norm * s->h_sub > MODEL_SUBSTEP_MAX_LAMBDA_H) s->h_sub = MODEL_SUBSTEP_MAX_LAMBDA_H / norm;
#if MODEL_LTI
    s->k.sub_kept = 1;
    memcpy(s->k.sub_p, s->p, sizeof s->k.sub_p);
    s->k.h_sub = s->h_sub;
#endif
    return 0;
#endif
}

/* dx = f(x, u, p), y = g(x, u, p); either output pointer may be NULL. Returns 0 on success. */
static int core_eval(const CoreState *s, const double *x, double *dx, double *y) {
    const double *arg[CORE_DIM(MODEL_ODE_SZ_ARG)];
    double *res[CORE_DIM(MODEL_ODE_SZ_RES)];
    long long int iw[CORE_DIM(MODEL_ODE_SZ_IW)];
    double w[CORE_DIM(MODEL_ODE_SZ_W)];
    double dx_scratch[CORE_DIM(MODEL_NX)];
    double y_scratch[CORE_DIM(MODEL_NY)];
    arg[0] = x;
    arg[1] = s->u;
    arg[2] = s->p;
    res[0] = dx ? dx : dx_scratch;
    res[1] = y ? y : y_scratch;
    return MODEL_ODE(arg, res, iw, w, 0);
}


#if !MODEL_LTI
/* Advance the state by h seconds with RK4 substeps; returns as core_step. */
static int core_step_rk4(CoreState *s, double h) {
    double nf = ceil(h / s->h_sub - 1e-9);
    int n, k, i;
    double dt, k1[CORE_DIM(MODEL_NX)], k2[CORE_DIM(MODEL_NX)], k3[CORE_DIM(MODEL_NX)],
        k4[CORE_DIM(MODEL_NX)], xt[CORE_DIM(MODEL_NX)];
    if (!(nf <= 1e8)) return 3; /* a step that would take too many substeps */
    n = nf < 1.0 ? 1 : (int)nf;
    dt = h / n;
    for (k = 0; k < n; k++) {
        if (core_eval(s, s->x, k1, NULL)) return 1;
        for (i = 0; i < MODEL_NX; i++) xt[i] = s->x[i] + 0.5 * dt * k1[i];
        if (core_eval(s, xt, k2, NULL)) return 1;
        for (i = 0; i < MODEL_NX; i++) xt[i] = s->x[i] + 0.5 * dt * k2[i];
        if (core_eval(s, xt, k3, NULL)) return 1;
        for (i = 0; i < MODEL_NX; i++) xt[i] = s->x[i] + dt * k3[i];
        if (core_eval(s, xt, k4, NULL)) return 1;
        for (i = 0; i < MODEL_NX; i++) s->x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    for (i = 0; i < MODEL_NX; i++)
        if (!isfinite(s->x[i])) return 2;
    return 0;
}


#endif

#if MODEL_LTI && MODEL_AFFINE_OUTPUT
/* cy, dy (generated output Jacobians, constant) and ey = g(0, 0, p); returns 0 or 1. */
static int core_output_matrices(CoreState *s) {
    const double *arg[CORE_DIM(MODEL_YLIN_SZ_ARG)];
    double *res[CORE_DIM(MODEL_YLIN_SZ_RES)];
    long long int iw[CORE_DIM(MODEL_YLIN_SZ_IW)];
    double w[CORE_DIM(MODEL_YLIN_SZ_W)];
    double C[CORE_DIM(MODEL_NY * MODEL_NX)], D[CORE_DIM(MODEL_NY * MODEL_NU)];
    double zx[CORE_DIM(MODEL_NX)], zu[CORE_DIM(MODEL_NU)], save_u[CORE_DIM(MODEL_NU)];
    int i, j, rc;
    s->k.out_kept = 0;
    arg[0] = s->x;
    arg[1] = s->u;
    arg[2] = s->p;
    res[0] = C;
    res[1] = D;
    if (MODEL_YLIN(arg, res, iw, w, 0) != 0) return 1;
    memset(zx, 0, sizeof zx);
    memset(zu, 0, sizeof zu);
    memcpy(save_u, s->u, sizeof save_u);
    memcpy(s->u, zu, sizeof zu);
    rc = core_eval(s, zx, NULL, s->k.ey);
    memcpy(s->u, save_u, sizeof save_u);
    if (rc != 0) return 1;
    for (i = 0; i < MODEL_NY; i++) {
        if (!isfinite(s->k.ey[i])) return 1;
        for (j = 0; j < MODEL_NX; j++) s->k.cy[i * MODEL_NX + j] = C[i + j * MODEL_NY]; /* column-major in */
        for (j = 0; j < MODEL_NU; j++) s->k.dy[i * MODEL_NU + j] = D[i + j * MODEL_NY];
    }
    memcpy(s->k.out_p, s->p, sizeof s->k.out_p);
    s->k.out_kept = 1;
    s->out_ok = 1;
    return 0;
}
#endif

/* Output i at the current state and inputs (NaN if the model evaluation fails). An affine
 * output of an LTI model is y = cy x + dy u + ey with matrices kept from the parameters, which
 * skips re-evaluating the parameter expressions of g at every call. */
static double core_output(CoreState *s, unsigned i) {
#if MODEL_LTI && MODEL_AFFINE_OUTPUT
    double t;
    int j;
    if (!s->out_ok) {
        if (s->k.out_kept && CORE_SAME_P(s->k.out_p, s->p))
            s->out_ok = 1;
        else if (core_output_matrices(s) != 0)
            return NAN;
    }
    t = s->k.ey[i];
    for (j = 0; j < MODEL_NX; j++) t += s->k.cy[i * MODEL_NX + j] * s->x[j];
    for (j = 0; j < MODEL_NU; j++) t += s->k.dy[i * MODEL_NU + j] * s->u[j];
    return t;
#else
    if (!s->y_ok || memcmp(s->yx, s->x, sizeof s->yx) || memcmp(s->yu, s->u, sizeof s->yu)
        || memcmp(s->yp, s->p, sizeof s->yp)) {
        s->y_ok = 0;
#ifdef MODEL_OUT
        /* a model that generates its outputs alone (y = g(x, u, p) without f) */
        const double *arg[CORE_DIM(MODEL_OUT_SZ_ARG)];
        double *res[CORE_DIM(MODEL_OUT_SZ_RES)];
        long long int iw[CORE_DIM(MODEL_OUT_SZ_IW)];
        double w[CORE_DIM(MODEL_OUT_SZ_W)];
        arg[0] = s->x;
        arg[1] = s->u;
        arg[2] = s->p;
        res[0] = s->y;
        if (MODEL_OUT(arg, res, iw, w, 0) != 0) return NAN;
#else
        if (core_eval(s, s->x, NULL, s->y) != 0) return NAN;
#endif
        memcpy(s->yx, s->x, sizeof s->yx);
        memcpy(s->yu, s->u, sizeof s->yu);
        memcpy(s->yp, s->p, sizeof s->yp);
        s->y_ok = 1;
    }
    return s->y[i];
#endif
}

#if MODEL_LTI
/* c = a b for n x n row-major matrices (c must not alias a or b). */
static void core_matmul(int n, const double *a, const double *b, double *c) {
    int i, j, k;
    double t;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            t = 0.0;
            for (k = 0; k < n; k++) t += a[i * n + k] * b[k * n + j];
            c[i * n + j] = t;
        }
}

/* e = expm(m) for the n x n row-major m (n <= CORE_NZ): the (6, 6) Pade approximant with
 * scaling and squaring (Golub & Van Loan, 4th ed., alg. 9.3.1). Returns 0, or 1 if m is not
 * finite or the Pade denominator is singular. */
static int core_expm(int n, const double *m, double *e) {
    enum { Q = 6 };
    double x[CORE_NZ * CORE_NZ], xk[CORE_NZ * CORE_NZ], tmp[CORE_NZ * CORE_NZ];
    double num[CORE_NZ * CORE_NZ], den[CORE_NZ * CORE_NZ];
    double norm = 0.0, row, c = 1.0, scale;
    int i, j, k, sq = 0, ex;
    for (i = 0; i < n; i++) {
        row = 0.0;
        for (j = 0; j < n; j++) row += fabs(m[i * n + j]);
        if (row > norm) norm = row;
    }
    if (!isfinite(norm)) return 1;
    if (norm > 0.5) {
        (void)frexp(norm, &ex); /* norm = f 2^ex, 0.5 <= f < 1 */
        sq = ex + 1;            /* norm / 2^sq = f / 2 < 1/2 */
    }
    scale = ldexp(1.0, -sq);
    for (i = 0; i < n * n; i++) {
        x[i] = m[i] * scale;
        xk[i] = x[i];
        num[i] = den[i] = 0.0;
    }
    for (i = 0; i < n; i++) num[i * n + i] = den[i * n + i] = 1.0;
    /* c_k = c_{k-1} (q - k + 1) / ((2q - k + 1) k); N = sum c_k X^k, D = sum (-1)^k c_k X^k */
    for (k = 1; k <= Q; k++) {
        c *= (double)(Q - k + 1) / (double)((2 * Q - k + 1) * k);
        for (i = 0; i < n * n; i++) {
            num[i] += c * xk[i];
            den[i] += ((k & 1) ? -c : c) * xk[i];
        }
        if (k < Q) {
            core_matmul(n, xk, x, tmp);
            memcpy(xk, tmp, sizeof(double) * (size_t)(n * n));
        }
    }
    if (cosim_solve(n, n, den, num)) return 1; /* num <- D^-1 N */
    for (k = 0; k < sq; k++) {
        core_matmul(n, num, num, tmp);
        memcpy(num, tmp, sizeof(double) * (size_t)(n * n));
    }
    memcpy(e, num, sizeof(double) * (size_t)(n * n));
    for (i = 0; i < n * n; i++)
        if (!isfinite(e[i])) return 1;
    return 0;
}

/* Phi(h), Gamma(h) of the current parameters into s; returns 0, or 1 if the model evaluation
 * or the matrix exponential failed. */
static int core_zoh(CoreState *s, double h) {
    const double *arg[CORE_DIM(MODEL_LIN_SZ_ARG)];
    double *res[CORE_DIM(MODEL_LIN_SZ_RES)];
    long long int iw[CORE_DIM(MODEL_LIN_SZ_IW)];
    double w[CORE_DIM(MODEL_LIN_SZ_W)];
    double A[CORE_DIM(MODEL_NX * MODEL_NX)], B[CORE_DIM(MODEL_NX * MODEL_NU)];
    double zx[CORE_DIM(MODEL_NX)], zu[CORE_DIM(MODEL_NU)], f0[CORE_DIM(MODEL_NX)], y0[CORE_DIM(MODEL_NY)];
    double m[CORE_NZ * CORE_NZ], e[CORE_NZ * CORE_NZ];
    const double *oarg[CORE_DIM(MODEL_ODE_SZ_ARG)];
    double *ores[CORE_DIM(MODEL_ODE_SZ_RES)];
    long long int oiw[CORE_DIM(MODEL_ODE_SZ_IW)];
    double ow[CORE_DIM(MODEL_ODE_SZ_W)];
    int i, j;
    const int n = CORE_NZ;
    /* The Jacobians are constant; evaluate them at the current point. */
    arg[0] = s->x;
    arg[1] = s->u;
    arg[2] = s->p;
    res[0] = A;
    res[1] = B;
    if (MODEL_LIN(arg, res, iw, w, 0) != 0) return 1;
    /* c = f(0, 0, p): the affine part. */
    memset(zx, 0, sizeof zx);
    memset(zu, 0, sizeof zu);
    oarg[0] = zx;
    oarg[1] = zu;
    oarg[2] = s->p;
    ores[0] = f0;
    ores[1] = y0;
    if (MODEL_ODE(oarg, ores, oiw, ow, 0) != 0) return 1;
    memset(m, 0, sizeof m);
    for (i = 0; i < MODEL_NX; i++) {
        for (j = 0; j < MODEL_NX; j++) m[i * n + j] = A[i + j * MODEL_NX] * h; /* column-major in */
        for (j = 0; j < MODEL_NU; j++) m[i * n + MODEL_NX + j] = B[i + j * MODEL_NX] * h;
        m[i * n + MODEL_NX + MODEL_NU] = f0[i] * h;
    }
    if (core_expm(n, m, e)) return 1;
    s->k.zoh_h = 0.0; /* what k holds changes now */
    for (i = 0; i < MODEL_NX; i++) {
        for (j = 0; j < MODEL_NX; j++) s->k.phi[i * MODEL_NX + j] = e[i * n + j];
        for (j = 0; j <= MODEL_NU; j++) s->k.gam[i * (MODEL_NU + 1) + j] = e[i * n + MODEL_NX + j];
        for (j = 0; j < n; j++) s->k.zcol[j * MODEL_NX + i] = e[i * n + j];
    }
    memcpy(s->k.zoh_p, s->p, sizeof s->k.zoh_p);
    s->k.zoh_h = h;
    s->zoh_h = h;
    return 0;
}

#if (defined(__GNUC__) || defined(__clang__)) && !defined(CORE_NO_PAIRS)
/* Two doubles, operated on lane by lane (SSE2 on x86-64, NEON on arm64): each lane's product
 * and sum are the IEEE operations of a scalar double. */
typedef double core_v2 __attribute__((vector_size(16)));
#define CORE_PAIRS 1
#else
#define CORE_PAIRS 0
#endif

/* Rows i0 .. i0 + 2 k - 1 of xn = c + Phi x + Gamma u, k <= 4 pairs of rows at once. */
#if CORE_PAIRS
static void core_zoh_rows(const CoreState *s, int i0, int k, double *xn) {
    const int nz = MODEL_NX + MODEL_NU;
    const double *col = s->k.zcol + i0;
    core_v2 a0, a1, a2, a3, v;
    int j;
    a0 = a1 = a2 = a3 = (core_v2){0.0, 0.0};
    memcpy(&a0, col + nz * MODEL_NX, sizeof a0);
    if (k > 1) memcpy(&a1, col + nz * MODEL_NX + 2, sizeof a1);
    if (k > 2) memcpy(&a2, col + nz * MODEL_NX + 4, sizeof a2);
    if (k > 3) memcpy(&a3, col + nz * MODEL_NX + 6, sizeof a3);
    for (j = 0; j < nz; j++, col += MODEL_NX) {
        core_v2 c0, c1, c2, c3;
        double z = j < MODEL_NX ? s->x[j] : s->u[j - MODEL_NX];
        v = (core_v2){z, z};
        memcpy(&c0, col, sizeof c0);
        a0 += c0 * v;
        if (k > 1) { memcpy(&c1, col + 2, sizeof c1); a1 += c1 * v; }
        if (k > 2) { memcpy(&c2, col + 4, sizeof c2); a2 += c2 * v; }
        if (k > 3) { memcpy(&c3, col + 6, sizeof c3); a3 += c3 * v; }
    }
    memcpy(xn, &a0, sizeof a0);
    if (k > 1) memcpy(xn + 2, &a1, sizeof a1);
    if (k > 2) memcpy(xn + 4, &a2, sizeof a2);
    if (k > 3) memcpy(xn + 6, &a3, sizeof a3);
}
#endif

/* x <- Phi x + Gamma [u; 1]; returns as core_step.
 *
 * Row i is c_i + Phi_i0 x_0 + ... + Gamma_i0 u_0 + ..., summed in that order. The rows are
 * summed side by side (pairs of rows in the two lanes of a vector, up to eight rows at once),
 * as independent chains of additions, where one row at a time waits on each of its additions.
 * Every row's operations and their order are those of a row-by-row sum (no fused multiply-add,
 * no reassociation), so the state is the same to the bit. */
static int core_step_zoh(CoreState *s, double h) {
    double xn[CORE_DIM(MODEL_NX)], t;
    int i, j;
    if (s->zoh_h != h) {
        if (s->k.zoh_h == h && CORE_SAME_P(s->k.zoh_p, s->p))
            s->zoh_h = h; /* what it computed for these parameters before a reset */
        else if (core_zoh(s, h) != 0)
            return 1;
    }
    i = 0;
#if CORE_PAIRS
    for (; i + 2 <= MODEL_NX; i += 8) {
        int pairs = (MODEL_NX - i) / 2;
        core_zoh_rows(s, i, pairs > 4 ? 4 : pairs, xn + i);
        if (pairs < 4) { i += 2 * pairs; break; }
    }
#endif
    for (; i < MODEL_NX; i++) {
        t = s->k.gam[i * (MODEL_NU + 1) + MODEL_NU];
        for (j = 0; j < MODEL_NX; j++) t += s->k.phi[i * MODEL_NX + j] * s->x[j];
        for (j = 0; j < MODEL_NU; j++) t += s->k.gam[i * (MODEL_NU + 1) + j] * s->u[j];
        xn[i] = t;
    }
    for (i = 0; i < MODEL_NX; i++) {
        if (!isfinite(xn[i])) return 2;
        s->x[i] = xn[i];
    }
    return 0;
}
#endif

/* Advance the state by h seconds (held inputs); returns 0 on success, 1 if the model
 * evaluation failed, 2 if the state is no longer finite, 3 if h is not finite or needs over
 * 1e8 RK4 substeps. */
static int core_step(CoreState *s, double h) {
    if (!isfinite(h)) return 3;
#if MODEL_LTI
    return core_step_zoh(s, h);
#else
    return core_step_rk4(s, h);
#endif
}

/* Read any variable; returns 0 on success, -1 for an unknown value reference. */
static int core_get(CoreState *s, unsigned vr, double *value) {
    unsigned i;
    switch (core_kind(vr, &i)) {
    case KIND_INPUT: *value = s->u[i]; return 0;
    case KIND_OUTPUT: *value = core_output(s, i); return 0;
    case KIND_PARAMETER: *value = s->p[i]; return 0;
    case KIND_STATE: *value = s->x[i]; return 0;
    case KIND_TIME: *value = s->time; return 0;
    default: return -1;
    }
}

#endif
