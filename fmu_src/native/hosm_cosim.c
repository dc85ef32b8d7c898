/* The co-simulation core shared by the FMI 2.0 and FMI 3.0 plumbing, written once.

   Included by hosm_fmi2.c or hosm_fmi3.c (never both: one all.c per FMU and FMI version)
   after variables.h (HOSM_MODEL_NAME, HOSM_GUID, HOSM_N_VARS, HOSM_N_TUNABLE, HOSM_VARS, and
   the check table HOSM_CHECKS: HOSM_N_PARAMETER_CHECKS rows of parameters, then the inputs'
   up to HOSM_N_CHECKS) and the model's model.c (ModelData, model_setup, model_step,
   model_check, and model_tune when the model has tunable parameters). The version file defines, before including it:

       hosm_host            what the host gave at instantiation (its logger, environment)
       hosm_vr              the standard's value reference type
       hosm_emit()          hand one finished line to the host's logger (declared below)
       HOSM_FMI             "FMI 2.0" / "FMI 3.0", for the messages
       HOSM_STATE_NAMES     the names of the five states in the standard's words
       HOSM_TYPE_NAMES      the names of the Real, Integer and Boolean types
       HOSM_EXIT_INIT       the name of the ExitInitializationMode call
       HOSM_FIXED_AGAIN     1: a fixed parameter may be set again to its current value after
                            initialization (FMI 2.0 masters that re-send every start value)
       HOSM_TOKEN           "guid" / "instantiationToken": what identifies a build
       HOSM_TIME_VR         (FMI 3.0) the value reference of the independent variable time,
                            HOSM_N_VARS: read-only, it reads the end of the last step
       HOSM_UPDATE_NAME     (FMI 3.0) the name of ST_UPDATE, Intermediate Update Mode: the
                            state inside the host's callback during fmi3DoStep

   What lives here: the instance and its plain-data snapshot, the one-line logger and the
   error state, the state-machine check, the table's single-variable checks (the parameters'
   before model_setup and before a tunable value takes effect, the inputs' before each step),
   variable access on doubles (with the tunable parameters, checked by the table and the model
   before they take effect), the doStep checks, and FMU state get/set/free/serialize. The
   version files map their API onto these functions.
   Never writes to stdout or stderr, never aborts. */

enum {
    ST_INSTANTIATED = 1,
    ST_INIT = 2,
    ST_STEP = 4,
    ST_TERMINATED = 8,
    ST_ERROR = 16,
    ST_UPDATE = 32             /* FMI 3.0 only; never in ST_ANY, never in a snapshot */
};

#define ST_ANY (ST_INSTANTIATED | ST_INIT | ST_STEP | ST_TERMINATED | ST_ERROR)

/* the status codes, the same numbers in FMI 2.0 and FMI 3.0 */
enum { HOSM_OK = 0, HOSM_WARNING = 1, HOSM_DISCARD = 2, HOSM_ERROR = 3 };

/* how a caller's value array is laid out in C (see hosm_value_at) */
enum { HOSM_C_DOUBLE = 0, HOSM_C_INT32 = 1, HOSM_C_INT_BOOL = 2, HOSM_C_BOOL = 3 };

static const char *hosm_state_name(int s)
{
    static const char *const names[] = HOSM_STATE_NAMES;
    switch (s) {
    case ST_INSTANTIATED: return names[0];
    case ST_INIT: return names[1];
    case ST_STEP: return names[2];
    case ST_TERMINATED: return names[3];
    case ST_ERROR: return names[4];
#ifdef HOSM_UPDATE_NAME
    case ST_UPDATE: return HOSM_UPDATE_NAME;
#endif
    default: return "unknown";
    }
}

/* Everything that makes up the instance's state: copied by GetFMUState, written by
   SerializeFMUState. Plain data only (no pointers). */
typedef struct {
    int32_t fmi_state;
    int32_t parameters_fixed;  /* after ExitInitializationMode */
    int32_t spare;             /* 0: the doubles follow without padding */
    int32_t stop_defined;      /* FMI 3.0: a step may not end after stop_time */
    double start_time;
    double stop_time;
    double next_time;          /* the currentCommunicationPoint the next doStep must pass */
    double last_time;          /* end of the last successful step */
    double values[HOSM_N_VARS];
    ModelData model;
} hosm_snapshot;

#define HOSM_STATE_MAGIC 0x484f534d53544154ULL /* "HOSMSTAT" */

typedef struct hosm_state {
    uint64_t magic;
    struct hosm_state *next;
    hosm_snapshot snap;
} hosm_state;

typedef struct hosm_instance {
    hosm_snapshot s;
    hosm_host host;
    void *(*allocate)(size_t, size_t);
    void (*release)(void *);
    char *name;
    int log_discard;           /* debug logging of logStatusDiscard (errors are always logged) */
    hosm_state *states;        /* FMU states created by this instance and not yet freed */
} hosm_instance;

static void hosm_emit(hosm_instance *c, int status, const char *category, const char *line);

/* --- logging and the error state ---------------------------------------------------------- */

static void hosm_poison_outputs(hosm_instance *c)
{
    int i;
    for (i = 0; i < HOSM_N_VARS; i++)
        if (HOSM_VARS[i].causality == HOSM_OUTPUT) c->s.values[i] = NAN;
}

/* "<model> '<instance>': <call> failed: <reason>" */
static void hosm_line(char *line, size_t size, const hosm_instance *c, const char *call,
                      const char *fmt, va_list ap)
{
    char reason[HOSM_MESSAGE_SIZE];
    vsnprintf(reason, sizeof reason, fmt, ap);
    snprintf(line, size, "%s '%s': %s failed: %s", HOSM_MODEL_NAME, c->name, call, reason);
}

static int hosm_verror(hosm_instance *c, const char *call, const char *fmt, va_list ap)
{
    char line[2 * HOSM_MESSAGE_SIZE + 128];
    hosm_line(line, sizeof line, c, call, fmt, ap);
    hosm_emit(c, HOSM_ERROR, "logStatusError", line);
    c->s.fmi_state = ST_ERROR;
    hosm_poison_outputs(c);
    return HOSM_ERROR;
}

/* Log the reason (always), enter the error state (outputs NaN), return HOSM_ERROR. */
static int hosm_error(hosm_instance *c, const char *call, const char *fmt, ...)
{
    va_list ap;
    int status;
    va_start(ap, fmt);
    status = hosm_verror(c, call, fmt, ap);
    va_end(ap);
    return status;
}

/* A call refused with the instance left as it was (a tunable value the model rejects): log
   the reason when logStatusDiscard is on, change nothing, return HOSM_DISCARD. */
HOSM_HELPER static int hosm_discard(hosm_instance *c, const char *call, const char *fmt, ...)
{
    char line[2 * HOSM_MESSAGE_SIZE + 128];
    va_list ap;
    if (!c->log_discard) return HOSM_DISCARD;
    va_start(ap, fmt);
    hosm_line(line, sizeof line, c, call, fmt, ap);
    va_end(ap);
    hosm_emit(c, HOSM_DISCARD, "logStatusDiscard", line);
    return HOSM_DISCARD;
}

/* A failure before there is an instance (instantiation): one line, no state. */
static void hosm_log_alone(const hosm_host *host, const char *name, const char *call,
                           const char *fmt, ...)
{
    hosm_instance tmp;
    char reason[HOSM_MESSAGE_SIZE], line[HOSM_MESSAGE_SIZE + 128];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(reason, sizeof reason, fmt, ap);
    va_end(ap);
    memset(&tmp, 0, sizeof tmp);
    tmp.host = *host;
    tmp.name = (char *)(name ? name : "");
    snprintf(line, sizeof line, HOSM_MODEL_NAME ": %s failed: %s", call, reason);
    hosm_emit(&tmp, HOSM_ERROR, "logStatusError", line);
}

/* The state-machine check at the top of every call on an instance. */
static int hosm_allowed(hosm_instance *c, const char *call, int states)
{
    char allowed[200];
    size_t k = 0;
    int s;
    if (c->s.fmi_state & states) return 1;
    allowed[0] = '\0';
    for (s = ST_INSTANTIATED; s <= ST_UPDATE; s <<= 1)
        if (states & s)
            k += (size_t)snprintf(allowed + k, sizeof allowed - k, "%s%s", k ? ", " : "",
                                  hosm_state_name(s));
    hosm_error(c, call, "not allowed in state %s (" HOSM_FMI " allows it in: %s)",
               hosm_state_name(c->s.fmi_state), allowed);
    return 0;
}

/* A call this FMU never allows: `where` says in which state the standard would. */
static int hosm_never(hosm_instance *c, const char *call, const char *where)
{
    return hosm_error(c, call, "not allowed in state %s (" HOSM_FMI " allows it in: %s)",
                      hosm_state_name(c->s.fmi_state), where);
}

/* A call this FMU does not support (a capability flag of the modelDescription says so). */
static int hosm_unsupported(hosm_instance *c, const char *call, int states, const char *flag)
{
    if (!hosm_allowed(c, call, states)) return HOSM_ERROR;
    return hosm_error(c, call, "not supported (%s)", flag);
}

/* --- life cycle ------------------------------------------------------------------------------ */

static void hosm_defaults(hosm_instance *c)
{
    int i;
    memset(&c->s, 0, sizeof c->s);
    c->s.fmi_state = ST_INSTANTIATED;
    for (i = 0; i < HOSM_N_VARS; i++) c->s.values[i] = HOSM_VARS[i].start;
}

/* A new instance, allocated with `allocate` and `release`; NULL when out of memory. */
static hosm_instance *hosm_new_instance(const char *name, const hosm_host *host,
                                        void *(*allocate)(size_t, size_t),
                                        void (*release)(void *), int logging_on)
{
    size_t len = strlen(name);
    hosm_instance *c = (hosm_instance *)allocate(1, sizeof *c);
    if (c == NULL) return NULL;
    memset(c, 0, sizeof *c);
    c->name = (char *)allocate(len + 1, 1);
    if (c->name == NULL) {
        release(c);
        return NULL;
    }
    memcpy(c->name, name, len + 1);
    c->host = *host;
    c->allocate = allocate;
    c->release = release;
    c->log_discard = logging_on;
    c->states = NULL;
    hosm_defaults(c);
    return c;
}

static void hosm_free_instance(hosm_instance *c)
{
    hosm_state *st, *next;
    if (c == NULL) return;
    for (st = c->states; st != NULL; st = next) {
        next = st->next;
        st->magic = 0;
        c->release(st);
    }
    c->release(c->name);
    c->release(c);
}

/* SetDebugLogging: the categories of the modelDescription; errors are logged whatever it says. */
static int hosm_debug_logging(hosm_instance *c, const char *call, int on, size_t n,
                              const char *const categories[])
{
    size_t i;
    int discard = 0;
    if (n > 0 && categories == NULL)
        return hosm_error(c, call, "categories is NULL with nCategories = %lu",
                          (unsigned long)n);
    for (i = 0; i < n; i++) {
        if (categories[i] != NULL && strcmp(categories[i], "logStatusDiscard") == 0)
            discard = 1;
        else if (categories[i] == NULL || strcmp(categories[i], "logStatusError") != 0)
            return hosm_error(c, call, "log category %.80s: expected logStatusError or "
                              "logStatusDiscard", categories[i] ? categories[i] : "(null)");
    }
    if (n == 0 || discard) c->log_discard = on != 0;
    return HOSM_OK;
}

/* --- the table's checks --------------------------------------------------------------- */

static const char *hosm_value_text(double x, int type, char *buf);

/* Does v meet every condition of check k? */
static int hosm_passes(const hosm_check *k, double v)
{
    int r = k->rules;
    return !((r & HOSM_FINITE && !hosm_isfinite(v)) || (r & HOSM_POSITIVE && !(v > 0.0)) ||
             (r & HOSM_NONNEGATIVE && !(v >= 0.0)) || (r & HOSM_NONZERO && !(v != 0.0)) ||
             (r & HOSM_MIN && !(v >= k->min)) || (r & HOSM_MAX && !(v <= k->max)));
}

/* The checks HOSM_CHECKS[first..last) on the values v: 1 when all pass; else the first that
   fails, as "<name> = <value>[ at t = <t>]: expected <rule>" in e (`t`: NULL, or the time of
   an input's sample). */
static int hosm_run_checks(const double *v, int first, int last, const double *t, hosm_err *e)
{
    char b1[HOSM_NUM_SIZE], b2[HOSM_NUM_SIZE];
    int i;
    for (i = first; i < last; i++) {
        const hosm_check *k = &HOSM_CHECKS[i];
        if (hosm_passes(k, v[k->vr])) continue;
        if (t != NULL)
            hosm_fail(e, "%s = %s at t = %s: expected %s", HOSM_VARS[k->vr].name,
                      hosm_value_text(v[k->vr], HOSM_VARS[k->vr].type, b1), hosm_num(*t, b2),
                      k->expected);
        else
            hosm_fail(e, "%s = %s: expected %s", HOSM_VARS[k->vr].name,
                      hosm_value_text(v[k->vr], HOSM_VARS[k->vr].type, b1), k->expected);
        return 0;
    }
    return 1;
}

/* ExitInitializationMode: the table checks the parameters, then the model starts (and
   checks those of its rules that relate parameters). */
static int hosm_exit_init(hosm_instance *c)
{
    hosm_err e;
    e.failed = 0;
    e.message[0] = '\0';
    memset(&c->s.model, 0, sizeof c->s.model);
    if (hosm_run_checks(c->s.values, 0, HOSM_N_PARAMETER_CHECKS, NULL, &e))
        model_setup(&c->s.model, c->s.values, &e);
    if (e.failed) return hosm_error(c, HOSM_EXIT_INIT, "%s", e.message);
    c->s.parameters_fixed = 1;
    c->s.next_time = c->s.start_time;
    c->s.last_time = c->s.start_time;
    c->s.fmi_state = ST_STEP;
    return HOSM_OK;
}

/* --- variables ------------------------------------------------------------------------------ */

static const char *hosm_type_name(int t)
{
    static const char *const names[] = HOSM_TYPE_NAMES;
    return names[t == HOSM_REAL ? 0 : t == HOSM_INTEGER ? 1 : 2];
}

static const char *hosm_article(const char *word)
{
    return strchr("AEIOU", word[0]) ? "an" : "a";
}

#ifdef HOSM_TIME_VR
#define HOSM_IS_TIME(vr, type) ((vr) == (hosm_vr)HOSM_TIME_VR && (type) == HOSM_REAL)
#define HOSM_LAST_VR HOSM_TIME_VR
#else
#define HOSM_IS_TIME(vr, type) 0
#define HOSM_LAST_VR (HOSM_N_VARS - 1)
#endif

/* the independent variable: the start time until initialization ends, then the end of the
   last step */
static double hosm_time(const hosm_instance *c)
{
    return c->s.parameters_fixed ? c->s.last_time : c->s.start_time;
}

/* Check that vr[0..nvr) are variables of type `type`; log and fail otherwise. */
static int hosm_check_refs(hosm_instance *c, const char *call, const hosm_vr vr[], size_t nvr,
                           const void *value, int type)
{
    size_t i;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        hosm_error(c, call, "vr or value is NULL with nvr = %lu", (unsigned long)nvr);
        return 0;
    }
    for (i = 0; i < nvr; i++) {
        if (HOSM_IS_TIME(vr[i], type)) continue;
        if (vr[i] >= (hosm_vr)HOSM_N_VARS) {
            hosm_error(c, call, "value reference %lu: expected one of 0..%d",
                       (unsigned long)vr[i], HOSM_LAST_VR);
            return 0;
        }
        if (HOSM_VARS[vr[i]].type != type) {
            const char *has = hosm_type_name(HOSM_VARS[vr[i]].type);
            const char *want = hosm_type_name(type);
            hosm_error(c, call, "%s (value reference %lu) is %s %s variable: expected %s %s "
                       "variable", HOSM_VARS[vr[i]].name, (unsigned long)vr[i],
                       hosm_article(has), has, hosm_article(want), want);
            return 0;
        }
    }
    return 1;
}

/* A value of FMI type `type` (stored as a double) for a message. */
static const char *hosm_value_text(double x, int type, char *buf)
{
    if (type == HOSM_REAL) return hosm_num(x, buf);
    if (type == HOSM_BOOLEAN) return x != 0.0 ? "True" : "False";
    snprintf(buf, HOSM_NUM_SIZE, "%d", (int)x);
    return buf;
}

/* value[i] of a caller's array laid out as `ctype`, as the double it is stored as */
static double hosm_value_at(const void *value, int ctype, size_t i)
{
    switch (ctype) {
    case HOSM_C_DOUBLE: return ((const double *)value)[i];
    case HOSM_C_INT32: return (double)((const int32_t *)value)[i];
    case HOSM_C_INT_BOOL: return ((const int *)value)[i] ? 1.0 : 0.0;
    default: return ((const unsigned char *)value)[i] ? 1.0 : 0.0; /* C99 bool: one byte */
    }
}

static void hosm_store_at(void *value, int ctype, size_t i, double x)
{
    switch (ctype) {
    case HOSM_C_DOUBLE: ((double *)value)[i] = x; break;
    case HOSM_C_INT32: ((int32_t *)value)[i] = (int32_t)x; break;
    case HOSM_C_INT_BOOL: ((int *)value)[i] = x != 0.0; break;
    default: ((unsigned char *)value)[i] = (unsigned char)(x != 0.0); break;
    }
}

/* May `value` be written to variable vr now? Logs and fails otherwise. Sets *tuned when a
   tunable parameter gets a new value after initialization (the model must check it). */
static int hosm_check_writable(hosm_instance *c, const char *call, hosm_vr vr, double value,
                               int *tuned)
{
    const hosm_var *v;
    if (HOSM_IS_TIME(vr, HOSM_REAL)) {
        hosm_error(c, call, "time (value reference %lu) is the independent variable: it is "
                   "set by the FMI calls that take a time, never by a Set call",
                   (unsigned long)vr);
        return 0;
    }
    v = &HOSM_VARS[vr];
    if (v->causality == HOSM_OUTPUT) {
        hosm_error(c, call, "%s (value reference %lu) is an output: expected a parameter or an "
                   "input", v->name, (unsigned long)vr);
        return 0;
    }
    if (v->causality == HOSM_PARAMETER && c->s.parameters_fixed) {
        double now = c->s.values[vr];
        int same = value == now || (value != value && now != now);
        if (v->variability == HOSM_TUNABLE) {
            *tuned |= !same;
        } else if (!same || !HOSM_FIXED_AGAIN) {
            char b1[HOSM_NUM_SIZE], b2[HOSM_NUM_SIZE];
            hosm_error(c, call, "%s = %s: expected no change after " HOSM_EXIT_INIT " (a fixed "
                       "parameter; the running component uses %s)", v->name,
                       hosm_value_text(value, v->type, b1), hosm_value_text(now, v->type, b2));
            return 0;
        }
    }
    return 1;
}

#if HOSM_N_TUNABLE > 0
/* New values of tunable parameters: the table and the model check them, and the model
   derives what follows (on a copy, so that a rejected value leaves the instance as it was:
   HOSM_DISCARD). */
static int hosm_set_tuned(hosm_instance *c, const char *call, const hosm_vr vr[], size_t nvr,
                          const void *value, int ctype)
{
    double proposed[HOSM_N_VARS];
    ModelData m;
    hosm_err e;
    size_t i;
    memcpy(proposed, c->s.values, sizeof proposed);
    for (i = 0; i < nvr; i++) proposed[vr[i]] = hosm_value_at(value, ctype, i);
    m = c->s.model;
    e.failed = 0;
    e.message[0] = '\0';
    if (hosm_run_checks(proposed, 0, HOSM_N_PARAMETER_CHECKS, NULL, &e))
        model_tune(&m, proposed, &e);
    if (e.failed) return hosm_discard(c, call, "%s", e.message);
    c->s.model = m;
    memcpy(c->s.values, proposed, sizeof proposed);
    return HOSM_OK;
}
#endif

/* Set vr[0..nvr) of type `type` from the caller's array; the state check is the caller's. */
static int hosm_set(hosm_instance *c, const char *call, const hosm_vr vr[], size_t nvr,
                    const void *value, int ctype, int type)
{
    size_t i;
    int tuned = 0;
    if (!hosm_check_refs(c, call, vr, nvr, value, type)) return HOSM_ERROR;
    for (i = 0; i < nvr; i++)
        if (!hosm_check_writable(c, call, vr[i], hosm_value_at(value, ctype, i), &tuned))
            return HOSM_ERROR;
#if HOSM_N_TUNABLE > 0
    if (tuned) return hosm_set_tuned(c, call, vr, nvr, value, ctype);
#endif
    for (i = 0; i < nvr; i++) c->s.values[vr[i]] = hosm_value_at(value, ctype, i);
    return HOSM_OK;
}

/* Get vr[0..nvr) of type `type` into the caller's array; the state check is the caller's. */
static int hosm_get(hosm_instance *c, const char *call, const hosm_vr vr[], size_t nvr,
                    void *value, int ctype, int type)
{
    size_t i;
    if (!hosm_check_refs(c, call, vr, nvr, value, type)) return HOSM_ERROR;
    for (i = 0; i < nvr; i++)
        hosm_store_at(value, ctype, i,
                      HOSM_IS_TIME(vr[i], type) ? hosm_time(c) : c->s.values[vr[i]]);
    return HOSM_OK;
}

/* A String (or other) variable this FMU does not have. */
static int hosm_no_such_type(hosm_instance *c, const char *call, const hosm_vr vr[],
                             size_t nvr, const char *type)
{
    if (nvr == 0) return HOSM_OK;
    if (vr == NULL) return hosm_error(c, call, "vr is NULL with nvr = %lu", (unsigned long)nvr);
    return hosm_error(c, call, "value reference %lu: this FMU has no %s variables",
                      (unsigned long)vr[0], type);
}

/* --- stepping ------------------------------------------------------------------------------- */

/* How far currentCommunicationPoint may be from the previous point plus the previous step.
   A master that accumulates time in doubles (t += h: Ecos, fmpy) passes exactly what we
   compute; one that counts integer steps or nanoseconds (t = i h, libcosim) differs by a
   few ulps of t, never accumulating, because each check starts from the point the master
   passed. 16 ulps of |t| covers that with margin at any horizon (over 1e7 steps of 1e-3 s
   it is 3e-11 s); 1e-9 of the step covers t near 0. A skipped, repeated or reversed step
   is off by a whole step and always fails. */
static double hosm_time_tolerance(double t, double expected, double h)
{
    double big = fabs(t) > fabs(expected) ? fabs(t) : fabs(expected);
    return 16.0 * DBL_EPSILON * big + 1e-9 * h;
}

/* A failed doStep: the logged call is "<name> at t = <t>" (made only on failure: the digits
   cost more than a step). */
static int hosm_step_error(hosm_instance *c, const char *name, double t, const char *fmt, ...)
{
    char call[96], b[HOSM_NUM_SIZE];
    va_list ap;
    int status;
    snprintf(call, sizeof call, "%s at t = %s", name, hosm_num(t, b));
    va_start(ap, fmt);
    status = hosm_verror(c, call, fmt, ap);
    va_end(ap);
    return status;
}

/* doStep from t to t + h after the state check: the checks of t, h and the inputs, then the
   model. `name` is the call's name ("fmi2DoStep"). */
static int hosm_do_step(hosm_instance *c, const char *name, double t, double h)
{
    char b1[HOSM_NUM_SIZE], b2[HOSM_NUM_SIZE], b3[HOSM_NUM_SIZE];
    hosm_err e;
    if (!(h > 0.0 && h < HUGE_VAL)) {
        if (h != h || isinf(h))
            return hosm_step_error(c, name, t, "communicationStepSize = %s: expected a finite "
                                   "real number", hosm_num(h, b2));
        return hosm_step_error(c, name, t, "communicationStepSize = %s: expected a finite "
                               "number > 0", hosm_num(h, b2));
    }
    if (!hosm_isfinite(t) || fabs(t - c->s.next_time) > hosm_time_tolerance(t, c->s.next_time, h))
        return hosm_step_error(c, name, t, "currentCommunicationPoint = %s: expected %s, the "
                               "previous communication point plus its step", hosm_num(t, b1),
                               hosm_num(c->s.next_time, b2));
    if (c->s.stop_defined &&
        t + h > c->s.stop_time + hosm_time_tolerance(t + h, c->s.stop_time, h))
        return hosm_step_error(c, name, t, "communicationStepSize = %s: the step ends at %s, "
                               "after stopTime = %s", hosm_num(h, b1), hosm_num(t + h, b2),
                               hosm_num(c->s.stop_time, b3));
    e.failed = 0;
    if (hosm_run_checks(c->s.values, HOSM_N_PARAMETER_CHECKS, HOSM_N_CHECKS, &t, &e))
        model_step(&c->s.model, c->s.values, t, h, &e);
    if (e.failed) return hosm_step_error(c, name, t, "%s", e.message);
    c->s.next_time = t + h;
    c->s.last_time = t + h;
    return HOSM_OK;
}

/* --- FMU state -------------------------------------------------------------------------------- */

/* Is `p` a state of this instance? Walks the list; never dereferences an unknown pointer. */
static hosm_state *hosm_find_state(hosm_instance *c, const void *p)
{
    hosm_state *st;
    for (st = c->states; st != NULL; st = st->next)
        if ((const void *)st == p) return st;
    return NULL;
}

static hosm_state *hosm_new_state(hosm_instance *c)
{
    hosm_state *st = (hosm_state *)c->allocate(1, sizeof *st);
    if (st == NULL) return NULL;
    memset(st, 0, sizeof *st);
    st->magic = HOSM_STATE_MAGIC;
    st->next = c->states;
    c->states = st;
    return st;
}

static int hosm_flag(int32_t x) { return x == 0 || x == 1; }

/* Is a snapshot's content one this build can run (for bytes from outside)? */
static int hosm_snapshot_valid(const hosm_snapshot *s)
{
    int i;
    switch (s->fmi_state) {
    case ST_INSTANTIATED: case ST_INIT: case ST_STEP: case ST_TERMINATED: case ST_ERROR: break;
    default: return 0;
    }
    if (!hosm_flag(s->parameters_fixed) || !hosm_flag(s->stop_defined) || s->spare != 0)
        return 0;
    for (i = 0; i < HOSM_N_VARS; i++) {
        double v = s->values[i];
        if (HOSM_VARS[i].type == HOSM_INTEGER &&
            !(v >= -2147483648.0 && v <= 2147483647.0 && v == floor(v))) return 0;
        if (HOSM_VARS[i].type == HOSM_BOOLEAN && v != 0.0 && v != 1.0) return 0;
    }
    if (s->parameters_fixed && !model_check(&s->model)) return 0;
    return 1;
}

static int hosm_get_state(hosm_instance *c, const char *call, void **FMUstate)
{
    hosm_state *st;
    if (FMUstate == NULL) return hosm_error(c, call, "FMUstate is NULL");
    st = *FMUstate ? hosm_find_state(c, *FMUstate) : NULL;
    if (*FMUstate != NULL && st == NULL)
        return hosm_error(c, call, "FMUstate %p was not created by this instance or was freed",
                          *FMUstate);
    if (st == NULL) st = hosm_new_state(c);
    if (st == NULL) return hosm_error(c, call, "out of memory");
    memcpy(&st->snap, &c->s, sizeof c->s);
    *FMUstate = st;
    return HOSM_OK;
}

/* `made_by` names the calls that make a state ("fmi2GetFMUstate or fmi2DeSerializeFMUstate") */
static int hosm_set_state(hosm_instance *c, const char *call, void *FMUstate,
                          const char *made_by, const char *move_by)
{
    hosm_state *st = FMUstate ? hosm_find_state(c, FMUstate) : NULL;
    if (st == NULL)
        return hosm_error(c, call, "FMUstate %p: expected a state made by %s of this instance "
                          "and not freed (move a state between instances with %s)", FMUstate,
                          made_by, move_by);
    memcpy(&c->s, &st->snap, sizeof c->s);
    return HOSM_OK;
}

static int hosm_free_state(hosm_instance *c, const char *call, void **FMUstate)
{
    hosm_state *st, **link;
    if (FMUstate == NULL || *FMUstate == NULL) return HOSM_OK;
    for (link = &c->states; (st = *link) != NULL; link = &st->next)
        if ((void *)st == *FMUstate) break;
    if (st == NULL)
        return hosm_error(c, call, "FMUstate %p was not created by this instance or was freed "
                          "already", *FMUstate);
    *link = st->next;
    st->magic = 0;
    c->release(st);
    *FMUstate = NULL;
    return HOSM_OK;
}

/* Serialized form: a fixed header, then the snapshot's bytes (this build's layout). */
#define HOSM_FORMAT_VERSION 2u
#define HOSM_MAGIC_TEXT "HOSMFMU"
#define HOSM_NAME_FIELD 48
#define HOSM_GUID_FIELD 40
#define HOSM_HEADER_SIZE (8 + 4 + 4 + HOSM_NAME_FIELD + HOSM_GUID_FIELD + 8 + 8)
#define HOSM_SERIALIZED_SIZE (HOSM_HEADER_SIZE + sizeof(hosm_snapshot))

static uint64_t hosm_checksum(const unsigned char *p, size_t n)
{
    uint64_t h = 1469598103934665603ULL; /* FNV-1a, 64 bit */
    size_t i;
    for (i = 0; i < n; i++) {
        h ^= p[i];
        h *= 1099511628211ULL;
    }
    return h;
}

static void hosm_header(unsigned char *out, const hosm_snapshot *s)
{
    uint32_t version = HOSM_FORMAT_VERSION, header = HOSM_HEADER_SIZE;
    uint64_t size = sizeof *s, sum = hosm_checksum((const unsigned char *)s, sizeof *s);
    memset(out, 0, HOSM_HEADER_SIZE);
    memcpy(out, HOSM_MAGIC_TEXT, 8);
    memcpy(out + 8, &version, 4);
    memcpy(out + 12, &header, 4);
    strncpy((char *)out + 16, HOSM_MODEL_NAME, HOSM_NAME_FIELD - 1);
    strncpy((char *)out + 16 + HOSM_NAME_FIELD, HOSM_GUID, HOSM_GUID_FIELD - 1);
    memcpy(out + 16 + HOSM_NAME_FIELD + HOSM_GUID_FIELD, &size, 8);
    memcpy(out + 24 + HOSM_NAME_FIELD + HOSM_GUID_FIELD, &sum, 8);
}

static int hosm_state_size(hosm_instance *c, const char *call, void *FMUstate, size_t *size)
{
    if (FMUstate == NULL || hosm_find_state(c, FMUstate) == NULL)
        return hosm_error(c, call, "FMUstate %p: expected a state of this instance", FMUstate);
    if (size == NULL) return hosm_error(c, call, "size is NULL");
    *size = HOSM_SERIALIZED_SIZE;
    return HOSM_OK;
}

/* `size_call` names the call that gives the size ("fmi2SerializedFMUstateSize") */
static int hosm_serialize(hosm_instance *c, const char *call, void *FMUstate,
                          unsigned char *out, size_t size, const char *size_call)
{
    hosm_state *st = FMUstate ? hosm_find_state(c, FMUstate) : NULL;
    if (st == NULL)
        return hosm_error(c, call, "FMUstate %p: expected a state of this instance", FMUstate);
    if (out == NULL || size < HOSM_SERIALIZED_SIZE)
        return hosm_error(c, call, "buffer of %lu bytes: expected %lu (%s)",
                          (unsigned long)size, (unsigned long)HOSM_SERIALIZED_SIZE, size_call);
    hosm_header(out, &st->snap);
    memcpy(out + HOSM_HEADER_SIZE, &st->snap, sizeof st->snap);
    return HOSM_OK;
}

/* Read serialized bytes into a state: *FMUstate if it is one of this instance's, else a new
   one; a non-NULL *FMUstate of no instance is an error when `unknown_is_error`. */
static int hosm_deserialize(hosm_instance *c, const char *call, const unsigned char *in,
                            size_t size, void **FMUstate, int unknown_is_error)
{
    unsigned char expected[HOSM_HEADER_SIZE];
    hosm_snapshot snap;
    hosm_state *st = NULL;
    uint32_t version;
    if (FMUstate == NULL) return hosm_error(c, call, "FMUstate is NULL");
    if (*FMUstate != NULL && (st = hosm_find_state(c, *FMUstate)) == NULL && unknown_is_error)
        return hosm_error(c, call, "FMUstate %p was not created by this instance or was freed",
                          *FMUstate);
    if (in == NULL) return hosm_error(c, call, "serializedState is NULL");
    if (size < 16 || memcmp(in, HOSM_MAGIC_TEXT, 8) != 0)
        return hosm_error(c, call, "%lu bytes that are not a serialized FMU state of a hosm "
                          "native FMU", (unsigned long)size);
    memcpy(&version, in + 8, 4);
    if (version != HOSM_FORMAT_VERSION)
        return hosm_error(c, call, "serialized FMU state of format version %lu: expected %u",
                          (unsigned long)version, HOSM_FORMAT_VERSION);
    if (size != HOSM_SERIALIZED_SIZE)
        return hosm_error(c, call, "serialized FMU state of %lu bytes: expected %lu (a state of "
                          "%s)", (unsigned long)size, (unsigned long)HOSM_SERIALIZED_SIZE,
                          HOSM_MODEL_NAME);
    if (strncmp((const char *)in + 16, HOSM_MODEL_NAME, HOSM_NAME_FIELD) != 0)
        return hosm_error(c, call, "serialized FMU state of model '%.*s': expected '%s'",
                          HOSM_NAME_FIELD - 1, (const char *)in + 16, HOSM_MODEL_NAME);
    if (strncmp((const char *)in + 16 + HOSM_NAME_FIELD, HOSM_GUID, HOSM_GUID_FIELD) != 0)
        return hosm_error(c, call, "serialized FMU state of build %.*s: expected %s (this "
                          "FMU's " HOSM_TOKEN ")", HOSM_GUID_FIELD - 1,
                          (const char *)in + 16 + HOSM_NAME_FIELD, HOSM_GUID);
    memcpy(&snap, in + HOSM_HEADER_SIZE, sizeof snap);
    hosm_header(expected, &snap);
    if (memcmp(expected, in, HOSM_HEADER_SIZE) != 0)
        return hosm_error(c, call, "serialized FMU state: checksum mismatch (corrupt bytes)");
    if (!hosm_snapshot_valid(&snap))
        return hosm_error(c, call, "serialized FMU state: content out of range (corrupt bytes)");
    if (st == NULL) st = hosm_new_state(c);
    if (st == NULL) return hosm_error(c, call, "out of memory");
    memcpy(&st->snap, &snap, sizeof snap);
    *FMUstate = st;
    return HOSM_OK;
}
