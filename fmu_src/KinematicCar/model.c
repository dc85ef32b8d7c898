/* KinematicCar, native: the paper's kinematic car (Levant 2001, Sec. III).

   hosm_core/plants.py operation for operation: car_rhs, car_step (explicit Euler or RK4,
   with substeps), path, car_sigma (sigma and its first three derivatives), and
   KinematicCar and the component KinematicCar of model.py beside this file (the seeded noise
   on sigma_measured, the non-finite state check; the parameters' checks are the table's);
   the integer powers are hosm_ipow (hosm_powers.c, hosm_core.powers). Two values are kept
   rather than recomputed, the same doubles either way: the powers of the parameters (w^2,
   w^3, v^3) and the cos phi, sin phi, tan theta of the published state, which the next
   step's first car_rhs needs again.
   Variables: interface.csv -> variables.h (VR_*). */
#include "hosm_model.h"

typedef struct ModelData {
    int32_t solver, substeps;
    double v, l, amplitude, wavenumber, offset;
    double w2, w3, v3; /* wavenumber^2, wavenumber^3, v^3: parameters only, so raised once
                          (param_powers); where one overflows it is raised again where
                          path and car_sigma raise it, for the same error at the same call */
    double x[4];  /* x, y, phi, theta */
    double trig[5]; /* phi, theta, cos phi, sin phi, tan theta of the last car_sigma: the
                       first car_rhs of the next step, at the same state, reuses them (the
                       same doubles: the same libm calls on the same arguments) */
    double u;     /* the steering rate of the last step */
    hosm_noise noise;
    double n;     /* the noise on the published sigma_measured */
} ModelData;

/* wavenumber^2, wavenumber^3, v^3 by hosm_ipow, errors ignored (an overflow leaves inf) */
static void param_powers(const ModelData *m, double *w2, double *w3, double *v3)
{
    hosm_err ignore;
    ignore.failed = 0;
    *w2 = hosm_ipow(&ignore, m->wavenumber, 2);
    *w3 = hosm_ipow(&ignore, m->wavenumber, 3);
    *v3 = hosm_ipow(&ignore, m->v, 3);
}

static void car_rhs(hosm_err *e, const double *s, double u, double v, double l, double *k)
{
    k[0] = v * py_cos(e, s[2]);
    k[1] = v * py_sin(e, s[2]);
    k[2] = v / l * py_tan(e, s[3]);
    k[3] = u;
}

static int same_bits(double a, double b)
{
    return memcmp(&a, &b, sizeof a) == 0;
}

/* car_rhs at the state of the last car_sigma, whose cos phi, sin phi, tan theta it reuses */
static void car_rhs_first(hosm_err *e, const ModelData *m, const double *s, double u,
                          double *k)
{
    const double *c = m->trig;
    if (!(same_bits(s[2], c[0]) && same_bits(s[3], c[1]))) {
        car_rhs(e, s, u, m->v, m->l, k);
        return;
    }
    k[0] = m->v * c[2];
    k[1] = m->v * c[3];
    k[2] = m->v / m->l * c[4];
    k[3] = u;
}

static void car_step(hosm_err *e, const ModelData *m, double *s, double u, double tau,
                     double v, double l, int solver, int substeps)
{
    double h = tau / (double)substeps, k1[4], k2[4], k3[4], k4[4], q[4];
    int n, i;
    for (n = 0; n < substeps; n++) {
        if (solver == 0) {
            if (n == 0) car_rhs_first(e, m, s, u, k1);
            else car_rhs(e, s, u, v, l, k1);
            for (i = 0; i < 4; i++) s[i] = s[i] + h * k1[i];
        } else {
            if (n == 0) car_rhs_first(e, m, s, u, k1);
            else car_rhs(e, s, u, v, l, k1);
            for (i = 0; i < 4; i++) q[i] = s[i] + 0.5 * h * k1[i];
            car_rhs(e, q, u, v, l, k2);
            for (i = 0; i < 4; i++) q[i] = s[i] + 0.5 * h * k2[i];
            car_rhs(e, q, u, v, l, k3);
            for (i = 0; i < 4; i++) q[i] = s[i] + h * k3[i];
            car_rhs(e, q, u, v, l, k4);
            for (i = 0; i < 4; i++)
                s[i] = s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        if (e->failed) return;
    }
}

/* path(x): g, g', g'', g''' of g(x) = A sin(w x) + c */
static void path(hosm_err *e, const ModelData *m, double x, double *g)
{
    double a = m->amplitude, w = m->wavenumber, c = m->offset;
    double s = py_sin(e, w * x), co = py_cos(e, w * x);
    g[0] = a * s + c;
    g[1] = a * w * co;
    g[2] = -a * (isinf(m->w2) ? hosm_ipow(e, w, 2) : m->w2) * s;
    g[3] = -a * (isinf(m->w3) ? hosm_ipow(e, w, 3) : m->w3) * co;
}

/* car_sigma: sigma = y - g(x) and its first three derivatives (the third with u) */
static void car_sigma(hosm_err *e, ModelData *m, double *out)
{
    double g[4], c, s, t, w, dw, a, da, v = m->v, l = m->l, u = m->u;
    path(e, m, m->x[0], g);
    c = py_cos(e, m->x[2]);
    s = py_sin(e, m->x[2]);
    t = py_tan(e, m->x[3]);
    m->trig[0] = m->x[2];
    m->trig[1] = m->x[3];
    m->trig[2] = c;
    m->trig[3] = s;
    m->trig[4] = t;
    w = v / l * t;
    dw = v / l * u * (1.0 + t * t); /* 1 / cos^2 = 1 + tan^2 */
    a = v * c + g[1] * v * s;
    da = -v * s * w + g[2] * v * v * c * s + g[1] * v * c * w;
    out[0] = m->x[1] - g[0];
    out[1] = v * s - g[1] * v * c;
    out[2] = a * w - g[2] * v * v * c * c;
    out[3] = da * w + a * dw - g[3] * (isinf(m->v3) ? hosm_ipow(e, v, 3) : m->v3) *
             (c * (c * c)) + /* cube(c) */
             2.0 * g[2] * v * v * c * s * w;
}

static void publish(hosm_err *e, ModelData *m, double *v)
{
    double s[4];
    car_sigma(e, m, s);
    if (e->failed) return;
    v[VR_x] = m->x[0];
    v[VR_y] = m->x[1];
    v[VR_phi] = m->x[2];
    v[VR_theta] = m->x[3];
    v[VR_sigma] = s[0];
    v[VR_sigma_measured] = s[0] + m->n;
    v[VR_sigma_d1] = s[1];
    v[VR_sigma_d2] = s[2];
    v[VR_sigma_d3] = s[3];
}

/* KinematicCar.setup (the table's checks have passed) */
static void model_setup(ModelData *m, double *v, hosm_err *e)
{
    hosm_noise_setup(&m->noise, v[VR_noise_amplitude], (int)v[VR_noise_seed]);
    m->solver = (int)v[VR_solver];
    m->substeps = (int)v[VR_substeps];
    m->v = v[VR_v];
    m->l = v[VR_l];
    m->amplitude = v[VR_path_amplitude];
    m->wavenumber = v[VR_path_wavenumber];
    m->offset = v[VR_path_offset];
    param_powers(m, &m->w2, &m->w3, &m->v3);
    m->x[0] = v[VR_x0];
    m->x[1] = v[VR_y0];
    m->x[2] = v[VR_phi0];
    m->x[3] = v[VR_theta0];
    m->u = 0.0;
    hosm_noise_reset(&m->noise);
    m->n = hosm_noise_draw(&m->noise); /* the noise on the sample published at t = 0 */
    publish(e, m, v);
}

static void model_step(ModelData *m, double *v, double t, double tau, hosm_err *e)
{
    char b[4][HOSM_NUM_SIZE], bu[HOSM_NUM_SIZE];
    double u = v[VR_u]; /* finite: the table's check */
    int i;
    (void)t;
    m->u = u;
    car_step(e, m, m->x, u, tau, m->v, m->l, m->solver, m->substeps);
    if (e->failed) return;
    for (i = 0; i < 4; i++)
        if (!hosm_isfinite(m->x[i])) {
            hosm_fail(e, "car state became non-finite ((%s, %s, %s, %s)) with u = %s",
                      hosm_num(m->x[0], b[0]), hosm_num(m->x[1], b[1]), hosm_num(m->x[2], b[2]),
                      hosm_num(m->x[3], b[3]), hosm_num(u, bu));
            return;
        }
    m->n = hosm_noise_draw(&m->noise);
    publish(e, m, v);
}

static int same_double(double a, double b)
{
    return a == b || (a != a && b != b);
}

static int model_check(const ModelData *m)
{
    double w2, w3, v3;
    hosm_err ignore;
    ignore.failed = 0;
    param_powers(m, &w2, &w3, &v3);
    return (m->solver == 0 || m->solver == 1) && m->substeps >= 1 && m->substeps <= 1000000 &&
           same_double(w2, m->w2) && same_double(w3, m->w3) && same_double(v3, m->v3) &&
           same_double(py_cos(&ignore, m->trig[0]), m->trig[2]) &&
           same_double(py_sin(&ignore, m->trig[0]), m->trig[3]) &&
           same_double(py_tan(&ignore, m->trig[1]), m->trig[4]);
}
