/* Life-cycle driver for the native FMUs, FMI 2.0 and FMI 3.0, built with the sanitizers by
   tests/test_native_fmi.py:
       gcc -std=c99 -fsanitize=address,undefined ... -I<sources> driver.c -lm
   It includes the model's all.c (one translation unit, of either FMI version: fmi_api.h
   gives both one spelling), so it sees the generated variable table and walks, for any
   model: bad instantiation arguments, every call in a wrong state, bad value references,
   types, NULL arrays, writes to outputs and to fixed parameters, tunable parameters (new
   values take effect, rejected ones leave the instance as it was), NaN/inf inputs and step
   sizes, wrong communication points, a bad value for every parameter, every pair of
   Integer parameters at 0..3, FMU state get/set/free, serialization round trips with bitwise equal continuation, corrupt and
   truncated serialized bytes, states of another instance, long runs with float-accumulated
   and integer-nanosecond time, frees with live states, and (FMI 3.0) the functions of the
   interfaces and modes the FMU does not have, and the intermediate update (the callback once
   at the end of each step, the outputs readable there and nothing else). Every failing call
   must return Error and log
   exactly one line that starts with "<model> '<instance>': " (a rejected tunable value:
   Discard, and one line when logging is on). Prints one summary line; exit status 0 when
   every check held. */
#include "all.c"

#include "fmi_api.h"

static int failures = 0;
static int logged = 0;
static char last_message[8192];

#define CHECK(cond, what)                                                                   \
    do {                                                                                    \
        if (!(cond)) {                                                                      \
            failures++;                                                                     \
            printf("CHECK FAILED line %d: %s\n", __LINE__, what);                          \
        }                                                                                   \
    } while (0)

static void on_log(int status, const char *message)
{
    (void)status;
    snprintf(last_message, sizeof last_message, "%s", message);
    logged++;
}

/* the call failed with `status` and logged exactly `lines` lines naming the instance */
static void expect_status(status_t s, status_t status, int before, int lines, const char *what)
{
    char prefix[128];
    snprintf(prefix, sizeof prefix, "%s 'c': ", HOSM_MODEL_NAME);
    CHECK(s == status, what);
    CHECK(logged == before + lines, what);
    if (lines) CHECK(strncmp(last_message, prefix, strlen(prefix)) == 0, what);
    if (s != status || logged != before + lines ||
        (lines && strncmp(last_message, prefix, strlen(prefix)) != 0))
        printf("  (status %d, %d lines logged; last: %s)\n", (int)s, logged - before,
               last_message);
}

static void expect_error(status_t s, int before, const char *what)
{
    expect_status(s, API_ERROR, before, 1, what);
}

#define EXPECT_ERROR(call)                                                                  \
    do {                                                                                    \
        int before_ = logged;                                                               \
        expect_error((call), before_, #call);                                               \
    } while (0)

#define EXPECT_OK(call) CHECK((call) == API_OK, #call)

static comp_t make_logging(int logging_on)
{
    comp_t c = api_instantiate_as("c", HOSM_GUID, logging_on);
    CHECK(c != NULL, "instantiate");
    return c;
}

static comp_t make(void) { return make_logging(0); }

static void init(comp_t c)
{
    EXPECT_OK(api_enter_init(c, 0.0));
    EXPECT_OK(api_exit_init(c));
}

static int first_of(int causality, int type)
{
    int i;
    for (i = 0; i < HOSM_N_VARS; i++)
        if (HOSM_VARS[i].causality == causality && (type < 0 || HOSM_VARS[i].type == type))
            return i;
    return -1;
}

/* the first parameter of a type and variability (fixed or tunable) */
static int first_parameter(int type, int variability)
{
    int i;
    for (i = 0; i < HOSM_N_VARS; i++)
        if (HOSM_VARS[i].causality == HOSM_PARAMETER && HOSM_VARS[i].type == type &&
            HOSM_VARS[i].variability == variability)
            return i;
    return -1;
}

/* set every input to a smooth signal of t; a few steps; then read every output */
static void drive(comp_t c, double t0, int steps, double h, double *outputs)
{
    int k, i, n = 0;
    for (k = 0; k < steps; k++) {
        double t = t0 + k * h;
        for (i = 0; i < HOSM_N_VARS; i++)
            if (HOSM_VARS[i].causality == HOSM_INPUT) {
                vr_t vr = (vr_t)i;
                double x = 0.5 * sin(t + i);
                EXPECT_OK(api_set_real(c, &vr, 1, &x));
            }
        EXPECT_OK(api_do_step(c, t, h));
    }
    for (i = 0; i < HOSM_N_VARS; i++)
        if (HOSM_VARS[i].causality == HOSM_OUTPUT) {
            vr_t vr = (vr_t)i;
            EXPECT_OK(api_get_real(c, &vr, 1, &outputs[n++]));
        }
}

static int n_outputs(void)
{
    int i, n = 0;
    for (i = 0; i < HOSM_N_VARS; i++) n += HOSM_VARS[i].causality == HOSM_OUTPUT;
    return n;
}

/* a failed instantiation returns NULL and logs one line */
static void expect_no_instance(comp_t c, int before, const char *what)
{
    CHECK(c == NULL, what);
    CHECK(logged == before + 1, what);
}

#define EXPECT_NO_INSTANCE(call)                                                            \
    do {                                                                                    \
        int before_ = logged;                                                               \
        expect_no_instance((call), before_, #call);                                         \
    } while (0)

static void bad_instantiation(void)
{
    EXPECT_NO_INSTANCE(api_instantiate_as("c", "{wrong}", 0));
    EXPECT_NO_INSTANCE(api_instantiate_as("c", NULL, 0));
    EXPECT_NO_INSTANCE(api_instantiate_as("", HOSM_GUID, 0));
    EXPECT_NO_INSTANCE(api_instantiate_as(NULL, HOSM_GUID, 0));
#if API_FMI3
    EXPECT_NO_INSTANCE(api_instantiate_as(" \t", HOSM_GUID, 0));
    EXPECT_NO_INSTANCE(fmi3InstantiateCoSimulation("c", HOSM_GUID, "", false, false, true,
                                                   false, NULL, 0, NULL, api_logger, NULL));
    {
        fmi3ValueReference vr = 0;
        EXPECT_NO_INSTANCE(fmi3InstantiateCoSimulation("c", HOSM_GUID, "", false, false, false,
                                                       true, &vr, 1, NULL, api_logger, NULL));
    }
    EXPECT_NO_INSTANCE(fmi3InstantiateModelExchange("c", HOSM_GUID, "", false, false, NULL,
                                                    api_logger));
    EXPECT_NO_INSTANCE(fmi3InstantiateScheduledExecution("c", HOSM_GUID, "", false, false,
                                                         NULL, api_logger, NULL, NULL, NULL));
    CHECK(fmi3InstantiateCoSimulation("c", "{wrong}", "", false, false, false, false, NULL, 0,
                                      NULL, NULL, NULL) == NULL, "no logger, wrong token");
    CHECK(strcmp(fmi3GetVersion(), "3.0") == 0, "version");
#else
    {
        fmi2CallbackFunctions no_alloc = {api_logger, NULL, api_release, NULL, NULL};
        CHECK(fmi2Instantiate("c", fmi2CoSimulation, HOSM_GUID, "", NULL, 0, 0) == NULL,
              "NULL cb");
        EXPECT_NO_INSTANCE(fmi2Instantiate("c", fmi2CoSimulation, HOSM_GUID, "", &no_alloc, 0,
                                           0));
        EXPECT_NO_INSTANCE(fmi2Instantiate("c", fmi2ModelExchange, HOSM_GUID, "",
                                           &API_CALLBACKS, 0, 0));
    }
    CHECK(strcmp(fmi2GetVersion(), "2.0") == 0, "version");
    CHECK(strcmp(fmi2GetTypesPlatform(), "default") == 0, "types platform");
#endif
}

/* the calls of one version only, in wrong states and with what the FMU does not have */
static void version_states(comp_t c)
{
    vr_t vr = 0;
    double x = 0.0, t;
#if API_FMI3
    fmi3Boolean flag;
    fmi3Float64 f;
    fmi3Float32 f32 = 0.0f;
    fmi3UInt64 u64 = 0;
    size_t n;
    fmi3Int32 order = 1;
    vr_t time_vr = (vr_t)HOSM_N_VARS, in = (vr_t)first_of(HOSM_INPUT, -1);
    vr_t out = (vr_t)first_of(HOSM_OUTPUT, -1);
    /* Instantiated: Get reads the start values; time is read-only */
    EXPECT_OK(api_get_real(c, &out, 1, &x));
    EXPECT_OK(api_get_real(c, &time_vr, 1, &t));
    CHECK(t == 0.0, "time before initialization");
    EXPECT_ERROR(api_set_real(c, &time_vr, 1, &x));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(fmi3GetFloat64(c, &vr, 1, &x, 2)); /* nValues != nValueReferences */
    EXPECT_OK(api_reset(c));
    EXPECT_OK(fmi3GetFloat32(c, NULL, 0, &f32, 0));
    EXPECT_ERROR(fmi3GetFloat32(c, &vr, 1, &f32, 1));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(fmi3SetUInt64(c, &vr, 1, &u64, 1));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(fmi3EnterStepMode(c));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(fmi3EnterConfigurationMode(c));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(fmi3ExitConfigurationMode(c));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(fmi3GetNumberOfContinuousStates(c, &n));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(fmi3GetNumberOfVariableDependencies(c, 0, &n));
    EXPECT_OK(api_reset(c));
    /* Initialization Mode: stop time, tolerance */
    EXPECT_ERROR(fmi3EnterInitializationMode(c, true, -1.0, 0.0, false, 0.0));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(fmi3EnterInitializationMode(c, false, 0.0, 1.0, true, 0.5));
    EXPECT_OK(api_reset(c));
    EXPECT_OK(fmi3EnterInitializationMode(c, false, 0.0, 0.0, true, 2e-3));
    EXPECT_OK(api_exit_init(c));
    EXPECT_OK(api_do_step(c, 0.0, 1e-3));
    EXPECT_OK(api_do_step(c, 1e-3, 1e-3));         /* ends at stopTime */
    EXPECT_ERROR(api_do_step(c, 2e-3, 1e-3));      /* past it */
    EXPECT_OK(api_reset(c));
    /* Step Mode: what this FMU never does, and Get after Set */
    init(c);
    EXPECT_OK(api_get_real(c, &time_vr, 1, &t));
    EXPECT_ERROR(fmi3EnterEventMode(c));
    EXPECT_OK(api_reset(c));
    init(c);
    EXPECT_ERROR(fmi3GetClock(c, &vr, 1, &flag));
    EXPECT_OK(api_reset(c));
    init(c);
    EXPECT_ERROR(fmi3SetIntervalDecimal(c, &vr, 1, &f));
    EXPECT_OK(api_reset(c));
    init(c);
    EXPECT_ERROR(fmi3UpdateDiscreteStates(c, &flag, &flag, &flag, &flag, &flag, &f));
    EXPECT_OK(api_reset(c));
    init(c);
    EXPECT_ERROR(fmi3SetTime(c, 0.0));
    EXPECT_OK(api_reset(c));
    init(c);
    EXPECT_ERROR(fmi3GetOutputDerivatives(c, &out, 1, &order, &x, 1));
    EXPECT_OK(api_reset(c));
    init(c);
    EXPECT_ERROR(fmi3GetDirectionalDerivative(c, &out, 1, &in, 1, &x, 1, &f, 1));
    EXPECT_OK(api_reset(c));
    init(c);
    EXPECT_ERROR(fmi3ActivateModelPartition(c, 0, 0.0));
    EXPECT_OK(api_reset(c));
    init(c);
    x = 0.25;
    EXPECT_OK(api_set_real(c, &in, 1, &x));
    EXPECT_OK(api_do_step(c, 0.0, 1e-3));
    EXPECT_OK(api_get_real(c, &out, 1, &f));
    x = -0.75;
    EXPECT_OK(api_set_real(c, &in, 1, &x));
    EXPECT_OK(api_get_real(c, &out, 1, &x));  /* Get after Set: the last step's output */
    CHECK(x == f || (x != x && f != f), "a Set changes no output");
    EXPECT_OK(api_get_real(c, &time_vr, 1, &t));
    CHECK(t == 1e-3, "time after one step");
    EXPECT_ERROR(fmi3DoStep(c, 1e-3, 1e-3, true, NULL, &flag, &flag, &f));
    EXPECT_OK(api_reset(c));
#else
    fmi2Status st;
    fmi2Boolean b;
    EXPECT_ERROR(fmi2CancelStep(c));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(fmi2GetStatus(c, fmi2DoStepStatus, &st));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(api_get_real(c, &vr, 1, &x));     /* no Get in instantiated */
    EXPECT_OK(api_reset(c));
    EXPECT_OK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    EXPECT_OK(fmi2EnterInitializationMode(c));
    EXPECT_ERROR(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    EXPECT_OK(api_reset(c));
    init(c);
    EXPECT_OK(fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &t));
    EXPECT_OK(fmi2GetBooleanStatus(c, fmi2Terminated, &b));
    CHECK(t == 0.0 && b == fmi2False, "status values");
    EXPECT_ERROR(fmi2GetDirectionalDerivative(c, NULL, 0, NULL, 0, NULL, NULL));
    EXPECT_OK(api_reset(c));
    init(c);
    EXPECT_ERROR(fmi2SetRealInputDerivatives(c, NULL, 0, NULL, NULL));
    EXPECT_OK(api_reset(c));
    init(c);
    EXPECT_ERROR(fmi2GetRealOutputDerivatives(c, NULL, 0, NULL, NULL));
    EXPECT_OK(api_reset(c));
#endif
}

static void wrong_states(void)
{
    comp_t c = make();
    vr_t vr;
    double x = 0.0;
    string_t categories[2] = {"nope", "logStatusError"};
    /* instantiated */
    EXPECT_ERROR(api_do_step(c, 0.0, 1e-3));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(api_exit_init(c));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(api_terminate(c));
    EXPECT_OK(api_reset(c));
    /* initialization mode */
    EXPECT_OK(api_enter_init(c, 0.0));
    EXPECT_ERROR(api_enter_init(c, 0.0));
    EXPECT_OK(api_reset(c));
    EXPECT_OK(api_enter_init(c, 0.0));
    EXPECT_ERROR(api_do_step(c, 0.0, 1e-3));
    EXPECT_OK(api_reset(c));
    /* step complete / Step Mode */
    init(c);
    EXPECT_ERROR(api_enter_init(c, 0.0));
    EXPECT_OK(api_reset(c));
    init(c);
    EXPECT_ERROR(api_exit_init(c));
    EXPECT_OK(api_reset(c));
    version_states(c);
    /* terminated */
    init(c);
    EXPECT_OK(api_do_step(c, 0.0, 1e-3));
    EXPECT_OK(api_terminate(c));
    EXPECT_ERROR(api_do_step(c, 1e-3, 1e-3));
    EXPECT_OK(api_reset(c));
    init(c);
    EXPECT_OK(api_terminate(c));
    EXPECT_ERROR(api_terminate(c));
    /* error state: getters, reset and free only */
    vr = (vr_t)first_of(HOSM_OUTPUT, HOSM_REAL);
    EXPECT_ERROR(api_set_real(c, &vr, 1, &x));
    EXPECT_OK(api_get_real(c, &vr, 1, &x));
    EXPECT_ERROR(api_debug_logging(c, API_TRUE, 1, categories));
    EXPECT_OK(api_debug_logging(c, API_TRUE, 1, categories + 1));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(api_debug_logging(c, API_TRUE, 2, NULL));
    api_free(c);
    api_free(NULL);
    CHECK(api_do_step(NULL, 0.0, 1e-3) == API_ERROR, "NULL instance");
}

static void bad_variables(void)
{
    comp_t c = make();
    int out = first_of(HOSM_OUTPUT, HOSM_REAL);
    int real_par = first_parameter(HOSM_REAL, HOSM_FIXED);
    int int_par = first_parameter(HOSM_INTEGER, HOSM_FIXED);
    int bool_par = first_parameter(HOSM_BOOLEAN, HOSM_FIXED);
    int in = first_of(HOSM_INPUT, HOSM_REAL);
    vr_t vr, big = 999999;
    double x = 1.0;
    int_t k = 3;
    bool_t b = API_TRUE;
    string_t s = "x";
    EXPECT_ERROR(api_set_real(c, &big, 1, &x));
    EXPECT_OK(api_reset(c));
    init(c);
    EXPECT_ERROR(api_get_real(c, &big, 1, &x));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(api_set_real(c, NULL, 1, &x));
    EXPECT_OK(api_reset(c));
    vr = (vr_t)in;
    EXPECT_ERROR(api_set_real(c, &vr, 1, NULL));
    EXPECT_OK(api_reset(c));
    EXPECT_OK(api_set_real(c, NULL, 0, NULL));
    vr = (vr_t)out;
    EXPECT_ERROR(api_set_real(c, &vr, 1, &x));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(api_set_int(c, &vr, 1, &k));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(api_set_bool(c, &vr, 1, &b));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(api_set_string(c, &vr, 1, &s));
    EXPECT_OK(api_reset(c));
    init(c);
    EXPECT_ERROR(api_get_int(c, &vr, 1, &k));
    EXPECT_OK(api_reset(c));
    init(c);
    EXPECT_ERROR(api_get_bool(c, &vr, 1, &b));
    EXPECT_OK(api_reset(c));
    init(c);
    EXPECT_ERROR(api_get_string(c, &vr, 1, &s));
    EXPECT_OK(api_reset(c));
    if (real_par >= 0) {
        double now;
        vr = (vr_t)real_par;
        EXPECT_ERROR(api_set_int(c, &vr, 1, &k));
        EXPECT_OK(api_reset(c));
        init(c);
        EXPECT_OK(api_get_real(c, &vr, 1, &now));
#if API_FMI3
        EXPECT_ERROR(api_set_real(c, &vr, 1, &now)); /* no fixed parameter in Step Mode */
#else
        EXPECT_OK(api_set_real(c, &vr, 1, &now));  /* the same value: allowed */
        x = now + 1.0;
        EXPECT_ERROR(api_set_real(c, &vr, 1, &x)); /* a fixed parameter cannot change */
#endif
        EXPECT_OK(api_reset(c));
    }
    if (int_par >= 0) {
        vr = (vr_t)int_par;
        EXPECT_ERROR(api_set_real(c, &vr, 1, &x));
        EXPECT_OK(api_reset(c));
        init(c);
        k = 12345;
        EXPECT_ERROR(api_set_int(c, &vr, 1, &k));
        EXPECT_OK(api_reset(c));
    }
    if (bool_par >= 0) {
        vr = (vr_t)bool_par;
        init(c);
        b = API_TRUE;
        EXPECT_ERROR(api_set_bool(c, &vr, 1, &b));
        EXPECT_OK(api_reset(c));
    }
    api_free(c);
}

/* A run of `steps` with every input a signal of t, the tunable parameter `vr` set to
   `value` before step `at`; the outputs after the last step in out. Returns the status of
   that set. */
static status_t tuned_run(comp_t c, vr_t vr, double value, int at, int steps, double *out)
{
    status_t s;
    init(c);
    drive(c, 0.0, at, 1e-3, out);
    s = api_set_real(c, &vr, 1, &value);
    drive(c, at * 1e-3, steps - at, 1e-3, out);
    return s;
}

/* Tunable parameters: a new value the model accepts takes effect (the outputs change); one it
   rejects returns Discard, logs one line with logging on and none with it off, and leaves
   the instance as it was: the same value reads back and the run continues as without it. */
static void tunables(void)
{
    static const double odd[] = {NAN, HUGE_VAL, -HUGE_VAL, 0.0, -1.0, 1e-300, 1e300};
    double base[64], tuned[64], after[64];
    int i, j, n = n_outputs(), logging;
    for (i = 0; i < HOSM_N_VARS; i++) {
        vr_t vr = (vr_t)i;
        if (HOSM_VARS[i].variability != HOSM_TUNABLE || HOSM_VARS[i].type != HOSM_REAL)
            continue;
        for (logging = 0; logging <= 1; logging++) {
            comp_t c = make_logging(logging);
            tuned_run(c, vr, HOSM_VARS[i].start, 20, 60, base);
            EXPECT_OK(api_reset(c));
            CHECK(tuned_run(c, vr, 3.0 * HOSM_VARS[i].start + 0.5, 20, 60, tuned) == API_OK,
                  "a new tunable value");
            /* HosmController's input_gain is read by the implicit law only
               (law_discretization = 1): at the defaults (the explicit law) it has no effect by
               design (tests/test_implicit_fmu.py tunes it with the implicit law) */
            if (strcmp(HOSM_VARS[i].name, "input_gain") != 0)
                CHECK(memcmp(base, tuned, n * sizeof(double)) != 0,
                      "a tunable value has effect");
            for (j = 0; j < (int)(sizeof odd / sizeof odd[0]); j++) {
                status_t s;
                double now;
                int before;
                EXPECT_OK(api_reset(c));
                init(c);
                drive(c, 0.0, 20, 1e-3, after);
                before = logged;
                s = api_set_real(c, &vr, 1, &odd[j]);
                if (s == API_OK) continue; /* the model takes it */
                expect_status(s, API_DISCARD, before, logging, HOSM_VARS[i].name);
                drive(c, 20e-3, 40, 1e-3, after);  /* the instance goes on */
                CHECK(memcmp(base, after, n * sizeof(double)) == 0,
                      "a rejected tunable value changes nothing");
                EXPECT_OK(api_get_real(c, &vr, 1, &now));
                CHECK(now == HOSM_VARS[i].start, "a rejected tunable value keeps the old one");
            }
            api_free(c);
        }
    }
}

/* every parameter set to NaN / -1 / 0 / a huge value: exit fails with one line or runs */
static void bad_parameters(void)
{
    static const double reals[] = {NAN, HUGE_VAL, -HUGE_VAL, -1.0, 0.0, 1e300, -1e-300};
    static const int_t ints[] = {-1, 0, 1, 2, 3, 8, 9, 1000001, -2147483647 - 1};
    comp_t c = make();
    double out[64];
    int i, j;
    for (i = 0; i < HOSM_N_VARS; i++) {
        vr_t vr = (vr_t)i;
        if (HOSM_VARS[i].causality != HOSM_PARAMETER) continue;
        for (j = 0; j < (HOSM_VARS[i].type == HOSM_REAL ? 7 : HOSM_VARS[i].type == HOSM_INTEGER
                                                                    ? 9 : 2); j++) {
            status_t s;
            int before;
            EXPECT_OK(api_reset(c));
            if (HOSM_VARS[i].type == HOSM_REAL) EXPECT_OK(api_set_real(c, &vr, 1, &reals[j]));
            else if (HOSM_VARS[i].type == HOSM_INTEGER)
                EXPECT_OK(api_set_int(c, &vr, 1, &ints[j]));
            else {
                bool_t b = j ? API_TRUE : API_FALSE;
                EXPECT_OK(api_set_bool(c, &vr, 1, &b));
            }
            EXPECT_OK(api_enter_init(c, 0.0));
            before = logged;
            s = api_exit_init(c);
            if (s != API_OK) {
                expect_error(s, before, HOSM_VARS[i].name);
                continue;
            }
            /* it initialized: a few steps must either run or fail with one line */
            {
                int k;
                for (k = 0; k < 20; k++) {
                    vr_t in = (vr_t)first_of(HOSM_INPUT, -1);
                    double x = 0.3 * k;
                    EXPECT_OK(api_set_real(c, &in, 1, &x));
                    before = logged;
                    s = api_do_step(c, k * 1e-3, 1e-3);
                    if (s != API_OK) {
                        expect_error(s, before, "step with an odd parameter");
                        break;
                    }
                }
            }
        }
    }
    EXPECT_OK(api_reset(c));
    init(c);
    drive(c, 0.0, 5, 1e-3, out);
    api_free(c);
}

/* every pair of Integer parameters at 0..3 (the choices of differentiator, discretization,
   filtering_order, ... together): exit and 50 steps either run or fail with one line */
static void integer_pairs(void)
{
    comp_t c = make();
    int i, j, a, b;
    for (i = 0; i < HOSM_N_VARS; i++) {
        if (HOSM_VARS[i].causality != HOSM_PARAMETER || HOSM_VARS[i].type != HOSM_INTEGER)
            continue;
        for (j = i + 1; j < HOSM_N_VARS; j++) {
            if (HOSM_VARS[j].causality != HOSM_PARAMETER || HOSM_VARS[j].type != HOSM_INTEGER)
                continue;
            for (a = 0; a < 4; a++)
                for (b = 0; b < 4; b++) {
                    vr_t vi = (vr_t)i, vj = (vr_t)j;
                    int_t x = a, y = b;
                    status_t s;
                    int before, k;
                    EXPECT_OK(api_reset(c));
                    EXPECT_OK(api_set_int(c, &vi, 1, &x));
                    EXPECT_OK(api_set_int(c, &vj, 1, &y));
                    EXPECT_OK(api_enter_init(c, 0.0));
                    before = logged;
                    s = api_exit_init(c);
                    if (s != API_OK) {
                        expect_error(s, before, HOSM_VARS[j].name);
                        continue;
                    }
                    for (k = 0; k < 50; k++) {
                        vr_t in = (vr_t)first_of(HOSM_INPUT, -1);
                        double u = 0.3 * sin(0.7 * k) + (k % 2 ? 0.05 : -0.05);
                        EXPECT_OK(api_set_real(c, &in, 1, &u));
                        before = logged;
                        s = api_do_step(c, k * 1e-2, 1e-2);
                        if (s != API_OK) {
                            expect_error(s, before, "step with an integer pair");
                            break;
                        }
                    }
                }
        }
    }
    api_free(c);
}

static void bad_steps(void)
{
    comp_t c = make();
    vr_t in = (vr_t)first_of(HOSM_INPUT, -1);
    double x;
    int i;
    static const double bad_h[] = {0.0, -1e-3, NAN, HUGE_VAL, -HUGE_VAL};
    static const double bad_t[] = {-5.0, 1.0, 2e-3, NAN, HUGE_VAL, 1e-3 + 1e-9};
    for (i = 0; i < 5; i++) {
        init(c);
        EXPECT_ERROR(api_do_step(c, 0.0, bad_h[i]));
        EXPECT_OK(api_reset(c));
    }
    for (i = 0; i < 6; i++) {
        init(c);
        EXPECT_OK(api_do_step(c, 0.0, 1e-3));
        EXPECT_ERROR(api_do_step(c, bad_t[i], 1e-3));
        { /* error state: the outputs read NaN, the setters fail */
            vr_t o = (vr_t)first_of(HOSM_OUTPUT, -1);
            EXPECT_OK(api_get_real(c, &o, 1, &x));
            CHECK(x != x, "outputs are NaN after a failure");
            EXPECT_ERROR(api_set_real(c, &in, 1, &x));
        }
        EXPECT_OK(api_reset(c));
    }
    /* every input NaN, inf and huge */
    for (i = 0; i < HOSM_N_VARS; i++) {
        vr_t vr = (vr_t)i;
        static const double bad[] = {NAN, HUGE_VAL, -HUGE_VAL, 1e300, -1e308};
        int j;
        if (HOSM_VARS[i].causality != HOSM_INPUT) continue;
        for (j = 0; j < 5; j++) {
            int before, k;
            init(c);
            EXPECT_OK(api_set_real(c, &vr, 1, &bad[j]));
            for (k = 0; k < 5; k++) {
                status_t s;
                before = logged;
                s = api_do_step(c, k * 1e-3, 1e-3);
                if (s != API_OK) {
                    expect_error(s, before, "bad input");
                    break;
                }
            }
            EXPECT_OK(api_reset(c));
        }
    }
    api_free(c);
}

/* corrupt, truncated and out-of-range serialized bytes are rejected with one line each */
static void bad_bytes(comp_t c, const byte_t *bytes, size_t size)
{
    state_t s3 = NULL;
    byte_t *bad = (byte_t *)malloc(size);
    size_t i;
    hosm_snapshot snap;
    for (i = 0; i < size; i++) { /* every single byte flipped in turn */
        int before_ = logged;
        status_t st_;
        memcpy(bad, bytes, size);
        bad[i] = (byte_t)(bad[i] ^ 0x5a);
        s3 = NULL;
        st_ = api_deserialize(c, bad, size, &s3);
        if (st_ != API_ERROR) printf("byte %d of %d not rejected\n", (int)i, (int)size);
        expect_error(st_, before_, "corrupt byte");
        CHECK(s3 == NULL, "no state from corrupt bytes");
        EXPECT_OK(api_reset(c));
    }
    EXPECT_ERROR(api_deserialize(c, bytes, size - 1, &s3));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(api_deserialize(c, bytes, 10, &s3));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(api_deserialize(c, NULL, size, &s3));
    EXPECT_OK(api_reset(c));
    /* content out of range behind a valid checksum */
    memcpy(&snap, bytes + HOSM_HEADER_SIZE, sizeof snap);
    snap.fmi_state = 99;
    memcpy(bad, bytes, size);
    hosm_header((unsigned char *)bad, &snap);
    memcpy(bad + HOSM_HEADER_SIZE, &snap, sizeof snap);
    EXPECT_ERROR(api_deserialize(c, bad, size, &s3));
    EXPECT_OK(api_reset(c));
    memcpy(&snap, bytes + HOSM_HEADER_SIZE, sizeof snap);
    memset(&snap.model, 0x7f, sizeof snap.model); /* garbage counts and indices */
    hosm_header((unsigned char *)bad, &snap);
    memcpy(bad + HOSM_HEADER_SIZE, &snap, sizeof snap);
    if (!model_check(&snap.model)) { /* a model with indices in its state rejects it */
        EXPECT_ERROR(api_deserialize(c, bad, size, &s3));
        EXPECT_OK(api_reset(c));
    }
    free(bad);
}

static void states(void)
{
    comp_t c = make(), d = make();
    state_t s = NULL, s2 = NULL, s3 = NULL, other = NULL;
    int n = n_outputs();
    double a[64], b[64], e[64];
    size_t size = 0;
    byte_t *bytes;
    init(c);
    init(d);
    drive(c, 0.0, 50, 1e-3, a);
    EXPECT_OK(api_get_state(c, &s));
    drive(c, 0.05, 50, 1e-3, a);               /* continuation from the state */
    EXPECT_OK(api_set_state(c, s));
    drive(c, 0.05, 50, 1e-3, b);               /* the same again */
    CHECK(memcmp(a, b, n * sizeof(double)) == 0, "get/set continuation bitwise equal");
    EXPECT_OK(api_get_state(c, &s));           /* overwrite an existing state */
    EXPECT_OK(api_set_state(c, s));
    /* serialize, deserialize into the other instance, continue there */
    EXPECT_OK(api_state_size(c, s, &size));
    CHECK(size == HOSM_SERIALIZED_SIZE, "size");
    bytes = (byte_t *)malloc(size);
    EXPECT_OK(api_serialize(c, s, bytes, size));
    EXPECT_OK(api_deserialize(d, bytes, size, &s2));
    EXPECT_OK(api_set_state(d, s2));
    drive(d, 0.1, 50, 1e-3, e);
    drive(c, 0.1, 50, 1e-3, b);
    CHECK(memcmp(e, b, n * sizeof(double)) == 0, "serialize round trip bitwise equal");
    /* state of another instance, freed states, NULLs */
    EXPECT_ERROR(api_set_state(d, s));
    EXPECT_OK(api_reset(d));
    EXPECT_ERROR(api_set_state(c, NULL));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(api_get_state(c, NULL));
    EXPECT_OK(api_reset(c));
    other = s2;
    EXPECT_ERROR(api_free_state(c, &other));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(api_serialize(c, s, bytes, size - 1));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(api_serialize(c, s2, bytes, size));
    EXPECT_OK(api_reset(c));
    EXPECT_ERROR(api_state_size(c, s, NULL));
    EXPECT_OK(api_reset(c));
    other = s2;                                /* a state of another instance as the target */
#if API_FMI3
    EXPECT_OK(api_deserialize(c, bytes, size, &other)); /* an output: a new state of c */
    CHECK(other != s2 && other != NULL, "deserialize into a new state");
#else
    EXPECT_ERROR(api_deserialize(c, bytes, size, &other));
    EXPECT_OK(api_reset(c));
#endif
    bad_bytes(c, bytes, size);
    /* deserialize over an existing state of this instance, then use it */
    init(c);
    EXPECT_OK(api_deserialize(c, bytes, size, &s));
    EXPECT_OK(api_set_state(c, s));
    drive(c, 0.1, 10, 1e-3, b);
    /* a state saved in the error state restores the error state */
    EXPECT_ERROR(api_do_step(c, 5.0, 1e-3));
    EXPECT_OK(api_get_state(c, &s3));
    EXPECT_OK(api_set_state(c, s));          /* back to a good state */
    drive(c, 0.1, 10, 1e-3, e);
    CHECK(memcmp(e, b, n * sizeof(double)) == 0, "recover from error by setFMUstate");
    EXPECT_OK(api_free_state(c, &s));
    CHECK(s == NULL, "freed state pointer cleared");
    EXPECT_OK(api_free_state(c, &s));        /* NULL: nothing to do */
    free(bytes);
    api_free(c);                               /* s3 still allocated: freed with the instance */
    api_free(d);
}

#if API_FMI3
/* --- FMI 3.0 intermediate update: the callback at the end of each step ------------------- */

#define MAX_OUTPUTS 64

/* what the callback saw, and what it does: 0 reads every output; 1..7 make a call that
   Intermediate Update Mode does not allow */
static struct {
    comp_t c;
    int calls, misuse, get_status, misuse_status, misuse_lines;
    double time;
    fmi3Boolean set_requested, get_allowed, finished, can_return_early;
    double outputs[MAX_OUTPUTS];
} upd;

static void on_update(fmi3InstanceEnvironment env, fmi3Float64 time, fmi3Boolean set_requested,
                      fmi3Boolean get_allowed, fmi3Boolean finished,
                      fmi3Boolean can_return_early, fmi3Boolean *early_requested,
                      fmi3Float64 *early_time)
{
    vr_t vr[MAX_OUTPUTS];
    int i, n = 0, before = logged;
    double x = 1.0;
    (void)env;
    (void)early_time;
    upd.calls++;
    upd.time = time;
    upd.set_requested = set_requested;
    upd.get_allowed = get_allowed;
    upd.finished = finished;
    upd.can_return_early = can_return_early;
    *early_requested = false;
    for (i = 0; i < HOSM_N_VARS; i++)
        if (HOSM_VARS[i].causality == HOSM_OUTPUT) vr[n++] = (vr_t)i;
    upd.get_status = (int)api_get_real(upd.c, vr, (size_t)n, upd.outputs);
    if (upd.misuse) {
        vr_t in = (vr_t)first_of(HOSM_INPUT, -1), par = (vr_t)first_of(HOSM_PARAMETER, -1);
        fmi3FMUState state = NULL;
        status_t st = API_OK;
        switch (upd.misuse) {
        case 1: st = api_do_step(upd.c, time, 1e-3); break;
        case 2: st = api_set_real(upd.c, &in, 1, &x); break;
        case 3: st = first_of(HOSM_PARAMETER, -1) >= 0 ? api_get_real(upd.c, &par, 1, &x)
                                                       : api_get_real(upd.c, &in, 1, &x); break;
        case 4: st = api_reset(upd.c); break;
        case 5: st = fmi3GetFMUState(upd.c, &state); break;
        case 6: st = api_terminate(upd.c); break;
        default: api_free(upd.c); st = API_ERROR; break; /* refused: it logs one line */
        }
        upd.misuse_status = (int)st;
        upd.misuse_lines = logged - before;
    }
}

static comp_t make_updating(const vr_t *required, size_t n)
{
    return fmi3InstantiateCoSimulation("c", HOSM_GUID, "", false, false, false, false, required,
                                       n, NULL, api_logger, on_update);
}

static void intermediate_update(void)
{
    vr_t outputs[MAX_OUTPUTS], bad[2];
    double after[MAX_OUTPUTS], x;
    int i, n = 0, misuse;
    comp_t c;
    for (i = 0; i < HOSM_N_VARS && n < MAX_OUTPUTS; i++)
        if (HOSM_VARS[i].causality == HOSM_OUTPUT) outputs[n++] = (vr_t)i;
    /* the outputs as required variables: the callback once per step, at its end */
    memset(&upd, 0, sizeof upd);
    c = upd.c = make_updating(outputs, (size_t)n);
    CHECK(c != NULL, "instantiate with the outputs as requiredIntermediateVariables");
    init(c);
    CHECK(upd.calls == 0, "no intermediate update in initialization");
    for (i = 0; i < 5; i++) {
        EXPECT_OK(api_do_step(c, i * 1e-3, 1e-3));
        CHECK(upd.calls == i + 1, "one intermediate update per step");
        CHECK(upd.time == (i + 1) * 1e-3 || fabs(upd.time - (i + 1) * 1e-3) < 1e-15,
              "at the end of the step");
        CHECK(upd.get_status == API_OK, "outputs readable in the intermediate update");
    }
    CHECK(upd.get_allowed && upd.finished && !upd.set_requested && !upd.can_return_early,
          "the callback's flags");
    EXPECT_OK(api_get_real(c, outputs, (size_t)n, after));
    CHECK(memcmp(after, upd.outputs, (size_t)n * sizeof(double)) == 0,
          "the intermediate values are the step's outputs");
    api_free(c);
    /* every other call inside the callback: Error, one line; the step fails with its own */
    for (misuse = 1; misuse <= 7; misuse++) {
        int before;
        memset(&upd, 0, sizeof upd);
        c = upd.c = make_updating(NULL, 0);
        CHECK(c != NULL, "instantiate with a callback and no required variable");
        init(c);
        upd.misuse = misuse;
        before = logged;
        CHECK(api_do_step(c, 0.0, 1e-3) == API_ERROR, "a step whose callback misused it");
        CHECK(upd.misuse_status == API_ERROR && upd.misuse_lines == 1, "the misuse refused");
        CHECK(logged == before + 2, "one line for the refused call, one for the step");
        CHECK(strstr(last_message, "fmi3DoStep failed: the intermediateUpdate callback") != NULL,
              "the step's line");
        x = 0.0;
        EXPECT_OK(api_get_real(c, outputs, 1, &x));
        CHECK(x != x, "outputs NaN after the failed step");
        upd.misuse = 0;
        EXPECT_OK(api_reset(c));
        init(c);
        EXPECT_OK(api_do_step(c, 0.0, 1e-3));
        api_free(c);
    }
    /* required variables that are not outputs, or a NULL array */
    bad[0] = outputs[0];
    bad[1] = (vr_t)HOSM_N_VARS; /* time */
    EXPECT_NO_INSTANCE(make_updating(bad, 2));
    bad[1] = (vr_t)first_of(HOSM_INPUT, -1);
    EXPECT_NO_INSTANCE(make_updating(bad, 2));
    bad[1] = 4000000000u;
    EXPECT_NO_INSTANCE(make_updating(bad, 2));
    EXPECT_NO_INSTANCE(make_updating(NULL, 1));
    CHECK(strstr(last_message, "requiredIntermediateVariables is NULL") != NULL, "NULL list");
}
#endif

/* Long runs: float-accumulated time (t += h) and integer-nanosecond time (t = k h_ns 1e-9) */
static void long_runs(long steps)
{
    comp_t c = make();
    double t = 0.0, h = 1e-3;
    long k;
    int ok = 1;
    init(c);
    for (k = 0; k < steps && ok; k++) {
        ok = api_do_step(c, t, h) == API_OK;
        t += h;
    }
    CHECK(ok, "float-accumulated time accepted");
    api_free(c);
    c = make();
    init(c);
    ok = 1;
    for (k = 0; k < steps && ok; k++) {
        long long ns = (long long)k * 1000000LL;
        ok = api_do_step(c, (double)ns * 1e-9, 1e6 * 1e-9) == API_OK;
    }
    CHECK(ok, "integer-nanosecond time accepted");
    api_free(c);
    c = make();
    init(c);
    ok = 1;
    for (k = 0; k < steps && ok; k++) /* t = k h computed by multiplication */
        ok = api_do_step(c, (double)k * 2e-5, 2e-5) == API_OK;
    CHECK(ok, "t = k h accepted");
    api_free(c);
}

int main(int argc, char **argv)
{
    long steps = argc > 1 ? atol(argv[1]) : 1000;
    bad_instantiation();
    wrong_states();
    bad_variables();
    tunables();
    bad_parameters();
    integer_pairs();
    bad_steps();
    states();
#if API_FMI3
    intermediate_update();
#endif
    long_runs(steps);
    printf("%s (%s): %d failed checks, %d logged lines, long runs of %ld steps\n",
           HOSM_MODEL_NAME, API_NAME, failures, logged, steps);
    return failures ? 1 : 0;
}
