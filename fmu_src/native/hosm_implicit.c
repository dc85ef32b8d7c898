/* The implicit (backward) discretization of the nested and quasi-continuous laws: the C twin
   of hosm_core/implicit.py, operation for operation (same IEEE operations in the same order,
   the powers of hosm_powers.c planned as laws.nested_powers and laws.qc_powers plan them), so
   that both give the same doubles (tests/test_implicit_native.py).

   - hosm_implicit_reach_of_pole: the reach factors of a pole (implicit.reach_of_pole);
   - hosm_implicit_setup: r, p, beta, reach and the power plans of (r, p);
   - hosm_implicit_prediction: x^(u) = base + slope u (implicit.prediction);
   - hosm_implicit_reconstructed_top: sigma^(r-1) for the implicit eq. (4) (reconstructed_top);
   - hosm_implicit_nested_bounds, hosm_implicit_nested_piece: beta_i N_{i,r} at the sample, and
     psi_{r-1}(x^(v)) with its slope and affine piece (nested_bounds, nested_piece);
   - hosm_implicit_nested: the law, solved by the piece walk (implicit_nested_solve);
   - hosm_implicit_qc: the quasi-continuous law, closed-form (implicit_qc_law).
   Needs hosm_model.h, hosm_pymath.c and hosm_powers.c before it (as all.c includes them). */
#include "hosm_model.h"

#define HOSM_IMPLICIT_MAX_R 8

typedef struct {
    int32_t r, spare;
    double p;
    double beta[HOSM_IMPLICIT_MAX_R - 1];   /* beta_1..beta_{r-1} > 0 */
    double reach[HOSM_IMPLICIT_MAX_R - 1];  /* c_1..c_{r-1} > 0 */
    /* laws.nested_powers(r, p): b -> b^p, and per i = 1..r-1 x^(1/(r-i+1)), M^(r-i),
       S^((r-i)/p); laws.qc_powers(r): x^((r-i)/(r-i+1)) */
    hosm_power pw_p, pw_root[HOSM_IMPLICIT_MAX_R], pw_m[HOSM_IMPLICIT_MAX_R],
        pw_s[HOSM_IMPLICIT_MAX_R], pw_qc[HOSM_IMPLICIT_MAX_R];
} hosm_implicit_law;

/* implicit.default_reach(r), r = 0..8 (the doubles nearest the exact ratios of
   implicit.reach_factors; tests/test_implicit_native.py holds them equal) */
static const double HOSM_IMPLICIT_REACH[HOSM_IMPLICIT_MAX_R + 1][HOSM_IMPLICIT_MAX_R - 1] = {
    {0.0},
    {0.0},
    {0x1.5555555555555p-1},
    {0x1.5555555555555p-2, 0x1.4924924924925p+0},
    {0x1.c71c71c71c71cp-3, 0x1.4d1bc25031597p-1, 0x1.d82d82d82d82ep+0},
    {0x1.5555555555555p-3, 0x1.bed61bed61bedp-2, 0x1.e58469ee5846ap-1,
     0x1.2b5ad6b5ad6b6p+1},
    {0x1.1111111111111p-3, 0x1.5059b184abe99p-2, 0x1.4828b87094829p-1,
     0x1.39763f7337947p+0, 0x1.62acd578022adp+1},
    {0x1.c71c71c71c71cp-4, 0x1.0dbc90dbc90dcp-2, 0x1.f043c8524ead1p-2,
     0x1.ab824623c6ffbp-1, 0x1.7a8b94ff40b5cp+0, 0x1.92d8e4fd2d8e5p+1},
    {0x1.8618618618618p-4, 0x1.c25875f298cbcp-3, 0x1.8f26a94602170p-2,
     0x1.44eccc20c7a41p-1, 0x1.049ce81bc47b7p+0, 0x1.b62ab5a432211p+0,
     0x1.bcdd2b30105e6p+1}};

/* implicit.shifted_numerators(r), r = 0..8: S_j(w) = r! N_j(w + 1) / w^j, the r - j
   coefficients of w^0, w^1, ... of row j (exact integers; tests/test_implicit_native.py
   holds hosm_implicit_reach_of_pole equal to implicit.reach_of_pole, which reads them) */
static const double
    HOSM_IMPLICIT_SHIFTED[HOSM_IMPLICIT_MAX_R + 1][HOSM_IMPLICIT_MAX_R][HOSM_IMPLICIT_MAX_R] = {
    {{0.0}},
    {{1.0}},
    {{2.0, 1.0},
     {2.0}},
    {{6.0, 6.0, 1.0},
     {6.0, 3.0},
     {6.0}},
    {{24.0, 36.0, 14.0, 1.0},
     {24.0, 24.0, 4.0},
     {24.0, 12.0},
     {24.0}},
    {{120.0, 240.0, 150.0, 30.0, 1.0},
     {120.0, 180.0, 70.0, 5.0},
     {120.0, 120.0, 20.0},
     {120.0, 60.0},
     {120.0}},
    {{720.0, 1800.0, 1560.0, 540.0, 62.0, 1.0},
     {720.0, 1440.0, 900.0, 180.0, 6.0},
     {720.0, 1080.0, 420.0, 30.0},
     {720.0, 720.0, 120.0},
     {720.0, 360.0},
     {720.0}},
    {{5040.0, 15120.0, 16800.0, 8400.0, 1806.0, 126.0, 1.0},
     {5040.0, 12600.0, 10920.0, 3780.0, 434.0, 7.0},
     {5040.0, 10080.0, 6300.0, 1260.0, 42.0},
     {5040.0, 7560.0, 2940.0, 210.0},
     {5040.0, 5040.0, 840.0},
     {5040.0, 2520.0},
     {5040.0}},
    {{40320.0, 141120.0, 191520.0, 126000.0, 40824.0, 5796.0, 254.0, 1.0},
     {40320.0, 120960.0, 134400.0, 67200.0, 14448.0, 1008.0, 8.0},
     {40320.0, 100800.0, 87360.0, 30240.0, 3472.0, 56.0},
     {40320.0, 80640.0, 50400.0, 10080.0, 336.0},
     {40320.0, 60480.0, 23520.0, 1680.0},
     {40320.0, 40320.0, 6720.0},
     {40320.0, 20160.0},
     {40320.0}}};

/* implicit.reach_of_pole: c_1..c_{r-1} putting the linear regime's r - 1 poles at pole, r in
   1..8 and pole in [0, 1) (the caller's checks): the table at 1/2, elsewhere the triangular
   system in w = z - 1, a_k = (C(r-1, k) d^(r-1-k) - sum_{j<k} a_j S_j[k-j]) / S_k[0] with
   d = 1 - pole, and c_i = a_{i-1} / a_i */
HOSM_HELPER static void hosm_implicit_reach_of_pole(int r, double pole, double *reach)
{
    double a[HOSM_IMPLICIT_MAX_R], dp[HOSM_IMPLICIT_MAX_R], d, acc;
    long binom;
    int i, j, k;
    if (pole == 0.5 || r == 1) {
        for (i = 0; i < r - 1; i++) reach[i] = HOSM_IMPLICIT_REACH[r][i];
        return;
    }
    d = 1.0 - pole;
    dp[0] = 1.0;
    for (i = 1; i < r; i++) dp[i] = dp[i - 1] * d;
    binom = 1;  /* C(r - 1, k) */
    for (k = 0; k < r; k++) {
        if (k > 0) binom = binom * (r - k) / k;
        acc = (double)binom * dp[r - 1 - k];
        for (j = 0; j < k; j++) acc = acc - a[j] * HOSM_IMPLICIT_SHIFTED[r][j][k - j];
        a[k] = acc / HOSM_IMPLICIT_SHIFTED[r][k][0];
    }
    for (i = 1; i < r; i++) reach[i - 1] = a[i - 1] / a[i];
}

/* implicit.max_evaluations */
static int hosm_implicit_budget(int r)
{
    return 2 * r + 1;
}

/* r in 1..8 (not checked here: the caller's parameter checks), p > 0, beta and reach hold
   r - 1 positive values each */
HOSM_HELPER static void hosm_implicit_setup(hosm_implicit_law *law, int r, double p,
                                            const double *beta, const double *reach)
{
    int i;
    memset(law, 0, sizeof *law);
    law->r = r;
    law->p = p;
    for (i = 0; i < r - 1; i++) {
        law->beta[i] = beta[i];
        law->reach[i] = reach[i];
    }
    law->pw_p = hosm_power_plan(p, 1.0);
    for (i = 1; i < r; i++) {
        law->pw_root[i] = hosm_power_plan(1.0, (double)(r - i + 1));
        law->pw_m[i] = hosm_power_plan((double)(r - i), 1.0);
        law->pw_s[i] = hosm_power_plan((double)(r - i), p);
        law->pw_qc[i] = hosm_power_plan((double)(r - i), (double)(r - i + 1));
    }
}

/* prediction: base_j = d_j + sum_{m>j} d_m coef_{m-j}, slope_j = gain coef_{r-j},
   coef_k = tau^k / k! */
HOSM_HELPER static void hosm_implicit_prediction(hosm_err *e, const double *d, int r, double tau,
                                                 double gain, double *base, double *slope)
{
    double coef[HOSM_IMPLICIT_MAX_R + 1], acc;
    int j, m;
    for (j = 0; j <= r; j++) coef[j] = hosm_ipow(e, tau, j) / hosm_factorial(j);
    for (j = 0; j < r; j++) {
        acc = d[j];
        for (m = j + 1; m < r; m++) acc += d[m] * coef[m - j];
        base[j] = acc;
        slope[j] = gain * coef[r - j];
    }
}

/* reconstructed_top: d holds r - 1 values, gain is g_n sign(alpha) */
HOSM_HELPER static double hosm_implicit_reconstructed_top(const double *d, int n, double prev_top,
                                                          double prev_w, double tau, double gain)
{
    return (d[n - 1] - prev_top) / tau + 0.5 * (gain * prev_w) * tau;
}

/* nested_bounds: beta_i N_{i,r}(d), i = 1..r-1, into bounds[0..r-2] */
HOSM_HELPER static void hosm_implicit_nested_bounds(hosm_err *e, const hosm_implicit_law *law,
                                                    const double *d, double *bounds)
{
    double m = 0.0, s = 0.0, b, n;
    int i;
    for (i = 1; i < law->r; i++) {
        b = hosm_power_apply(e, &law->pw_root[i], fabs(d[i - 1]));
        if (b > m) {
            s = (m > 0.0 ? s * hosm_power_apply(e, &law->pw_p, m / b) : 0.0) + 1.0;
            m = b;
        } else if (m > 0.0) {
            s += hosm_power_apply(e, &law->pw_p, b / m);
        }
        n = m > 0.0 ? hosm_power_apply(e, &law->pw_m[i], m) *
                      hosm_power_apply(e, &law->pw_s[i], s) : 0.0;
        bounds[i - 1] = law->beta[i - 1] * n;
    }
}

/* nested_piece: psi_{r-1}(base + slope v), its slope *dpsi and the piece [*left, *right] */
HOSM_HELPER static double hosm_implicit_nested_piece(const double *base, const double *slope,
                                                     int r, double v, const double *bounds,
                                                     const double *gains, double *dpsi_out,
                                                     double *left_out, double *right_out)
{
    double psi = base[0] + slope[0] * v, dpsi = slope[0], left = -HUGE_VAL, right = HUGE_VAL;
    double b, k, y, dy, term, dterm, t;
    int i;
    for (i = 1; i < r; i++) {
        b = bounds[i - 1];
        k = gains[i - 1];
        y = k * psi;
        dy = k * dpsi;
        if (!(b > 0.0)) { /* clamp(y, 0, 0): 0 whatever y */
            term = 0.0;
            dterm = 0.0;
        } else if (y > b) {
            term = b;
            dterm = 0.0;
            if (dy > 0.0) {
                t = v - (y - b) / dy;
                if (t > left) left = t;
            }
        } else if (y < -b) {
            term = -b;
            dterm = 0.0;
            if (dy > 0.0) {
                t = v + (-b - y) / dy;
                if (t < right) right = t;
            }
        } else {
            term = y;
            dterm = dy;
            if (dy > 0.0) {
                t = v + (b - y) / dy;
                if (t < right) right = t;
                t = v - (y + b) / dy;
                if (t > left) left = t;
            }
        }
        psi = (base[i] + slope[i] * v) + term;
        dpsi = slope[i] + dterm;
    }
    *dpsi_out = dpsi;
    *left_out = left;
    *right_out = right;
    return psi;
}

/* _walk: the root v of psi(x^(v)) - offset in [-mag, mag]; *phi = psi at v */
static double hosm_implicit_walk(const double *base, const double *slope, int r,
                                 const double *bounds, const double *gains, double offset,
                                 double mag, int budget, double *phi, int *evaluations)
{
    double lo = -mag, hi = mag, v = 0.0, psi, dpsi, left, right, f, w;
    int n = 0;
    for (;;) {
        psi = hosm_implicit_nested_piece(base, slope, r, v, bounds, gains, &dpsi, &left, &right);
        n++;
        *evaluations = n;
        f = psi - offset;
        if (f == 0.0) {
            *phi = psi;
            return v;
        }
        w = v - f / dpsi;
        if (f < 0.0) {
            if (w <= right) {
                if (w >= mag) {
                    *phi = psi + dpsi * (mag - v);
                    return mag;
                }
                *phi = psi + dpsi * (w - v);
                return w;
            }
            if (right >= mag) {
                *phi = psi + dpsi * (mag - v);
                return mag;
            }
            lo = right > lo ? right : v;
        } else {
            if (w >= left) {
                if (w <= -mag) {
                    *phi = psi + dpsi * (-mag - v);
                    return -mag;
                }
                *phi = psi + dpsi * (w - v);
                return w;
            }
            if (left <= -mag) {
                *phi = psi + dpsi * (-mag - v);
                return -mag;
            }
            hi = left < hi ? left : v;
        }
        if (n >= budget || !(lo < hi)) {
            w = w < lo ? lo : (w > hi ? hi : w);
            *phi = psi + dpsi * (w - v);
            return w;
        }
        v = (lo < w && w < hi) ? w : 0.5 * (lo + hi);
    }
}

/* implicit_nested_solve: u, with *phi = psi_{r-1} at the predicted state and *evaluations */
HOSM_HELPER static double hosm_implicit_nested(hosm_err *e, const hosm_implicit_law *law,
                                               const double *d, double tau, double alpha,
                                               double gain, double relaxation, double *phi,
                                               int *evaluations)
{
    double base[HOSM_IMPLICIT_MAX_R], slope[HOSM_IMPLICIT_MAX_R], zero[HOSM_IMPLICIT_MAX_R];
    double bounds[HOSM_IMPLICIT_MAX_R], gains[HOSM_IMPLICIT_MAX_R];
    double mag = alpha > 0.0 ? alpha : -alpha, sgn = alpha > 0.0 ? 1.0 : -1.0;
    double offset = 0.0, v, dpsi, left, right;
    int i, r = law->r;
    hosm_implicit_prediction(e, d, r, tau, gain, base, slope);
    hosm_implicit_nested_bounds(e, law, d, bounds);
    for (i = 0; i < r - 1; i++) gains[i] = law->reach[i] / tau;
    if (relaxation != 1.0) {
        for (i = 0; i < r; i++) zero[i] = 0.0;
        offset = (1.0 - relaxation) *
                 hosm_implicit_nested_piece(d, zero, r, 0.0, bounds, gains, &dpsi, &left, &right);
    }
    v = hosm_implicit_walk(base, slope, r, bounds, gains, offset, mag, hosm_implicit_budget(r),
                           phi, evaluations);
    return sgn * v;
}

/* qc_affine + implicit_qc_law: u, with *phi = phi_{r-1} at the predicted state */
HOSM_HELPER static double hosm_implicit_qc(hosm_err *e, const hosm_implicit_law *law,
                                           const double *d, double tau, double alpha, double gain,
                                           double relaxation, double *phi)
{
    double base[HOSM_IMPLICIT_MAX_R], slope[HOSM_IMPLICIT_MAX_R];
    double mag = alpha > 0.0 ? alpha : -alpha, sgn = alpha > 0.0 ? 1.0 : -1.0;
    double now = d[0], n = fabs(d[0]), big_p, big_q, w, k, f, offset, v;
    int i, r = law->r;
    hosm_implicit_prediction(e, d, r, tau, gain, base, slope);
    big_p = base[0];
    big_q = slope[0];
    for (i = 1; i < r; i++) {
        w = law->beta[i - 1] * hosm_power_apply(e, &law->pw_qc[i], n);
        k = law->reach[i - 1] / tau;
        if (n > 0.0) {
            f = w / n;
            if (f > k) f = k;
        } else {
            f = k;
        }
        now = d[i] + f * now;
        big_p = base[i] + f * big_p;
        big_q = slope[i] + f * big_q;
        n = fabs(d[i]) + w;
    }
    offset = relaxation != 1.0 ? (1.0 - relaxation) * now : 0.0;
    v = -mag * (big_p - offset) / (n + mag * big_q);
    if (v > mag)
        v = mag;
    else if (v < -mag)
        v = -mag;
    *phi = big_p + big_q * v;
    return sgn * v;
}

enum { HOSM_IMPLICIT_NESTED = 0, HOSM_IMPLICIT_QC = 1 };

/* SlidingController._implicit_output: the law's output w for the scaled sample ds (its
   needed values: r, or r - 1 with eq. (4)), tau_scaled = lambda tau, magnitude = lambda^r
   alpha, gain_scaled = g_n lambda^-r; with eq. (4) (discrete) sigma^(r-1) is rebuilt from
   *prev_top and prev_w (the output held over the last step) and *prev_top is updated */
HOSM_HELPER static double hosm_implicit_output(hosm_err *e, const hosm_implicit_law *law,
                                               int kind, int discrete, const double *ds,
                                               double tau_scaled, double magnitude,
                                               double gain_scaled, double relaxation,
                                               double *prev_top, double prev_w, double *phi)
{
    double full[HOSM_IMPLICIT_MAX_R];
    int j, r = law->r, evaluations;
    if (discrete) {
        double prev = *prev_top;
        if (prev != prev) prev = ds[r - 2];
        for (j = 0; j < r - 1; j++) full[j] = ds[j];
        full[r - 1] = hosm_implicit_reconstructed_top(
            ds, r - 1, prev, prev_w, tau_scaled, magnitude > 0.0 ? gain_scaled : -gain_scaled);
        *prev_top = ds[r - 2];
    } else {
        for (j = 0; j < r; j++) full[j] = ds[j];
    }
    if (kind == HOSM_IMPLICIT_NESTED)
        return hosm_implicit_nested(e, law, full, tau_scaled, magnitude, gain_scaled, relaxation,
                                    phi, &evaluations);
    return hosm_implicit_qc(e, law, full, tau_scaled, magnitude, gain_scaled, relaxation, phi);
}
