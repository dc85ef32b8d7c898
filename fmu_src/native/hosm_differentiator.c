/* The arbitrary-order robust exact differentiator of hosm_core/differentiators.py
   (RobustExactDifferentiator), shared by the HosmController and RobustDifferentiator models:
   non-recursive form (Levant 2003) discretized by explicit Euler, the Livne-Levant Taylor
   scheme, or implicit Euler with bias-free outputs (implicit_step, implicit_root,
   implicit_outputs), operation for operation as the Python code; with a known input
   (KnownInput: zoh_weights, known_input_weights, known_input_terms), the sample split in two
   halves as there: hosm_red_estimate (estimate) and hosm_red_hold (hold). */
#include "hosm_model.h"

#define HOSM_RED_MAX 7
enum { HOSM_EULER = 0, HOSM_TAYLOR = 1, HOSM_IMPLICIT = 2 };
#define HOSM_IMPLICIT_MAX_ITER 50

/* differentiators.DEFAULT_GAINS: lt_0..lt_n per order n */
static const double HOSM_RED_GAINS[HOSM_RED_MAX + 1][HOSM_RED_MAX + 1] = {
    {0}, {1.1, 1.5}, {1.1, 2.12, 2.0}, {1.1, 3.06, 4.16, 3.0}, {1.1, 4.57, 9.30, 10.03, 5.0},
    {1.1, 6.75, 20.26, 32.24, 23.72, 7.0}, {1.1, 9.91, 43.65, 101.96, 110.08, 47.69, 10.0},
    {1.1, 14.13, 88.78, 295.74, 455.40, 281.37, 84.14, 12.0}};

/* --- the known input (differentiators.KnownInput) ------------------------------------------
   w, the known part of f^(m) held over each step; v[0..n] the values held over the last
   steps (v[0] the latest). degree 0: no known input. Also the sample between the two halves
   of a step, estimate and hold (the differentiators' _pending), which both kinds share. */
typedef struct {
    int32_t degree, has_zoh, has_scaled, pending;
    double pending_f, pending_tau;
    double v[HOSM_RED_MAX + 1];
    double beta[HOSM_RED_MAX + 1];                      /* known_input_weights, as doubles */
    double gamma[HOSM_RED_MAX + 1][HOSM_RED_MAX + 1];
    double zoh_tau, b[HOSM_RED_MAX + 2];                /* zoh_weights(zoh_tau, m, n) */
    double scaled_h, sbeta[HOSM_RED_MAX + 1];          /* beta_j h^(m-n-1), gamma_ij h^(m-i) */
    double sgamma[HOSM_RED_MAX + 1][HOSM_RED_MAX + 1];
} hosm_known;

/* (x)_+^p for an integer x and p >= 1, as an exact double */
static double hosm_known_pos(int x, int p)
{
    return x > 0 ? (double)x * (p > 1 ? hosm_known_pos(x, p - 1) : 1.0) : 0.0;
}

/* known_input_weights(n, m) as doubles: each weight is an integer numerator over an integer
   denominator, both exact in a double (below 2^47 for n <= 7), and one division rounds them
   as float(Fraction) does. With K_j(t) = ((t + j + 1)_+^m - (t + j)_+^m) / m!, N_p =
   m! nabla^p K_j(0) is an integer: beta_j = N_(n+1) / m!, and with A_ip = i! c(p, i) / p!
   (c: unsigned Stirling numbers of the first kind) gamma_ij = (V_i m!/(m-i)! n! -
   sum_p i! c(p, i) n!/p! N_p) / (n! m!), V_i = (j+1)^(m-i) - [j > 0] j^(m-i) for i <= m
   (0^0 of the left limit: the [j > 0]) and 0 above m. */
static void hosm_known_weights(hosm_known *k, int n, int m)
{
    double st[HOSM_RED_MAX + 1][HOSM_RED_MAX + 1], nab[HOSM_RED_MAX + 2], fm = hosm_factorial(m),
           fn = hosm_factorial(n);
    int a, b, i, j, p, q;
    memset(st, 0, sizeof st);
    st[0][0] = 1.0;
    for (a = 1; a <= n; a++)
        for (b = 0; b <= a; b++)
            st[a][b] = (b ? st[a - 1][b - 1] : 0.0) + (double)(a - 1) * st[a - 1][b];
    for (j = 0; j <= n; j++) {
        for (p = 0; p <= n + 1; p++) {
            double acc = 0.0, binom = 1.0;
            for (q = 0; q <= p; q++) {
                double sq = hosm_known_pos(j + 1 - q, m) - hosm_known_pos(j - q, m);
                acc += (q % 2 ? -binom : binom) * sq;
                binom = binom * (double)(p - q) / (double)(q + 1);
            }
            nab[p] = acc;
        }
        k->beta[j] = nab[n + 1] / fm;
        for (i = 0; i <= n; i++) {
            double num = 0.0;
            if (i <= m) {
                double vi = (m - i ? hosm_known_pos(j + 1, m - i) : 1.0) -
                            (j > 0 ? (m - i ? hosm_known_pos(j, m - i) : 1.0) : 0.0);
                num = vi * (fm / hosm_factorial(m - i)) * fn;
            }
            for (p = i; p <= n; p++)
                num -= hosm_factorial(i) * st[p][i] * (fn / hosm_factorial(p)) * nab[p];
            k->gamma[i][j] = num / (fn * fm);
        }
    }
}

/* KnownInput(n, m) and its reset; m = 0: none */
static void hosm_known_setup(hosm_known *k, int n, int m)
{
    memset(k, 0, sizeof *k);
    k->degree = m;
    if (m) hosm_known_weights(k, n, m);
}

/* KnownInput.hold: w becomes v_0, the others move one step back */
static void hosm_known_hold(hosm_known *k, int n, double w)
{
    int j;
    for (j = n; j > 0; j--) k->v[j] = k->v[j - 1];
    k->v[0] = w;
}

/* KnownInput.zoh: the increment dw (0: none) and its weights b[0..*nb-1] */
static double hosm_known_zoh(hosm_err *e, hosm_known *k, int n, double tau, int *nb)
{
    int m = k->degree, i, top = m < n ? m : n;
    double dw = m == n + 1 ? k->v[0] : k->v[0] - k->v[1];
    *nb = top + 1;
    if (dw == 0.0) return 0.0;
    if (!(k->has_zoh && tau == k->zoh_tau)) {
        for (i = 0; i <= top; i++) k->b[i] = hosm_ipow(e, tau, m - i) / hosm_factorial(m - i);
        k->zoh_tau = tau;
        k->has_zoh = 1;
    }
    return dw;
}

/* KnownInput.implicit_terms: W (the return value) and R[0..n] (*has_r = 1), or W = 0 and no
   R while every held value is 0 */
static double hosm_known_implicit(hosm_err *e, hosm_known *k, int n, double h, double *r,
                                  int *has_r)
{
    int m = k->degree, i, j, any = 0;
    double big_w;
    for (j = 0; j <= n; j++) any |= k->v[j] != 0.0;
    *has_r = any;
    if (!any) return 0.0;
    if (!(k->has_scaled && h == k->scaled_h)) {
        double s = py_pow(e, h, (double)(m - n - 1));
        for (j = 0; j <= n; j++) k->sbeta[j] = k->beta[j] * s;
        for (i = 0; i <= n; i++) {
            s = py_pow(e, h, (double)(m - i));
            for (j = 0; j <= n; j++) k->sgamma[i][j] = k->gamma[i][j] * s;
        }
        k->scaled_h = h;
        k->has_scaled = 1;
    }
    big_w = k->sbeta[0] * k->v[0]; /* known_input_terms */
    for (j = 1; j <= n; j++) big_w += k->sbeta[j] * k->v[j];
    for (i = 0; i <= n; i++) {
        double acc = k->sgamma[i][0] * k->v[0];
        for (j = 1; j <= n; j++) acc += k->sgamma[i][j] * k->v[j];
        r[i] = acc;
    }
    return big_w;
}

static int hosm_known_valid(const hosm_known *k, int n)
{
    return k->degree >= 0 && k->degree <= n + 1 && (k->has_zoh == 0 || k->has_zoh == 1) &&
           (k->has_scaled == 0 || k->has_scaled == 1) && k->pending == 0;
}

/* input_degree: 0 (none) or 1..n+1, as differentiators._input_degree */
static int hosm_known_check(hosm_err *e, int degree, int n)
{
    if (degree == 0 || (degree >= 1 && degree <= n + 1)) return 1;
    hosm_fail(e, "input_degree = %d: expected an integer in 1..%d", degree, n + 1);
    return 0;
}

/* differentiators._check_turn: estimate(f) refuses a sample while one awaits its hold */
static int hosm_known_turn(hosm_err *e, const hosm_known *k, double f)
{
    char b1[HOSM_NUM_SIZE], b2[HOSM_NUM_SIZE];
    if (!k->pending) return 1;
    hosm_fail(e, "sample f = %s: expected hold() for the previous sample first (f = %s)",
              hosm_num(f, b1), hosm_num(k->pending_f, b2));
    return 0;
}

/* the end of estimate(): the sample awaits its hold */
static void hosm_known_pending(hosm_known *k, double f, double tau)
{
    k->pending = 1;
    k->pending_f = f;
    k->pending_tau = tau;
}

/* differentiators._hold_input: a sample must await its hold, w = 0 without a known input;
   then w is held and the sample taken (1), or 0 after hosm_fail */
static int hosm_known_take(hosm_err *e, hosm_known *k, int n, double w)
{
    char b1[HOSM_NUM_SIZE];
    if (!k->pending) {
        hosm_fail(e, "hold(w = %s): expected a sample first (estimate())", hosm_num(w, b1));
        return 0;
    }
    if (k->degree == 0 && w != 0.0) {
        hosm_fail(e, "w = %s: expected 0 (this differentiator has no known input: "
                  "input_degree = None)", hosm_num(w, b1));
        return 0;
    }
    if (k->degree) hosm_known_hold(k, n, w);
    k->pending = 0;
    return 1;
}

typedef struct {
    int32_t n, disc, taylor, initialised, has_cache, spare;
    double lipschitz;
    double k[HOSM_RED_MAX + 1];         /* k_i = lt_{n-i} L^((i+1)/(n+1)), k_n = lt_0 L */
    double z[HOSM_RED_MAX + 1];
    double h;                            /* IMPLICIT: the step given with the last sample */
    double cache_tau;                    /* the step of c (Taylor) or w (implicit) */
    double c[HOSM_RED_MAX + 1];          /* tau^j / j! */
    double w[HOSM_RED_MAX + 1][HOSM_RED_MAX + 1];  /* A_ij h^(j-i) */
    hosm_known known;                    /* and the sample between estimate and hold */
} hosm_red;

/* nonrecursive_gains: k_i = lt_{n-i} L^((i+1)/(n+1)), k_n = lt_0 L */
static void hosm_red_gains(hosm_err *e, hosm_red *d, double lip)
{
    int i, n = d->n;
    for (i = 0; i < n; i++)
        d->k[i] = HOSM_RED_GAINS[n][n - i] * py_pow(e, lip, (double)(i + 1) / (double)(n + 1));
    d->k[n] = HOSM_RED_GAINS[n][0] * lip;
    d->lipschitz = lip;
}

HOSM_HELPER static void hosm_red_setup(hosm_err *e, hosm_red *d, int n, double lip, int disc)
{
    memset(d, 0, sizeof *d);
    d->n = n;
    d->disc = disc;
    hosm_red_gains(e, d, lip);
    d->taylor = disc == HOSM_TAYLOR && n >= 2;
}

/* RobustExactDifferentiator(..., input_degree=degree) after hosm_red_setup: 0 none, 1..n+1 */
HOSM_HELPER static void hosm_red_set_input(hosm_err *e, hosm_red *d, int degree)
{
    if (hosm_known_check(e, degree, d->n)) hosm_known_setup(&d->known, d->n, degree);
}

/* L tau^(n+1), the divisor of the implicit step (inf where the power overflows) */
static double hosm_implicit_scale(double lip, double tau, int n)
{
    hosm_err ignore;
    ignore.failed = 0;
    return lip * py_pow(&ignore, tau, (double)(n + 1));
}

/* RobustExactDifferentiator.retune: a new L > 0 (checked by the caller) between samples;
   `name` is the parameter named in the message */
HOSM_HELPER static void hosm_red_retune(hosm_err *e, hosm_red *d, double lip, const char *name)
{
    char b1[HOSM_NUM_SIZE], b2[HOSM_NUM_SIZE];
    double scale;
    if (d->disc == HOSM_IMPLICIT && d->h > 0.0) {
        scale = hosm_implicit_scale(lip, d->h, d->n);
        if (!(1e-300 < scale && scale < 1e300)) {
            hosm_fail(e, "%s = %s: expected 1e-300 < L tau^(n+1) < 1e300 for the implicit "
                      "scheme at the current step (tau = %s, n = %d)", name, hosm_num(lip, b1),
                      hosm_num(d->h, b2), d->n);
            return;
        }
    }
    hosm_red_gains(e, d, lip);
}

HOSM_HELPER static int hosm_red_valid(const hosm_red *d)
{
    return d->n >= 1 && d->n <= HOSM_RED_MAX && d->disc >= 0 && d->disc <= 2 &&
           (d->taylor == 0 || d->taylor == 1) && (d->initialised == 0 || d->initialised == 1) &&
           (d->has_cache == 0 || d->has_cache == 1) && hosm_known_valid(&d->known, d->n);
}

/* implicit_root: the root rho > 0 of G(rho) = q, monotone Newton from an upper bound */
static double hosm_implicit_root(hosm_err *e, double q, const double *lt, int n)
{
    double c = q - lt[0], rho = hosm_rpow(e, c, 1.0, (double)(n + 1)), bound, g, dd, nxt;
    int m, it;
    for (m = 1; m <= n; m++) {
        bound = hosm_rpow(e, c / lt[m], 1.0, (double)m);
        if (bound < rho) rho = bound;
    }
    for (it = 0; it < HOSM_IMPLICIT_MAX_ITER; it++) {
        g = 1.0;
        dd = 0.0;
        for (m = n; m >= 0; m--) {
            dd = dd * rho + g;
            g = g * rho + lt[m];
        }
        g -= q;
        if (g <= 0.0) break;
        nxt = rho - g / dd;
        if (!(nxt < rho)) break;
        rho = nxt;
    }
    return rho;
}

/* implicit_step: z(k-1) -> z(k) with the sample f(t_k) and the step h (in place) */
static void hosm_implicit_step(hosm_err *e, double *z, int n, double f, double h,
                               const double *lt, double lip, double kw)
{
    double zn = kw != 0.0 ? z[n] + h * kw : z[n], p = zn, scale, q, s, rho, w, hr,
           nz[HOSM_RED_MAX + 1];
    int j, m;
    for (j = n - 1; j >= 0; j--) p = p * h + z[j];
    p -= f;
    scale = lip * hosm_ipow(e, h, n + 1);
    q = fabs(p) / scale;
    if (q <= lt[0]) {
        s = p / (lt[0] * scale);
        rho = 0.0;
    } else {
        s = p > 0.0 ? 1.0 : -1.0;
        rho = hosm_implicit_root(e, q, lt, n);
    }
    w = s * lip * h;
    nz[n] = zn - lt[0] * w;
    hr = h * rho;
    for (m = 1; m <= n; m++) {
        int i = n - m;
        w *= hr;
        nz[i] = z[i] + h * nz[i + 1] - lt[m] * w;
    }
    for (j = 0; j <= n; j++) z[j] = nz[j];
}

/* implicit_output_weights(n)[i][j] as a double: i! c(j, i) / j! (c: unsigned Stirling numbers
   of the first kind), correctly rounded like float(Fraction) */
static double hosm_implicit_a(int i, int j)
{
    double st[HOSM_RED_MAX + 1][HOSM_RED_MAX + 2];
    int a, b;
    memset(st, 0, sizeof st);
    st[0][0] = 1.0;
    for (a = 1; a <= j; a++)
        for (b = 0; b <= a; b++)
            st[a][b] = (b ? st[a - 1][b - 1] : 0.0) + (double)(a - 1) * st[a - 1][b];
    return hosm_factorial(i) * st[j][i] / hosm_factorial(j);
}

/* RobustExactDifferentiator.estimate: the estimates at t_k in out[0..n] */
HOSM_HELPER static void hosm_red_estimate(hosm_err *e, hosm_red *d, double f, double tau,
                                          double *out)
{
    int n = d->n, i, j;
    double *z = d->z;
    if (!hosm_known_turn(e, &d->known, f)) return;
    if (d->disc == HOSM_IMPLICIT) {
        char b1[HOSM_NUM_SIZE], b2[HOSM_NUM_SIZE];
        double h, r[HOSM_RED_MAX + 1];
        int has_r = 0;
        if (tau != d->h) { /* _check_implicit_step */
            double scale = hosm_implicit_scale(d->lipschitz, tau, n);
            if (!(1e-300 < scale && scale < 1e300)) {
                hosm_fail(e, "tau = %s: expected a step with 1e-300 < L tau^(n+1) < 1e300 for "
                          "the implicit scheme (L = %s, n = %d)", hosm_num(tau, b1),
                          hosm_num(d->lipschitz, b2), n);
                return;
            }
        }
        if (d->initialised) {
            double kw = 0.0;
            h = d->h;
            if (d->known.degree) kw = hosm_known_implicit(e, &d->known, n, h, r, &has_r);
            hosm_implicit_step(e, z, n, f, h, HOSM_RED_GAINS[n], d->lipschitz, kw);
        } else {
            h = tau;
            z[0] = f;
            for (i = 1; i <= n; i++) z[i] = 0.0;
            d->initialised = 1;
        }
        d->h = tau;
        if (!(d->has_cache && h == d->cache_tau)) { /* _weights(h) */
            for (i = 0; i <= n; i++)
                for (j = 0; j <= n; j++)
                    d->w[i][j] = j >= i ? hosm_implicit_a(i, j) * py_pow(e, h, (double)(j - i))
                                        : 0.0;
            d->cache_tau = h;
            d->has_cache = 1;
        }
        for (i = 0; i <= n; i++) { /* implicit_outputs */
            double acc = z[n] * d->w[i][n];
            for (j = n - 1; j >= i; j--) acc += d->w[i][j] * z[j];
            out[i] = acc;
        }
        if (has_r)
            for (i = 0; i <= n; i++) out[i] += r[i];
    } else {
        if (!d->initialised) {
            z[0] = f;
            for (i = 1; i <= n; i++) z[i] = 0.0;
            d->initialised = 1;
        }
        for (i = 0; i <= n; i++) out[i] = z[i];
    }
    hosm_known_pending(&d->known, f, tau);
}

/* RobustExactDifferentiator.hold: w held over the step begun by the estimate; advances */
HOSM_HELPER static void hosm_red_hold(hosm_err *e, hosm_red *d, double w)
{
    int n = d->n, i, j, nb = 0;
    double *z = d->z, nz[HOSM_RED_MAX + 1], f, tau, err, s, r, a, dw = 0.0;
    if (!hosm_known_take(e, &d->known, n, w) || d->disc == HOSM_IMPLICIT) return;
    f = d->known.pending_f;
    tau = d->known.pending_tau;
    if (d->known.degree) dw = hosm_known_zoh(e, &d->known, n, tau, &nb);
    if (d->taylor && !(d->has_cache && tau == d->cache_tau)) {
        for (j = 0; j <= n; j++) d->c[j] = py_pow(e, tau, (double)j) / hosm_factorial(j);
        d->cache_tau = tau;
        d->has_cache = 1;
    }
    err = z[0] - f; /* nonrecursive_step */
    s = err > 0.0 ? 1.0 : (err < 0.0 ? -1.0 : 0.0);
    r = hosm_rpow(e, fabs(err), 1.0, (double)(n + 1));
    nz[n] = z[n] - tau * d->k[n] * s;
    a = r * s;
    for (i = n - 1; i >= 0; i--) {
        double zi = z[i] + tau * (z[i + 1] - d->k[i] * a);
        if (d->taylor)
            for (j = 2; j < n - i + 1; j++) zi += d->c[j] * z[i + j];
        nz[i] = zi;
        a *= r;
    }
    if (dw != 0.0)
        for (i = 0; i < nb; i++) nz[i] += dw * d->known.b[i];
    for (i = 0; i <= n; i++) z[i] = nz[i];
}

/* RobustExactDifferentiator.advance without a known input (w = 0): estimate, then hold */
HOSM_HELPER static void hosm_red_update(hosm_err *e, hosm_red *d, double f, double tau,
                                        double *out)
{
    hosm_red_estimate(e, d, f, tau, out);
    if (d->known.pending) hosm_red_hold(e, d, 0.0);
}

/* --- hosm_core/filtering.py: the filtering differentiator (Levant & Livne 2020) ------------
   State x = (w_1..w_nf, z_0..z_nd), n = nd + nf; the gains of order n. filtering_step,
   filtering_implicit_step and FilteringDifferentiator.advance, operation for operation. */

#define HOSM_RFD_MAX_NF 3
#define HOSM_RFD_MAX_N (HOSM_RED_MAX + HOSM_RFD_MAX_NF)

/* filtering.GAINS for n = 8..10 (1..7: HOSM_RED_GAINS) */
static const double HOSM_RFD_GAINS[HOSM_RFD_MAX_NF][HOSM_RFD_MAX_N + 1] = {
    {1.1, 19.66, 171.73, 795.63, 1703.9, 1464.2, 608.99, 120.79, 14.0},
    {1.1, 26.93, 322.31, 2045.8, 6002.3, 7066.2, 4026.3, 1094.1, 173.72, 17.0},
    {1.1, 36.34, 586.78, 5025.4, 19895.0, 31601.0, 24296.0, 8908.0, 1908.5, 251.99, 20.0}};

typedef struct {
    int32_t nd, nf, disc, taylor, initialised, has_cache;
    double lipschitz;
    double k[HOSM_RFD_MAX_N + 1];        /* k_m = lt_{n-m} L^((m+1)/(n+1)), k_n = lt_0 L */
    double x[HOSM_RFD_MAX_N + 1];        /* w_1..w_nf, z_0..z_nd */
    double h;                            /* IMPLICIT: the step given with the last sample */
    double cache_tau;                    /* the step of c (Taylor) or w (implicit) */
    double c[HOSM_RED_MAX + 1];          /* tau^j / j! */
    double w[HOSM_RED_MAX + 1][HOSM_RED_MAX + 1];  /* A_ij h^(j-i), order nd */
    hosm_known known;                    /* of order nd, on the z states; the sample */
} hosm_rfd;

/* filtering._pow: the one power of the filtering equations */
static double hosm_rfd_pow(hosm_err *e, double x, double y)
{
    return py_pow(e, x, y);
}

static const double *hosm_rfd_gains(int n)
{
    return n <= HOSM_RED_MAX ? HOSM_RED_GAINS[n] : HOSM_RFD_GAINS[n - HOSM_RED_MAX - 1];
}

/* FilteringDifferentiator.__init__ with the default gains (filtering_gains) */
HOSM_HELPER static void hosm_rfd_setup(hosm_err *e, hosm_rfd *d, int nd, int nf, double lip,
                                       int disc)
{
    int n = nd + nf, m;
    const double *lt = hosm_rfd_gains(n);
    memset(d, 0, sizeof *d);
    d->nd = nd;
    d->nf = nf;
    d->disc = disc;
    d->lipschitz = lip;
    for (m = 0; m < n; m++)
        d->k[m] = lt[n - m] * hosm_rfd_pow(e, lip, (double)(m + 1) / (double)(n + 1));
    d->k[n] = lt[0] * lip;
    d->taylor = disc == HOSM_TAYLOR && nd >= 2;
}

/* FilteringDifferentiator(..., input_degree=degree) after hosm_rfd_setup: 0, 1..nd+1 */
HOSM_HELPER static void hosm_rfd_set_input(hosm_err *e, hosm_rfd *d, int degree)
{
    if (hosm_known_check(e, degree, d->nd)) hosm_known_setup(&d->known, d->nd, degree);
}

/* FilteringDifferentiator.retune: a new L > 0 (checked by the caller) between samples, as
   hosm_red_retune; `name` is the parameter named in the message */
HOSM_HELPER static void hosm_rfd_retune(hosm_err *e, hosm_rfd *d, double lip, const char *name)
{
    char b1[HOSM_NUM_SIZE], b2[HOSM_NUM_SIZE];
    int n = d->nd + d->nf, m;
    const double *lt = hosm_rfd_gains(n);
    if (d->disc == HOSM_IMPLICIT && d->h > 0.0) {
        hosm_err ignore;
        double scale;
        ignore.failed = 0;
        scale = lip * hosm_rfd_pow(&ignore, d->h, (double)(n + 1));
        if (!(1e-300 < scale && scale < 1e300)) {
            hosm_fail(e, "%s = %s: expected 1e-300 < L tau^(n+1) < 1e300 for the implicit "
                      "scheme at the current step (tau = %s, n = n_d + n_f = %d)", name,
                      hosm_num(lip, b1), hosm_num(d->h, b2), n);
            return;
        }
    }
    for (m = 0; m < n; m++)
        d->k[m] = lt[n - m] * hosm_rfd_pow(e, lip, (double)(m + 1) / (double)(n + 1));
    d->k[n] = lt[0] * lip;
    d->lipschitz = lip;
}

HOSM_HELPER static int hosm_rfd_valid(const hosm_rfd *d)
{
    return d->nd >= 1 && d->nd <= HOSM_RED_MAX && d->nf >= 1 && d->nf <= HOSM_RFD_MAX_NF &&
           d->disc >= 0 && d->disc <= 2 && (d->taylor == 0 || d->taylor == 1) &&
           (d->initialised == 0 || d->initialised == 1) &&
           (d->has_cache == 0 || d->has_cache == 1) && hosm_known_valid(&d->known, d->nd);
}

/* filtering_step: x(k) -> x(k+1) with the sample f(t_k) (in place) */
static void hosm_rfd_explicit(hosm_err *e, hosm_rfd *d, double f, double tau, double dw, int nb)
{
    int nf = d->nf, n = d->nd + nf, m, j;
    double *x = d->x, nx[HOSM_RFD_MAX_N + 1], err = x[0], s, r, w;
    s = err > 0.0 ? 1.0 : (err < 0.0 ? -1.0 : 0.0);
    r = hosm_rpow(e, fabs(err), 1.0, (double)(n + 1));
    nx[n] = x[n] - tau * d->k[n] * s;
    w = r * s;
    for (m = n - 1; m >= 0; m--) {
        double nxt = m == nf - 1 ? x[m + 1] - f : x[m + 1];
        double xm = x[m] + tau * (nxt - d->k[m] * w);
        if (d->taylor && m >= nf)
            for (j = 2; j < n - m + 1; j++) xm += d->c[j] * x[m + j];
        nx[m] = xm;
        w *= r;
    }
    if (dw != 0.0)
        for (j = 0; j < nb; j++) nx[nf + j] += dw * d->known.b[j];
    for (m = 0; m <= n; m++) x[m] = nx[m];
}

/* filtering_implicit_step: x(k-1) -> x(k) with the sample f(t_k) and the step h (in place) */
static void hosm_rfd_implicit(hosm_err *e, hosm_rfd *d, double f, double h, double kw)
{
    int nf = d->nf, n = d->nd + nf, j, m;
    const double *lt = hosm_rfd_gains(n);
    double *x = d->x, nx[HOSM_RFD_MAX_N + 1], lip = d->lipschitz,
           xn = kw != 0.0 ? x[n] + h * kw : x[n], p = xn, scale, q, s, rho, w, hr;
    for (j = n - 1; j >= 0; j--) {
        p = p * h + x[j];
        if (j == nf) p -= f;
    }
    scale = lip * hosm_ipow(e, h, n + 1);
    q = fabs(p) / scale;
    if (q <= lt[0]) {
        s = p / (lt[0] * scale);
        rho = 0.0;
    } else {
        s = p > 0.0 ? 1.0 : -1.0;
        rho = hosm_implicit_root(e, q, lt, n);
    }
    w = s * lip * h;
    nx[n] = xn - lt[0] * w;
    hr = h * rho;
    for (m = 1; m <= n; m++) {
        int i = n - m;
        double nxt;
        w *= hr;
        nxt = i == nf - 1 ? nx[i + 1] - f : nx[i + 1];
        nx[i] = x[i] + h * nxt - lt[m] * w;
    }
    for (j = 0; j <= n; j++) x[j] = nx[j];
}

/* FilteringDifferentiator.estimate: the estimates of f..f^(nd) at t_k in out[0..nd] */
HOSM_HELPER static void hosm_rfd_estimate(hosm_err *e, hosm_rfd *d, double f, double tau,
                                          double *out)
{
    int nd = d->nd, nf = d->nf, n = nd + nf, i, j;
    double *x = d->x, *z = d->x + nf;
    if (!hosm_known_turn(e, &d->known, f)) return;
    if (d->disc == HOSM_IMPLICIT) {
        char b1[HOSM_NUM_SIZE], b2[HOSM_NUM_SIZE];
        double h, r[HOSM_RED_MAX + 1];
        int has_r = 0;
        if (tau != d->h) { /* _check_implicit_step */
            hosm_err ignore;
            double scale;
            ignore.failed = 0;
            scale = d->lipschitz * hosm_rfd_pow(&ignore, tau, (double)(n + 1));
            if (!(1e-300 < scale && scale < 1e300)) {
                hosm_fail(e, "tau = %s: expected a step with 1e-300 < L tau^(n+1) < 1e300 for "
                          "the implicit scheme (L = %s, n = n_d + n_f = %d)", hosm_num(tau, b1),
                          hosm_num(d->lipschitz, b2), n);
                return;
            }
        }
        if (d->initialised) {
            double kw = 0.0;
            h = d->h;
            if (d->known.degree) kw = hosm_known_implicit(e, &d->known, nd, h, r, &has_r);
            hosm_rfd_implicit(e, d, f, h, kw);
        } else {
            h = tau;
            for (i = 0; i <= n; i++) x[i] = 0.0;
            z[0] = f;
            d->initialised = 1;
        }
        d->h = tau;
        if (!(d->has_cache && h == d->cache_tau)) { /* _weights(h) */
            for (i = 0; i <= nd; i++)
                for (j = 0; j <= nd; j++)
                    d->w[i][j] = j >= i ? hosm_implicit_a(i, j) *
                                              hosm_rfd_pow(e, h, (double)(j - i)) : 0.0;
            d->cache_tau = h;
            d->has_cache = 1;
        }
        for (i = 0; i <= nd; i++) { /* implicit_outputs of z */
            double acc = z[nd] * d->w[i][nd];
            for (j = nd - 1; j >= i; j--) acc += d->w[i][j] * z[j];
            out[i] = acc;
        }
        if (has_r)
            for (i = 0; i <= nd; i++) out[i] += r[i];
    } else {
        if (!d->initialised) {
            for (i = 0; i <= n; i++) x[i] = 0.0;
            z[0] = f;
            d->initialised = 1;
        }
        for (i = 0; i <= nd; i++) out[i] = z[i];
    }
    hosm_known_pending(&d->known, f, tau);
}

/* FilteringDifferentiator.hold: w held over the step begun by the estimate; advances */
HOSM_HELPER static void hosm_rfd_hold(hosm_err *e, hosm_rfd *d, double w)
{
    int nd = d->nd, j, nb = 0;
    double tau, dw = 0.0;
    if (!hosm_known_take(e, &d->known, nd, w) || d->disc == HOSM_IMPLICIT) return;
    tau = d->known.pending_tau;
    if (d->known.degree) dw = hosm_known_zoh(e, &d->known, nd, tau, &nb);
    if (d->taylor && !(d->has_cache && tau == d->cache_tau)) {
        for (j = 0; j <= nd; j++) d->c[j] = hosm_rfd_pow(e, tau, (double)j) / hosm_factorial(j);
        d->cache_tau = tau;
        d->has_cache = 1;
    }
    hosm_rfd_explicit(e, d, d->known.pending_f, tau, dw, nb);
}

/* FilteringDifferentiator.advance without a known input (w = 0): estimate, then hold */
HOSM_HELPER static void hosm_rfd_update(hosm_err *e, hosm_rfd *d, double f, double tau,
                                        double *out)
{
    hosm_rfd_estimate(e, d, f, tau, out);
    if (d->known.pending) hosm_rfd_hold(e, d, 0.0);
}
