/* KinematicCar, native: the paper's kinematic car (Levant 2001, Sec. III).

   hosm_core/plants.py operation for operation: car_rhs, car_step (explicit Euler or RK4,
   with substeps), path, car_sigma (sigma and its first three derivatives), and
   KinematicCar / components.CarCore (the seeded noise on sigma_measured, parameter checks with the same messages, the
   non-finite state check). Variables: interface.csv -> variables.h (VR_*). */
#include "hosm_model.h"

typedef struct ModelData {
    int32_t solver, substeps;
    double v, l, amplitude, wavenumber, offset;
    double x[4];  /* x, y, phi, theta */
    double u;     /* the steering rate of the last step */
    hosm_noise noise;
    double n;     /* the noise on the published sigma_measured */
} ModelData;

static void car_rhs(hosm_err *e, const double *s, double u, double v, double l, double *k)
{
    k[0] = v * py_cos(e, s[2]);
    k[1] = v * py_sin(e, s[2]);
    k[2] = v / l * py_tan(e, s[3]);
    k[3] = u;
}

static void car_step(hosm_err *e, double *s, double u, double tau, double v, double l,
                     int solver, int substeps)
{
    double h = tau / (double)substeps, k1[4], k2[4], k3[4], k4[4], q[4];
    int n, i;
    for (n = 0; n < substeps; n++) {
        if (solver == 0) {
            car_rhs(e, s, u, v, l, k1);
            for (i = 0; i < 4; i++) s[i] = s[i] + h * k1[i];
        } else {
            car_rhs(e, s, u, v, l, k1);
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
static void path(hosm_err *e, double x, double a, double w, double c, double *g)
{
    double s = py_sin(e, w * x), co = py_cos(e, w * x);
    g[0] = a * s + c;
    g[1] = a * w * co;
    g[2] = -a * py_pow(e, w, 2.0) * s;
    g[3] = -a * py_pow(e, w, 3.0) * co;
}

/* car_sigma: sigma = y - g(x) and its first three derivatives (the third with u) */
static void car_sigma(hosm_err *e, const ModelData *m, double *out)
{
    double g[4], c, s, w, dw, a, da, v = m->v, l = m->l, u = m->u;
    path(e, m->x[0], m->amplitude, m->wavenumber, m->offset, g);
    c = py_cos(e, m->x[2]);
    s = py_sin(e, m->x[2]);
    w = v / l * py_tan(e, m->x[3]);
    dw = v / l * u / py_pow(e, py_cos(e, m->x[3]), 2.0);
    a = v * c + g[1] * v * s;
    da = -v * s * w + g[2] * v * v * c * s + g[1] * v * c * w;
    out[0] = m->x[1] - g[0];
    out[1] = v * s - g[1] * v * c;
    out[2] = a * w - g[2] * v * v * c * c;
    out[3] = da * w + a * dw - g[3] * py_pow(e, v, 3.0) * py_pow(e, c, 3.0) +
             2.0 * g[2] * v * v * c * s * w;
}

static void publish(hosm_err *e, const ModelData *m, double *v)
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

static void model_setup(ModelData *m, double *v, hosm_err *e)
{
    if (!hosm_noise_setup(e, &m->noise, v[VR_noise_amplitude], (int)v[VR_noise_seed])) return;
    if (!hosm_check_real(e, "v", v[VR_v])) return;
    if (!hosm_check_positive(e, "l", v[VR_l])) return;
    if (!hosm_check_real(e, "path_amplitude", v[VR_path_amplitude])) return;
    if (!hosm_check_real(e, "path_wavenumber", v[VR_path_wavenumber])) return;
    if (!hosm_check_real(e, "path_offset", v[VR_path_offset])) return;
    if (!hosm_check_real(e, "x0", v[VR_x0])) return;
    if (!hosm_check_real(e, "y0", v[VR_y0])) return;
    if (!hosm_check_real(e, "phi0", v[VR_phi0])) return;
    if (!hosm_check_real(e, "theta0", v[VR_theta0])) return;
    m->solver = (int)v[VR_solver];
    if (!hosm_check_choice(e, "solver", m->solver, 2)) return;
    m->substeps = (int)v[VR_substeps];
    if (!hosm_check_int(e, "substeps", m->substeps, 1, 1000000)) return;
    m->v = v[VR_v];
    m->l = v[VR_l];
    m->amplitude = v[VR_path_amplitude];
    m->wavenumber = v[VR_path_wavenumber];
    m->offset = v[VR_path_offset];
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
    char b[4][HOSM_REPR_SIZE], bu[HOSM_REPR_SIZE];
    double u = v[VR_u];
    int i;
    (void)t;
    if (!hosm_check_measurement(e, "u", u)) return;
    m->u = u;
    car_step(e, m->x, u, tau, m->v, m->l, m->solver, m->substeps);
    if (e->failed) return;
    for (i = 0; i < 4; i++)
        if (!hosm_isfinite(m->x[i])) {
            hosm_fail(e, "car state became non-finite ((%s, %s, %s, %s)) with u = %s",
                      py_repr(m->x[0], b[0]), py_repr(m->x[1], b[1]), py_repr(m->x[2], b[2]),
                      py_repr(m->x[3], b[3]), py_repr(u, bu));
            return;
        }
    m->n = hosm_noise_draw(&m->noise);
    publish(e, m, v);
}

static int model_check(const ModelData *m)
{
    return (m->solver == 0 || m->solver == 1) && m->substeps >= 1 && m->substeps <= 1000000;
}
