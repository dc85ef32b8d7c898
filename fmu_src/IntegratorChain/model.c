/* IntegratorChain, native: x^(n) = u + d(t), d(t) = a cos(w t), sigma = x - z(t), exact
   under zero-order hold.

   hosm_core/plants.py (IntegratorChain, paper_reference) and the component IntegratorChain of
   model.py beside this file (with the seeded noise on sigma_measured) operation for
   operation, with the exact chain step of hosm_core/zoh.py: the disturbance is split off as
   x = y + P(t), P^(n) = d. Variables and their checks: interface.csv -> variables.h. */
#include "hosm_model.h"

#define MAX_CHAIN 8
#define HOSM_PI 3.141592653589793  /* math.pi */

typedef struct ModelData {
    int32_t n, reference;
    double d_amp, d_freq;
    double t;
    double y[MAX_CHAIN];
    hosm_noise noise;
    double noise_sample;  /* the noise on the published sigma_measured */
} ModelData;

typedef char hosm_table_order_check[(VR_x0_7 - VR_x0_0 == 7 && VR_sigma_d7 - VR_sigma_d1 == 6)
                                    ? 1 : -1];

/* P^(j)(t), the n-fold antiderivative of d differentiated j times (0 when a or w is 0) */
static double particular(hosm_err *e, const ModelData *m, double t, int j)
{
    double w = m->d_freq;
    if (m->d_amp == 0.0 || m->d_freq == 0.0) return 0.0;
    return m->d_amp * py_pow(e, w, (double)(j - m->n)) *
           py_cos(e, w * t + (double)(j - m->n) * HOSM_PI / 2.0);
}

/* paper_reference(t, j): z^(j) for z = 2 sin t - sqrt(2) sin(sqrt(2) t) */
static double paper_reference(hosm_err *e, double t, int j)
{
    double s2 = sqrt(2.0);
    return 2.0 * py_sin(e, t + (double)j * HOSM_PI / 2.0) -
           py_pow(e, s2, (double)(j + 1)) * py_sin(e, s2 * t + (double)j * HOSM_PI / 2.0);
}

static void publish(hosm_err *e, const ModelData *m, double *v)
{
    double s[MAX_CHAIN];
    int j;
    for (j = 0; j < m->n; j++) {
        double z = m->reference == 1 ? paper_reference(e, m->t, j) : 0.0;
        s[j] = m->y[j] + particular(e, m, m->t, j) - z;
    }
    if (e->failed) return;
    v[VR_sigma] = s[0];
    v[VR_sigma_measured] = s[0] + m->noise_sample;
    for (j = 1; j < MAX_CHAIN; j++) v[VR_sigma_d1 + j - 1] = j < m->n ? s[j] : 0.0;
}

/* IntegratorChain.setup (the table's checks have passed): the initial values beyond the
   chain's length must be 0 */
static void model_setup(ModelData *m, double *v, hosm_err *e)
{
    char b[HOSM_NUM_SIZE];
    int n = (int)v[VR_n], j;
    for (j = n; j < MAX_CHAIN; j++)
        if (v[VR_x0_0 + j] != 0.0) {
            hosm_fail(e, "x0_%d = %s: expected 0 for a chain of length n = %d (initial values "
                      "x0_0..x0_%d)", j, hosm_num(v[VR_x0_0 + j], b), n, n - 1);
            return;
        }
    m->reference = (int)v[VR_reference];
    m->n = n;
    m->d_amp = v[VR_disturbance_amplitude];
    m->d_freq = v[VR_disturbance_frequency];
    m->t = 0.0;
    for (j = 0; j < n; j++) m->y[j] = v[VR_x0_0 + j] - particular(e, m, 0.0, j);
    if (e->failed) return;
    hosm_noise_setup(&m->noise, v[VR_noise_amplitude], (int)v[VR_noise_seed]);
    m->noise_sample = hosm_noise_draw(&m->noise); /* the noise on the sample at t = 0 */
    publish(e, m, v);
}

static void model_step(ModelData *m, double *v, double t, double tau, hosm_err *e)
{
    double u = v[VR_u]; /* finite: the table's check */
    if (m->d_freq == 0.0) u = u + m->d_amp;
    hosm_chain_step(e, m->y, m->n, u, tau);
    m->t = t + tau;
    if (e->failed) return;
    m->noise_sample = hosm_noise_draw(&m->noise);
    publish(e, m, v);
}

static int model_check(const ModelData *m)
{
    return m->n >= 1 && m->n <= MAX_CHAIN && (m->reference == 0 || m->reference == 1);
}
