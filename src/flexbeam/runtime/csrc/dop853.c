/* The one integrator of flexbeam's C backend (issue 23): written once, not generated.
 *
 * flexbeam.cbackend compiles it in one translation unit AFTER the generated kernels of a model
 * (generated/eom_<letters>.c, which define fb_rhs_into, fb_load_projection_body_into, fb_point_uv_into,
 * fb_energy_into and, with
 * FB_AXIAL, fb_reduced_system_into and fb_stretch_into). It is a transliteration of the numba
 * driver's step loop (derive/drivers.py `run`, derive/axial.py `run_reduced`): SciPy's DOP853
 * tableau (passed in from scipy.integrate._ivp.dop853_coefficients), error norm, initial step
 * (select_initial_step, order 7), step-size control and 7th-order dense output at the output
 * times; the loads are data (the table of profile terms of flexbeam.fast.compile_loads) evaluated
 * here; the deflection and non-finite checks and the status codes are those of the numba loop:
 *
 *   0 reached t_end, 1 diverged (deflection), 2 non-finite state, 3 step size too small,
 *   4 invalid (stop_valid), 5 max_steps, 6 singular matrix, 7 out of memory.
 *
 * Entry points (ctypes, flexbeam.cbackend): fb_run (one integration from t to t_end), fb_deriv
 * (the right-hand side, for tests and SciPy's solvers), fb_reduced_full (ν, ν̇ of the reduced
 * axial system), fb_samples (positions, energy and angular momentum of the output samples, from the
 * generated fb_point_uv_into and fb_energy_into), fb_abi (the layout version of the structs below).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define FB_ABI 5
#ifndef FB_RELIEF
#define FB_RELIEF 0  /* the generated file defines it as 1 for a model with the mean of w_c (effect relief) */
#endif

typedef struct {
    long na, nb, n;
    double Mb, J0;
    const double *Sxpsi, *Sxphi, *Mpsipsi, *Mpsiphi, *Mphiphi, *Rphiphi, *G, *Kpsi, *Kphi, *Dpsi, *Dphi, *Jphi, *Jphiphi;
} fb_model;

typedef struct {  /* flexbeam.fast.compile_loads, integer arrays as int64 */
    long nf, npts, ngen;
    const long *point_of, *is_body, *gen_dof, *ch_start, *kind;
    const double *par, *tab_t, *tab_v, *xP, *psiP, *phiP, *CP;
    const double *Cbar;  /* relief (FB_RELIEF): C̄ = (1/M_b) ∫γ C dV (nb x nb); unused otherwise */
} fb_loads;

typedef struct {  /* SciPy's DOP853 tableau: A (12x12), B (12), C (12), E3, E5 (13), D (4x16), AX (3x16), CX (3) */
    const double *A, *B, *C, *E3, *E5, *D, *AX, *CX;
} fb_tableau;

typedef struct {
    /* in */
    double rtol, atol, max_step, defl_div, defl_valid;
    long reduced, qs, m, ie, ntip, nts, stop_valid, max_steps;
    const double *tipphi, *ts;
    double *Ys;
    /* in and out */
    double t, h_abs;
    long k;
    /* out */
    double t_invalid;
    long status, nfev, nsteps, nrej;
} fb_run_args;

long fb_abi(void) { return FB_ABI; }

/* -- work arrays -------------------------------------------------------------------------------- */
typedef struct {
    double *M, *f, *F, *bx, *by, *X, *Kw;
    int singular;
} fb_work;

static int work_alloc(fb_work *W, long n, long npts) {
    long np = npts > 1 ? npts : 1;
    W->M = calloc((size_t)(n * n), sizeof(double));
    W->f = calloc((size_t)n, sizeof(double));
    W->F = calloc((size_t)n, sizeof(double));
    W->bx = calloc((size_t)np, sizeof(double));
    W->by = calloc((size_t)np, sizeof(double));
    W->X = calloc((size_t)(8 * n), sizeof(double));
    W->Kw = calloc((size_t)(n * n), sizeof(double));
    W->singular = 0;
    return W->M && W->f && W->F && W->bx && W->by && W->X && W->Kw;
}

static void work_free(fb_work *W) {
    free(W->M); free(W->f); free(W->F); free(W->bx); free(W->by); free(W->X); free(W->Kw);
}

/* -- loads as data -------------------------------------------------------------------------------- */
/* Sum of the profile terms a..b-1 at t: 0 constant, 1 pulse, 2 smoothed ramp, 3 cosine, 4 table. */
static double profile_sum(double t, long a, long b, const fb_loads *L) {
    const double pi = 3.14159265358979323846;
    double v = 0.0;
    for (long k = a; k < b; ++k) {
        long kd = L->kind[k];
        const double *p = L->par + 4 * k;
        double c = p[0];
        if (kd == 0) {
            v += c;
        } else if (kd == 1) {
            if (p[1] <= t && t < p[2]) v += c;
        } else if (kd == 2) {
            double V = p[1], tau = p[2], Te = p[3];
            if (0.0 <= t && t < tau)
                v += c * (V / tau) * (1.0 - cos(2.0 * pi * t / tau));
            else if (Te <= t && t < Te + tau)
                v -= c * (V / tau) * (1.0 - cos(2.0 * pi * (t - Te) / tau));
        } else if (kd == 3) {
            double Te = p[1];
            if (0.0 <= t && t <= Te) v += c * (1.0 - cos(2.0 * pi * t / Te));
        } else {
            long off = (long)p[1], m = (long)p[2];
            const double *tt = L->tab_t, *tv = L->tab_v;
            if (tt[off] <= t && t <= tt[off + m - 1]) {
                long j = off;
                while (j < off + m - 2 && tt[j + 1] <= t) j++;
                double w = tt[j + 1] > tt[j] ? (t - tt[j]) / (tt[j + 1] - tt[j]) : 0.0;
                v += c * (tv[j] + (tv[j + 1] - tv[j]) * w);
            }
        }
    }
    return v;
}

/* Body components (bx, by) of the point forces, summed per material point. */
static void body_components(double tl, const double *nu, const fb_loads *L, double *bx, double *by) {
    double c = cos(nu[2]), s = sin(nu[2]);
    for (long j = 0; j < L->npts; ++j) { bx[j] = 0.0; by[j] = 0.0; }
    for (long i = 0; i < L->nf; ++i) {
        double fx = profile_sum(tl, L->ch_start[2 * i], L->ch_start[2 * i + 1], L);
        double fy = profile_sum(tl, L->ch_start[2 * i + 1], L->ch_start[2 * i + 2], L);
        long j = L->point_of[i];
        if (L->is_body[i]) {
            bx[j] += fx;
            by[j] += fy;
        } else {
            bx[j] += c * fx + s * fy;
            by[j] += -s * fx + c * fy;
        }
    }
}

static void load_into(const fb_model *P, const fb_loads *L, const double *nu, const double *bx, const double *by,
                      double *F) {
#if FB_RELIEF
    fb_load_projection_body_into((int)P->na, (int)P->nb, (int)L->npts, nu, L->xP, L->psiP, L->phiP, L->CP, L->Cbar, bx, by,
                                 F);
#else
    fb_load_projection_body_into((int)P->na, (int)P->nb, (int)L->npts, nu, L->xP, L->psiP, L->phiP, L->CP, bx, by, F);
#endif
}

static void generalized_into(double tl, const fb_loads *L, double *F) {
    for (long g = 0; g < L->ngen; ++g) {
        long k = 2 * L->nf + g;
        F[L->gen_dof[g]] += profile_sum(tl, L->ch_start[k], L->ch_start[k + 1], L);
    }
}

/* M x = f into x (n x n, row-major): Gaussian elimination with partial pivoting in place (M and f
 * are overwritten). Returns 0, or 1 for a singular matrix. */
static int solve_into(long n, double *M, double *f, double *x) {
    for (long c = 0; c < n; ++c) {
        long p = c;
        double big = fabs(M[c * n + c]);
        for (long r = c + 1; r < n; ++r)
            if (fabs(M[r * n + c]) > big) { big = fabs(M[r * n + c]); p = r; }
        if (big == 0.0) return 1;
        if (p != c) {
            for (long j = c; j < n; ++j) { double tmp = M[c * n + j]; M[c * n + j] = M[p * n + j]; M[p * n + j] = tmp; }
            double tmp = f[c]; f[c] = f[p]; f[p] = tmp;
        }
        for (long r = c + 1; r < n; ++r) {
            double w = M[r * n + c] / M[c * n + c];
            if (w != 0.0) {
                for (long j = c + 1; j < n; ++j) M[r * n + j] -= w * M[c * n + j];
                f[r] -= w * f[c];
            }
        }
    }
    for (long r = n - 1; r >= 0; --r) {
        double acc = f[r];
        for (long j = r + 1; j < n; ++j) acc -= M[r * n + j] * x[j];
        x[r] = acc / M[r * n + r];
    }
    return 0;
}

#define FB_I(P) P->Mb, P->J0, P->Sxpsi, P->Sxphi, P->Mpsipsi, P->Mpsiphi, P->Mphiphi, P->Rphiphi, P->G, P->Kpsi, P->Kphi, P->Dpsi, P->Dphi, P->Jphi, P->Jphiphi

/* (M, f + F_ext) of the full model at (nu, nud) into W->M, W->f. */
static void full_force_into(const fb_model *P, const fb_loads *L, double t, const double *nu, const double *nud,
                            double t_hi, fb_work *W) {
    long n = P->n;
    fb_rhs_into((int)P->na, (int)P->nb, nu, nud, FB_I(P), W->M, W->f);
    double tl = t < t_hi ? t : t_hi;
    if (L->nf > 0) {
        body_components(tl, nu, L, W->bx, W->by);
        load_into(P, L, nu, W->bx, W->by, W->F);
        for (long i = 0; i < n; ++i) W->f[i] += W->F[i];
    }
    generalized_into(tl, L, W->f);
}

#if FB_AXIAL
/* time step of the load rate dF_q/dt by a one-sided difference along the motion [s] (x max(1, t)) */
#define LOAD_RATE_DT 1e-5

/* The reduced axial system at yr = (ν_r, ν̇_r): fills the rows nu, nud, nudd of W->X (derive/axial.py
 * reduced_solve of the numba driver, step by step). */
static void reduced_solve(const fb_model *P, const fb_loads *L, double t, const double *yr, double t_hi, fb_work *W) {
    long n = P->n, na = P->na, nr = n - na;
    double *M = W->M, *f = W->f, *F = W->F, *bx = W->bx, *by = W->by, *X = W->X, *Kw = W->Kw;
    double *nu = X, *nud = X + n, *nudd = X + 2 * n, *z = X + 3 * n, *F2 = X + 4 * n, *nu2 = X + 5 * n;
    double *rq = X + 6 * n, *qv = X + 7 * n;
    for (long i = 0; i < n; ++i) { nu[i] = 0.0; nud[i] = 0.0; nudd[i] = 0.0; F[i] = 0.0; F2[i] = 0.0; }
    for (long i = 0; i < 3; ++i) { nu[i] = yr[i]; nud[i] = yr[nr + i]; }
    for (long i = 3; i < nr; ++i) { nu[na + i] = yr[i]; nud[na + i] = yr[nr + i]; }
    double tl = t < t_hi ? t : t_hi;
    if (L->nf > 0) {
        body_components(tl, nu, L, bx, by);
        load_into(P, L, nu, bx, by, F);
    }
    generalized_into(tl, L, F);
    fb_stretch_into((int)na, (int)P->nb, nu, nud, nudd, FB_I(P), M, f);
    for (long i = 0; i < na; ++i) {
        rq[i] = f[3 + i] + F[3 + i];
        for (long j = 0; j < na; ++j) Kw[i * na + j] = M[(3 + i) * n + 3 + j];
    }
    if (solve_into(na, Kw, rq, qv)) W->singular = 1;
    for (long i = 0; i < na; ++i) nu[3 + i] = qv[i];
    fb_reduced_system_into((int)na, (int)P->nb, nu, nud, FB_I(P), M, f);
    if (L->nf > 0) {  /* the projection at the stretched state (moment arms) */
        load_into(P, L, nu, bx, by, F);
        generalized_into(tl, L, F);
    }
    int loaded = L->nf > 0;
    for (long g = 0; g < L->ngen; ++g)
        if (L->gen_dof[g] >= 3 && L->gen_dof[g] < 3 + na) loaded = 1;
    for (long i = 0; i < n; ++i)
        if (i < 3 || i >= 3 + na) f[i] += F[i];
    if (loaded) {  /* the q rows: the load rate dF_q/dt along the motion */
        double dt = LOAD_RATE_DT * (fabs(tl) > 1.0 ? fabs(tl) : 1.0);
        double t2 = tl + dt <= t_hi ? tl + dt : tl - dt;
        for (long i = 0; i < n; ++i) nu2[i] = nu[i] + (t2 - tl) * nud[i];
        if (L->nf > 0) {
            body_components(t2, nu2, L, bx, by);
            load_into(P, L, nu2, bx, by, F2);
        }
        generalized_into(t2, L, F2);
        for (long i = 3; i < 3 + na; ++i) f[i] += (F2[i] - F[i]) / (t2 - tl);
    }
    if (solve_into(n, M, f, z)) W->singular = 1;
    for (long i = 0; i < n; ++i) {
        if (i >= 3 && i < 3 + na) nud[i] = z[i];
        else nudd[i] = z[i];
    }
}
#endif

/* (ν̇, ν̈) of the integrated state y into out: the full model (reduced = 0) or the reduced axial dofs. */
static void deriv_into(const fb_model *P, const fb_loads *L, int reduced, double t, const double *y, double *out,
                       double t_hi, fb_work *W) {
    long n = P->n;
    if (!reduced) {
        full_force_into(P, L, t, y, y + n, t_hi, W);
        for (long i = 0; i < n; ++i) out[i] = y[n + i];
        if (solve_into(n, W->M, W->f, out + n)) W->singular = 1;
        return;
    }
#if FB_AXIAL
    long na = P->na, nr = n - na;
    reduced_solve(P, L, t, y, t_hi, W);
    const double *X = W->X;
    for (long i = 0; i < 3; ++i) { out[i] = y[nr + i]; out[nr + i] = X[2 * n + i]; }
    for (long i = 3; i < nr; ++i) { out[i] = y[nr + i]; out[nr + i] = X[2 * n + na + i]; }
#else
    W->singular = 1;  /* no reduced axial system without axial dofs (the runtime never asks) */
#endif
}

/* (ν̇, ν̈) at y into out; returns 0, 6 (singular) or 7 (memory). */
long fb_deriv(const fb_model *P, const fb_loads *L, long reduced, double t, const double *y, double *out, double t_hi) {
    fb_work W;
    if (!work_alloc(&W, P->n, L->npts)) { work_free(&W); return 7; }
    deriv_into(P, L, (int)reduced, t, y, out, t_hi, &W);
    long st = W.singular ? 6 : 0;
    work_free(&W);
    return st;
}

/* Full (ν, ν̇) of the reduced axial system at yr = (ν_r, ν̇_r) into nu, nud; returns 0, 1 (not axial), 6, 7. */
long fb_reduced_full(const fb_model *P, const fb_loads *L, double t, const double *yr, double *nu, double *nud,
                     double t_hi) {
#if FB_AXIAL
    fb_work W;
    if (!work_alloc(&W, P->n, L->npts)) { work_free(&W); return 7; }
    reduced_solve(P, L, t, yr, t_hi, &W);
    memcpy(nu, W.X, (size_t)P->n * sizeof(double));
    memcpy(nud, W.X + P->n, (size_t)P->n * sizeof(double));
    long st = W.singular ? 6 : 0;
    work_free(&W);
    return st;
#else
    (void)P; (void)L; (void)t; (void)yr; (void)nu; (void)nud; (void)t_hi;
    return 1;
#endif
}

/* The same for k samples at once: YR (k x nr2, the integrated reduced states) at the times T (k)
 * into Y (k x 2n); returns 0, 1 (not axial), 6 (singular at some sample), 7. One call per run for the
 * outputs (the per-sample calls from Python cost more than the solves). */
long fb_reduced_full_many(const fb_model *P, const fb_loads *L, long k, const double *T, const double *YR, long nr2,
                          double *Y, double t_hi) {
#if FB_AXIAL
    fb_work W;
    if (!work_alloc(&W, P->n, L->npts)) { work_free(&W); return 7; }
    long st = 0, n2 = 2 * P->n;
    for (long i = 0; i < k; i++) {
        reduced_solve(P, L, T[i], YR + i * nr2, t_hi, &W);
        memcpy(Y + i * n2, W.X, (size_t)n2 * sizeof(double));
        if (W.singular) st = 6;
    }
    work_free(&W);
    return st;
#else
    (void)P; (void)L; (void)k; (void)T; (void)YR; (void)nr2; (void)Y; (void)t_hi;
    return 1;
#endif
}

/* Outputs of the first k full samples Y[i] = (ν, ν̇) (k x 2n): positions pos (k x npt x 2) of the
 * points (xP, psiP, phiP, CP; npt of them), energy T + U (k) and angular momentum about the centroid
 * (row θ of M times ν̇) into H (k). Returns 0 or 7 (memory). */
long fb_samples(const fb_model *P, long k, const double *Y, long npt, const double *xP, const double *psiP,
                const double *phiP, const double *CP, const double *Cbar, double *pos, double *energy, double *H) {
    long n = P->n, np1 = npt > 1 ? npt : 1;
    double *M = calloc((size_t)(n * n), sizeof(double)), *f = calloc((size_t)n, sizeof(double));
    double *u = calloc((size_t)np1, sizeof(double)), *v = calloc((size_t)np1, sizeof(double));
    long st = 0;
    if (!(M && f && u && v)) {
        st = 7;
        goto out;
    }
    for (long i = 0; i < k; ++i) {
        const double *nu = Y + i * 2 * n, *nud = nu + n;
        double E[2];
        fb_rhs_into((int)P->na, (int)P->nb, nu, nud, FB_I(P), M, f);
        double h = 0.0;
        for (long j = 0; j < n; ++j) h += M[2 * n + j] * nud[j];
        H[i] = h;
        fb_energy_into((int)P->na, (int)P->nb, nu, nud, FB_I(P), E);
        energy[i] = E[0] + E[1];
#if FB_RELIEF
        fb_point_uv_into((int)P->na, (int)P->nb, (int)npt, nu, xP, psiP, phiP, CP, Cbar, u, v);
#else
        (void)Cbar;
        fb_point_uv_into((int)P->na, (int)P->nb, (int)npt, nu, xP, psiP, phiP, CP, u, v);
#endif
        double c = cos(nu[2]), s = sin(nu[2]);
        for (long j = 0; j < npt; ++j) {
            pos[(i * npt + j) * 2] = nu[0] + c * u[j] - s * v[j];
            pos[(i * npt + j) * 2 + 1] = nu[1] + s * u[j] + c * v[j];
        }
    }
out:
    free(M); free(f); free(u); free(v);
    return st;
}

static double dmin(double a, double b) { return a < b ? a : b; }
static double dmax(double a, double b) { return a > b ? a : b; }

/* DOP853 from a->t to t_end (as scipy.integrate.DOP853; the numba driver's `run`). y: the state
 * (in/out, length a->m). Returns a->status. */
long fb_run(const fb_model *P, const fb_loads *L, const fb_tableau *T, fb_run_args *a, double *y, double t_end) {
    const long m = a->m, n = P->n;
    const int reduced = (int)a->reduced;
    const double rtol = a->rtol, atol = a->atol, max_step = a->max_step;
    double t = a->t, h_abs = a->h_abs;
    long k = a->k;
    long nfev = 0, nsteps = 0, nrej = 0, status = 0;
    double t_invalid = -1.0;
    double *K = calloc((size_t)(16 * m), sizeof(double));
    double *ytmp = calloc((size_t)m, sizeof(double));
    double *y_new = calloc((size_t)m, sizeof(double));
    double *f = calloc((size_t)m, sizeof(double));
    double *f1 = calloc((size_t)m, sizeof(double));
    double *Fd = calloc((size_t)(7 * m), sizeof(double));
    fb_work W;
    int ok = work_alloc(&W, n, L->npts);
    if (!(ok && K && ytmp && y_new && f && f1 && Fd)) {
        status = 7;
        goto done;
    }
    const double t_hi = nextafter(t_end, -INFINITY);
    deriv_into(P, L, reduced, t, y, f, t_hi, &W);
    nfev = 1;
    if (h_abs <= 0.0) {  /* initial step as scipy's select_initial_step (order 7) */
        double d0 = 0.0, d1 = 0.0, d2 = 0.0;
        for (long i = 0; i < m; ++i) {
            double sc = atol + fabs(y[i]) * rtol;
            d0 += (y[i] / sc) * (y[i] / sc);
            d1 += (f[i] / sc) * (f[i] / sc);
        }
        d0 = sqrt(d0 / m);
        d1 = sqrt(d1 / m);
        double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
        h0 = dmin(h0, t_end - t);
        for (long i = 0; i < m; ++i) ytmp[i] = y[i] + h0 * f[i];
        deriv_into(P, L, reduced, t + h0, ytmp, f1, t_hi, &W);
        nfev += 1;
        for (long i = 0; i < m; ++i) {
            double sc = atol + fabs(y[i]) * rtol;
            double d = (f1[i] - f[i]) / sc;
            d2 += d * d;
        }
        d2 = sqrt(d2 / m) / h0;
        double h1;
        if (d1 <= 1e-15 && d2 <= 1e-15)
            h1 = dmax(1e-6, h0 * 1e-3);
        else
            h1 = pow(0.01 / dmax(d1, d2), 1.0 / 8.0);
        h_abs = dmin(dmin(100 * h0, h1), dmin(t_end - t, max_step));
    }
    while (t < t_end) {
        if (W.singular) { status = 6; break; }
        if (nsteps >= a->max_steps) { status = 5; break; }
        double min_step = 10 * fabs(nextafter(t, INFINITY) - t);
        h_abs = dmin(h_abs, max_step);
        if (h_abs < min_step) h_abs = min_step;
        int accepted = 0, rejected = 0;
        double h = 0.0, t_new = t;
        while (!accepted) {
            if (h_abs < min_step) { status = 3; break; }
            h = h_abs;
            t_new = t + h;
            if (t_new > t_end) t_new = t_end;
            h = t_new - t;
            h_abs = fabs(h);
            for (long i = 0; i < m; ++i) K[i] = f[i];
            for (int s = 1; s < 12; ++s) {  /* stages */
                for (long i = 0; i < m; ++i) {
                    double acc = 0.0;
                    for (int j = 0; j < s; ++j) acc += T->A[s * 12 + j] * K[j * m + i];
                    ytmp[i] = y[i] + h * acc;
                }
                deriv_into(P, L, reduced, t + T->C[s] * h, ytmp, K + s * m, t_hi, &W);
            }
            for (long i = 0; i < m; ++i) {
                double acc = 0.0;
                for (int j = 0; j < 12; ++j) acc += T->B[j] * K[j * m + i];
                y_new[i] = y[i] + h * acc;
            }
            deriv_into(P, L, reduced, t + h, y_new, K + 12 * m, t_hi, &W);
            nfev += 12;
            double n5 = 0.0, n3 = 0.0, err;
            for (long i = 0; i < m; ++i) {
                double sc = atol + dmax(fabs(y[i]), fabs(y_new[i])) * rtol;
                double a5 = 0.0, a3 = 0.0;
                for (int j = 0; j < 13; ++j) {
                    a5 += T->E5[j] * K[j * m + i];
                    a3 += T->E3[j] * K[j * m + i];
                }
                a5 /= sc;
                a3 /= sc;
                n5 += a5 * a5;
                n3 += a3 * a3;
            }
            if (n5 == 0.0 && n3 == 0.0)
                err = 0.0;
            else
                err = fabs(h) * n5 / sqrt((n5 + 0.01 * n3) * m);
            if (!isfinite(err)) err = 1e10;
            if (err < 1.0) {
                double factor = err == 0.0 ? 10.0 : dmin(10.0, 0.9 * pow(err, -1.0 / 8.0));
                if (rejected) factor = dmin(1.0, factor);
                h_abs *= factor;
                accepted = 1;
            } else {
                h_abs *= dmax(0.2, 0.9 * pow(err, -1.0 / 8.0));
                rejected = 1;
                nrej += 1;
            }
        }
        if (status != 0) break;
        nsteps += 1;
        int finite = 1;
        for (long i = 0; i < m; ++i)
            if (!isfinite(y_new[i])) finite = 0;
        if (!finite) { status = 2; break; }
        /* samples in (t, t_new] from the 7th-order dense output */
        if (k < a->nts && a->ts[k] <= t_new) {
            for (int s = 13; s < 16; ++s) {
                for (long i = 0; i < m; ++i) {
                    double acc = 0.0;
                    for (int j = 0; j < s; ++j) acc += T->AX[(s - 13) * 16 + j] * K[j * m + i];
                    ytmp[i] = y[i] + h * acc;
                }
                deriv_into(P, L, reduced, t + T->CX[s - 13] * h, ytmp, K + s * m, t_hi, &W);
            }
            nfev += 3;
            for (long i = 0; i < m; ++i) {
                double dlt = y_new[i] - y[i];
                Fd[0 * m + i] = dlt;
                Fd[1 * m + i] = h * f[i] - dlt;
                Fd[2 * m + i] = 2 * dlt - h * (K[12 * m + i] + f[i]);
                for (int r = 0; r < 4; ++r) {
                    double acc = 0.0;
                    for (int j = 0; j < 16; ++j) acc += T->D[r * 16 + j] * K[j * m + i];
                    Fd[(3 + r) * m + i] = h * acc;
                }
            }
            while (k < a->nts && a->ts[k] <= t_new) {
                double *Yk = a->Ys + k * m;
                if (a->ts[k] >= t_new) {
                    for (long i = 0; i < m; ++i) Yk[i] = y_new[i];
                } else {
                    double x = (a->ts[k] - t) / h;
                    for (long i = 0; i < m; ++i) {
                        double yy = 0.0;
                        for (int r = 0; r < 7; ++r) {
                            yy += Fd[(6 - r) * m + i];
                            if (r % 2 == 0) yy *= x;
                            else yy *= 1.0 - x;
                        }
                        Yk[i] = yy + y[i];
                    }
                }
                k += 1;
            }
        }
        t = t_new;
        for (long i = 0; i < m; ++i) {
            y[i] = y_new[i];
            f[i] = K[12 * m + i];
        }
        /* deflection of the tracked points relative to the frame */
        long nbt = P->nb;
        double dm = 0.0;
        for (long p = 0; p < a->ntip; ++p) {
            double d = 0.0;
            for (long j = 0; j < nbt; ++j) d += a->tipphi[p * nbt + j] * y[a->ie + j];
            dm = dmax(dm, fabs(d));
        }
        if (dm > a->defl_div) { status = 1; break; }
        if (dm > a->defl_valid && t_invalid < 0.0) {
            t_invalid = t;
            if (a->stop_valid) { status = 4; break; }
        }
    }
    if (status == 0 && W.singular) status = 6;
done:
    free(K); free(ytmp); free(y_new); free(f); free(f1); free(Fd);
    work_free(&W);
    a->t = t;
    a->h_abs = h_abs;
    a->k = k;
    a->t_invalid = t_invalid;
    a->status = status;
    a->nfev = nfev;
    a->nsteps = nsteps;
    a->nrej = nrej;
    return status;
}
