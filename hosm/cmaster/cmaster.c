/* cmaster: a small C co-simulation master for the benchmarks (no Python in the loop).

   It dlopens FMI 2.0 co-simulation FMUs (their binaries, already extracted), couples them in
   Gauss-Seidel order as hosm.master does (each FMU, in the order given, gets its inputs from
   the current outputs with fmi2GetReal + fmi2SetReal and then steps; t_i = i tau, an integer
   count), and times the stepping loop of one or more systems, the systems taking turns
   over the repeats so that a passing load touches all of them alike.

   Loading, callbacks and status checks are the host library's (fmi2_load.h, beside this
   file). The system description is read from stdin, one directive per line (written by
   hosm/cmaster/__init__.py from the FMUs' model descriptions):

       system NAME                     start a system (the following lines belong to it)
       fmu INST SO_PATH GUID RESOURCE_URI
       real INST VR VALUE              a Real start value, set before initialization
       integer INST VR VALUE           an Integer start value
       boolean INST VR 0|1             a Boolean start value
       connect SRC_INST VR DST_INST VR a Real output to a Real input
       drive INST VR AMPLITUDE         set this input to AMPLITUDE sin(t_i) before each step
       read INST VR                    read this Real output (fmi2GetReal) after each step
       result INST VR                  a Real output printed after the last step
       window T0 T1                    sup |read values| over t_i in [T0, T1] (also t_0)
       record PATH EVERY               the read values at i = 0, EVERY, 2 EVERY, ... and the
                                       last point, as doubles, to PATH (one row per point)
       stop LIMIT...                   at a recorded point, stop when a read value's
                                       magnitude exceeds its LIMIT (one per read) or is NaN
       run TAU STEPS REPEATS           (once, last) run every system

   The FMUs step in the order of their fmu lines. Output, one line per system:

       NAME us_per_step SETUP_MS RESULT_HEX...

   us_per_step is the best over the repeats of the stepping loop's time over STEPS (the loop
   alone: instantiation and initialization are timed apart, as SETUP_MS, the best of the
   repeats); each RESULT is printed with %a (exact). A system with a window, a record or a
   stop line (a study run, not a benchmark) prints a second line

       NAME monitor STEPS_DONE STOPPED FAILED SUP_HEX...

   and an FMI failure there ends that run (FAILED 1, the message on stderr); elsewhere any
   FMI failure exits with status 1, the FMU's logged message on stderr. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2_load.h"

#define MAX_SYSTEMS 8
#define MAX_FMUS 8
#define MAX_ITEMS 64
#define NAME_SIZE 64
#define PATH_SIZE 1024

typedef struct {
    char name[NAME_SIZE], so[PATH_SIZE], guid[NAME_SIZE], resources[PATH_SIZE];
    fmi2_api api;
    fmi2Component c;
} fmu_t;

typedef struct {
    int kind; /* 0 real, 1 integer, 2 boolean */
    int fmu;
    fmi2ValueReference vr;
    double value;
} start_t;

typedef struct {
    int src, dst;
    fmi2ValueReference src_vr, dst_vr;
} link_t;

typedef struct {
    int fmu;
    fmi2ValueReference vr;
    double amplitude;
} drive_t;

typedef struct {
    int fmu;
    fmi2ValueReference vr;
} read_t;

typedef struct {
    char name[NAME_SIZE];
    fmu_t fmus[MAX_FMUS];
    int n_fmus;
    start_t starts[MAX_ITEMS];
    int n_starts;
    link_t links[MAX_ITEMS];
    int n_links;
    drive_t drives[MAX_ITEMS];
    int n_drives;
    read_t reads[MAX_ITEMS];
    int n_reads;
    int results[MAX_ITEMS][2];
    int n_results;
    double best_us, best_setup_ms;
    double result[MAX_ITEMS];
    /* study runs */
    int monitored, failed, stopped;
    long steps_done;
    double window[2], sup[MAX_ITEMS], limit[MAX_ITEMS];
    int n_limits;
    char record_path[PATH_SIZE];
    long record_every;
    FILE *record;
} system_t;

static system_t systems[MAX_SYSTEMS];
static int n_systems;

static void die(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("cmaster: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    exit(1);
}

/* the FMUs' error lines go to stderr */
static void log_errors(void *context, fmi2String instance, fmi2Status status,
                       fmi2String category, const char *text)
{
    (void)context;
    (void)category;
    if (status >= fmi2Error) fprintf(stderr, "cmaster: %s: %s\n", instance, text);
}

static fmi2_log_target log_target = {log_errors, NULL};
static fmi2CallbackFunctions callbacks; /* fmi2_callbacks(&log_target), set in main */

static void load(fmu_t *f)
{
    char error[PATH_SIZE + 128];
    if (!fmi2_load(&f->api, f->so, error, sizeof error)) die("%s: %s", f->name, error);
}

static system_t *running; /* the system being stepped: a study run keeps going after a failure */

static void failed_call(fmi2Status st, const fmu_t *f, const char *call)
{
    if (running && running->monitored) {
        if (!running->failed)
            fprintf(stderr, "cmaster: %s: %s returned status %d\n", f->name, call, (int)st);
        running->failed = 1;
        return;
    }
    die("%s: %s returned status %d", f->name, call, (int)st);
}

static inline void check(fmi2Status st, const fmu_t *f, const char *call)
{
    if (FMI2_FAILED(st)) failed_call(st, f, call);
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* pull: the inputs of fmu k from the current outputs of its sources (one value per link) */
static inline void pull(system_t *s, int k)
{
    int j;
    for (j = 0; j < s->n_links; j++) {
        link_t *l = &s->links[j];
        fmi2Real x;
        if (l->dst != k) continue;
        check(s->fmus[l->src].api.get_real(s->fmus[l->src].c, &l->src_vr, 1, &x),
              &s->fmus[l->src], "fmi2GetReal");
        check(s->fmus[k].api.set_real(s->fmus[k].c, &l->dst_vr, 1, &x), &s->fmus[k],
              "fmi2SetReal");
    }
}

static void drive(system_t *s, int k, double t)
{
    int j;
    for (j = 0; j < s->n_drives; j++) {
        drive_t *d = &s->drives[j];
        fmi2Real x;
        if (d->fmu != k) continue;
        x = d->amplitude * sin(t);
        check(s->fmus[k].api.set_real(s->fmus[k].c, &d->vr, 1, &x), &s->fmus[k], "fmi2SetReal");
    }
}

static void initialize(system_t *s)
{
    int k, j;
    for (k = 0; k < s->n_fmus; k++) {
        fmu_t *f = &s->fmus[k];
        f->c = f->api.instantiate(f->name, fmi2CoSimulation, f->guid, f->resources,
                                  &callbacks, fmi2False, fmi2False);
        if (!f->c) die("%s: fmi2Instantiate failed", f->name);
        check(f->api.setup_experiment(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0), f,
              "fmi2SetupExperiment");
    }
    for (j = 0; j < s->n_starts; j++) {
        start_t *v = &s->starts[j];
        fmu_t *f = &s->fmus[v->fmu];
        if (v->kind == 0) {
            fmi2Real x = v->value;
            check(f->api.set_real(f->c, &v->vr, 1, &x), f, "fmi2SetReal");
        } else if (v->kind == 1) {
            fmi2Integer x = (fmi2Integer)v->value;
            check(f->api.set_integer(f->c, &v->vr, 1, &x), f, "fmi2SetInteger");
        } else {
            fmi2Boolean x = v->value != 0.0;
            check(f->api.set_boolean(f->c, &v->vr, 1, &x), f, "fmi2SetBoolean");
        }
    }
    for (k = 0; k < s->n_fmus; k++)
        check(s->fmus[k].api.enter_initialization_mode(s->fmus[k].c), &s->fmus[k],
              "fmi2EnterInitializationMode");
    for (k = 0; k < s->n_fmus; k++) pull(s, k);
    for (k = 0; k < s->n_fmus; k++)
        check(s->fmus[k].api.exit_initialization_mode(s->fmus[k].c), &s->fmus[k],
              "fmi2ExitInitializationMode");
}

/* a study run's point i (t_i = i tau): the sups over the window, the record, the stop test */
static void monitor(system_t *s, long i, long steps, double tau)
{
    double x[MAX_ITEMS], t = (double)i * tau;
    int j, recorded = s->record_every > 0 && (i % s->record_every == 0 || i == steps);
    for (j = 0; j < s->n_reads; j++) {
        fmu_t *f = &s->fmus[s->reads[j].fmu];
        x[j] = 0.0;
        check(f->api.get_real(f->c, &s->reads[j].vr, 1, &x[j]), f, "fmi2GetReal");
        if (s->window[0] <= t && t <= s->window[1] && fabs(x[j]) > s->sup[j])
            s->sup[j] = fabs(x[j]);
    }
    if (s->failed) return;
    if (recorded && s->record && fwrite(x, sizeof x[0], (size_t)s->n_reads, s->record) !=
                                     (size_t)s->n_reads)
        die("%s: cannot write %s", s->name, s->record_path);
    if (recorded)
        for (j = 0; j < s->n_limits && j < s->n_reads; j++)
            if (!(fabs(x[j]) <= s->limit[j])) s->stopped = 1;
}

/* a study run's loop: the points t_0 .. t_STEPS monitored, until a failure or a stop */
static void study(system_t *s, double tau, long steps)
{
    long i;
    int k;
    monitor(s, 0, steps, tau);
    for (i = 0; i < steps && !s->failed && !s->stopped; i++) {
        double t = (double)i * tau;
        for (k = 0; k < s->n_fmus && !s->failed; k++) {
            fmu_t *f = &s->fmus[k];
            pull(s, k);
            if (s->n_drives) drive(s, k, t);
            check(f->api.do_step(f->c, t, tau, fmi2True), f, "fmi2DoStep");
        }
        if (s->failed) break;
        s->steps_done = i + 1;
        monitor(s, i + 1, steps, tau);
    }
}

/* one run: set up, STEPS Gauss-Seidel steps (timed), read the results, free */
static void run_once(system_t *s, double tau, long steps)
{
    double t0 = now(), t1, t2, us, setup_ms;
    long i;
    int k, j;
    running = s;
    s->failed = s->stopped = 0;
    s->steps_done = 0;
    for (j = 0; j < MAX_ITEMS; j++) s->sup[j] = 0.0;
    if (s->record_every > 0 && !(s->record = fopen(s->record_path, "wb")))
        die("%s: cannot open %s", s->name, s->record_path);
    initialize(s);
    t1 = now();
    if (s->monitored) {
        study(s, tau, steps);
    } else {
        for (i = 0; i < steps; i++) { /* the benchmark loop: nothing but the coupling */
            double t = (double)i * tau;
            for (k = 0; k < s->n_fmus; k++) {
                fmu_t *f = &s->fmus[k];
                pull(s, k);
                if (s->n_drives) drive(s, k, t);
                check(f->api.do_step(f->c, t, tau, fmi2True), f, "fmi2DoStep");
            }
            for (j = 0; j < s->n_reads; j++) {
                fmu_t *f = &s->fmus[s->reads[j].fmu];
                fmi2Real x;
                check(f->api.get_real(f->c, &s->reads[j].vr, 1, &x), f, "fmi2GetReal");
            }
        }
        s->steps_done = steps;
    }
    t2 = now();
    if (s->record) {
        fclose(s->record);
        s->record = NULL;
    }
    for (j = 0; j < s->n_results; j++) {
        fmu_t *f = &s->fmus[s->results[j][0]];
        fmi2ValueReference vr = (fmi2ValueReference)s->results[j][1];
        fmi2Real x;
        check(f->api.get_real(f->c, &vr, 1, &x), f, "fmi2GetReal");
        s->result[j] = x;
    }
    for (k = 0; k < s->n_fmus; k++) {
        check(s->fmus[k].api.terminate(s->fmus[k].c), &s->fmus[k], "fmi2Terminate");
        s->fmus[k].api.free_instance(s->fmus[k].c);
    }
    running = NULL;
    us = (t2 - t1) / (double)(s->steps_done ? s->steps_done : 1) * 1e6;
    setup_ms = (t1 - t0) * 1e3;
    if (us < s->best_us) s->best_us = us;
    if (setup_ms < s->best_setup_ms) s->best_setup_ms = setup_ms;
}

static int find(const system_t *s, const char *inst)
{
    int k;
    for (k = 0; k < s->n_fmus; k++)
        if (!strcmp(s->fmus[k].name, inst)) return k;
    die("system %s: no fmu named %s", s->name, inst);
    return -1;
}

static system_t *current(int line)
{
    if (!n_systems) die("line %d: a 'system' line must come first", line);
    return &systems[n_systems - 1];
}

/* every system, taking turns over the repeats, then one line each (and its monitor line) */
static void run_systems(double tau, long steps, int repeats)
{
    int r, k, j;
    for (r = 0; r < repeats; r++)
        for (k = 0; k < n_systems; k++) run_once(&systems[k], tau, steps);
    for (k = 0; k < n_systems; k++) {
        system_t *s = &systems[k];
        printf("%s %.6f %.6f", s->name, s->best_us, s->best_setup_ms);
        for (j = 0; j < s->n_results; j++) printf(" %a", s->result[j]);
        printf("\n");
        if (s->monitored) {
            printf("%s monitor %ld %d %d", s->name, s->steps_done, s->stopped, s->failed);
            for (j = 0; j < s->n_reads; j++) printf(" %a", s->sup[j]);
            printf("\n");
        }
    }
}

static void parse_and_run(FILE *in)
{
    char buf[4096], a[NAME_SIZE], b[NAME_SIZE];
    double s_window[2];
    int line = 0;
    while (fgets(buf, sizeof buf, in)) {
        char word[32];
        unsigned va, vb;
        double x;
        long steps;
        int repeats;
        system_t *s;
        line++;
        if (sscanf(buf, "%31s", word) != 1 || word[0] == '#') continue;
        if (!strcmp(word, "system") && sscanf(buf, "%*s %63s", a) == 1) {
            if (n_systems == MAX_SYSTEMS) die("line %d: too many systems", line);
            s = &systems[n_systems++];
            memcpy(s->name, a, sizeof s->name);
            s->best_us = s->best_setup_ms = HUGE_VAL;
            s->window[0] = HUGE_VAL; /* no window: no sup */
            s->window[1] = -HUGE_VAL;
        } else if (!strcmp(word, "fmu")) {
            fmu_t *f;
            s = current(line);
            if (s->n_fmus == MAX_FMUS) die("line %d: too many FMUs", line);
            f = &s->fmus[s->n_fmus];
            if (sscanf(buf, "%*s %63s %1023s %63s %1023s", f->name, f->so, f->guid,
                       f->resources) != 4)
                die("line %d: expected fmu INST SO_PATH GUID RESOURCE_URI", line);
            s->n_fmus++;
            load(f);
        } else if ((!strcmp(word, "real") || !strcmp(word, "integer") ||
                    !strcmp(word, "boolean")) &&
                   sscanf(buf, "%*s %63s %u %lf", a, &va, &x) == 3) {
            start_t *v;
            s = current(line);
            if (s->n_starts == MAX_ITEMS) die("line %d: too many start values", line);
            v = &s->starts[s->n_starts++];
            v->kind = word[0] == 'r' ? 0 : (word[0] == 'i' ? 1 : 2);
            v->fmu = find(s, a);
            v->vr = va;
            v->value = x;
        } else if (!strcmp(word, "connect") &&
                   sscanf(buf, "%*s %63s %u %63s %u", a, &va, b, &vb) == 4) {
            link_t *l;
            s = current(line);
            if (s->n_links == MAX_ITEMS) die("line %d: too many connections", line);
            l = &s->links[s->n_links++];
            l->src = find(s, a);
            l->src_vr = va;
            l->dst = find(s, b);
            l->dst_vr = vb;
        } else if (!strcmp(word, "drive") && sscanf(buf, "%*s %63s %u %lf", a, &va, &x) == 3) {
            drive_t *dr;
            s = current(line);
            if (s->n_drives == MAX_ITEMS) die("line %d: too many drives", line);
            dr = &s->drives[s->n_drives++];
            dr->fmu = find(s, a);
            dr->vr = va;
            dr->amplitude = x;
        } else if (!strcmp(word, "read") && sscanf(buf, "%*s %63s %u", a, &va) == 2) {
            s = current(line);
            if (s->n_reads == MAX_ITEMS) die("line %d: too many reads", line);
            s->reads[s->n_reads].fmu = find(s, a);
            s->reads[s->n_reads].vr = va;
            s->n_reads++;
        } else if (!strcmp(word, "window") &&
                   sscanf(buf, "%*s %lf %lf", &s_window[0], &s_window[1]) == 2) {
            s = current(line);
            s->window[0] = s_window[0];
            s->window[1] = s_window[1];
            s->monitored = 1;
        } else if (!strcmp(word, "record")) {
            s = current(line);
            if (sscanf(buf, "%*s %1023s %ld", s->record_path, &s->record_every) != 2 ||
                s->record_every < 1)
                die("line %d: expected record PATH EVERY", line);
            s->monitored = 1;
        } else if (!strcmp(word, "stop")) {
            char *p = buf;
            int used;
            s = current(line);
            sscanf(p, "%*s%n", &used);
            p += used;
            while (s->n_limits < MAX_ITEMS && sscanf(p, "%lf%n", &s->limit[s->n_limits], &used) == 1) {
                s->n_limits++;
                p += used;
            }
            s->monitored = 1;
        } else if (!strcmp(word, "result") && sscanf(buf, "%*s %63s %u", a, &va) == 2) {
            s = current(line);
            if (s->n_results == MAX_ITEMS) die("line %d: too many results", line);
            s->results[s->n_results][0] = find(s, a);
            s->results[s->n_results][1] = (int)va;
            s->n_results++;
        } else if (!strcmp(word, "run") &&
                   sscanf(buf, "%*s %lf %ld %d", &x, &steps, &repeats) == 3) {
            if (!(x > 0.0) || steps < 1 || repeats < 1) die("line %d: bad run line", line);
            run_systems(x, steps, repeats);
            return;
        } else {
            die("line %d: cannot read: %s", line, buf);
        }
    }
    die("no 'run' line");
}

int main(void)
{
    callbacks = fmi2_callbacks(&log_target);
    parse_and_run(stdin);
    return 0;
}
