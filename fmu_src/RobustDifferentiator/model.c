/* RobustDifferentiator, native: the arbitrary-order robust exact differentiator alone.

   The component RobustDifferentiator of model.py beside this file: absorb f(t_k), hold the
   known input w (the known part of f^(n+1), input_degree n + 1) over the step, publish the
   estimates of f^(i) at t_k + tau: the state z_i after the step (Euler, Taylor), or the
   implicit scheme's estimates at t_k carried to t_k + tau by their Taylor polynomial
   (hosm_core.zoh.predict) plus, for w != 0, w tau^(n+1-i)/(n+1-i)! (zoh_weights); outputs
   above the order stay 0. The differentiator
   (Euler, Taylor, implicit) is fmu_src/native/hosm_differentiator.c, shared with
   HosmController; filtering_order > 0 selects the filtering differentiator there
   (filtering.make_differentiator). Variables and their checks: interface.csv -> variables.h. */
#include "hosm_model.h"

typedef struct ModelData {
    int32_t filtering, spare;      /* filtering order n_f; 0: the standard differentiator */
    hosm_red red;
    hosm_rfd rfd;
} ModelData;

typedef char hosm_table_order_check[(VR_z_7 - VR_z_0 == 7) ? 1 : -1];

static void model_setup(ModelData *m, double *v, hosm_err *e)
{
    int order = (int)v[VR_order], disc = (int)v[VR_discretization], i;
    m->filtering = (int)v[VR_filtering_order];
    if (m->filtering) {
        hosm_rfd_setup(e, &m->rfd, order, m->filtering, v[VR_L], disc);
        if (!e->failed) hosm_rfd_set_input(e, &m->rfd, order + 1);
    } else {
        hosm_red_setup(e, &m->red, order, v[VR_L], disc);
        if (!e->failed) hosm_red_set_input(e, &m->red, order + 1);
    }
    if (e->failed) return;
    for (i = 0; i <= HOSM_RED_MAX; i++) v[VR_z_0 + i] = 0.0;
}

static void model_step(ModelData *m, double *v, double t, double tau, hosm_err *e)
{
    double f = v[VR_f], w = v[VR_w], out[HOSM_RED_MAX + 1]; /* finite: the table's checks */
    const double *z;
    int i, n, implicit;
    (void)t;
    if (m->filtering) {
        hosm_rfd_estimate(e, &m->rfd, f, tau, out);
        if (!e->failed) hosm_rfd_hold(e, &m->rfd, w);
        n = m->rfd.nd;
        implicit = m->rfd.disc == HOSM_IMPLICIT;
        z = m->rfd.x + m->rfd.nf;
    } else {
        hosm_red_estimate(e, &m->red, f, tau, out);
        if (!e->failed) hosm_red_hold(e, &m->red, w);
        n = m->red.n;
        implicit = m->red.disc == HOSM_IMPLICIT;
        z = m->red.z;
    }
    if (e->failed) return;
    if (implicit) { /* hosm_core.zoh.predict(y, tau) */
        double c[HOSM_RED_MAX + 1];
        int j;
        for (j = 0; j <= n; j++) c[j] = hosm_ipow(e, tau, j) / hosm_factorial(j);
        if (e->failed) return;
        for (i = 0; i <= n; i++) {
            double acc = out[n] * c[n - i];
            for (j = n - 1; j >= i; j--) acc += out[j] * c[j - i];
            if (w != 0.0) acc += w * (hosm_ipow(e, tau, n + 1 - i) / hosm_factorial(n + 1 - i));
            v[VR_z_0 + i] = acc;
        }
    } else {
        for (i = 0; i <= n; i++) v[VR_z_0 + i] = z[i];
    }
}

static int model_check(const ModelData *m)
{
    if (m->filtering < 0 || m->filtering > HOSM_RFD_MAX_NF) return 0;
    return m->filtering ? hosm_rfd_valid(&m->rfd) && m->rfd.nf == m->filtering
                        : hosm_red_valid(&m->red);
}
