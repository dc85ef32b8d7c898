/* A small FMI 2.0 co-simulation host for the tests, generic over the FMI 2 C API: it loads
   each binary and takes its functions with the project's host library (hosm/cmaster/
   fmi2_load.h: dlopen or LoadLibrary, the callbacks, the status checks), and runs a script
   of FMI calls. Included by master.c (one script, any platform zig builds for)
   and threads.c (several scripts at once on pthreads).

   A script has one command per line (tokens separated by blanks; '#' starts a comment).
   A double is written as the 16 hex digits of its IEEE bits, so nothing is lost in text:
       load INST BINARY GUID     dlopen BINARY, fmi2Instantiate(INST, co-simulation, GUID,
                                 logging on); prints "load INST", then the call's result
       setup INST                fmi2SetupExperiment(no tolerance, start 0, no stop)
       setr INST VR BITS | seti INST VR INT | setb INST VR 0|1
       getr INST VR              prints "getr INST STATUS BITS"
       enter INST | exit INST | terminate INST | reset INST | free INST
       step INST T_BITS H_BITS   fmi2DoStep
       connect SRC SVR DST DVR   DST's input DVR takes SRC's output SVR before DST steps
       pull INST                 copy INST's connected inputs now (initialization mode)
       drive INST VR A_BITS W_BITS   INST's input VR = A sin(W t) before each step from t
       record INST VR            a column of the loop's rows
       sin X | cos X | pow X Y   prints "sin BITS": this platform's C library, which the
                                 FMUs call too (X, Y in bits)
       loop TAU_BITS STEPS       Gauss-Seidel, instances in load order: pull, step at
                                 t = k TAU; prints "row K BITS..." for k = 0 (before the first
                                 step) .. STEPS, or "loop failed at step K: CALL INST STATUS"
   Every single call prints "CALL INST STATUS"; the FMU's log lines print as
   "log INST STATUS CATEGORY: MESSAGE". Output goes to the run's buffer (host_run.out): one
   run per thread, so a run shares nothing with another (the logger finds its run through
   the componentEnvironment pointer). */
#ifndef HOSM_FMI2_HOST_H
#define HOSM_FMI2_HOST_H

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_load.h"

#define HOST_MAX_INST 8
#define HOST_MAX_LINKS 32
#define HOST_MAX_RECORD 32

typedef struct {
    char name[64];
    fmi2_api api;
    fmi2Component c;
} host_inst;

typedef struct { int src, dst; fmi2ValueReference svr, dvr; } host_link;
typedef struct { int inst; fmi2ValueReference vr; double a, w; } host_drive;
typedef struct { int inst; fmi2ValueReference vr; } host_col;

typedef struct {
    char *out;
    size_t len, cap;
    int n_inst, n_links, n_drives, n_cols;
    host_inst inst[HOST_MAX_INST];
    host_link links[HOST_MAX_LINKS];
    host_drive drives[HOST_MAX_LINKS];
    host_col cols[HOST_MAX_RECORD];
    fmi2_log_target log;             /* the FMUs' lines go to this run's output */
    fmi2CallbackFunctions callbacks;
} host_run;

static void host_print(host_run *r, const char *fmt, ...)
{
    va_list ap;
    int n;
    for (;;) {
        size_t room = r->cap - r->len;
        va_start(ap, fmt);
        n = vsnprintf(r->out + r->len, room, fmt, ap);
        va_end(ap);
        if (n < 0) return;
        if ((size_t)n < room) {
            r->len += (size_t)n;
            return;
        }
        r->cap = 2 * r->cap + (size_t)n + 1;
        r->out = (char *)realloc(r->out, r->cap);
        if (r->out == NULL) abort();
    }
}

static const char *host_status(fmi2Status s) { return fmi2_status_name(s); }

/* the log sink: a line of the run's output (the run is the sink's context) */
static void host_log(void *context, fmi2String instance, fmi2Status status,
                     fmi2String category, const char *text)
{
    host_print((host_run *)context, "log %s %s %s: %s\n", instance, host_status(status),
               category, text);
}

static double host_double(const char *hex)
{
    uint64_t bits = (uint64_t)strtoull(hex, NULL, 16);
    double x;
    memcpy(&x, &bits, sizeof x);
    return x;
}

static void host_bits(host_run *r, double x)
{
    static const char digits[] = "0123456789abcdef";
    char text[18];
    uint64_t bits;
    int i;
    memcpy(&bits, &x, sizeof bits);
    text[0] = ' ';
    for (i = 0; i < 16; i++) text[1 + i] = digits[(bits >> (60 - 4 * i)) & 15u];
    text[17] = '\0';
    host_print(r, "%s", text);
}

static int host_find(host_run *r, const char *name)
{
    int i;
    for (i = 0; i < r->n_inst; i++)
        if (strcmp(r->inst[i].name, name) == 0) return i;
    return -1;
}

/* load NAME again: the old instance (freed or not) and its library go first */
static int host_load(host_run *r, const char *name, const char *path, const char *guid)
{
    host_inst *h;
    char error[1200];
    int i = host_find(r, name);
    if (i >= 0) {
        h = &r->inst[i];
        if (h->c != NULL) h->api.free_instance(h->c);
        fmi2_unload(&h->api);
    } else {
        if (r->n_inst == HOST_MAX_INST) return 0;
        i = r->n_inst++;
        h = &r->inst[i];
    }
    memset(h, 0, sizeof *h);
    snprintf(h->name, sizeof h->name, "%s", name);
    if (!fmi2_load(&h->api, path, error, sizeof error)) {
        host_print(r, "load %s %s\n", name, error);
        return 0;
    }
    host_print(r, "load %s\n", name);  /* before: fmi2Instantiate may log */
    h->c = h->api.instantiate(h->name, fmi2CoSimulation, guid, "", &r->callbacks, fmi2False,
                              fmi2True);
    host_print(r, "fmi2Instantiate %s %s\n", name, h->c ? "OK" : "NULL");
    return 1;
}

/* pull: the connected inputs of instance i, and its driven inputs at time t */
static fmi2Status host_pull(host_run *r, int i, double t, const char **call)
{
    int k;
    fmi2Status s;
    for (k = 0; k < r->n_links; k++) {
        host_link *l = &r->links[k];
        double v;
        if (l->dst != i) continue;
        *call = "fmi2GetReal";
        s = r->inst[l->src].api.get_real(r->inst[l->src].c, &l->svr, 1, &v);
        if (FMI2_FAILED(s)) return s;
        *call = "fmi2SetReal";
        s = r->inst[i].api.set_real(r->inst[i].c, &l->dvr, 1, &v);
        if (FMI2_FAILED(s)) return s;
    }
    for (k = 0; k < r->n_drives; k++) {
        host_drive *d = &r->drives[k];
        double v = d->a * sin(d->w * t);
        if (d->inst != i) continue;
        *call = "fmi2SetReal";
        s = r->inst[i].api.set_real(r->inst[i].c, &d->vr, 1, &v);
        if (FMI2_FAILED(s)) return s;
    }
    return fmi2OK;
}

static int host_row(host_run *r, long k)
{
    int j;
    host_print(r, "row %ld", k);
    for (j = 0; j < r->n_cols; j++) {
        double v = NAN;
        host_inst *h = &r->inst[r->cols[j].inst];
        if (FMI2_FAILED(h->api.get_real(h->c, &r->cols[j].vr, 1, &v))) {
            host_print(r, "\nloop failed at step %ld: fmi2GetReal %s\n", k, h->name);
            return 0;
        }
        host_bits(r, v);
    }
    host_print(r, "\n");
    return 1;
}

static void host_loop(host_run *r, double tau, long steps)
{
    long k;
    int i;
    const char *call = "";
    if (!host_row(r, 0)) return;
    for (k = 0; k < steps; k++) {
        double t = (double)k * tau;
        for (i = 0; i < r->n_inst; i++) {
            fmi2Status s = host_pull(r, i, t, &call);
            if (!FMI2_FAILED(s)) {
                call = "fmi2DoStep";
                s = r->inst[i].api.do_step(r->inst[i].c, t, tau, fmi2True);
            }
            if (FMI2_FAILED(s)) {
                host_print(r, "loop failed at step %ld: %s %s %s\n", k, call, r->inst[i].name,
                           host_status(s));
                return;
            }
        }
        if (!host_row(r, k + 1)) return;
    }
}

/* one command; returns 0 on a malformed line */
static int host_command(host_run *r, char **tok, int n)
{
    const char *cmd = tok[0];
    host_inst *h;
    fmi2Status s;
    int i = n > 1 ? host_find(r, tok[1]) : -1;
    if (strcmp(cmd, "load") == 0) return n == 4 && host_load(r, tok[1], tok[2], tok[3]);
    if ((strcmp(cmd, "sin") == 0 || strcmp(cmd, "cos") == 0) && n == 2) {
        double x = host_double(tok[1]);
        host_print(r, "%s", cmd);
        host_bits(r, cmd[0] == 's' ? sin(x) : cos(x));
        host_print(r, "\n");
        return 1;
    }
    if (strcmp(cmd, "pow") == 0 && n == 3) {
        host_print(r, "pow");
        host_bits(r, pow(host_double(tok[1]), host_double(tok[2])));
        host_print(r, "\n");
        return 1;
    }
    if (strcmp(cmd, "loop") == 0) {
        if (n != 3) return 0;
        host_loop(r, host_double(tok[1]), strtol(tok[2], NULL, 10));
        return 1;
    }
    if (strcmp(cmd, "connect") == 0 || strcmp(cmd, "drive") == 0 || strcmp(cmd, "record") == 0) {
        if (i < 0) return 0;
        if (cmd[0] == 'c') {
            host_link *l = &r->links[r->n_links];
            if (n != 5 || r->n_links == HOST_MAX_LINKS || (l->dst = host_find(r, tok[3])) < 0)
                return 0;
            l->src = i;
            l->svr = (fmi2ValueReference)strtoul(tok[2], NULL, 10);
            l->dvr = (fmi2ValueReference)strtoul(tok[4], NULL, 10);
            r->n_links++;
        } else if (cmd[0] == 'd') {
            host_drive *d = &r->drives[r->n_drives];
            if (n != 5 || r->n_drives == HOST_MAX_LINKS) return 0;
            d->inst = i;
            d->vr = (fmi2ValueReference)strtoul(tok[2], NULL, 10);
            d->a = host_double(tok[3]);
            d->w = host_double(tok[4]);
            r->n_drives++;
        } else {
            if (n != 3 || r->n_cols == HOST_MAX_RECORD) return 0;
            r->cols[r->n_cols].inst = i;
            r->cols[r->n_cols].vr = (fmi2ValueReference)strtoul(tok[2], NULL, 10);
            r->n_cols++;
        }
        return 1;
    }
    if (i < 0) return 0;
    h = &r->inst[i];
    if (strcmp(cmd, "free") == 0) {
        h->api.free_instance(h->c);
        h->c = NULL;
        host_print(r, "free %s\n", h->name);
        return 1;
    }
    if (strcmp(cmd, "pull") == 0) {
        const char *call = "";
        s = host_pull(r, i, 0.0, &call);
    } else if (strcmp(cmd, "setup") == 0) {
        s = h->api.setup_experiment(h->c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    } else if (strcmp(cmd, "enter") == 0) {
        s = h->api.enter_initialization_mode(h->c);
    } else if (strcmp(cmd, "exit") == 0) {
        s = h->api.exit_initialization_mode(h->c);
    } else if (strcmp(cmd, "terminate") == 0) {
        s = h->api.terminate(h->c);
    } else if (strcmp(cmd, "reset") == 0) {
        s = h->api.reset(h->c);
    } else if (strcmp(cmd, "step") == 0 && n == 4) {
        s = h->api.do_step(h->c, host_double(tok[2]), host_double(tok[3]), fmi2True);
    } else if (n == 4 && (strcmp(cmd, "setr") == 0 || strcmp(cmd, "seti") == 0 ||
                          strcmp(cmd, "setb") == 0)) {
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(tok[2], NULL, 10);
        if (cmd[3] == 'r') {
            fmi2Real v = host_double(tok[3]);
            s = h->api.set_real(h->c, &vr, 1, &v);
        } else if (cmd[3] == 'i') {
            fmi2Integer v = (fmi2Integer)strtol(tok[3], NULL, 10);
            s = h->api.set_integer(h->c, &vr, 1, &v);
        } else {
            fmi2Boolean v = strcmp(tok[3], "0") != 0;
            s = h->api.set_boolean(h->c, &vr, 1, &v);
        }
    } else if (strcmp(cmd, "getr") == 0 && n == 3) {
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(tok[2], NULL, 10);
        fmi2Real v = NAN;
        s = h->api.get_real(h->c, &vr, 1, &v);
        host_print(r, "getr %s %s", h->name, host_status(s));
        host_bits(r, v);
        host_print(r, "\n");
        return 1;
    } else {
        return 0;
    }
    host_print(r, "%s %s %s\n", cmd, h->name, host_status(s));
    return 1;
}

/* split `line` in place at blanks (strtok is not reentrant: runs share no state) */
static int host_split(char *line, char **tok, int max)
{
    int n = 0;
    char *p = line;
    for (;;) {
        while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') *p++ = '\0';
        if (*p == '\0' || n == max) return n;
        tok[n++] = p;
        while (*p != '\0' && *p != ' ' && *p != '\t' && *p != '\r' && *p != '\n') p++;
    }
}

/* Run the script in file `path`; the output is in r->out (r->len bytes). 0: unreadable or
   malformed (the bad line is in the output). */
static int host_run_script(host_run *r, const char *path)
{
    char line[4096], *tok[8];
    FILE *f = fopen(path, "r");
    int ok = 1, i;
    memset(r, 0, sizeof *r);
    r->cap = 1 << 16;
    r->out = (char *)malloc(r->cap);
    if (r->out == NULL) abort();
    r->out[0] = '\0';
    r->log.sink = host_log;
    r->log.context = r;
    r->callbacks = fmi2_callbacks(&r->log);
    if (f == NULL) {
        host_print(r, "cannot open script %s\n", path);
        return 0;
    }
    while (ok && fgets(line, sizeof line, f) != NULL) {
        int n = host_split(line, tok, 8);
        if (n == 0 || tok[0][0] == '#') continue;
        if (!host_command(r, tok, n)) {
            host_print(r, "bad script line:");
            for (i = 0; i < n; i++) host_print(r, " %s", tok[i]);
            host_print(r, "\n");
            ok = 0;
        }
    }
    fclose(f);
    for (i = 0; i < r->n_inst; i++) {
        if (r->inst[i].c != NULL) r->inst[i].api.free_instance(r->inst[i].c);
        fmi2_unload(&r->inst[i].api);
    }
    return ok;
}

#endif
