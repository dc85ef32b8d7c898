/* hosm_core.zoh: the integrator chain y^(n) = u under a zero-order hold, exact; used by
   IntegratorChain (the plant) and HosmController (the control integrators). Operation for
   operation as the Python code, so the doubles are the same. */
#include "hosm_model.h"

/* chain_step: y_j <- sum_{m>=j} y_m tau^(m-j)/(m-j)! + u tau^(n-j)/(n-j)!  (in place) */
HOSM_HELPER static void hosm_chain_step(hosm_err *e, double *y, int n, double u, double tau)
{
    double out[16], tp[17];
    int j, m;
    for (j = 0; j <= n; j++) tp[j] = hosm_ipow(e, tau, j); /* tau^k, in the order of zoh.py */
    for (j = 0; j < n; j++) {
        double acc = u * tp[n - j] / hosm_factorial(n - j);
        for (m = j; m < n; m++)
            acc += y[m] * tp[m - j] / hosm_factorial(m - j);
        out[j] = acc;
    }
    for (j = 0; j < n; j++) y[j] = out[j];
}

/* chain_mean: sum_m y_m tau^m/(m+1)! + u tau^n/(n+1)! */
HOSM_HELPER static double hosm_chain_mean(hosm_err *e, const double *y, int n, double u, double tau)
{
    double mean = u * hosm_ipow(e, tau, n) / hosm_factorial(n + 1);
    int m;
    for (m = 0; m < n; m++)
        mean += y[m] * hosm_ipow(e, tau, m) / hosm_factorial(m + 1);
    return mean;
}
