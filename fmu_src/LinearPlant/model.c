/* LinearPlant, native: x' = A x + B (u + d(t)), y = C x, sigma = y - y_ref(t), exact under
   zero-order hold of u, n = 1..8.

   hosm_core/linear.py (expm, augmented_matrix, zoh_rows, output_rows, sine_sum, zoh_step,
   LinearPlant) and the component LinearPlant of model.py beside this file operation for
   operation: every sum is a loop from 0.0 in index order, every product in the order Python
   writes it, so the doubles are the same. Variables and their checks: interface.csv ->
   variables.h. */
#include "hosm_model.h"

#define LP_MAX 8                               /* linear.MAX_ORDER */
#define LP_TERMS 3                             /* linear.MAX_TERMS */
#define LP_AUG (LP_MAX + 1 + 2 * LP_TERMS)     /* the largest augmented matrix: 15 */
#define LP_TAYLOR 18                           /* linear.TAYLOR_DEGREE */
#define LP_RTOL 1e-12                          /* linear.RELATIVE_DEGREE_RTOL */
#define LP_CACHE 8                             /* linear.CACHED_STEPS */

typedef struct {
    double tau;
    double rows[LP_MAX][LP_AUG];               /* the first n rows of e^(M tau) */
} lp_transition;

typedef struct ModelData {
    int32_t n, r, m;                           /* order, relative degree, disturbance terms */
    int32_t cached, next;                      /* transitions held; the slot replaced next */
    double A[LP_MAX][LP_MAX], B[LP_MAX], C[LP_MAX];
    double dist[LP_TERMS][3];                  /* (a, w, phi) of the terms with a != 0 */
    double ref[LP_TERMS][3];                   /* (a, w, phi) of the reference, all three */
    double rows[LP_MAX + 1][LP_MAX];           /* C A^j, j = 0..r */
    double gain;                               /* C A^(r-1) B */
    double t, u;                               /* time; the held u of the last step */
    double x[LP_MAX];
    lp_transition cache[LP_CACHE];
} ModelData;

typedef char lp_table_order_check[(VR_A_8_8 - VR_A_1_1 == 63 && VR_B_8 - VR_B_1 == 7 &&
                                   VR_C_8 - VR_C_1 == 7 && VR_x0_8 - VR_x0_1 == 7 &&
                                   VR_sigma_d8 - VR_sigma == 8 && VR_x_8 - VR_x_1 == 7 &&
                                   VR_d_phase_3 - VR_d_amplitude_1 == 8 &&
                                   VR_ref_phase_3 - VR_ref_amplitude_1 == 8)
                                  ? 1 : -1];

typedef double lp_mat[LP_AUG][LP_AUG];

/* --- linear.matmul, one_norm, expm --------------------------------------------------------- */

static void lp_matmul(int N, lp_mat X, lp_mat Y, lp_mat out)
{
    int i, j, k;
    for (i = 0; i < N; i++)
        for (j = 0; j < N; j++) {
            double acc = 0.0;
            for (k = 0; k < N; k++) acc += X[i][k] * Y[k][j];
            out[i][j] = acc;
        }
}

static double lp_one_norm(int N, lp_mat X)
{
    double best = 0.0;
    int i, j;
    for (j = 0; j < N; j++) {
        double acc = 0.0;
        for (i = 0; i < N; i++) acc += fabs(X[i][j]);
        if (acc > best || acc != acc) best = acc;
    }
    return best;
}

/* e^X by scaling and squaring, Taylor degree LP_TAYLOR in Horner form (X: finite norm) */
static void lp_expm(int N, lp_mat X, lp_mat T)
{
    lp_mat Y, P;
    double norm = lp_one_norm(N, X);
    int s = 0, i, j, k;
    while (norm > 1.0) {
        norm = norm * 0.5;
        s++;
    }
    for (i = 0; i < N; i++)
        for (j = 0; j < N; j++) {
            Y[i][j] = ldexp(X[i][j], -s);
            T[i][j] = i == j ? 1.0 : 0.0;
        }
    for (k = LP_TAYLOR; k > 0; k--) {
        lp_matmul(N, Y, T, P);
        for (i = 0; i < N; i++)
            for (j = 0; j < N; j++) T[i][j] = P[i][j] / (double)k + (i == j ? 1.0 : 0.0);
    }
    for (k = 0; k < s; k++) {
        lp_matmul(N, T, T, P);
        memcpy(T, P, sizeof(lp_mat));
    }
}

/* --- linear.augmented_matrix, zoh_rows ----------------------------------------------------- */

static int lp_size(const ModelData *m)
{
    return m->n + 1 + 2 * m->m;
}

static void lp_augmented(const ModelData *m, double tau, lp_mat Mt)
{
    int n = m->n, N = lp_size(m), i, j, k;
    lp_mat M;
    for (i = 0; i < N; i++)
        for (j = 0; j < N; j++) M[i][j] = 0.0;
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) M[i][j] = m->A[i][j];
        M[i][n] = m->B[i];
        for (k = 0; k < m->m; k++) M[i][n + 1 + 2 * k] = m->B[i];
    }
    for (k = 0; k < m->m; k++) {
        int p = n + 1 + 2 * k;
        M[p][p + 1] = m->dist[k][1];
        M[p + 1][p] = -m->dist[k][1];
    }
    for (i = 0; i < N; i++)
        for (j = 0; j < N; j++) Mt[i][j] = M[i][j] * tau;
}

static int lp_zoh_rows(hosm_err *e, const ModelData *m, double tau, lp_transition *out)
{
    char b1[HOSM_NUM_SIZE], b2[HOSM_NUM_SIZE];
    lp_mat Mt, E;
    int N = lp_size(m), i, j;
    double norm;
    lp_augmented(m, tau, Mt);
    norm = lp_one_norm(N, Mt);
    if (!hosm_isfinite(norm)) {
        hosm_fail(e, "tau = %s: ||[A, B; 0, 0]|| tau = %s: expected a finite norm (a smaller "
                  "step)", hosm_num(tau, b1), hosm_num(norm, b2));
        return 0;
    }
    lp_expm(N, Mt, E);
    for (i = 0; i < m->n; i++)
        for (j = 0; j < N; j++)
            if (!hosm_isfinite(E[i][j])) {
                hosm_fail(e, "tau = %s: e^(A tau) overflows (the plant grows by more than "
                          "1e308 over one step): expected a smaller step", hosm_num(tau, b1));
                return 0;
            }
    out->tau = tau;
    for (i = 0; i < m->n; i++)
        for (j = 0; j < N; j++) out->rows[i][j] = E[i][j];
    return 1;
}

/* LinearPlant.transition: the rows for tau, from the cache or computed (first in, first out) */
static const lp_transition *lp_transition_of(hosm_err *e, ModelData *m, double tau)
{
    lp_transition fresh;
    int k, slot;
    for (k = 0; k < m->cached; k++)
        if (m->cache[k].tau == tau) return &m->cache[k];
    if (!lp_zoh_rows(e, m, tau, &fresh)) return NULL;
    if (m->cached < LP_CACHE) {
        slot = m->cached++;
    } else {
        slot = m->next;
        m->next = (m->next + 1) % LP_CACHE;
    }
    m->cache[slot] = fresh;
    return &m->cache[slot];
}

/* --- linear.dot, output_rows, sine_sum ------------------------------------------------------ */

static double lp_dot(const double *a, const double *b, int n)
{
    double acc = 0.0;
    int i;
    for (i = 0; i < n; i++) acc += a[i] * b[i];
    return acc;
}

static void lp_row_times(const double *c, double A[LP_MAX][LP_MAX], int n, double *out)
{
    int i, k;
    for (k = 0; k < n; k++) {
        double acc = 0.0;
        for (i = 0; i < n; i++) acc += c[i] * A[i][k];
        out[k] = acc;
    }
}

static int lp_output_rows(hosm_err *e, ModelData *m)
{
    char b1[HOSM_NUM_SIZE], b2[HOSM_NUM_SIZE];
    double absA[LP_MAX][LP_MAX], absB[LP_MAX], arow[LP_MAX], next[LP_MAX];
    int n = m->n, i, j;
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) absA[i][j] = fabs(m->A[i][j]);
        absB[i] = fabs(m->B[i]);
        arow[i] = fabs(m->C[i]);
        m->rows[0][i] = m->C[i];
    }
    for (j = 0; j < n; j++) {
        double g = lp_dot(m->rows[j], m->B, n), bound = lp_dot(arow, absB, n);
        if (!(hosm_isfinite(g) && hosm_isfinite(bound))) {
            hosm_fail(e, "C A^%d B = %s (|C| |A|^%d |B| = %s): expected finite numbers (the "
                      "entries of A are too large)", j, hosm_num(g, b1), j, hosm_num(bound, b2));
            return 0;
        }
        lp_row_times(m->rows[j], m->A, n, m->rows[j + 1]);
        if (fabs(g) > LP_RTOL * bound) {
            m->r = j + 1;
            m->gain = g;
            return 1;
        }
        lp_row_times(arow, absA, n, next);
        memcpy(arow, next, sizeof arow);
    }
    hosm_fail(e, "C A^(j-1) B = 0 for j = 1..%d: u does not reach y (the transfer function "
              "C (sI - A)^-1 B is zero); expected a relative degree in 1..%d", n, n);
    return 0;
}

/* f^(j)(t), j = 0..order, of sum_k a_k sin(w_k t + phi_k); terms with a_k = 0 skipped */
static void lp_sine_sum(hosm_err *e, double terms[][3], int count, double t, int order,
                        double *out)
{
    int j, k;
    for (j = 0; j <= order; j++) out[j] = 0.0;
    for (k = 0; k < count; k++) {
        double a = terms[k][0], w = terms[k][1], arg, s, c, pw = 1.0;
        if (a == 0.0) continue;
        arg = w * t + terms[k][2];
        s = py_sin(e, arg);
        c = py_cos(e, arg);
        if (e->failed) return;
        for (j = 0; j <= order; j++) {
            int q = j & 3;
            double cyc = q == 0 ? s : q == 1 ? c : q == 2 ? -s : -c;
            out[j] += a * pw * cyc;
            pw *= w;
        }
    }
}

/* --- the component: model.py's LinearPlant ------------------------------------------------ */

static const char *const LP_CHECKED[] = {"y", "sigma", "sigma_d1", "sigma_d2", "sigma_d3",
                                         "sigma_d4", "sigma_d5", "sigma_d6", "sigma_d7",
                                         "sigma_d8"};

/* LinearPlant.sigma and the component's _publish */
static void publish(hosm_err *e, ModelData *m, double *v)
{
    char b1[HOSM_NUM_SIZE], b2[HOSM_NUM_SIZE];
    double ref[LP_MAX + 1], s[LP_MAX + 1], d;
    int n = m->n, r = m->r, j;
    double y = lp_dot(m->C, m->x, n);
    lp_sine_sum(e, m->ref, LP_TERMS, m->t, r, ref);
    if (e->failed) return;
    for (j = 0; j < r; j++) s[j] = lp_dot(m->rows[j], m->x, n) - ref[j];
    lp_sine_sum(e, m->dist, m->m, m->t, 0, &d);
    if (e->failed) return;
    s[r] = lp_dot(m->rows[r], m->x, n) + m->gain * (m->u + d) - ref[r];
    v[VR_y] = y;
    for (j = 0; j <= LP_MAX; j++) v[VR_sigma + j] = j <= r ? s[j] : 0.0;
    for (j = 0; j < LP_MAX; j++) v[VR_x_1 + j] = j < n ? m->x[j] : 0.0;
    v[VR_relative_degree] = (double)r;
    for (j = 0; j <= LP_MAX + 1; j++) {
        double q = j == 0 ? v[VR_y] : v[VR_sigma + j - 1];
        if (!hosm_isfinite(q)) {
            hosm_fail(e, "output %s = %s at t = %s: expected a finite value (the plant or its "
                      "reference left the doubles)", LP_CHECKED[j], hosm_num(q, b1),
                      hosm_num(m->t, b2));
            return;
        }
    }
}

static void lp_terms(const double *v, int first, double terms[][3])
{
    int k;
    for (k = 0; k < LP_TERMS; k++) {
        terms[k][0] = v[first + 3 * k];
        terms[k][1] = v[first + 3 * k + 1];
        terms[k][2] = v[first + 3 * k + 2];
    }
}

/* the entries within n (the table's checks have passed: every entry finite, the frequencies
   >= 0); B and C must not vanish, as hosm_core.linear.LinearPlant checks */
static int lp_matrices(hosm_err *e, ModelData *m, const double *v)
{
    int n = m->n, i, j, nonzero;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) m->A[i][j] = v[VR_A_1_1 + LP_MAX * i + j];
    for (i = 0; i < n; i++) {
        m->B[i] = v[VR_B_1 + i];
        m->C[i] = v[VR_C_1 + i];
        m->x[i] = v[VR_x0_1 + i];
    }
    lp_terms(v, VR_d_amplitude_1, m->dist);
    lp_terms(v, VR_ref_amplitude_1, m->ref);
    for (nonzero = 0, i = 0; i < n; i++) nonzero |= m->B[i] != 0.0;
    if (!nonzero) {
        hosm_fail(e, "B = 0 (B_1..B_%d all zero, n = %d): expected a nonzero input vector B",
                  n, n);
        return 0;
    }
    for (nonzero = 0, i = 0; i < n; i++) nonzero |= m->C[i] != 0.0;
    if (!nonzero) {
        hosm_fail(e, "C = 0 (C_1..C_%d all zero, n = %d): expected a nonzero output row C",
                  n, n);
        return 0;
    }
    return 1;
}

static void model_setup(ModelData *m, double *v, hosm_err *e)
{
    int n = (int)v[VR_n], k;
    m->n = n;
    if (!lp_matrices(e, m, v)) return;
    if (!lp_output_rows(e, m)) return;
    m->m = 0; /* keep the disturbance terms with a != 0, in order */
    for (k = 0; k < LP_TERMS; k++)
        if (m->dist[k][0] != 0.0) {
            memmove(m->dist[m->m], m->dist[k], sizeof m->dist[k]);
            m->m++;
        }
    m->cached = 0;
    m->next = 0;
    m->t = 0.0;
    m->u = 0.0;
    publish(e, m, v);
}

/* the component's step: LinearPlant.advance and zoh_step (u finite: the table's check) */
static void model_step(ModelData *m, double *v, double t, double tau, hosm_err *e)
{
    char b1[HOSM_NUM_SIZE], b2[HOSM_NUM_SIZE];
    double u = v[VR_u], z[LP_AUG], x[LP_MAX], t_end;
    const lp_transition *E;
    int n = m->n, N = lp_size(m), i, j, k;
    E = lp_transition_of(e, m, tau);
    if (E == NULL) return;
    for (i = 0; i < n; i++) z[i] = m->x[i];
    z[n] = u;
    for (k = 0; k < m->m; k++) {
        double a = m->dist[k][0], arg = m->dist[k][1] * t + m->dist[k][2];
        z[n + 1 + 2 * k] = a * py_sin(e, arg);
        z[n + 2 + 2 * k] = a * py_cos(e, arg);
    }
    if (e->failed) return;
    for (i = 0; i < n; i++) {
        double acc = 0.0;
        for (j = 0; j < N; j++) acc += E->rows[i][j] * z[j];
        x[i] = acc;
    }
    t_end = t + tau;
    for (i = 0; i < n; i++)
        if (!hosm_isfinite(x[i])) {
            hosm_fail(e, "state x became non-finite at t = %s (u = %s): the plant left the "
                      "doubles", hosm_num(t_end, b1), hosm_num(u, b2));
            return;
        }
    for (i = 0; i < n; i++) m->x[i] = x[i];
    m->u = u;
    m->t = t_end;
    publish(e, m, v);
}

static int model_check(const ModelData *m)
{
    return m->n >= 1 && m->n <= LP_MAX && m->r >= 1 && m->r <= m->n && m->m >= 0 &&
           m->m <= LP_TERMS && m->cached >= 0 && m->cached <= LP_CACHE && m->next >= 0 &&
           m->next < LP_CACHE;
}
