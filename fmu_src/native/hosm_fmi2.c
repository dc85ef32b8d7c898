/* The FMI 2.0 co-simulation API of every native model, over the shared core (hosm_cosim.c).

   Included by all.c after variables.h and the model's model.c.

   - State machine: each fmi2 function names the states in which FMI 2.0 (section 4.2.4,
     co-simulation) allows it; a call in any other state fails with fmi2Error and logs one
     line naming the call and the state. Every fmi2Error moves the instance to the error
     state, where FMI 2.0 allows only the getters, the FMU-state functions, fmi2Reset and
     fmi2FreeInstance; the outputs read NaN there (no value may look valid after a failure).
   - Variables: one double per value reference (Integer and Boolean stored exactly).
     fmi2Set* accepts parameters (before fmi2ExitInitializationMode; after it a tunable one
     any value its model accepts, a fixed one only its current value) and inputs; an output,
     an unknown reference or another type fails.
   - A tunable parameter's new value is checked by the model at once and takes effect at
     the next fmi2DoStep. A value the model rejects returns fmi2Discard with the old value
     kept and the instance still usable: FMI 2.0.4 (section 2.1.3) says of fmi2Error that "the
     simulation cannot be continued with this FMU instance", and that fmi2SetXXX "could check
     whether the input arguments are in their validity range. If not, these functions could
     return with fmi2Discard" (the master "has to decide if the simulation run can be
     continued").
   - fmi2DoStep checks currentCommunicationPoint against the previous point plus the
     previous step (hosm_time_tolerance) and the step size (finite, > 0).
   - FMU state: one plain struct, copied; serialized behind a header with a magic, the
     format version, the model name, the build's GUID, the size and a checksum, and read back
     only when all of them match and the content is in range.
   - Never writes to stdout or stderr: all reporting goes through the host's logger
     (fmi2Error messages are logged whether or not debug logging is on). */
#include "fmi2Functions.h"

typedef struct {
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
} hosm_host;

typedef fmi2ValueReference hosm_vr;

#define HOSM_FMI "FMI 2.0"
#define HOSM_STATE_NAMES \
    {"instantiated", "initialization mode", "step complete", "terminated", "error"}
#define HOSM_TYPE_NAMES {"Real", "Integer", "Boolean"}
#define HOSM_EXIT_INIT "fmi2ExitInitializationMode"
#define HOSM_FIXED_AGAIN 1
#define HOSM_TOKEN "guid"

#include "hosm_cosim.c"

/* fmi2Integer and fmi2Boolean are C ints: the core reads them as int32_t and int */
typedef char hosm_fmi2_int_check[sizeof(fmi2Integer) == sizeof(int32_t) ? 1 : -1];

static void hosm_emit(hosm_instance *c, int status, const char *category, const char *line)
{
    /* FMI 2.0 hands the message to the logger as a printf format: escape '%'. */
    char escaped[4 * HOSM_MESSAGE_SIZE + 256];
    size_t i, k = 0;
    if (c->host.logger == NULL) return;
    for (i = 0; line[i] != '\0' && k + 2 < sizeof escaped; i++) {
        if (line[i] == '%') escaped[k++] = '%';
        escaped[k++] = line[i];
    }
    escaped[k] = '\0';
    c->host.logger(c->host.env, c->name, (fmi2Status)status, category, escaped);
}

#define HOSM_ENTER(call, states)                                                            \
    hosm_instance *c = (hosm_instance *)component;                                         \
    if (c == NULL) return fmi2Error;                                                        \
    if (!hosm_allowed(c, call, states)) return fmi2Error

/* --- life cycle ---------------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    static const char *call = "fmi2Instantiate";
    hosm_host host;
    (void)fmuResourceLocation; (void)visible;
    if (functions == NULL) return NULL;
    host.logger = functions->logger;
    host.env = functions->componentEnvironment;
    if (functions->allocateMemory == NULL || functions->freeMemory == NULL) {
        hosm_log_alone(&host, instanceName, call, "allocateMemory and freeMemory are required");
        return NULL;
    }
    if (instanceName == NULL || instanceName[0] == '\0') {
        hosm_log_alone(&host, instanceName, call, "instanceName is empty");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        hosm_log_alone(&host, instanceName, call, "fmuType is not fmi2CoSimulation (this FMU "
                       "has no model-exchange interface)");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, HOSM_GUID) != 0) {
        hosm_log_alone(&host, instanceName, call, "fmuGUID %.80s, expected %s (the "
                       "modelDescription.xml of this binary)", fmuGUID ? fmuGUID : "(null)",
                       HOSM_GUID);
        return NULL;
    }
    return hosm_new_instance(instanceName, &host, functions->allocateMemory,
                             functions->freeMemory, loggingOn != fmi2False);
}

void fmi2FreeInstance(fmi2Component component)
{
    hosm_free_instance((hosm_instance *)component);
}

fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn,
                               size_t nCategories, const fmi2String categories[])
{
    HOSM_ENTER("fmi2SetDebugLogging", ST_ANY);
    return (fmi2Status)hosm_debug_logging(c, "fmi2SetDebugLogging", loggingOn != fmi2False,
                                          nCategories, categories);
}

fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    char b[HOSM_NUM_SIZE];
    HOSM_ENTER("fmi2SetupExperiment", ST_INSTANTIATED);
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (!hosm_isfinite(startTime))
        return (fmi2Status)hosm_error(c, "fmi2SetupExperiment", "startTime = %s: expected a "
                                      "finite time", hosm_num(startTime, b));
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
    HOSM_ENTER("fmi2ExitInitializationMode", ST_INIT);
    return (fmi2Status)hosm_exit_init(c);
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

#define GET_STATES (ST_INIT | ST_STEP | ST_TERMINATED | ST_ERROR)
#define SET_STATES (ST_INSTANTIATED | ST_INIT | ST_STEP)

fmi2Status fmi2GetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    HOSM_ENTER("fmi2GetReal", GET_STATES);
    return (fmi2Status)hosm_get(c, "fmi2GetReal", vr, nvr, value, HOSM_C_DOUBLE, HOSM_REAL);
}

fmi2Status fmi2GetInteger(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    HOSM_ENTER("fmi2GetInteger", GET_STATES);
    return (fmi2Status)hosm_get(c, "fmi2GetInteger", vr, nvr, value, HOSM_C_INT32,
                                HOSM_INTEGER);
}

fmi2Status fmi2GetBoolean(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    HOSM_ENTER("fmi2GetBoolean", GET_STATES);
    return (fmi2Status)hosm_get(c, "fmi2GetBoolean", vr, nvr, value, HOSM_C_INT_BOOL,
                                HOSM_BOOLEAN);
}

fmi2Status fmi2GetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    HOSM_ENTER("fmi2GetString", GET_STATES);
    (void)value;
    return (fmi2Status)hosm_no_such_type(c, "fmi2GetString", vr, nvr, "String");
}

fmi2Status fmi2SetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    HOSM_ENTER("fmi2SetReal", SET_STATES);
    return (fmi2Status)hosm_set(c, "fmi2SetReal", vr, nvr, value, HOSM_C_DOUBLE, HOSM_REAL);
}

fmi2Status fmi2SetInteger(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    HOSM_ENTER("fmi2SetInteger", SET_STATES);
    return (fmi2Status)hosm_set(c, "fmi2SetInteger", vr, nvr, value, HOSM_C_INT32,
                                HOSM_INTEGER);
}

fmi2Status fmi2SetBoolean(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    HOSM_ENTER("fmi2SetBoolean", SET_STATES);
    return (fmi2Status)hosm_set(c, "fmi2SetBoolean", vr, nvr, value, HOSM_C_INT_BOOL,
                                HOSM_BOOLEAN);
}

fmi2Status fmi2SetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    HOSM_ENTER("fmi2SetString", SET_STATES);
    (void)value;
    return (fmi2Status)hosm_no_such_type(c, "fmi2SetString", vr, nvr, "String");
}

/* --- stepping ------------------------------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    HOSM_ENTER("fmi2DoStep", ST_STEP);
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)hosm_do_step(c, "fmi2DoStep", currentCommunicationPoint,
                                    communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component component)
{
    hosm_instance *c = (hosm_instance *)component;
    if (c == NULL) return fmi2Error;
    /* only while a step is pending, and fmi2DoStep never pends */
    return (fmi2Status)hosm_never(c, "fmi2CancelStep", "step in progress, which never happens "
                                  "here");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component component, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    hosm_instance *c = (hosm_instance *)component;
    (void)vr; (void)nvr; (void)order; (void)value;
    if (c == NULL) return fmi2Error;
    return (fmi2Status)hosm_unsupported(c, "fmi2SetRealInputDerivatives", SET_STATES,
                                        "canInterpolateInputs = false");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    hosm_instance *c = (hosm_instance *)component;
    (void)vr; (void)nvr; (void)order; (void)value;
    if (c == NULL) return fmi2Error;
    return (fmi2Status)hosm_unsupported(c, "fmi2GetRealOutputDerivatives",
                                        ST_STEP | ST_TERMINATED | ST_ERROR,
                                        "maxOutputDerivativeOrder = 0");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component component,
                                        const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    hosm_instance *c = (hosm_instance *)component;
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown;
    (void)dvUnknown;
    if (c == NULL) return fmi2Error;
    return (fmi2Status)hosm_unsupported(c, "fmi2GetDirectionalDerivative", GET_STATES,
                                        "providesDirectionalDerivative = false");
}

#define STATUS_STATES (ST_STEP | ST_TERMINATED)

/* A status this FMU cannot give: fmi2Discard ("the slave is not able to return the required
   status information"), with the reason logged when logStatusDiscard is on. */
static fmi2Status hosm_no_status(hosm_instance *c, const char *call, fmi2StatusKind s,
                                 const void *value)
{
    if (value == NULL) return (fmi2Status)hosm_discard(c, call, "value is NULL");
    return (fmi2Status)hosm_discard(c, call, "status kind %d: not provided (fmi2DoStep "
                                    "never returns fmi2Pending; fmi2GetRealStatus gives "
                                    "fmi2LastSuccessfulTime, fmi2GetBooleanStatus "
                                    "fmi2Terminated)", (int)s);
}

fmi2Status fmi2GetStatus(fmi2Component component, const fmi2StatusKind s, fmi2Status *value)
{
    HOSM_ENTER("fmi2GetStatus", STATUS_STATES);
    return hosm_no_status(c, "fmi2GetStatus", s, value);
}

fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real *value)
{
    HOSM_ENTER("fmi2GetRealStatus", STATUS_STATES);
    if (s != fmi2LastSuccessfulTime || value == NULL)
        return hosm_no_status(c, "fmi2GetRealStatus", s, value);
    *value = c->s.last_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component component, const fmi2StatusKind s,
                                fmi2Integer *value)
{
    HOSM_ENTER("fmi2GetIntegerStatus", STATUS_STATES);
    return hosm_no_status(c, "fmi2GetIntegerStatus", s, value);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s,
                                fmi2Boolean *value)
{
    HOSM_ENTER("fmi2GetBooleanStatus", STATUS_STATES);
    if (s != fmi2Terminated || value == NULL)
        return hosm_no_status(c, "fmi2GetBooleanStatus", s, value);
    *value = fmi2False; /* the FMU never asks to stop the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component component, const fmi2StatusKind s,
                               fmi2String *value)
{
    HOSM_ENTER("fmi2GetStringStatus", STATUS_STATES);
    return hosm_no_status(c, "fmi2GetStringStatus", s, (const void *)value);
}

/* --- FMU state -------------------------------------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *FMUstate)
{
    HOSM_ENTER("fmi2GetFMUstate", ST_ANY);
    return (fmi2Status)hosm_get_state(c, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate FMUstate)
{
    HOSM_ENTER("fmi2SetFMUstate", ST_ANY);
    return (fmi2Status)hosm_set_state(c, "fmi2SetFMUstate", FMUstate, "fmi2GetFMUstate or "
                                      "fmi2DeSerializeFMUstate", "fmi2SerializeFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *FMUstate)
{
    HOSM_ENTER("fmi2FreeFMUstate", ST_ANY);
    return (fmi2Status)hosm_free_state(c, "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate FMUstate,
                                      size_t *size)
{
    HOSM_ENTER("fmi2SerializedFMUstateSize", ST_ANY);
    return (fmi2Status)hosm_state_size(c, "fmi2SerializedFMUstateSize", FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    HOSM_ENTER("fmi2SerializeFMUstate", ST_ANY);
    return (fmi2Status)hosm_serialize(c, "fmi2SerializeFMUstate", FMUstate,
                                      (unsigned char *)serializedState, size,
                                      "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    HOSM_ENTER("fmi2DeSerializeFMUstate", ST_ANY);
    return (fmi2Status)hosm_deserialize(c, "fmi2DeSerializeFMUstate",
                                        (const unsigned char *)serializedState, size, FMUstate,
                                        1);
}
