/* HosmController, native: Levant's r-sliding controller plus a robust exact differentiator.

   The equations of hosm_core, operation for operation, so the doubles are the same:
   laws.py (nested eq. (3), discrete form eq. (4), quasi-continuous law), controller.py
   (time scaling, previous sample, control integrators and their mean over the step),
   differentiators.py (the eq. (5) cascade here; the arbitrary-order differentiator, Euler,
   Taylor and implicit, in fmu_src/native/hosm_differentiator.c), filtering.py (the filtering
   differentiator, differentiator = 2, also in hosm_differentiator.c), and the component
   HosmController of model.py beside this file (the rules that relate parameters, t_enable,
   the published estimates, the tune of alpha and differentiator_gain; the single-parameter
   checks are the table's, run by the plumbing). Python's x ** y is
   py_pow, abs is fabs, math.sqrt is sqrt; the powers of the laws are those of
   hosm_core.powers (hosm_powers.c), planned once in model_setup as laws.nested_powers and
   laws.qc_powers plan them once per (r, p).
   law_discretization = 1 is hosm_core.implicit (fmu_src/native/hosm_implicit.c).
   Variables: interface.csv -> variables.h (VR_*). */
#include "hosm_model.h"

#define MAX_R 8
#define MAX_DER 7

typedef struct ModelData {
    int32_t r, law, discrete, k, source, used, kind, order, initialised, spare;
    double alpha, p, time_scale, magnitude, t_enable, gain;
    double beta[MAX_R - 1];
    double weights[MAX_R];
    double prev_top;               /* sigma^(r-2) at the previous sample (NaN: none yet) */
    double integ[MAX_R - 1];       /* the control integrators u, u', ..., u^(k-1) */
    double lam[MAX_DER], mu[MAX_DER];  /* cascade gains per stage */
    double z[2 * MAX_DER];         /* cascade state */
    hosm_red red;                  /* the arbitrary-order differentiator */
    int32_t filtering, spare2;     /* differentiator = 2: the filtering order n_f >= 1 */
    hosm_rfd rfd;                  /* the filtering differentiator */
    /* laws.nested_powers(r, p): b^p, and per i = 1..r-1 x^(1/(r-i+1)), M^(r-i), S^((r-i)/p);
       S^(1/p) of eq. (4); laws.qc_powers(r): x^((r-i)/(r-i+1)) */
    hosm_power pw_p, pw_root[MAX_R], pw_m[MAX_R], pw_s[MAX_R], pw_sp, pw_qc[MAX_R];
    /* law_discretization = 1 (hosm_implicit.c): g_n, g_n lambda^-r, the output held over the
       last step (SlidingController._prev_w) and the law's plan */
    int32_t implicit, spare3;
    double input_gain, gain_scaled, prev_w;
    hosm_implicit_law il;
} ModelData;

enum { NESTED = 0, QUASI_CONTINUOUS = 1 };
enum { INTERNAL = 0, MEASURED = 1 };
enum { NONE = -1, CASCADE = 0, ARBITRARY = 1, FILTERING = 2 };

/* the table's beta_j, cascade_lambda_j, cascade_mu_j, sigma_dj, sigma_hat_j are consecutive */
typedef char hosm_table_order_check[(VR_beta_7 - VR_beta_1 == 6 &&
                                     VR_cascade_lambda_7 - VR_cascade_lambda_1 == 6 &&
                                     VR_cascade_mu_7 - VR_cascade_mu_1 == 6 &&
                                     VR_sigma_d7 - VR_sigma_d1 == 6 &&
                                     VR_sigma_hat_7 - VR_sigma_hat_0 == 7) ? 1 : -1];

/* laws.NESTED_BETA and laws.QC_BETA, generated from hosm_core/laws.py (hosm.builder.native_tables) */
#include "hosm_laws.h"

static const char *const MEASURED_NAMES[] = {"sigma", "sigma_d1", "sigma_d2", "sigma_d3",
                                             "sigma_d4", "sigma_d5", "sigma_d6", "sigma_d7"};

static double sign_of(double x)
{
    return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0);
}

/* --- laws.py -------------------------------------------------------------------------------- */

/* laws.nested_powers and laws.qc_powers for m->r and m->p */
static void plan_powers(ModelData *m)
{
    int i, r = m->r;
    memset(m->pw_root, 0, sizeof m->pw_root);
    memset(m->pw_m, 0, sizeof m->pw_m);
    memset(m->pw_s, 0, sizeof m->pw_s);
    memset(m->pw_qc, 0, sizeof m->pw_qc);
    m->pw_p = hosm_power_plan(m->p, 1.0);
    m->pw_sp = hosm_power_plan(1.0, m->p);
    for (i = 1; i < r; i++) {
        m->pw_root[i] = hosm_power_plan(1.0, (double)(r - i + 1));
        m->pw_m[i] = hosm_power_plan((double)(r - i), 1.0);
        m->pw_s[i] = hosm_power_plan((double)(r - i), m->p);
        m->pw_qc[i] = hosm_power_plan((double)(r - i), (double)(r - i + 1));
    }
}

/* _accumulate: add b^p to M^p S, kept as (M, S) with M = max b */
static void accumulate(hosm_err *e, const ModelData *md, double *m, double *s, double b)
{
    if (b > *m) {
        *s = (*m > 0.0 ? *s * hosm_power_apply(e, &md->pw_p, *m / b) : 0.0) + 1.0;
        *m = b;
    } else if (*m > 0.0) {
        *s += hosm_power_apply(e, &md->pw_p, b / *m);
    }
}

/* _nested_chain: phi_{len-1,r} of eq. (3) and the running (M, S) */
static double nested_chain(hosm_err *e, const ModelData *md, const double *d, int len,
                           double *m_out, double *s_out)
{
    double phi = d[0], m = 0.0, s = 0.0, n;
    int i;
    for (i = 1; i < len; i++) {
        accumulate(e, md, &m, &s, hosm_power_apply(e, &md->pw_root[i], fabs(d[i - 1])));
        n = m > 0.0 ? hosm_power_apply(e, &md->pw_m[i], m) *
                      hosm_power_apply(e, &md->pw_s[i], s) : 0.0;
        phi = d[i] + md->beta[i - 1] * n * sign_of(phi);
    }
    *m_out = m;
    *s_out = s;
    return phi;
}

/* nested_discrete_phi, eq. (4): d holds r - 1 values */
static double nested_discrete_phi(hosm_err *e, const ModelData *md, const double *d,
                                  double prev_top, double tau)
{
    int r = md->r;
    double m, s, n, phi = nested_chain(e, md, d, r - 1, &m, &s);
    accumulate(e, md, &m, &s, hosm_power_apply(e, &md->pw_root[r - 1], fabs(d[r - 2])));
    n = m > 0.0 ? m * hosm_power_apply(e, &md->pw_sp, s) : 0.0;
    return (d[r - 2] - prev_top) + md->beta[r - 2] * tau * n * sign_of(phi);
}

/* qc_phi_n: (phi_{r-1}, N_{r-1}) of the quasi-continuous law */
static double qc_phi_n(hosm_err *e, const ModelData *md, const double *d, double *n_out)
{
    double phi = d[0], n = fabs(phi), w, psi;
    int i, r = md->r;
    for (i = 1; i < r; i++) {
        w = md->beta[i - 1] * hosm_power_apply(e, &md->pw_qc[i], n);
        psi = n > 0.0 ? phi / n : 0.0;
        phi = d[i] + w * psi;
        n = fabs(d[i]) + w;
    }
    *n_out = n;
    return phi;
}

/* --- differentiators.py --------------------------------------------------------------------- */

/* CascadeDifferentiator.update: out = (f, v_1, ..., v_k) at t_k; advances z */
static void cascade_update(hosm_err *e, ModelData *m, double f, double tau, double *out)
{
    double new_z[2 * MAX_DER], x = f;
    int j, init = !m->initialised;
    (void)e;
    out[0] = f;
    for (j = 0; j < m->order; j++) {
        double z = init ? x : m->z[2 * j], z1 = init ? 0.0 : m->z[2 * j + 1];
        double lam = m->lam[j], mu = m->mu[j], err = z - x, v;
        if (err > 0.0) {
            v = z1 - lam * sqrt(err);
            new_z[2 * j] = z + tau * v;
            new_z[2 * j + 1] = z1 - tau * mu;
        } else if (err < 0.0) {
            v = z1 + lam * sqrt(-err);
            new_z[2 * j] = z + tau * v;
            new_z[2 * j + 1] = z1 + tau * mu;
        } else {
            v = z1;
            new_z[2 * j] = z + tau * z1;
            new_z[2 * j + 1] = z1;
        }
        x = v;
        out[j + 1] = x;
    }
    for (j = 0; j < 2 * m->order; j++) m->z[j] = new_z[j];
    m->initialised = 1;
}

/* --- model.py: HosmController ---------------------------------------------------------------- */

static long lcm_1_to(int r)
{
    long a = 1, b, x, y;
    int i;
    for (i = 2; i <= r; i++) {
        x = a;
        y = i;
        while (y) {
            b = x % y;
            x = y;
            y = b;
        }
        a = a / x * i;
    }
    return a;
}

static void reset_outputs(double *v)
{
    int j;
    v[VR_u] = 0.0;
    v[VR_law_output] = 0.0;
    v[VR_phi] = 0.0;
    for (j = 0; j <= MAX_DER; j++) v[VR_sigma_hat_0 + j] = 0.0;
}

/* hosm_core.gains.cascade_gains: each stage's (lambda_j, mu_j) as set, or where 0 the paper's
   1.5 L^(1/2), 1.1 L; and CascadeDifferentiator's check that they are finite */
static void cascade_gains(hosm_err *e, ModelData *m, const double *v, double gain)
{
    double lam0 = 1.5 * sqrt(gain), mu0 = 1.1 * gain;
    int j;
    for (j = 0; j < m->order; j++) {
        double lam = v[VR_cascade_lambda_1 + j], mu = v[VR_cascade_mu_1 + j];
        m->lam[j] = lam != 0.0 ? lam : lam0;
        m->mu[j] = mu != 0.0 ? mu : mu0;
        if (!(m->mu[j] < HUGE_VAL)) { /* 1.1 L overflows; lambda_j cannot */
            hosm_fail(e, "gains[%d][1] = inf: expected a finite real number", j);
            return;
        }
    }
}

/* HosmController.setup; the table's checks have passed (r 1..8, alpha finite nonzero,
   ...): what is left are the rules that relate parameters, in the order Python meets them */
/* implicit.check_input_gain: g_n finite (the table's check), > 0 for the implicit law */
static int check_input_gain(hosm_err *e, int implicit, double gain)
{
    char b[HOSM_NUM_SIZE];
    if (implicit && !(gain > 0.0)) {
        hosm_fail(e, "input_gain = %s: the implicit law (law_discretization = 1) needs the "
                  "nominal gain g_n > 0", hosm_num(gain, b));
        return 0;
    }
    return 1;
}

/* SlidingController.retune_input_gain: g_n and its scaled g_n lambda^-r */
static void set_input_gain(hosm_err *e, ModelData *m, double gain)
{
    m->input_gain = gain;
    m->gain_scaled = m->time_scale == 1.0 ? gain
                                          : gain * py_pow(e, m->time_scale, (double)(-m->r));
}

static void model_setup(ModelData *m, double *v, hosm_err *e)
{
    int r = (int)v[VR_r], law = (int)v[VR_law], j, needed, disc;
    double lambda = v[VR_lambda_time], gain, reach[HOSM_IMPLICIT_MAX_R];
    char num[HOSM_NUM_SIZE];
    for (j = 0; j < r - 1; j++) {
        double b = v[VR_beta_1 + j];
        m->beta[j] = b != 0.0 ? b : (law == NESTED ? NESTED_BETA : QC_BETA)[r][j];
    }
    /* SlidingController */
    m->r = r;
    m->law = law;
    m->alpha = v[VR_alpha];
    m->p = v[VR_p] != 0.0 ? v[VR_p] : (double)lcm_1_to(r);
    plan_powers(m);
    m->time_scale = lambda;
    m->discrete = v[VR_discrete_delta] != 0.0;
    if (m->discrete && r < 2) {
        hosm_fail(e, "discrete_delta = True with r = %d: eq. (4) needs r >= 2", r);
        return;
    }
    if (m->discrete && law != NESTED) {
        hosm_fail(e, "discrete_delta = True with law = quasi-continuous: eq. (4) is defined for "
                  "the nested law (law = 0) only");
        return;
    }
    m->k = (int)v[VR_control_integrators];
    if (m->k > r - 1) {
        hosm_fail(e, "control_integrators = %d: expected an integer in 0..%d", m->k, r - 1);
        return;
    }
    m->implicit = (int)v[VR_law_discretization];
    if (!check_input_gain(e, m->implicit, v[VR_input_gain])) return;
    m->magnitude = py_pow(e, lambda, (double)r) * m->alpha;
    for (j = 0; j < r; j++) m->weights[j] = py_pow(e, lambda, (double)(-j));
    if (e->failed) return;
    set_input_gain(e, m, v[VR_input_gain]);
    if (!(v[VR_implicit_pole] < 1.0)) { /* implicit.check_pole (>= 0: the table's check) */
        hosm_fail(e, "implicit_pole = %s: expected a number in [0, 1) (the pole of the implicit "
                  "law's linear regime)", hosm_num(v[VR_implicit_pole], num));
        return;
    }
    hosm_implicit_reach_of_pole(r, v[VR_implicit_pole], reach);
    hosm_implicit_setup(&m->il, r, m->p, m->beta, reach);
    if (e->failed) return;
    /* the rest of HosmController.setup */
    m->source = (int)v[VR_derivative_source];
    m->t_enable = v[VR_t_enable];
    m->used = m->discrete ? r - 1 : r;
    m->kind = (int)v[VR_differentiator];
    m->filtering = (int)v[VR_filtering_order];
    disc = (int)v[VR_discretization];
    if (disc == HOSM_IMPLICIT && m->kind == CASCADE) {
        hosm_fail(e, "discretization = %d: expected 0 or 1 with differentiator = 0 (the "
                  "cascade); the implicit scheme (2) is for differentiator = 1 or 2", disc);
        return;
    }
    if (m->kind == FILTERING && m->filtering == 0) m->kind = ARBITRARY; /* make_differentiator */
    gain = v[VR_differentiator_gain];
    m->gain = gain;
    m->order = (int)v[VR_differentiator_order];
    if (m->source == INTERNAL && m->used > 1) {
        needed = m->used - 1;
        if (m->order && m->order < needed) {
            hosm_fail(e, "differentiator_order = %d: expected 0 (automatic) or at least %d for "
                      "r = %d", m->order, needed, r);
            return;
        }
        if (!m->order) m->order = needed;
        /* the known input g_n v enters sigma^(r) = f^(m), m = r <= order + 1 (model.py) */
        if (m->kind == ARBITRARY) {
            hosm_red_setup(e, &m->red, m->order, gain, disc);
            if (r <= m->order + 1) hosm_red_set_input(e, &m->red, r);
        } else if (m->kind == FILTERING) {
            hosm_rfd_setup(e, &m->rfd, m->order, m->filtering, gain, disc);
            if (r <= m->order + 1) hosm_rfd_set_input(e, &m->rfd, r);
        } else
            cascade_gains(e, m, v, gain);
    } else {
        m->kind = NONE;
        m->order = 0;
    }
    if (m->kind != FILTERING) m->filtering = 0;
    if (e->failed) return;
    /* reset */
    m->prev_top = NAN;
    m->prev_w = 0.0;
    m->initialised = 0;
    reset_outputs(v);
}

/* HosmController.step: sigma is finite (the table's check); sigma_d1.. are read, and checked,
   with derivative_source = 1 */
static void model_step(ModelData *m, double *v, double t, double tau, hosm_err *e)
{
    char b1[HOSM_NUM_SIZE], b2[HOSM_NUM_SIZE];
    double d[MAX_DER + 1], ds[MAX_R], sigma = v[VR_sigma], w, phi, u;
    int nd, j, enabled, needed = m->used;
    if (m->source == MEASURED) {
        d[0] = sigma;
        for (j = 1; j < m->used; j++) {
            double x = v[VR_sigma_d1 + j - 1];
            if (!hosm_isfinite(x)) {
                hosm_fail(e, "%s = %s at t = %s: expected a finite measurement",
                          MEASURED_NAMES[j], hosm_num(x, b1), hosm_num(t, b2));
                return;
            }
            d[j] = x;
        }
        nd = m->used;
    } else if (m->kind == CASCADE) {
        cascade_update(e, m, sigma, tau, d);
        nd = m->order + 1;
    } else if (m->kind == ARBITRARY) {
        hosm_red_estimate(e, &m->red, sigma, tau, d);
        d[0] = sigma;
        nd = m->order + 1;
    } else if (m->kind == FILTERING) { /* the law is fed the filtered z_0 too */
        hosm_rfd_estimate(e, &m->rfd, sigma, tau, d);
        nd = m->order + 1;
    } else {
        d[0] = sigma;
        nd = 1;
    }
    if (e->failed) return;
    enabled = t + 1e-9 * tau >= m->t_enable;
    /* SlidingController.step: the estimates are trusted (not checked), as in hosm_core */
    for (j = 0; j < needed; j++) ds[j] = d[j] * m->weights[j];
    if (m->implicit) {
        w = hosm_implicit_output(e, &m->il, m->law, m->discrete, ds, m->time_scale * tau,
                                 m->magnitude, m->gain_scaled, 1.0, &m->prev_top, m->prev_w,
                                 &phi);
    } else if (m->discrete) {
        double prev = m->prev_top;
        if (prev != prev) prev = ds[needed - 1];
        phi = nested_discrete_phi(e, m, ds, prev, m->time_scale * tau);
        m->prev_top = ds[needed - 1];
        w = -m->magnitude * sign_of(phi);
    } else if (m->law == NESTED) {
        double mm, ss;
        phi = nested_chain(e, m, ds, m->r, &mm, &ss);
        w = -m->magnitude * sign_of(phi);
    } else {
        double n;
        phi = qc_phi_n(e, m, ds, &n);
        w = n > 0.0 ? -m->magnitude * phi / n : 0.0;
    }
    if (!enabled) w = 0.0;
    m->prev_w = w; /* the output held over the step (the implicit eq. (4) reads it) */
    if (m->k) {
        u = hosm_chain_mean(e, m->integ, m->k, w, tau);
        hosm_chain_step(e, m->integ, m->k, w, tau);
    } else {
        u = w;
    }
    if (e->failed) return;
    if (m->kind == ARBITRARY || m->kind == FILTERING) { /* HosmController.known_input */
        double known = 0.0;
        int degree = m->kind == ARBITRARY ? m->red.known.degree : m->rfd.known.degree;
        if (m->input_gain != 0.0 && degree)
            known = (m->alpha > 0.0 ? m->input_gain : -m->input_gain) * w;
        if (m->kind == ARBITRARY)
            hosm_red_hold(e, &m->red, known);
        else
            hosm_rfd_hold(e, &m->rfd, known);
        if (e->failed) return;
    }
    v[VR_u] = u;
    v[VR_law_output] = w; /* HosmController.law_value: u^(k), u itself when k = 0 */
    v[VR_phi] = phi;
    for (j = 0; j < nd; j++) v[VR_sigma_hat_0 + j] = d[j];
}

/* HosmController.tune: new values of the tunable alpha and differentiator_gain in v (the
   table's checks have passed), then the magnitude lambda^r alpha of eq. (3) and the
   differentiator's gains that follow from L; the state is kept. */
static void model_tune(ModelData *m, const double *v, hosm_err *e)
{
    double alpha = v[VR_alpha], gain = v[VR_differentiator_gain];
    if (!check_input_gain(e, m->implicit, v[VR_input_gain])) return;
    if (gain == m->gain) {
        /* L as it was: the gains stand */
    } else if (m->kind == CASCADE) {
        cascade_gains(e, m, v, gain);
    } else if (m->kind == ARBITRARY) {
        hosm_red_retune(e, &m->red, gain, "differentiator_gain");
    } else if (m->kind == FILTERING) {
        hosm_rfd_retune(e, &m->rfd, gain, "differentiator_gain");
    }
    if (e->failed) return;
    m->gain = gain;
    m->alpha = alpha;
    m->magnitude = py_pow(e, m->time_scale, (double)m->r) * alpha;
    set_input_gain(e, m, v[VR_input_gain]);
}

static int same_power(const hosm_power *a, const hosm_power *b)
{
    return a->form == b->form && a->k == b->k && a->d == b->d &&
           (a->y == b->y || (a->y != a->y && b->y != b->y));
}

/* the planned powers are those of (r, p) (a restored FMU state) */
static int powers_match(const ModelData *m)
{
    ModelData fresh;
    int i;
    fresh.r = m->r;
    fresh.p = m->p;
    plan_powers(&fresh);
    if (!same_power(&fresh.pw_p, &m->pw_p) || !same_power(&fresh.pw_sp, &m->pw_sp)) return 0;
    for (i = 0; i < MAX_R; i++)
        if (!same_power(&fresh.pw_root[i], &m->pw_root[i]) ||
            !same_power(&fresh.pw_m[i], &m->pw_m[i]) ||
            !same_power(&fresh.pw_s[i], &m->pw_s[i]) ||
            !same_power(&fresh.pw_qc[i], &m->pw_qc[i]))
            return 0;
    return 1;
}

static int model_check(const ModelData *m)
{
    if (m->r < 1 || m->r > MAX_R || m->law < 0 || m->law > 1) return 0;
    if (m->k < 0 || m->k > m->r - 1 || m->used < 0 || m->used > m->r) return 0;
    if (m->source != INTERNAL && m->source != MEASURED) return 0;
    if (m->kind < NONE || m->kind > FILTERING || m->order < 0 || m->order > MAX_DER) return 0;
    if (m->kind != NONE && m->order < 1) return 0;
    if ((m->discrete != 0 && m->discrete != 1) || (m->initialised != 0 && m->initialised != 1))
        return 0;
    if ((m->implicit != 0 && m->implicit != 1) || m->il.r != m->r) return 0;
    if (m->kind == ARBITRARY && (!hosm_red_valid(&m->red) || m->red.n != m->order)) return 0;
    if (m->kind == FILTERING && (!hosm_rfd_valid(&m->rfd) || m->rfd.nd != m->order ||
                                 m->rfd.nf != m->filtering))
        return 0;
    return powers_match(m);
}
