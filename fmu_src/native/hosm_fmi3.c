/* The FMI 3.0 co-simulation API of every native model, over the shared core (hosm_cosim.c).

   Included by the FMI 3.0 all.c after variables.h and the model's model.c (the same model.c
   as the FMI 2.0 build). Co-Simulation only: no Event Mode (hasEventMode = false), no clocks,
   no early return; tau is the communication step of fmi3DoStep.

   - State machine (FMI 3.0, sections 2.3 and 4.2): Instantiated, Initialization Mode, Step
     Mode, Terminated. Each function names the states in which the standard allows it; a
     call in any other state, a function of Model Exchange, Scheduled Execution, Event Mode,
     Configuration Mode or clocks, and an illegal argument fail with fmi3Error and one logged
     line. "If any function called in super state FMU State Settable returns fmi3Error, the
     FMU enters state Terminated": here a Terminated in which the outputs read NaN (the error
     state of hosm_cosim.c, allowed wherever Terminated is).
   - Variables: Float64, Int32 and Boolean scalars (nValues must equal nValueReferences).
     Gets are allowed from Instantiated on (start values there). Sets: parameters and inputs
     in Instantiated and Initialization Mode; inputs and tunable parameters in Step Mode;
     never an output. Section 4.2.1 says "Calling fmi3Get{VariableType} is not allowed after
     fmi3Set{VariableType} without calling fmi3DoStep in between", so that an FMU may
     compute in place. This one does not (a Set never changes an output, which keeps the
     last step's value), and it does not refuse such a Get: Ecos 0.7.2 makes that call
     right after fmi3ExitInitializationMode, and the Reference FMUs allow it too.
   - A tunable parameter's new value is checked by the model at once and takes effect at the
     next fmi3DoStep; a value the model rejects returns fmi3Discard ("the FMU is in the same
     state as before the call ... the computation may continue", section 2.2.3, whose
     examples name min/max violations), logged when logStatusDiscard is on, the old value
     kept.
   - fmi3DoStep: the checks of hosm_cosim.c (point, step size) and, when stopTimeDefined, no
     step past stopTime ("the FMU has to return fmi3Error"); eventHandlingNeeded,
     terminateSimulation and earlyReturn are always false, lastSuccessfulTime is t + h.
   - Intermediate update (providesIntermediateUpdate = true, every output intermediateUpdate =
     true), as the Reference FMUs do it: the FMU takes one internal step per fmi3DoStep, and
     when the host gave an intermediateUpdate callback it calls it once at the end of each
     successful step (intermediateUpdateTime = t + h, intermediateStepFinished and
     intermediateVariableGetAllowed true, intermediateVariableSetRequested and
     canReturnEarly false). Inside the callback the instance is in Intermediate Update Mode:
     fmi3GetFloat64/Int32/Boolean of outputs are allowed, every other call fails with
     fmi3Error and one line (and then fmi3DoStep fails too, with a line of its own).
     requiredIntermediateVariables must name outputs.
   - FMU state: as in FMI 2.0 (hosm_cosim.c), serialized with this build's instantiation
     token; fmi3DeserializeFMUState reuses *FMUState if it is this instance's, else makes a
     new state (the standard treats the argument as an output).
   - Errors are always logged (a NULL logMessage disables all logging); never writes to
     stdout or stderr. */
/* fmi3FunctionTypes.h declares the preemption callbacks as "void (*)()": clang's -Wall
   -Wextra -pedantic call that a declaration without a prototype. The standard's header is
   taken as it is. */
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wstrict-prototypes"
#endif
#include "fmi3Functions.h"
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

typedef struct {
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
    fmi3IntermediateUpdateCallback update; /* NULL: the host asked for none */
    int in_update;                         /* inside that callback, during fmi3DoStep */
} hosm_host;

typedef fmi3ValueReference hosm_vr;

#define HOSM_FMI "FMI 3.0"
#define HOSM_STATE_NAMES                                                                   \
    {"Instantiated", "Initialization Mode", "Step Mode", "Terminated",                     \
     "Terminated (after an error)"}
#define HOSM_TYPE_NAMES {"Float64", "Int32", "Boolean"}
#define HOSM_EXIT_INIT "fmi3ExitInitializationMode"
#define HOSM_FIXED_AGAIN 0
#define HOSM_TOKEN "instantiationToken"
#define HOSM_TIME_VR HOSM_N_VARS
#define HOSM_UPDATE_NAME "Intermediate Update Mode"

#include "hosm_cosim.c"

/* the core reads fmi3Int32 as int32_t and fmi3Boolean as one byte */
typedef char hosm_fmi3_bool_check[sizeof(fmi3Boolean) == 1 ? 1 : -1];

static void hosm_emit(hosm_instance *c, int status, const char *category, const char *line)
{
    if (c->host.logger != NULL) c->host.logger(c->host.env, (fmi3Status)status, category, line);
}

static void *hosm_calloc(size_t n, size_t size) { return calloc(n, size); }

static void hosm_free(void *p) { free(p); }

/* Inside the intermediateUpdate callback only the getters of outputs are allowed (even
   after an error there); the call is named by __func__. */
static int hosm_update_allows(hosm_instance *c, const char *call)
{
    static const char *const allowed[] = {"fmi3GetFloat64", "fmi3GetInt32", "fmi3GetBoolean"};
    size_t i;
    if (!c->host.in_update) return 1;
    for (i = 0; i < sizeof allowed / sizeof *allowed; i++)
        if (strcmp(call, allowed[i]) == 0) return 1;
    hosm_error(c, call, "not allowed in " HOSM_UPDATE_NAME ", inside the intermediateUpdate "
               "callback (" HOSM_FMI " allows only fmi3Get{VariableType} of the outputs there)");
    return 0;
}

#define HOSM_INSTANCE                                                                       \
    hosm_instance *c = (hosm_instance *)instance;                                          \
    if (c == NULL || !hosm_update_allows(c, __func__)) return fmi3Error

#define HOSM_ENTER(call, states)                                                            \
    HOSM_INSTANCE;                                                                          \
    if (!hosm_allowed(c, call, states)) return fmi3Error

/* Terminated is entered after any fmi3Error: wherever the standard allows Terminated, the
   error state is allowed too. */
#define ST_TERM (ST_TERMINATED | ST_ERROR)
#define GET_STATES (ST_INSTANTIATED | ST_INIT | ST_STEP | ST_TERM)
#define SET_STATES (ST_INSTANTIATED | ST_INIT | ST_STEP)

/* --- life cycle ---------------------------------------------------------------------------- */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    HOSM_ENTER("fmi3SetDebugLogging", ST_ANY);
    return (fmi3Status)hosm_debug_logging(c, "fmi3SetDebugLogging", loggingOn, nCategories,
                                          categories);
}

static int hosm_blank(const char *s)
{
    for (; *s != '\0'; s++)
        if (!strchr(" \t\r\n\v\f", *s)) return 0;
    return 1;
}

/* The index of the first entry that is not an output's value reference (the variables with
   intermediateUpdate = true), or n when all are. */
static size_t hosm_first_non_output(const fmi3ValueReference vr[], size_t n)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (vr[i] >= (fmi3ValueReference)HOSM_N_VARS || HOSM_VARS[vr[i]].causality != HOSM_OUTPUT)
            return i;
    return n;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    static const char *call = "fmi3InstantiateCoSimulation";
    hosm_host host;
    (void)resourcePath; (void)visible;
    size_t bad;
    (void)earlyReturnAllowed; /* fmi3DoStep never returns early */
    memset(&host, 0, sizeof host);
    host.logger = logMessage;
    host.env = instanceEnvironment;
    host.update = intermediateUpdate;
    if (instanceName == NULL || hosm_blank(instanceName)) {
        hosm_log_alone(&host, instanceName, call, "instanceName is empty: expected at least "
                       "one character that is not white space");
        return NULL;
    }
    if (instantiationToken == NULL || strcmp(instantiationToken, HOSM_GUID) != 0) {
        hosm_log_alone(&host, instanceName, call, "instantiationToken %.80s, expected %s (the "
                       "modelDescription.xml of this binary)",
                       instantiationToken ? instantiationToken : "(null)", HOSM_GUID);
        return NULL;
    }
    if (eventModeUsed) {
        hosm_log_alone(&host, instanceName, call, "eventModeUsed = true: this FMU has no Event "
                       "Mode (hasEventMode = false)");
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0 && requiredIntermediateVariables == NULL) {
        hosm_log_alone(&host, instanceName, call, "requiredIntermediateVariables is NULL with "
                       "nRequiredIntermediateVariables = %lu",
                       (unsigned long)nRequiredIntermediateVariables);
        return NULL;
    }
    bad = hosm_first_non_output(requiredIntermediateVariables, nRequiredIntermediateVariables);
    if (bad < nRequiredIntermediateVariables) {
        hosm_log_alone(&host, instanceName, call, "requiredIntermediateVariables[%lu] = %lu: "
                       "expected the value reference of an output (the variables with "
                       "intermediateUpdate = true)", (unsigned long)bad,
                       (unsigned long)requiredIntermediateVariables[bad]);
        return NULL;
    }
    return hosm_new_instance(instanceName, &host, hosm_calloc, hosm_free, loggingOn);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName,
                                          fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    hosm_host host;
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    memset(&host, 0, sizeof host);
    host.logger = logMessage;
    host.env = instanceEnvironment;
    hosm_log_alone(&host, instanceName, "fmi3InstantiateModelExchange", "this FMU has no "
                   "Model Exchange interface (Co-Simulation only)");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    hosm_host host;
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    memset(&host, 0, sizeof host);
    host.logger = logMessage;
    host.env = instanceEnvironment;
    hosm_log_alone(&host, instanceName, "fmi3InstantiateScheduledExecution", "this FMU has no "
                   "Scheduled Execution interface (Co-Simulation only)");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    hosm_instance *c = (hosm_instance *)instance;
    if (c != NULL && !hosm_update_allows(c, "fmi3FreeInstance")) return; /* in fmi3DoStep */
    hosm_free_instance(c);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    static const char *call = "fmi3EnterInitializationMode";
    char b1[HOSM_NUM_SIZE], b2[HOSM_NUM_SIZE];
    HOSM_ENTER(call, ST_INSTANTIATED);
    if (!hosm_isfinite(startTime))
        return (fmi3Status)hosm_error(c, call, "startTime = %s: expected a finite time",
                                      hosm_num(startTime, b1));
    if (toleranceDefined && !(tolerance > 0.0 && tolerance < HUGE_VAL))
        return (fmi3Status)hosm_error(c, call, "tolerance = %s: expected a finite number > 0",
                                      hosm_num(tolerance, b1));
    if (stopTimeDefined && !(stopTime >= startTime && stopTime < HUGE_VAL))
        return (fmi3Status)hosm_error(c, call, "stopTime = %s: expected a finite time >= "
                                      "startTime = %s", hosm_num(stopTime, b1),
                                      hosm_num(startTime, b2));
    c->s.start_time = startTime;
    c->s.stop_defined = stopTimeDefined ? 1 : 0;
    c->s.stop_time = stopTimeDefined ? stopTime : 0.0;
    c->s.fmi_state = ST_INIT;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    HOSM_ENTER("fmi3ExitInitializationMode", ST_INIT);
    return (fmi3Status)hosm_exit_init(c);
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    HOSM_INSTANCE;
    return (fmi3Status)hosm_never(c, "fmi3EnterEventMode", "Step Mode of an instance with "
                                  "eventModeUsed = true, which this FMU (hasEventMode = false) "
                                  "never has");
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    HOSM_ENTER("fmi3Terminate", ST_STEP);
    c->s.fmi_state = ST_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    HOSM_ENTER("fmi3Reset", ST_ANY);
    hosm_defaults(c);
    return fmi3OK;
}

/* --- variables ------------------------------------------------------------------------------ */

/* The checks every getter and setter shares: the state, and nValues of scalars. */
static int hosm_access(hosm_instance *c, const char *call, int states, size_t nvr,
                       size_t nValues)
{
    if (!hosm_allowed(c, call, states)) return 0;
    if (nValues != nvr) {
        hosm_error(c, call, "nValues = %lu: expected %lu, nValueReferences (every variable is "
                   "a scalar)", (unsigned long)nValues, (unsigned long)nvr);
        return 0;
    }
    return 1;
}

/* In Intermediate Update Mode only the outputs (intermediateUpdate = true) may be read. */
static int hosm_update_refs(hosm_instance *c, const char *call, const fmi3ValueReference vr[],
                            size_t n)
{
    size_t i;
    if (!c->host.in_update || vr == NULL) return 1;
    for (i = 0; i < n; i++)
        if (vr[i] <= (fmi3ValueReference)HOSM_N_VARS && hosm_first_non_output(vr + i, 1) == 0) {
            hosm_error(c, call, "value reference %lu: not an output, and in " HOSM_UPDATE_NAME
                       " only the outputs (intermediateUpdate = true) may be read",
                       (unsigned long)vr[i]);
            return 0;
        }
    return 1;
}

#define HOSM_GET(T, ctype, type)                                                           \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                          size_t nValueReferences, fmi3##T values[], size_t nValues)      \
    {                                                                                      \
        HOSM_INSTANCE;                                                                     \
        if (!hosm_access(c, "fmi3Get" #T, GET_STATES | ST_UPDATE, nValueReferences,        \
                         nValues) ||                                                       \
            !hosm_update_refs(c, "fmi3Get" #T, valueReferences, nValueReferences))         \
            return fmi3Error;                                                              \
        return (fmi3Status)hosm_get(c, "fmi3Get" #T, valueReferences, nValueReferences,    \
                                    values, ctype, type);                                  \
    }

#define HOSM_SET(T, ctype, type)                                                           \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                          size_t nValueReferences, const fmi3##T values[], size_t nValues) \
    {                                                                                      \
        HOSM_INSTANCE;                                                                     \
        if (!hosm_access(c, "fmi3Set" #T, SET_STATES, nValueReferences, nValues))      \
            return fmi3Error;                                                              \
        return (fmi3Status)hosm_set(c, "fmi3Set" #T, valueReferences, nValueReferences,    \
                                    values, ctype, type);                                  \
    }

HOSM_GET(Float64, HOSM_C_DOUBLE, HOSM_REAL)
HOSM_GET(Int32, HOSM_C_INT32, HOSM_INTEGER)
HOSM_GET(Boolean, HOSM_C_BOOL, HOSM_BOOLEAN)
HOSM_SET(Float64, HOSM_C_DOUBLE, HOSM_REAL)
HOSM_SET(Int32, HOSM_C_INT32, HOSM_INTEGER)
HOSM_SET(Boolean, HOSM_C_BOOL, HOSM_BOOLEAN)

/* The types this FMU has no variable of: any value reference is an error. */
#define HOSM_GET_NONE(T)                                                                   \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                          size_t nValueReferences, fmi3##T values[], size_t nValues)      \
    {                                                                                      \
        HOSM_INSTANCE;                                                                     \
        (void)values;                                                                      \
        if (!hosm_access(c, "fmi3Get" #T, GET_STATES, nValueReferences, nValues))      \
            return fmi3Error;                                                              \
        return (fmi3Status)hosm_no_such_type(c, "fmi3Get" #T, valueReferences,             \
                                             nValueReferences, #T);                        \
    }

#define HOSM_SET_NONE(T)                                                                   \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                          size_t nValueReferences, const fmi3##T values[], size_t nValues) \
    {                                                                                      \
        HOSM_INSTANCE;                                                                     \
        (void)values;                                                                      \
        if (!hosm_access(c, "fmi3Set" #T, SET_STATES, nValueReferences, nValues))      \
            return fmi3Error;                                                              \
        return (fmi3Status)hosm_no_such_type(c, "fmi3Set" #T, valueReferences,             \
                                             nValueReferences, #T);                        \
    }

HOSM_GET_NONE(Float32)
HOSM_GET_NONE(Int8)
HOSM_GET_NONE(UInt8)
HOSM_GET_NONE(Int16)
HOSM_GET_NONE(UInt16)
HOSM_GET_NONE(UInt32)
HOSM_GET_NONE(Int64)
HOSM_GET_NONE(UInt64)
HOSM_GET_NONE(String)
HOSM_SET_NONE(Float32)
HOSM_SET_NONE(Int8)
HOSM_SET_NONE(UInt8)
HOSM_SET_NONE(Int16)
HOSM_SET_NONE(UInt16)
HOSM_SET_NONE(UInt32)
HOSM_SET_NONE(Int64)
HOSM_SET_NONE(UInt64)
HOSM_SET_NONE(String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues)
{
    HOSM_INSTANCE;
    (void)valueSizes; (void)values;
    if (!hosm_access(c, "fmi3GetBinary", GET_STATES, nValueReferences, nValues))
        return fmi3Error;
    return (fmi3Status)hosm_no_such_type(c, "fmi3GetBinary", valueReferences, nValueReferences,
                                         "Binary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    HOSM_INSTANCE;
    (void)valueSizes; (void)values;
    if (!hosm_access(c, "fmi3SetBinary", SET_STATES, nValueReferences, nValues))
        return fmi3Error;
    return (fmi3Status)hosm_no_such_type(c, "fmi3SetBinary", valueReferences, nValueReferences,
                                         "Binary");
}

/* --- what this FMU never does: clocks, Event, Configuration and Model Exchange modes ------- */

#define HOSM_NO_CLOCKS "Event Mode, for the clocks of an FMU; this one has none"

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[])
{
    HOSM_INSTANCE;
    (void)valueReferences; (void)nValueReferences; (void)values;
    return (fmi3Status)hosm_never(c, "fmi3GetClock", HOSM_NO_CLOCKS);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[])
{
    HOSM_INSTANCE;
    (void)valueReferences; (void)nValueReferences; (void)values;
    return (fmi3Status)hosm_never(c, "fmi3SetClock", HOSM_NO_CLOCKS);
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance,
                                  const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    HOSM_INSTANCE;
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    return (fmi3Status)hosm_never(c, "fmi3GetIntervalDecimal", HOSM_NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    HOSM_INSTANCE;
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    (void)qualifiers;
    return (fmi3Status)hosm_never(c, "fmi3GetIntervalFraction", HOSM_NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    HOSM_INSTANCE;
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return (fmi3Status)hosm_never(c, "fmi3GetShiftDecimal", HOSM_NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    HOSM_INSTANCE;
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return (fmi3Status)hosm_never(c, "fmi3GetShiftFraction", HOSM_NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance,
                                  const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    HOSM_INSTANCE;
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    return (fmi3Status)hosm_never(c, "fmi3SetIntervalDecimal", HOSM_NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    HOSM_INSTANCE;
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return (fmi3Status)hosm_never(c, "fmi3SetIntervalFraction", HOSM_NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    HOSM_INSTANCE;
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return (fmi3Status)hosm_never(c, "fmi3SetShiftDecimal", HOSM_NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    HOSM_INSTANCE;
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return (fmi3Status)hosm_never(c, "fmi3SetShiftFraction", HOSM_NO_CLOCKS);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    HOSM_INSTANCE;
    return (fmi3Status)hosm_never(c, "fmi3EvaluateDiscreteStates", "Event Mode of an FMU with "
                                  "providesEvaluateDiscreteStates = true; this one has false");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    HOSM_INSTANCE;
    (void)discreteStatesNeedUpdate; (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged; (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined; (void)nextEventTime;
    return (fmi3Status)hosm_never(c, "fmi3UpdateDiscreteStates", "Event Mode, which this FMU "
                                  "(hasEventMode = false) never enters");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    HOSM_INSTANCE;
    return (fmi3Status)hosm_never(c, "fmi3EnterConfigurationMode", "Instantiated or Step Mode "
                                  "of an FMU with structural parameters; this one has none");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    HOSM_INSTANCE;
    return (fmi3Status)hosm_never(c, "fmi3ExitConfigurationMode", "Configuration Mode and "
                                  "Reconfiguration Mode, which this FMU never enters");
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    HOSM_INSTANCE;
    return (fmi3Status)hosm_never(c, "fmi3EnterStepMode", "Event Mode, which this FMU "
                                  "(hasEventMode = false) never enters; "
                                  "fmi3ExitInitializationMode leads to Step Mode");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    HOSM_INSTANCE;
    (void)clockReference; (void)activationTime;
    return (fmi3Status)hosm_never(c, "fmi3ActivateModelPartition", "Clock Activation Mode of "
                                  "Scheduled Execution, which this FMU does not have");
}

/* Model Exchange only: "Not allowed in Co-Simulation" */
#define HOSM_ME_ONLY "Model Exchange, which this FMU does not have"

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    HOSM_INSTANCE;
    return (fmi3Status)hosm_never(c, "fmi3EnterContinuousTimeMode", HOSM_ME_ONLY);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    HOSM_INSTANCE;
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return (fmi3Status)hosm_never(c, "fmi3CompletedIntegratorStep", HOSM_ME_ONLY);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    HOSM_INSTANCE;
    (void)time;
    return (fmi3Status)hosm_never(c, "fmi3SetTime", HOSM_ME_ONLY);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    HOSM_INSTANCE;
    (void)continuousStates; (void)nContinuousStates;
    return (fmi3Status)hosm_never(c, "fmi3SetContinuousStates", HOSM_ME_ONLY);
}

#define HOSM_ME_ARRAY(F)                                                                   \
    fmi3Status fmi3##F(fmi3Instance instance, fmi3Float64 values[], size_t n)              \
    {                                                                                      \
        HOSM_INSTANCE;                                                                     \
        (void)values;                                                                      \
        (void)n;                                                                           \
        return (fmi3Status)hosm_never(c, "fmi3" #F, HOSM_ME_ONLY);                         \
    }

HOSM_ME_ARRAY(GetContinuousStateDerivatives)
HOSM_ME_ARRAY(GetEventIndicators)
HOSM_ME_ARRAY(GetContinuousStates)
HOSM_ME_ARRAY(GetNominalsOfContinuousStates)

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    HOSM_INSTANCE;
    (void)nEventIndicators;
    return (fmi3Status)hosm_never(c, "fmi3GetNumberOfEventIndicators", HOSM_ME_ONLY);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    HOSM_INSTANCE;
    (void)nContinuousStates;
    return (fmi3Status)hosm_never(c, "fmi3GetNumberOfContinuousStates", HOSM_ME_ONLY);
}

/* --- what this FMU does not provide (capability flags) ------------------------------------ */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    HOSM_INSTANCE;
    (void)valueReference; (void)nDependencies;
    return (fmi3Status)hosm_unsupported(c, "fmi3GetNumberOfVariableDependencies", ST_ANY,
                                        "providesPerElementDependencies = false");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    HOSM_INSTANCE;
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
    return (fmi3Status)hosm_unsupported(c, "fmi3GetVariableDependencies", ST_ANY,
                                        "providesPerElementDependencies = false");
}

#define DERIVATIVE_STATES (ST_INIT | ST_STEP | ST_TERM)

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance,
                                        const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    HOSM_INSTANCE;
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return (fmi3Status)hosm_unsupported(c, "fmi3GetDirectionalDerivative", DERIVATIVE_STATES,
                                        "providesDirectionalDerivatives = false");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    HOSM_INSTANCE;
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return (fmi3Status)hosm_unsupported(c, "fmi3GetAdjointDerivative", DERIVATIVE_STATES,
                                        "providesAdjointDerivatives = false");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                    const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues)
{
    HOSM_INSTANCE;
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    return (fmi3Status)hosm_unsupported(c, "fmi3GetOutputDerivatives", ST_STEP | ST_TERM,
                                        "maxOutputDerivativeOrder = 0");
}

/* --- stepping ------------------------------------------------------------------------------- */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    int status;
    HOSM_ENTER("fmi3DoStep", ST_STEP);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (eventHandlingNeeded == NULL || terminateSimulation == NULL || earlyReturn == NULL ||
        lastSuccessfulTime == NULL)
        return (fmi3Status)hosm_error(c, "fmi3DoStep", "eventHandlingNeeded, "
                                      "terminateSimulation, earlyReturn and lastSuccessfulTime "
                                      "must not be NULL");
    status = hosm_do_step(c, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    if (status == HOSM_OK && c->host.update != NULL) {
        fmi3Boolean early_requested = fmi3False;
        fmi3Float64 early_time = c->s.last_time;
        c->s.fmi_state = ST_UPDATE;
        c->host.in_update = 1;
        c->host.update(c->host.env, c->s.last_time, fmi3False, fmi3True, fmi3True, fmi3False,
                       &early_requested, &early_time);
        c->host.in_update = 0;
        if (c->s.fmi_state == ST_UPDATE)
            c->s.fmi_state = ST_STEP;
        else /* a call the mode does not allow (logged): this step fails too */
            status = hosm_error(c, "fmi3DoStep", "the intermediateUpdate callback made a call "
                                "that " HOSM_UPDATE_NAME " does not allow (logged before)");
    }
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = c->s.last_time;
    return (fmi3Status)status;
}

/* --- FMU state -------------------------------------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    HOSM_ENTER("fmi3GetFMUState", ST_ANY);
    return (fmi3Status)hosm_get_state(c, "fmi3GetFMUState", FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    HOSM_ENTER("fmi3SetFMUState", ST_ANY);
    return (fmi3Status)hosm_set_state(c, "fmi3SetFMUState", FMUState, "fmi3GetFMUState or "
                                      "fmi3DeserializeFMUState", "fmi3SerializeFMUState");
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    HOSM_ENTER("fmi3FreeFMUState", ST_ANY);
    return (fmi3Status)hosm_free_state(c, "fmi3FreeFMUState", FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    HOSM_ENTER("fmi3SerializedFMUStateSize", ST_ANY);
    return (fmi3Status)hosm_state_size(c, "fmi3SerializedFMUStateSize", FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size)
{
    HOSM_ENTER("fmi3SerializeFMUState", ST_ANY);
    return (fmi3Status)hosm_serialize(c, "fmi3SerializeFMUState", FMUState, serializedState,
                                      size, "fmi3SerializedFMUStateSize");
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState)
{
    HOSM_ENTER("fmi3DeserializeFMUState", ST_ANY);
    return (fmi3Status)hosm_deserialize(c, "fmi3DeserializeFMUState", serializedState, size,
                                        FMUState, 0);
}
