/* TrivialFloor, native: y = u at each fmi2DoStep and nothing else (the benchmark's floor:
   what the FMI boundary costs by itself). Variables: interface.csv -> variables.h. */
#include "hosm_model.h"

typedef struct ModelData {
    int32_t unused;
} ModelData;

static void model_setup(ModelData *m, double *v, hosm_err *e)
{
    (void)m;
    (void)e;
    v[VR_y] = 0.0;
}

static void model_step(ModelData *m, double *v, double t, double tau, hosm_err *e)
{
    (void)m;
    (void)t;
    (void)tau;
    (void)e;
    v[VR_y] = v[VR_u];
}

static int model_check(const ModelData *m)
{
    (void)m;
    return 1;
}
