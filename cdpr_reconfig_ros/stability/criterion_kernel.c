/* Compiled kernel of the criterion's fast path (cdpr_reconfig_ros/kernel.py loads it with ctypes).
 *
 * Per (pose, cable set) row it does what criterion.evaluate's numpy fast path does for a row whose
 * rank is 6 beyond doubt: the cable geometry (Eq. 1), the Gram matrix's Cholesky rank test, the
 * closed form (Eq. 11), the Farkas test of its y, the semismooth Newton solve of the dual
 * (forces.py), the stiffness sym(K) (Eq. 4, stiffness.py) and the Cholesky stability certificate.
 * Rows the numpy path decides otherwise (a zero-length cable, a rank not certified by the Gram
 * matrix, an undecided Newton solve that needs the LP, more than MAX_CABLES cables) are handed
 * back as CODE_DEFER; a feasible row without the certificate as CODE_EIGENVALUES (its eigenvalues
 * decide). Same formulas and order of operations as the numpy code; no fused multiply-adds (built
 * with -ffp-contract=off), so the answers agree to round-off (test/test_criterion_paths.py).
 *
 * Units: m, N, N m; arrays row-major, doubles.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#define MAX_CABLES 64
#define MAX_NEWTON_ITERATIONS 40  /* forces.MAX_NEWTON_ITERATIONS */
#define RESIDUAL_TOLERANCE 1e-10  /* forces.RESIDUAL_TOLERANCE */
#define FULL_RANK_CLEARANCE 1e-6  /* solvability.FULL_RANK_CLEARANCE */
#define MIN_CABLE_LENGTH 1e-9     /* kinematics.MIN_CABLE_LENGTH */
#define BACKTRACKING_STEPS 16     /* forces.STEP_SIZES: 0.5^1 ... 0.5^16 */

enum { CODE_STABLE = 0, CODE_INFEASIBLE = 3, CODE_EIGENVALUES = -1, CODE_DEFER = -2 };

/* par[]: the robot's numbers (kernel.py PARAMETERS has the same order) */
enum { P_FMIN, P_FMAX, P_FREF, P_EA, P_EIG_TOL, P_NEWTON, P_LOAD, P_COM = P_LOAD + 3, P_COUNT = P_COM + 3 };

typedef struct {
    int m;                   /* cables present */
    double col[MAX_CABLES][6]; /* columns A_i = [u_i; p_i x u_i] of A^T */
    double w[6];             /* wrench w_P */
    double lo, hi, fref;     /* limits and reference tension [N] */
    double scale;            /* forces.distribute's scale [N] */
} system_t;

static double dot6(const double *a, const double *b) {
    double s = 0.0;
    for (int r = 0; r < 6; r++) s += a[r] * b[r];
    return s;
}

static double norm6(const double *a) { return sqrt(dot6(a, a)); }

/* Cholesky factorisation of a symmetric 6 x 6 matrix: 1 when positive definite. */
static int positive_definite(const double a[6][6]) {
    double l[6][6];
    for (int j = 0; j < 6; j++) {
        double d = a[j][j];
        for (int k = 0; k < j; k++) d -= l[j][k] * l[j][k];
        if (!(d > 0.0)) return 0;
        l[j][j] = sqrt(d);
        for (int i = j + 1; i < 6; i++) {
            double s = a[i][j];
            for (int k = 0; k < j; k++) s -= l[i][k] * l[j][k];
            l[i][j] = s / l[j][j];
        }
    }
    return 1;
}

/* x = a^-1 b for a 6 x 6 matrix by LU with partial pivoting (as LAPACK's gesv): 0 if singular. */
static int solve6(const double a_in[6][6], const double *b, double *x) {
    double a[6][6], y[6];
    memcpy(a, a_in, sizeof a);
    memcpy(y, b, sizeof y);
    for (int j = 0; j < 6; j++) {
        int p = j;
        for (int i = j + 1; i < 6; i++)
            if (fabs(a[i][j]) > fabs(a[p][j])) p = i;
        if (a[p][j] == 0.0) return 0;
        if (p != j) {
            for (int k = 0; k < 6; k++) {
                double t = a[j][k];
                a[j][k] = a[p][k];
                a[p][k] = t;
            }
            double t = y[j];
            y[j] = y[p];
            y[p] = t;
        }
        for (int i = j + 1; i < 6; i++) {
            double f = a[i][j] / a[j][j];
            for (int k = j + 1; k < 6; k++) a[i][k] -= f * a[j][k];
            y[i] -= f * y[j];
        }
    }
    for (int i = 5; i >= 0; i--) {
        double s = y[i];
        for (int k = i + 1; k < 6; k++) s -= a[i][k] * x[k];
        x[i] = s / a[i][i];
    }
    return 1;
}

static double clip(double z, double lo, double hi) { return fmin(fmax(z, lo), hi); }

/* forces._certifies: min over the box of mu^T (A^T f + w) > 0 proves that no f in it balances w. */
static int certifies(const system_t *s, const double *mu) {
    double inf = dot6(mu, s->w);
    for (int i = 0; i < s->m; i++) {
        double si = dot6(mu, s->col[i]);
        inf += fmin(s->lo * si, s->hi * si);
    }
    return inf > 1e-11 * s->scale * norm6(mu);
}

/* forces._dual_point: z = f_ref - A mu, f = clip(z), g = A^T f + w; returns the dual value q. */
static double dual_point(const system_t *s, const double *mu, double *z, double *f, double *g) {
    double dd = 0.0;
    memcpy(g, s->w, 6 * sizeof(double));
    for (int i = 0; i < s->m; i++) {
        z[i] = s->fref - dot6(mu, s->col[i]);
        f[i] = clip(z[i], s->lo, s->hi);
        double d = f[i] - s->fref;
        dd += d * d;
        for (int r = 0; r < 6; r++) g[r] += f[i] * s->col[i][r];
    }
    return 0.5 * dd + dot6(mu, g);
}

/* forces._line_search: 1 on Armijo or a halved residual, else the largest 0.5^k passing Armijo, else 0. */
static double line_search(const system_t *s, const double *mu, const double *step, double q, const double *g) {
    double z[MAX_CABLES], f[MAX_CABLES], gt[6], trial[6];
    double slope = dot6(g, step);
    for (int r = 0; r < 6; r++) trial[r] = mu[r] + step[r];
    double q_full = dual_point(s, trial, z, f, gt);
    if (q_full >= q + 1e-4 * slope || norm6(gt) <= 0.5 * norm6(g)) return 1.0;
    double t = 1.0;
    for (int k = 0; k < BACKTRACKING_STEPS; k++) {
        t *= 0.5;
        for (int r = 0; r < 6; r++) trial[r] = mu[r] + t * step[r];
        if (dual_point(s, trial, z, f, gt) >= q + 1e-4 * t * slope) return t;
    }
    return 0.0;
}

/* forces._newton_step: the Levenberg-Marquardt-damped semismooth Newton step on the dual. */
static int newton_step(const system_t *s, const double *z, const double *g, double *step) {
    double h[6][6] = {{0.0}};
    for (int i = 0; i < s->m; i++) {
        if (!(z[i] > s->lo && z[i] < s->hi)) continue;
        for (int r = 0; r < 6; r++)
            for (int c = 0; c < 6; c++) h[r][c] += s->col[i][r] * s->col[i][c];
    }
    double trace = 0.0;
    for (int r = 0; r < 6; r++) trace += h[r][r];
    double reg = 1e-4 * norm6(g) / s->scale * (trace + 1.0) + 1e-12;
    for (int r = 0; r < 6; r++) h[r][r] += reg;
    return solve6(h, g, step);
}

/* forces._dual_newton for one system from mu = y: 1 solved (f), -1 certified infeasible, 0 undecided. */
static int dual_newton(const system_t *s, const double *y, double *f) {
    double mu[6], z[MAX_CABLES], g[6], step[6];
    memcpy(mu, y, sizeof mu);
    for (int it = 0; it < MAX_NEWTON_ITERATIONS; it++) {
        double q = dual_point(s, mu, z, f, g);
        if (norm6(g) <= RESIDUAL_TOLERANCE * s->scale) return 1;
        if (certifies(s, mu)) return -1;
        if (!newton_step(s, z, g, step)) return 0;
        if (certifies(s, step)) return -1;
        double t = line_search(s, mu, step, q, g);
        if (t == 0.0) return 0;
        for (int r = 0; r < 6; r++) mu[r] += t * step[r];
    }
    return 0;
}

static void skew(const double *v, double k[3][3]) {
    k[0][0] = 0.0, k[0][1] = -v[2], k[0][2] = v[1];
    k[1][0] = v[2], k[1][1] = 0.0, k[1][2] = -v[0];
    k[2][0] = -v[1], k[2][1] = v[0], k[2][2] = 0.0;
}

static void cross(const double *a, const double *b, double *out) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* stiffness.stiffness_matrix and criterion._symmetric_stiffness: sym(K) of Eq. (4). */
static void symmetric_stiffness(const system_t *s, const double *len, const double (*p)[3], const double *f,
                                const double *par, const double *arm, double sym[6][6]) {
    double k[6][6] = {{0.0}}, mp[3][3] = {{0.0}}, cp[3] = {0.0}, sum_c = 0.0;
    for (int i = 0; i < s->m; i++) {
        double inv_l = 1.0 / len[i], c = f[i] * inv_l, kk = par[P_EA] * inv_l - c;
        const double *a = s->col[i];
        for (int r = 0; r < 6; r++)
            for (int q = 0; q < 6; q++) k[r][q] += a[r] * kk * a[q];
        for (int r = 0; r < 3; r++) {
            double v = f[i] * a[r] + c * p[i][r];
            for (int q = 0; q < 3; q++) mp[q][r] += p[i][q] * v;
            cp[r] += c * p[i][r];
        }
        sum_c += c;
    }
    double kcp[3][3], kf[3][3], ka[3][3];
    skew(cp, kcp);
    skew(par + P_LOAD, kf);
    skew(arm, ka);
    double trace = mp[0][0] + mp[1][1] + mp[2][2];
    for (int r = 0; r < 3; r++) {
        k[r][r] += sum_c;
        for (int q = 0; q < 3; q++) {
            k[r][3 + q] -= kcp[r][q];
            k[3 + r][q] += kcp[r][q];
            k[3 + r][3 + q] += (r == q ? trace : 0.0) - mp[r][q];
            double load = kf[r][0] * ka[0][q] + kf[r][1] * ka[1][q] + kf[r][2] * ka[2][q];
            k[3 + r][3 + q] -= load;
        }
    }
    for (int r = 0; r < 6; r++)
        for (int q = 0; q < 6; q++) sym[r][q] = 0.5 * (k[r][q] + k[q][r]);
}

/* criterion._classify's certificate: sym - 2 tol |sym|_F I positive definite means stable. */
static int certified_stable(const double sym[6][6], double tolerance) {
    double a[6][6], fro = 0.0;
    for (int r = 0; r < 6; r++)
        for (int q = 0; q < 6; q++) fro += sym[r][q] * sym[r][q];
    double shift = 2.0 * tolerance * sqrt(fro);
    memcpy(a, sym, sizeof a);
    for (int r = 0; r < 6; r++) a[r][r] -= shift;
    return positive_definite(a);
}

/* One row; returns its code and fills f (m_all,) and sym (6, 6). */
static int row(long m_all, const double *frame, const double *platform, const uint8_t *mask, const double *pos,
               const double *rot, const double *par, double scale, double *tensions, double sym[6][6]) {
    system_t s;
    double len[MAX_CABLES], p[MAX_CABLES][3], f[MAX_CABLES];
    int slot[MAX_CABLES];
    s.m = 0, s.lo = par[P_FMIN], s.hi = par[P_FMAX], s.fref = par[P_FREF], s.scale = scale;
    memset(sym, 0, 36 * sizeof(double));
    for (long j = 0; j < m_all; j++) tensions[j] = 0.0;
    for (long j = 0; j < m_all; j++) {
        if (!mask[j]) continue;
        if (s.m == MAX_CABLES) return CODE_DEFER;
        const double *a = frame + 3 * j, *b = platform + 3 * j;
        double *pi = p[s.m], vec[3], *u = s.col[s.m];
        for (int r = 0; r < 3; r++) {
            pi[r] = b[0] * rot[3 * r] + b[1] * rot[3 * r + 1] + b[2] * rot[3 * r + 2];
            vec[r] = a[r] - pos[r] - pi[r];
        }
        double l = sqrt(vec[0] * vec[0] + vec[1] * vec[1] + vec[2] * vec[2]);
        if (l < MIN_CABLE_LENGTH) return CODE_DEFER;
        for (int r = 0; r < 3; r++) u[r] = vec[r] / l;
        cross(pi, u, u + 3);
        len[s.m] = l;
        slot[s.m] = (int)j;
        s.m++;
    }
    double gram[6][6] = {{0.0}}, trace = 0.0;
    for (int i = 0; i < s.m; i++)
        for (int r = 0; r < 6; r++)
            for (int c = 0; c < 6; c++) gram[r][c] += s.col[i][r] * s.col[i][c];
    for (int r = 0; r < 6; r++) trace += gram[r][r];
    double shifted[6][6];
    memcpy(shifted, gram, sizeof shifted);
    for (int r = 0; r < 6; r++) shifted[r][r] -= FULL_RANK_CLEARANCE * trace;
    if (!positive_definite(shifted)) return CODE_DEFER;

    double arm[3], rhs[6], y[6];
    for (int r = 0; r < 3; r++) {
        arm[r] = rot[3 * r] * par[P_COM] + rot[3 * r + 1] * par[P_COM + 1] + rot[3 * r + 2] * par[P_COM + 2];
        s.w[r] = par[P_LOAD + r];
    }
    cross(arm, par + P_LOAD, s.w + 3);
    for (int r = 0; r < 6; r++) {
        rhs[r] = 0.0;
        for (int i = 0; i < s.m; i++) rhs[r] += s.col[i][r] * s.fref;
        rhs[r] += s.w[r];
    }
    if (!solve6(gram, rhs, y)) return CODE_DEFER;
    double tol = 1e-9 * scale;
    int within = 1;
    for (int i = 0; i < s.m; i++) {
        f[i] = s.fref - dot6(y, s.col[i]);
        within &= f[i] >= s.lo - tol && f[i] <= s.hi + tol;
    }
    for (int i = 0; i < s.m; i++) tensions[slot[i]] = f[i];
    if (!within) {
        if (par[P_NEWTON] == 0.0 || certifies(&s, y)) return CODE_INFEASIBLE;
        double fn[MAX_CABLES];
        int status = dual_newton(&s, y, fn);
        if (status == 0) return CODE_DEFER;
        if (status < 0) return CODE_INFEASIBLE;
        memcpy(f, fn, s.m * sizeof(double));
        for (int i = 0; i < s.m; i++) tensions[slot[i]] = f[i];
    }
    symmetric_stiffness(&s, len, (const double (*)[3])p, f, par, arm, sym);
    return certified_stable((const double (*)[6])sym, par[P_EIG_TOL]) ? CODE_STABLE : CODE_EIGENVALUES;
}

/* forces.distribute's scale of a batch: max(f_max if a cable is present, max |w|, 1) [N]. */
static double batch_scale(long n, long m, const uint8_t *mask, long mask_stride, const double *rot, long rot_stride,
                          const double *par) {
    double scale = 1.0;
    for (long k = 0; k < n; k++) {
        const double *rk = rot + k * rot_stride;
        double arm[3], w[6];
        for (int r = 0; r < 3; r++) {
            arm[r] = rk[3 * r] * par[P_COM] + rk[3 * r + 1] * par[P_COM + 1] + rk[3 * r + 2] * par[P_COM + 2];
            w[r] = par[P_LOAD + r];
        }
        cross(arm, par + P_LOAD, w + 3);
        scale = fmax(scale, norm6(w));
        for (long j = 0; j < m; j++)
            if (mask[k * mask_stride + j]) scale = fmax(scale, par[P_FMAX]);
        if (rot_stride == 0 && mask_stride == 0) break;
    }
    return scale;
}

/* The criterion of n rows of m (padded) cables. frame/platform anchors (n, m, 3), mask (n, m),
 * rotations (n, 3, 3), each with a row stride (0: shared by every row), positions (n, 3) [m].
 * Out: tensions (n, m) [N], sym (n, 6, 6), code (n,) (a Classification value, CODE_EIGENVALUES
 * or CODE_DEFER); returns forces.distribute's scale [N] of the batch. */
double cdpr_criterion(long n, long m, const double *frame, long frame_stride, const double *platform,
                      long platform_stride, const uint8_t *mask, long mask_stride, const double *pos, const double *rot,
                      long rot_stride, const double *par, double *tensions, double *sym, int8_t *code) {
    double scale = batch_scale(n, m, mask, mask_stride, rot, rot_stride, par);
    for (long k = 0; k < n; k++)
        code[k] = (int8_t)row(m, frame + k * frame_stride, platform + k * platform_stride, mask + k * mask_stride,
                              pos + 3 * k, rot + k * rot_stride, par, scale, tensions + k * m,
                              (double (*)[6])(sym + 36 * k));
    return scale;
}

int cdpr_kernel_parameters(void) { return P_COUNT; }
