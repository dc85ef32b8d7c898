/* A minimal FMI 2.0 co-simulation host, loading an FMU as a C tool does: with dlopen.

   usage: host MODE UNZIPDIR STEPS
     MODE      free    terminate, fmi2FreeInstance, dlclose, then return from main
               nofree  terminate, then return from main with the instance alive
     UNZIPDIR  an extracted FMU (modelDescription.xml, binaries/linux64/<id>.so, resources/)
     STEPS     communication steps of 1e-3 s

   It reads the GUID, the model identifier and the Real inputs and outputs from
   modelDescription.xml, instantiates with default parameters, sets up at t = 0, initializes,
   and at each step sets every Real input to 0.1 sin(t), steps and reads every Real output.
   It prints one line "ok MODEL steps=N outputs=K sum=S" (S: the sum of |output| after the
   last step) and returns 0, or prints "error ..." and returns 2. Whatever the FMU's library
   does after that happens in exit(): a crash there shows as the process's status.

   Loading, callbacks and status checks are the project's host library (hosm/cmaster/
   fmi2_load.h). Built by tests/test_c_host.py with gcc -std=c99 -O2 -Wall -Wextra -Werror
   -pedantic. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_load.h"

#define MAX_VARS 256

/* every line the FMU logs goes to stderr */
static void log_to_stderr(void *context, fmi2String name, fmi2Status status,
                          fmi2String category, const char *text) {
    (void)context;
    (void)category;
    fprintf(stderr, "[%d] %s: %s\n", (int)status, name, text);
}

static char *read_file(const char *path) {
    FILE *f = fopen(path, "rb");
    char *text;
    long n;
    if (f == NULL) return NULL;
    if (fseek(f, 0, SEEK_END) != 0 || (n = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        return NULL;
    }
    text = malloc((size_t)n + 1);
    if (text != NULL && fread(text, 1, (size_t)n, f) != (size_t)n) {
        free(text);
        text = NULL;
    }
    if (text != NULL) text[n] = '\0';
    fclose(f);
    return text;
}

/* The value of attribute NAME inside the element text [from, end), copied into OUT. */
static int attribute(const char *from, const char *end, const char *name, char *out,
                     size_t size) {
    size_t len = strlen(name);
    const char *p = from;
    while ((p = strstr(p, name)) != NULL && p < end) {
        if ((p == from || p[-1] == ' ' || p[-1] == '\t' || p[-1] == '\n') && p[len] == '='
                && p[len + 1] == '"') {
            const char *v = p + len + 2, *q = strchr(v, '"');
            if (q == NULL || q > end || (size_t)(q - v) >= size) return 0;
            memcpy(out, v, (size_t)(q - v));
            out[q - v] = '\0';
            return 1;
        }
        p += len;
    }
    return 0;
}

/* The Real inputs and outputs: each <ScalarVariable ...> whose first child is <Real. */
static void real_variables(const char *xml, fmi2ValueReference *in, size_t *n_in,
                           fmi2ValueReference *out, size_t *n_out) {
    const char *p = xml;
    char causality[32], vr[32];
    *n_in = *n_out = 0;
    while ((p = strstr(p, "<ScalarVariable")) != NULL) {
        const char *tag_end = strchr(p, '>'), *child, *close = strstr(p, "</ScalarVariable>");
        if (tag_end == NULL) return;
        child = tag_end + 1;
        while (*child == ' ' || *child == '\t' || *child == '\n' || *child == '\r') child++;
        if (strncmp(child, "<Real", 5) == 0 && close != NULL
                && attribute(p, tag_end, "valueReference", vr, sizeof vr)
                && attribute(p, tag_end, "causality", causality, sizeof causality)) {
            if (strcmp(causality, "input") == 0 && *n_in < MAX_VARS)
                in[(*n_in)++] = (fmi2ValueReference)strtoul(vr, NULL, 10);
            else if (strcmp(causality, "output") == 0 && *n_out < MAX_VARS)
                out[(*n_out)++] = (fmi2ValueReference)strtoul(vr, NULL, 10);
        }
        p = tag_end;
    }
}

#define CHECK(call, what)                                                    \
    do {                                                                     \
        fmi2Status st_ = (call);                                             \
        if (FMI2_FAILED(st_)) {                                              \
            printf("error %s returned status %d\n", what, (int)st_);         \
            return 2;                                                        \
        }                                                                    \
    } while (0)

int main(int argc, char **argv) {
    static char path[4096], uri[4096], guid[128], id[256], error[4400];
    static fmi2ValueReference in[MAX_VARS], out[MAX_VARS];
    static fmi2Real u[MAX_VARS], y[MAX_VARS];
    fmi2_log_target log = {log_to_stderr, NULL};
    fmi2CallbackFunctions callbacks = fmi2_callbacks(&log);
    fmi2_api fmi;
    size_t n_in, n_out, i;
    long k, steps;
    int free_it;
    const char *cs, *md;
    char *xml;
    fmi2Component c;
    double t = 0.0, h = 1e-3, sum = 0.0;

    if (argc != 4 || (strcmp(argv[1], "free") != 0 && strcmp(argv[1], "nofree") != 0)) {
        fprintf(stderr, "usage: %s free|nofree UNZIPDIR STEPS\n", argv[0]);
        return 2;
    }
    free_it = strcmp(argv[1], "free") == 0;
    steps = strtol(argv[3], NULL, 10);
    snprintf(path, sizeof path, "%s/modelDescription.xml", argv[2]);
    if ((xml = read_file(path)) == NULL) {
        printf("error cannot read %s\n", path);
        return 2;
    }
    md = strstr(xml, "<fmiModelDescription");
    cs = strstr(xml, "<CoSimulation");
    if (md == NULL || !attribute(md, strchr(md, '>'), "guid", guid, sizeof guid)
            || cs == NULL || !attribute(cs, strchr(cs, '>'), "modelIdentifier", id, sizeof id)) {
        printf("error no guid or co-simulation modelIdentifier in %s\n", path);
        return 2;
    }
    real_variables(xml, in, &n_in, out, &n_out);
    free(xml);

    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[2], id);
    if (!fmi2_load(&fmi, path, error, sizeof error)) {
        printf("error %s\n", error);
        return 2;
    }

    snprintf(uri, sizeof uri, "file://%s/resources", argv[2]);
    c = fmi.instantiate("host", fmi2CoSimulation, guid, uri, &callbacks, 0, 0);
    if (c == NULL) {
        printf("error fmi2Instantiate returned NULL\n");
        return 2;
    }
    CHECK(fmi.setup_experiment(c, 0, 0.0, 0.0, 1, (double)steps * h), "fmi2SetupExperiment");
    CHECK(fmi.enter_initialization_mode(c), "fmi2EnterInitializationMode");
    CHECK(fmi.exit_initialization_mode(c), "fmi2ExitInitializationMode");
    for (k = 0; k < steps; k++) {
        t = (double)k * h;
        for (i = 0; i < n_in; i++) u[i] = 0.1 * sin(t);
        if (n_in > 0) CHECK(fmi.set_real(c, in, n_in, u), "fmi2SetReal");
        CHECK(fmi.do_step(c, t, h, 1), "fmi2DoStep");
        if (n_out > 0) CHECK(fmi.get_real(c, out, n_out, y), "fmi2GetReal");
    }
    for (i = 0; i < n_out; i++) sum += fabs(y[i]);
    CHECK(fmi.terminate(c), "fmi2Terminate");
    if (free_it) {
        fmi.free_instance(c);
        fmi2_unload(&fmi);
    }
    printf("ok %s steps=%ld outputs=%lu sum=%.17g\n", id, steps, (unsigned long)n_out, sum);
    fflush(stdout);
    return 0;
}
