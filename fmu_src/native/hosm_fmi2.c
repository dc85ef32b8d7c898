/* FMI 2.0 co-simulation plumbing shared by every native model, written once.

   Included by all.c after variables.h (HOSM_MODEL_NAME, HOSM_GUID, HOSM_N_VARS, HOSM_VARS)
   and the model's model.c (ModelData, model_setup, model_step, model_check).

   - State machine: each fmi2 function names the states in which FMI 2.0 (section 4.2.4,
     co-simulation) allows it; a call in any other state fails with fmi2Error and logs one
     line naming the call and the state. Every fmi2Error moves the instance to the error
     state, where FMI 2.0 allows only the getters, the FMU-state functions, fmi2Reset and
     fmi2FreeInstance; the outputs read NaN there (no value may look valid after a failure).
   - Variables: one double per value reference (Integer and Boolean stored exactly).
     fmi2Set* accepts parameters (before fmi2ExitInitializationMode; after it only their
     current value) and inputs; an output, an unknown reference or another type fails.
   - fmi2DoStep checks currentCommunicationPoint against the previous point plus the
     previous step (see hosm_time_tolerance) and the step size (finite, > 0).
   - FMU state: one plain struct (hosm_snapshot), copied; serialized behind a header with a
     magic, the format version, the model name, the build's GUID, the size and a checksum,
     and read back only when all of them match and the content is in range.
   - Never writes to stdout or stderr, never aborts: all reporting goes through the host's
     logger (fmi2Error messages are logged whether or not debug logging is on). */
#include "fmi2Functions.h"

enum {
    ST_INSTANTIATED = 1,
    ST_INIT = 2,
    ST_STEP = 4,
    ST_TERMINATED = 8,
    ST_ERROR = 16
};

#define ST_ANY (ST_INSTANTIATED | ST_INIT | ST_STEP | ST_TERMINATED | ST_ERROR)

static const char *hosm_state_name(int s)
{
    switch (s) {
    case ST_INSTANTIATED: return "instantiated";
    case ST_INIT: return "initialization mode";
    case ST_STEP: return "step complete";
    case ST_TERMINATED: return "terminated";
    case ST_ERROR: return "error";
    default: return "unknown";
    }
}

/* Everything that makes up the instance's state: copied by fmi2GetFMUstate, written by
   fmi2SerializeFMUstate. Plain data only (no pointers). */
typedef struct {
    int32_t fmi_state;
    int32_t parameters_fixed;  /* after fmi2ExitInitializationMode */
    double start_time;
    double next_time;          /* the currentCommunicationPoint the next fmi2DoStep must pass */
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

typedef struct {
    hosm_snapshot s;
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocate;
    fmi2CallbackFreeMemory release;
    fmi2ComponentEnvironment env;
    char *name;
    int logging_on;
    hosm_state *states;        /* FMU states created by this instance and not yet freed */
} hosm_instance;

/* --- logging ---------------------------------------------------------------------------- */

static void hosm_log(hosm_instance *c, fmi2Status status, const char *category,
                     const char *text)
{
    /* FMI 2.0 hands the message to the logger as a printf format: escape '%'. */
    char escaped[2 * HOSM_MESSAGE_SIZE + 256];
    size_t i, k = 0;
    if (c->logger == NULL) return;
    for (i = 0; text[i] != '\0' && k + 2 < sizeof escaped; i++) {
        if (text[i] == '%') escaped[k++] = '%';
        escaped[k++] = text[i];
    }
    escaped[k] = '\0';
    c->logger(c->env, c->name, status, category, escaped);
}

static void hosm_poison_outputs(hosm_instance *c)
{
    int i;
    for (i = 0; i < HOSM_N_VARS; i++)
        if (HOSM_VARS[i].causality == HOSM_OUTPUT) c->s.values[i] = NAN;
}

/* Log "<model> '<instance>': <call> failed: <reason>", enter the error state, fail. */
static fmi2Status hosm_error(hosm_instance *c, const char *call, const char *fmt, ...)
{
    char reason[HOSM_MESSAGE_SIZE], line[2 * HOSM_MESSAGE_SIZE + 128];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(reason, sizeof reason, fmt, ap);
    va_end(ap);
    snprintf(line, sizeof line, "%s '%s': %s failed: %s", HOSM_MODEL_NAME, c->name, call,
             reason);
    hosm_log(c, fmi2Error, "logStatusError", line);
    c->s.fmi_state = ST_ERROR;
    hosm_poison_outputs(c);
    return fmi2Error;
}

/* The state-machine check at the top of every call on an instance. */
static int hosm_allowed(hosm_instance *c, const char *call, int states)
{
    char allowed[160];
    size_t k = 0;
    int s;
    if (c->s.fmi_state & states) return 1;
    allowed[0] = '\0';
    for (s = ST_INSTANTIATED; s <= ST_ERROR; s <<= 1)
        if (states & s)
            k += (size_t)snprintf(allowed + k, sizeof allowed - k, "%s%s", k ? ", " : "",
                                  hosm_state_name(s));
    if (k == 0) /* fmi2CancelStep: only while a step is pending, and fmi2DoStep never pends */
        snprintf(allowed, sizeof allowed, "step in progress, which never happens here");
    hosm_error(c, call, "not allowed in state %s (FMI 2.0 allows it in: %s)",
               hosm_state_name(c->s.fmi_state), allowed);
    return 0;
}

#define HOSM_ENTER(call, states)                                                            \
    hosm_instance *c = (hosm_instance *)component;                                         \
    if (c == NULL) return fmi2Error;                                                        \
    if (!hosm_allowed(c, call, states)) return fmi2Error

/* --- life cycle ---------------------------------------------------------------------------- */

static void hosm_defaults(hosm_instance *c)
{
    int i;
    memset(&c->s, 0, sizeof c->s);
    c->s.fmi_state = ST_INSTANTIATED;
    for (i = 0; i < HOSM_N_VARS; i++) c->s.values[i] = HOSM_VARS[i].start;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    hosm_instance tmp, *c;
    const char *name = instanceName ? instanceName : "";
    size_t len = strlen(name);
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL) return NULL;
    memset(&tmp, 0, sizeof tmp);
    tmp.logger = functions->logger;
    tmp.env = functions->componentEnvironment;
    tmp.name = (char *)name;
    if (functions->allocateMemory == NULL || functions->freeMemory == NULL) {
        hosm_log(&tmp, fmi2Error, "logStatusError",
                 HOSM_MODEL_NAME ": fmi2Instantiate failed: allocateMemory and freeMemory "
                 "are required");
        return NULL;
    }
    if (instanceName == NULL || len == 0) {
        hosm_log(&tmp, fmi2Error, "logStatusError",
                 HOSM_MODEL_NAME ": fmi2Instantiate failed: instanceName is empty");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        hosm_log(&tmp, fmi2Error, "logStatusError",
                 HOSM_MODEL_NAME ": fmi2Instantiate failed: fmuType is not fmi2CoSimulation "
                 "(this FMU has no model-exchange interface)");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, HOSM_GUID) != 0) {
        char line[256];
        snprintf(line, sizeof line, HOSM_MODEL_NAME ": fmi2Instantiate failed: fmuGUID %.80s, "
                 "expected %s (the modelDescription.xml of this binary)",
                 fmuGUID ? fmuGUID : "(null)", HOSM_GUID);
        hosm_log(&tmp, fmi2Error, "logStatusError", line);
        return NULL;
    }
    c = (hosm_instance *)functions->allocateMemory(1, sizeof *c);
    if (c == NULL) return NULL;
    memset(c, 0, sizeof *c);
    c->name = (char *)functions->allocateMemory(len + 1, 1);
    if (c->name == NULL) {
        functions->freeMemory(c);
        return NULL;
    }
    memcpy(c->name, name, len + 1);
    c->logger = functions->logger;
    c->allocate = functions->allocateMemory;
    c->release = functions->freeMemory;
    c->env = functions->componentEnvironment;
    c->logging_on = loggingOn != fmi2False;
    c->states = NULL;
    hosm_defaults(c);
    return c;
}

void fmi2FreeInstance(fmi2Component component)
{
    hosm_instance *c = (hosm_instance *)component;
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

fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn,
                               size_t nCategories, const fmi2String categories[])
{
    size_t i;
    HOSM_ENTER("fmi2SetDebugLogging", ST_ANY);
    if (nCategories > 0 && categories == NULL)
        return hosm_error(c, "fmi2SetDebugLogging", "categories is NULL with nCategories = %lu",
                          (unsigned long)nCategories);
    for (i = 0; i < nCategories; i++)
        if (categories[i] == NULL || strcmp(categories[i], "logStatusError") != 0)
            return hosm_error(c, "fmi2SetDebugLogging", "log category %.80s: expected "
                              "logStatusError", categories[i] ? categories[i] : "(null)");
    c->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    char b[HOSM_REPR_SIZE];
    HOSM_ENTER("fmi2SetupExperiment", ST_INSTANTIATED);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!hosm_isfinite(startTime))
        return hosm_error(c, "fmi2SetupExperiment", "startTime = %s: expected a finite time",
                          py_repr(startTime, b));
    c->s.start_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component component)
{
    HOSM_ENTER("fmi2EnterInitializationMode", ST_INSTANTIATED);
    c->s.fmi_state = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component component)
{
    hosm_err e;
    HOSM_ENTER("fmi2ExitInitializationMode", ST_INIT);
    e.failed = 0;
    e.message[0] = '\0';
    memset(&c->s.model, 0, sizeof c->s.model);
    model_setup(&c->s.model, c->s.values, &e);
    if (e.failed) return hosm_error(c, "fmi2ExitInitializationMode", "%s", e.message);
    c->s.parameters_fixed = 1;
    c->s.next_time = c->s.start_time;
    c->s.last_time = c->s.start_time;
    c->s.fmi_state = ST_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component component)
{
    HOSM_ENTER("fmi2Terminate", ST_STEP);
    c->s.fmi_state = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component component)
{
    HOSM_ENTER("fmi2Reset", ST_ANY);
    hosm_defaults(c);
    return fmi2OK;
}

/* --- variables ------------------------------------------------------------------------------ */

static const char *hosm_type_name(int t)
{
    return t == HOSM_REAL ? "Real" : t == HOSM_INTEGER ? "Integer" : "Boolean";
}

/* Check that vr[0..nvr) are variables of type `type`; log and fail otherwise. */
static int hosm_check_refs(hosm_instance *c, const char *call, const fmi2ValueReference vr[],
                           size_t nvr, const void *value, int type)
{
    size_t i;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        hosm_error(c, call, "vr or value is NULL with nvr = %lu", (unsigned long)nvr);
        return 0;
    }
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= (fmi2ValueReference)HOSM_N_VARS) {
            hosm_error(c, call, "value reference %lu: expected one of 0..%d",
                       (unsigned long)vr[i], HOSM_N_VARS - 1);
            return 0;
        }
        if (HOSM_VARS[vr[i]].type != type) {
            hosm_error(c, call, "%s (value reference %lu) is a%s %s variable: expected a%s %s "
                       "variable", HOSM_VARS[vr[i]].name, (unsigned long)vr[i],
                       HOSM_VARS[vr[i]].type == HOSM_INTEGER ? "n" : "",
                       hosm_type_name(HOSM_VARS[vr[i]].type),
                       type == HOSM_INTEGER ? "n" : "", hosm_type_name(type));
            return 0;
        }
    }
    return 1;
}

/* Python's repr of a value of FMI type `type` (stored as a double). */
static const char *hosm_value_text(double x, int type, char *buf)
{
    if (type == HOSM_REAL) return py_repr(x, buf);
    if (type == HOSM_BOOLEAN) return x != 0.0 ? "True" : "False";
    snprintf(buf, HOSM_REPR_SIZE, "%d", (int)x);
    return buf;
}

/* May `value` be written to variable vr now? Logs and fails otherwise. */
static int hosm_check_writable(hosm_instance *c, const char *call, fmi2ValueReference vr,
                               double value)
{
    const hosm_var *v = &HOSM_VARS[vr];
    if (v->causality == HOSM_OUTPUT) {
        hosm_error(c, call, "%s (value reference %lu) is an output: expected a parameter or an "
                   "input", v->name, (unsigned long)vr);
        return 0;
    }
    if (v->causality == HOSM_PARAMETER && c->s.parameters_fixed) {
        double now = c->s.values[vr];
        int same = value == now || (value != value && now != now);
        if (!same) {
            char b1[HOSM_REPR_SIZE], b2[HOSM_REPR_SIZE];
            hosm_error(c, call, "%s = %s: expected no change after fmi2ExitInitializationMode "
                       "(a fixed parameter; the running component uses %s)", v->name,
                       hosm_value_text(value, v->type, b1), hosm_value_text(now, v->type, b2));
            return 0;
        }
    }
    return 1;
}

#define GET_STATES (ST_INIT | ST_STEP | ST_TERMINATED | ST_ERROR)
#define SET_STATES (ST_INSTANTIATED | ST_INIT | ST_STEP)

fmi2Status fmi2GetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    size_t i;
    HOSM_ENTER("fmi2GetReal", GET_STATES);
    if (!hosm_check_refs(c, "fmi2GetReal", vr, nvr, value, HOSM_REAL)) return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = c->s.values[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    size_t i;
    HOSM_ENTER("fmi2GetInteger", GET_STATES);
    if (!hosm_check_refs(c, "fmi2GetInteger", vr, nvr, value, HOSM_INTEGER)) return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = (fmi2Integer)c->s.values[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    size_t i;
    HOSM_ENTER("fmi2GetBoolean", GET_STATES);
    if (!hosm_check_refs(c, "fmi2GetBoolean", vr, nvr, value, HOSM_BOOLEAN)) return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = c->s.values[vr[i]] != 0.0 ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    HOSM_ENTER("fmi2GetString", GET_STATES);
    (void)value;
    if (nvr > 0)
        return hosm_error(c, "fmi2GetString", "value reference %lu: this FMU has no String "
                          "variables", vr ? (unsigned long)vr[0] : 0UL);
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    size_t i;
    HOSM_ENTER("fmi2SetReal", SET_STATES);
    if (!hosm_check_refs(c, "fmi2SetReal", vr, nvr, value, HOSM_REAL)) return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (!hosm_check_writable(c, "fmi2SetReal", vr[i], value[i])) return fmi2Error;
    for (i = 0; i < nvr; i++) c->s.values[vr[i]] = value[i];
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    size_t i;
    HOSM_ENTER("fmi2SetInteger", SET_STATES);
    if (!hosm_check_refs(c, "fmi2SetInteger", vr, nvr, value, HOSM_INTEGER)) return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (!hosm_check_writable(c, "fmi2SetInteger", vr[i], (double)value[i]))
            return fmi2Error;
    for (i = 0; i < nvr; i++) c->s.values[vr[i]] = (double)value[i];
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    size_t i;
    HOSM_ENTER("fmi2SetBoolean", SET_STATES);
    if (!hosm_check_refs(c, "fmi2SetBoolean", vr, nvr, value, HOSM_BOOLEAN)) return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (!hosm_check_writable(c, "fmi2SetBoolean", vr[i], value[i] ? 1.0 : 0.0))
            return fmi2Error;
    for (i = 0; i < nvr; i++) c->s.values[vr[i]] = value[i] ? 1.0 : 0.0;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    HOSM_ENTER("fmi2SetString", SET_STATES);
    (void)value;
    if (nvr > 0)
        return hosm_error(c, "fmi2SetString", "value reference %lu: this FMU has no String "
                          "variables", vr ? (unsigned long)vr[0] : 0UL);
    return fmi2OK;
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

static const char *hosm_step_call(char *call, size_t size, double t)
{
    char b[HOSM_REPR_SIZE];
    snprintf(call, size, "fmi2DoStep at t = %s", py_repr(t, b));
    return call;
}

fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    char call[96], b1[HOSM_REPR_SIZE], b2[HOSM_REPR_SIZE];
    double t = currentCommunicationPoint, h = communicationStepSize;
    hosm_err e;
    HOSM_ENTER("fmi2DoStep", ST_STEP);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!(h > 0.0 && h < HUGE_VAL)) {
        if (h != h || isinf(h))
            return hosm_error(c, hosm_step_call(call, sizeof call, t), "communicationStepSize "
                              "= %s: expected a finite real number", py_repr(h, b2));
        return hosm_error(c, hosm_step_call(call, sizeof call, t), "communicationStepSize = "
                          "%s: expected a finite number > 0", py_repr(h, b2));
    }
    if (!hosm_isfinite(t) || fabs(t - c->s.next_time) > hosm_time_tolerance(t, c->s.next_time, h))
        return hosm_error(c, hosm_step_call(call, sizeof call, t), "currentCommunicationPoint "
                          "= %s: expected %s, the previous communication point plus its step",
                          py_repr(t, b1), py_repr(c->s.next_time, b2));
    e.failed = 0;
    model_step(&c->s.model, c->s.values, t, h, &e);
    if (e.failed) return hosm_error(c, hosm_step_call(call, sizeof call, t), "%s", e.message);
    c->s.next_time = t + h;
    c->s.last_time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component component)
{
    HOSM_ENTER("fmi2CancelStep", 0);
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component component, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    HOSM_ENTER("fmi2SetRealInputDerivatives", SET_STATES);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return hosm_error(c, "fmi2SetRealInputDerivatives", "not supported "
                      "(canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    HOSM_ENTER("fmi2GetRealOutputDerivatives", ST_STEP | ST_TERMINATED | ST_ERROR);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return hosm_error(c, "fmi2GetRealOutputDerivatives", "not supported "
                      "(maxOutputDerivativeOrder = 0)");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component component,
                                        const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    HOSM_ENTER("fmi2GetDirectionalDerivative", GET_STATES);
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return hosm_error(c, "fmi2GetDirectionalDerivative", "not supported "
                      "(providesDirectionalDerivative = false)");
}

#define STATUS_STATES (ST_STEP | ST_TERMINATED)

fmi2Status fmi2GetStatus(fmi2Component component, const fmi2StatusKind s, fmi2Status *value)
{
    HOSM_ENTER("fmi2GetStatus", STATUS_STATES);
    (void)s;
    (void)value;
    return fmi2Discard; /* fmi2DoStep never returns fmi2Pending */
}

fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real *value)
{
    HOSM_ENTER("fmi2GetRealStatus", STATUS_STATES);
    if (s != fmi2LastSuccessfulTime || value == NULL) return fmi2Discard;
    *value = c->s.last_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component component, const fmi2StatusKind s,
                                fmi2Integer *value)
{
    HOSM_ENTER("fmi2GetIntegerStatus", STATUS_STATES);
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s,
                                fmi2Boolean *value)
{
    HOSM_ENTER("fmi2GetBooleanStatus", STATUS_STATES);
    if (s != fmi2Terminated || value == NULL) return fmi2Discard;
    *value = fmi2False; /* the FMU never asks to stop the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component component, const fmi2StatusKind s,
                               fmi2String *value)
{
    HOSM_ENTER("fmi2GetStringStatus", STATUS_STATES);
    (void)s;
    (void)value;
    return fmi2Discard;
}

/* --- FMU state -------------------------------------------------------------------------------- */

#define STATE_STATES ST_ANY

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

/* Is a snapshot's content one this build can run (for bytes from outside)? */
static int hosm_snapshot_valid(const hosm_snapshot *s)
{
    int i;
    switch (s->fmi_state) {
    case ST_INSTANTIATED: case ST_INIT: case ST_STEP: case ST_TERMINATED: case ST_ERROR: break;
    default: return 0;
    }
    if (s->parameters_fixed != 0 && s->parameters_fixed != 1) return 0;
    for (i = 0; i < HOSM_N_VARS; i++) {
        double v = s->values[i];
        if (HOSM_VARS[i].type == HOSM_INTEGER &&
            !(v >= -2147483648.0 && v <= 2147483647.0 && v == floor(v))) return 0;
        if (HOSM_VARS[i].type == HOSM_BOOLEAN && v != 0.0 && v != 1.0) return 0;
    }
    if (s->parameters_fixed && !model_check(&s->model)) return 0;
    return 1;
}

fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *FMUstate)
{
    hosm_state *st;
    HOSM_ENTER("fmi2GetFMUstate", STATE_STATES);
    if (FMUstate == NULL) return hosm_error(c, "fmi2GetFMUstate", "FMUstate is NULL");
    st = *FMUstate ? hosm_find_state(c, *FMUstate) : NULL;
    if (*FMUstate != NULL && st == NULL)
        return hosm_error(c, "fmi2GetFMUstate", "FMUstate %p was not created by this instance "
                          "or was freed", *FMUstate);
    if (st == NULL) st = hosm_new_state(c);
    if (st == NULL) return hosm_error(c, "fmi2GetFMUstate", "out of memory");
    memcpy(&st->snap, &c->s, sizeof c->s);
    *FMUstate = st;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate FMUstate)
{
    hosm_state *st;
    HOSM_ENTER("fmi2SetFMUstate", STATE_STATES);
    st = FMUstate ? hosm_find_state(c, FMUstate) : NULL;
    if (st == NULL)
        return hosm_error(c, "fmi2SetFMUstate", "FMUstate %p: expected a state made by "
                          "fmi2GetFMUstate or fmi2DeSerializeFMUstate of this instance and not "
                          "freed (move a state between instances with fmi2SerializeFMUstate)",
                          FMUstate);
    memcpy(&c->s, &st->snap, sizeof c->s);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *FMUstate)
{
    hosm_state *st, **link;
    HOSM_ENTER("fmi2FreeFMUstate", STATE_STATES);
    if (FMUstate == NULL || *FMUstate == NULL) return fmi2OK;
    for (link = &c->states; (st = *link) != NULL; link = &st->next)
        if ((void *)st == *FMUstate) break;
    if (st == NULL)
        return hosm_error(c, "fmi2FreeFMUstate", "FMUstate %p was not created by this instance "
                          "or was freed already", *FMUstate);
    *link = st->next;
    st->magic = 0;
    c->release(st);
    *FMUstate = NULL;
    return fmi2OK;
}

/* Serialized form: a fixed header, then the snapshot's bytes (this build's layout). */
#define HOSM_FORMAT_VERSION 1u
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

fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate FMUstate,
                                      size_t *size)
{
    HOSM_ENTER("fmi2SerializedFMUstateSize", STATE_STATES);
    if (FMUstate == NULL || hosm_find_state(c, FMUstate) == NULL)
        return hosm_error(c, "fmi2SerializedFMUstateSize", "FMUstate %p: expected a state of "
                          "this instance", FMUstate);
    if (size == NULL) return hosm_error(c, "fmi2SerializedFMUstateSize", "size is NULL");
    *size = HOSM_SERIALIZED_SIZE;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    hosm_state *st;
    HOSM_ENTER("fmi2SerializeFMUstate", STATE_STATES);
    st = FMUstate ? hosm_find_state(c, FMUstate) : NULL;
    if (st == NULL)
        return hosm_error(c, "fmi2SerializeFMUstate", "FMUstate %p: expected a state of this "
                          "instance", FMUstate);
    if (serializedState == NULL || size < HOSM_SERIALIZED_SIZE)
        return hosm_error(c, "fmi2SerializeFMUstate", "buffer of %lu bytes: expected %lu "
                          "(fmi2SerializedFMUstateSize)", (unsigned long)size,
                          (unsigned long)HOSM_SERIALIZED_SIZE);
    hosm_header((unsigned char *)serializedState, &st->snap);
    memcpy((unsigned char *)serializedState + HOSM_HEADER_SIZE, &st->snap, sizeof st->snap);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    static const char *call = "fmi2DeSerializeFMUstate";
    const unsigned char *in = (const unsigned char *)serializedState;
    unsigned char expected[HOSM_HEADER_SIZE];
    hosm_snapshot snap;
    hosm_state *st = NULL;
    uint32_t version;
    HOSM_ENTER("fmi2DeSerializeFMUstate", STATE_STATES);
    if (FMUstate == NULL) return hosm_error(c, call, "FMUstate is NULL");
    if (*FMUstate != NULL && (st = hosm_find_state(c, *FMUstate)) == NULL)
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
                          "FMU's guid)", HOSM_GUID_FIELD - 1,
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
    return fmi2OK;
}
