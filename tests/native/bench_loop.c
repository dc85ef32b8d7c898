/* Per-step cost of one native FMU inside a C loop (setReal + doStep + getReal, 2e6 steps of
   1e-3 s, default parameters): built and run by tests/native/bench_native.py. */
#define _POSIX_C_SOURCE 199309L
#include "all.c"
#include <time.h>
static void lg(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...) {(void)e;(void)n;(void)s;(void)c;(void)m;}
static void *al(size_t n, size_t s) { return calloc(n, s); }
int main(void) {
    fmi2CallbackFunctions cb = {lg, al, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("c", fmi2CoSimulation, HOSM_GUID, "", &cb, 0, 0);
    fmi2ValueReference in = 0, out = 0; int i; long k, n = 2000000; double x, y = 0, t = 0;
    struct timespec a, b;
    for (i = 0; i < HOSM_N_VARS; i++) { if (HOSM_VARS[i].causality == HOSM_INPUT) { in = i; break; } }
    for (i = 0; i < HOSM_N_VARS; i++) { if (HOSM_VARS[i].causality == HOSM_OUTPUT) { out = i; break; } }
    fmi2SetupExperiment(c, 0, 0, 0, 0, 0); fmi2EnterInitializationMode(c); fmi2ExitInitializationMode(c);
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (k = 0; k < n; k++) { x = 0.01 * sin(t); fmi2SetReal(c, &in, 1, &x); fmi2DoStep(c, t, 1e-3, 1); fmi2GetReal(c, &out, 1, &y); t += 1e-3; }
    clock_gettime(CLOCK_MONOTONIC, &b);
    printf("%s %.3f us/step (y=%g)\n", HOSM_MODEL_NAME, ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / n / 1e3, y);
    return 0;
}
