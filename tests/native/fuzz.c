/* Random call sequences against a native FMU's FMI API (FMI 2.0 or 3.0), beside the path
   walk of driver.c. Built with the model's all.c by tests/test_native_fmi.py, under
   AddressSanitizer and UndefinedBehaviorSanitizer:
       gcc -std=c99 -fsanitize=address,undefined ... -I<sources> fuzz.c -lm
       ./fuzz SEQUENCES [SEED]

   Each sequence (seeded: sequence k of seed s draws from splitmix64(s, k)) works on two
   instance slots and makes 10 to 80 calls drawn from every function of the version, in
   whatever state the instances are: instantiation with good and bad arguments (FMI 3.0: with
   an intermediateUpdate callback that reads outputs and sometimes misuses the mode), the life
   cycle, doStep at the expected point or not, get/set with valid, unknown, other-type and
   output value references, NaN, infinities, huge and subnormal values, out-of-range
   integers, NULL arrays, 0..8 references, tunable parameters (valid and rejected values),
   debug logging, FMU states (own, another instance's, freed, bogus pointers),
   serialization with intact, flipped, truncated and foreign bytes, and the functions of
   what the FMU does not have. Most calls keep the sequence moving (the expected
   communication point, a step of 1e-3 s), so the runs also reach deep into Step Mode.

   The checks, on every call: a call that returns OK logs nothing; one that returns Error
   logs exactly one line naming the model (and, on an instance, "'<instance>': <call>
   failed: "); Discard logs one such line when the instance's debug logging is on and none
   when it is off (FMI 3.0: no message but errors when logging is off); after an Error, the
   instance's outputs read NaN. A call on no instance (NULL) returns Error and logs nothing.
   Prints the counts: sequences, calls, rejections (Error, Discard) and logged lines; exit
   status 0 when every check held (the sanitizers abort on any report). */
#include "all.c"

#include "fmi_api.h"

#define SLOTS 2
#define MAX_REFS 8
#define MAX_STATES 6

static long failures = 0, calls = 0, errors = 0, discards = 0, null_calls = 0, lines = 0;
static int call_lines = 0;
static char first_line[4096];

static void on_log(int status, const char *message)
{
    (void)status;
    if (call_lines == 0) snprintf(first_line, sizeof first_line, "%s", message);
    call_lines++;
    lines++;
}

/* --- the generator: splitmix64 ------------------------------------------------------------ */

static uint64_t rng_state;

static uint64_t next_u64(void)
{
    uint64_t z = (rng_state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

static int below(int n) { return (int)(next_u64() % (uint64_t)n); }
static int chance(int percent) { return below(100) < percent; }

static double uniform(double lo, double hi)
{
    return lo + (hi - lo) * ((double)(next_u64() >> 11) / 9007199254740992.0);
}

static double odd_real(void)
{
    static const double pool[] = {0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 1e-3, -1e-3, 1e300, -1e300,
                                  1e308, DBL_MAX, -DBL_MAX, DBL_MIN, 4.9e-324, 1e-300,
                                  NAN, HUGE_VAL, -HUGE_VAL, 3.0, 7.0, 1e6, -1e6};
    return chance(30) ? uniform(-10.0, 10.0) : pool[below((int)(sizeof pool / sizeof *pool))];
}

static int32_t odd_int(void)
{
    static const int32_t pool[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, -1, -2, 100, 1000001,
                                   2147483647, -2147483647 - 1};
    return chance(20) ? (int32_t)next_u64() : pool[below((int)(sizeof pool / sizeof *pool))];
}

/* a value reference: usually a variable of the model, sometimes time (FMI 3.0), past the
   table or any 32-bit number */
static vr_t odd_ref(void)
{
    int k = below(100);
    if (k < 80) return (vr_t)below(HOSM_N_VARS);
    if (k < 88) return (vr_t)(HOSM_N_VARS + below(3));
    return (vr_t)next_u64();
}

/* a reference of a variable of `type` (any causality) if there is one */
static vr_t ref_of(int type)
{
    int i, tries;
    for (tries = 0; tries < 16; tries++) {
        i = below(HOSM_N_VARS);
        if (HOSM_VARS[i].type == type) return (vr_t)i;
    }
    return odd_ref();
}

/* --- the instances and their states -------------------------------------------------------- */

typedef struct {
    comp_t c;
    int logging;                 /* the debug logging of logStatusDiscard, as the FMU has it */
    double start;
    state_t states[MAX_STATES];  /* own (live or freed), and bogus pointers */
} slot_t;

static slot_t slots[SLOTS];
static byte_t *blob;             /* the last serialized state of any instance */
static size_t blob_size;
static slot_t *current;          /* the slot of the call being made (the callback's instance) */
static int in_update = 0;        /* inside the intermediateUpdate callback */
static int update_failed = 0;    /* a call in the callback was refused: the step must fail */
#if API_FMI3
static long updates = 0, misused_updates = 0;
#endif

static void clear_slot(slot_t *s)
{
    memset(s, 0, sizeof *s);
}

/* One call made, its status and the lines it logged checked. `instance` is 0 for the
   calls on no instance (instantiation): then the line starts with "<model>: ". */
static void check(const char *what, int status, comp_t c, int logging, int instance)
{
    char prefix[256];
    calls++;
    if (instance && c == NULL) {
        null_calls++;
        if (status != API_ERROR || call_lines != 0) {
            failures++;
            printf("FAILED %s on NULL: status %d, %d lines\n", what, status, call_lines);
        }
        return;
    }
    if (status == API_ERROR) errors++;
    if (status == API_DISCARD) discards++;
    if (!in_update && update_failed) {
        update_failed = 0;
        if (status != API_ERROR) {
            failures++;
            printf("FAILED %s: status %d after a refused call in its intermediate update\n",
                   what, status);
        }
    }
    {
        int want = status == API_OK ? 0 : status == API_ERROR ? 1 : logging ? 1 : 0;
        if (status != API_OK && status != API_ERROR && status != API_DISCARD) {
            failures++;
            printf("FAILED %s: status %d\n", what, status);
        }
        if (call_lines != want) {
            failures++;
            printf("FAILED %s: status %d logged %d lines, expected %d (%s)\n", what, status,
                   call_lines, want, first_line);
        }
    }
    if (call_lines > 0) {
        if (instance)
            snprintf(prefix, sizeof prefix, "%s '%s': ", HOSM_MODEL_NAME,
                     ((hosm_instance *)c)->name);
        else
            snprintf(prefix, sizeof prefix, "%s: ", HOSM_MODEL_NAME);
        if (strncmp(first_line, prefix, strlen(prefix)) != 0 || !strstr(first_line, " failed: ")) {
            failures++;
            printf("FAILED %s: line %s\n", what, first_line);
        }
    }
}

#define CALL(what, slot, expr)                                                              \
    do {                                                                                    \
        int st_;                                                                            \
        call_lines = 0;                                                                     \
        st_ = (int)(expr);                                                                  \
        check(what, st_, (slot)->c, (slot)->logging, 1);                                    \
        after_call(slot, st_);                                                              \
    } while (0)

/* after an Error the outputs read NaN (and the Get is allowed) */
static void after_call(slot_t *s, int status)
{
    vr_t out;
    double x = 0.0;
    int i;
    if (status != API_ERROR || s->c == NULL || !chance(25)) return;
    for (i = 0; i < HOSM_N_VARS && HOSM_VARS[i].causality != HOSM_OUTPUT; i++) {}
    if (i == HOSM_N_VARS) return;
    out = (vr_t)i;
    call_lines = 0;
    calls++;
    if (api_get_real(s->c, &out, 1, &x) != API_OK || call_lines != 0 || x == x) {
        failures++;
        printf("FAILED: outputs after an error: status, %d lines, %g\n", call_lines, x);
    }
}

static const char *odd_name(void)
{
    static const char *const names[] = {"c", "instance_1", "", " ", "a%sb%d", "#1#"};
    return chance(85) ? names[below(2)] : names[below(6)];
}

#if API_FMI3
/* The intermediateUpdate callback: reads outputs (allowed); in one update of ten it may make
   a call that Intermediate Update Mode does not allow (Error, one line; the step then fails
   too). The lines logged here are checked here, and not counted for the step. */
static void on_update(fmi3InstanceEnvironment env, fmi3Float64 time, fmi3Boolean set_requested,
                      fmi3Boolean get_allowed, fmi3Boolean finished,
                      fmi3Boolean can_return_early, fmi3Boolean *early_requested,
                      fmi3Float64 *early_time)
{
    slot_t *s = current;
    int saved_lines = call_lines, k, n = 1 + below(3), misuse = chance(10);
    char saved_first[sizeof first_line];
    (void)env; (void)early_time;
    *early_requested = false;
    if (s == NULL || s->c == NULL || set_requested || !get_allowed || !finished ||
        can_return_early || !(time == time)) {
        failures++;
        printf("FAILED intermediate update: flags %d %d %d %d, time %g\n", set_requested,
               get_allowed, finished, can_return_early, time);
        return;
    }
    memcpy(saved_first, first_line, sizeof saved_first);
    updates++;
    in_update = 1;
    for (k = 0; k < n; k++) {
        vr_t vr = (vr_t)below(HOSM_N_VARS);
        real_t x = 0.0;
        fmi3FMUState state = NULL;
        int st;
        call_lines = 0;
        while (!misuse && HOSM_VARS[vr].causality != HOSM_OUTPUT) /* most updates: outputs */
            vr = (vr_t)((vr + 1) % HOSM_N_VARS);
        if (HOSM_VARS[vr].causality == HOSM_OUTPUT && (!misuse || chance(75))) {
            st = (int)api_get_real(s->c, &vr, 1, &x);
            check("GetReal (output, in the intermediate update)", st, s->c, s->logging, 1);
            if (st != API_OK) {
                failures++;
                printf("FAILED GetReal of an output in the intermediate update: %d\n", st);
            }
            continue;
        }
        switch (below(8)) {
        case 0: st = (int)api_get_real(s->c, &vr, 1, &x); break; /* vr: not an output */
        case 1: st = (int)api_set_real(s->c, &vr, 1, &x); break;
        case 2: st = (int)api_do_step(s->c, time, 1e-3); break;
        case 3: st = (int)api_reset(s->c); break;
        case 4: st = (int)fmi3GetFMUState(s->c, &state); break;
        case 5: st = (int)api_terminate(s->c); break;
        case 6: st = (int)fmi3EnterEventMode(s->c); break;
        default: api_free(s->c); st = API_ERROR; break; /* refused: the instance lives on */
        }
        if (HOSM_VARS[vr].causality == HOSM_OUTPUT && st == API_OK && call_lines == 0)
            continue; /* case 0 drew an output after all */
        check("a call in the intermediate update", st, s->c, s->logging, 1);
        if (st != API_ERROR) {
            failures++;
            printf("FAILED: a call in the intermediate update returned %d\n", st);
        }
        misused_updates += !update_failed;
        update_failed = 1;
    }
    in_update = 0;
    call_lines = saved_lines;
    memcpy(first_line, saved_first, sizeof saved_first);
}

/* requiredIntermediateVariables: some outputs, or (rarely) anything */
static size_t required_refs(vr_t *vr, int *bad)
{
    size_t n = (size_t)below(4), i;
    *bad = 0;
    for (i = 0; i < n; i++) {
        vr[i] = chance(90) ? ref_of(HOSM_REAL) : odd_ref();
        if (vr[i] >= (vr_t)HOSM_N_VARS || HOSM_VARS[vr[i]].causality != HOSM_OUTPUT) *bad = 1;
    }
    return n;
}
#endif

static void do_instantiate(slot_t *s)
{
    const char *name = odd_name(), *token = chance(90) ? HOSM_GUID : chance(50) ? "{x}" : NULL;
    int logging = below(2), bad_required = 0;
    comp_t c;
    (void)bad_required; /* FMI 3.0 only */
    if (s->c != NULL) api_free(s->c);
    clear_slot(s);
    call_lines = 0;
#if API_FMI3
    {
        vr_t req = 0, required[4];
        int k = below(100);
        if (k < 60)
            c = fmi3InstantiateCoSimulation(name, token, "/tmp/", chance(10), logging,
                                            false, chance(50), NULL, 0, NULL, api_logger,
                                            NULL);
        else if (k < 90) { /* with the intermediate update */
            size_t n = required_refs(required, &bad_required);
            c = fmi3InstantiateCoSimulation(name, token, "/tmp/", false, logging, false,
                                            chance(50), chance(5) && n ? NULL : required, n,
                                            NULL, api_logger, on_update);
            if (c != NULL && bad_required) {
                failures++;
                printf("FAILED instantiate accepted a required variable that is no output\n");
            }
        }
        else if (k < 94)
            c = fmi3InstantiateCoSimulation(name, token, NULL, false, logging, true, false,
                                            &req, 1, NULL, api_logger, NULL);
        else if (k < 97)
            c = fmi3InstantiateModelExchange(name, token, "", false, logging, NULL,
                                             api_logger);
        else
            c = fmi3InstantiateScheduledExecution(name, token, "", false, logging, NULL,
                                                  api_logger, NULL, NULL, NULL);
    }
#else
    c = fmi2Instantiate(name, chance(95) ? fmi2CoSimulation : fmi2ModelExchange, token, "",
                        &API_CALLBACKS, fmi2False, logging ? fmi2True : fmi2False);
#endif
    calls++;
    if ((c == NULL) != (call_lines == 1) || call_lines > 1) {
        failures++;
        printf("FAILED instantiate: %s, %d lines\n", c ? "an instance" : "NULL", call_lines);
    }
    if (c == NULL) {
        errors++;
    } else if (strlen(name) == 0 || token == NULL || strcmp(token, HOSM_GUID) != 0) {
        failures++;
        printf("FAILED instantiate accepted name '%s' token %s\n", name, token ? token : "NULL");
    }
    s->c = c;
    s->logging = logging;
}

static double expected_time(slot_t *s)
{
    return s->c ? ((hosm_instance *)s->c)->s.next_time : 0.0;
}

static double odd_time(slot_t *s)
{
    double t = expected_time(s);
    int k = below(100);
    if (k < 80) return t;
    if (k < 85) return t + 1e-3;
    if (k < 90) return t - 1e-3;
    return odd_real();
}

static double odd_step(void)
{
    int k = below(100);
    if (k < 85) return 1e-3;
    if (k < 90) return uniform(1e-6, 1e-1);
    return odd_real();
}

static void do_enter_init(slot_t *s)
{
    double start = chance(85) ? 0.0 : odd_real();
#if API_FMI3
    int tol = chance(20), stop = chance(20);
    CALL("fmi3EnterInitializationMode", s,
         fmi3EnterInitializationMode(s->c, tol, odd_real(), start, stop,
                                     chance(50) ? start + 10.0 : odd_real()));
#else
    if (chance(70)) {
        CALL("fmi2SetupExperiment", s,
             fmi2SetupExperiment(s->c, below(2), odd_real(), start, below(2), odd_real()));
    }
    CALL("fmi2EnterInitializationMode", s, fmi2EnterInitializationMode(s->c));
#endif
}

/* random references and values; NULL arrays sometimes */
static size_t fill_refs(vr_t *vr, int type)
{
    size_t n = (size_t)(chance(70) ? 1 : below(MAX_REFS + 1)), i;
    for (i = 0; i < n; i++) vr[i] = chance(75) ? ref_of(type) : odd_ref();
    return n;
}

/* GET(Real, ...) is fmi2GetReal(...) or fmi3GetFloat64(..., nValues); T is expanded first */
#if API_FMI3
#define NVALUES(n) (chance(92) ? (n) : (size_t)below(MAX_REFS + 1))
#define GET_(T, c, vr, n, v) fmi3Get##T(c, vr, n, v, NVALUES(n))
#define SET_(T, c, vr, n, v) fmi3Set##T(c, vr, n, v, NVALUES(n))
#else
#define GET_(T, c, vr, n, v) fmi2Get##T(c, vr, n, v)
#define SET_(T, c, vr, n, v) fmi2Set##T(c, vr, n, v)
#endif
#define GET(T, c, vr, n, v) GET_(T, c, vr, n, v)
#define SET(T, c, vr, n, v) SET_(T, c, vr, n, v)

#if API_FMI3
#define T_REAL Float64
#define T_INT Int32
#else
#define T_REAL Real
#define T_INT Integer
#endif

static void do_variables(slot_t *s)
{
    vr_t vr[MAX_REFS] = {0};
    real_t x[MAX_REFS] = {0};
    int_t k[MAX_REFS] = {0};
    bool_t b[MAX_REFS] = {0};
    string_t str[MAX_REFS] = {0};
    size_t n, i;
    int null_vr = chance(3), null_values = chance(3);
    switch (below(8)) {
    case 0: case 1:
        n = fill_refs(vr, HOSM_REAL);
        for (i = 0; i < n; i++) x[i] = odd_real();
        CALL("SetReal", s, SET(T_REAL, s->c, null_vr ? NULL : vr, n, null_values ? NULL : x));
        break;
    case 2:
        n = fill_refs(vr, HOSM_REAL);
        CALL("GetReal", s, GET(T_REAL, s->c, null_vr ? NULL : vr, n, null_values ? NULL : x));
        break;
    case 3:
        n = fill_refs(vr, HOSM_INTEGER);
        for (i = 0; i < n; i++) k[i] = odd_int();
        CALL("SetInteger", s, SET(T_INT, s->c, null_vr ? NULL : vr, n, null_values ? NULL : k));
        break;
    case 4:
        n = fill_refs(vr, HOSM_INTEGER);
        CALL("GetInteger", s, GET(T_INT, s->c, null_vr ? NULL : vr, n, null_values ? NULL : k));
        break;
    case 5:
        n = fill_refs(vr, HOSM_BOOLEAN);
        for (i = 0; i < n; i++) b[i] = below(2) ? API_TRUE : API_FALSE;
        CALL("SetBoolean", s, SET(Boolean, s->c, null_vr ? NULL : vr, n, null_values ? NULL : b));
        break;
    case 6:
        n = fill_refs(vr, HOSM_BOOLEAN);
        CALL("GetBoolean", s, GET(Boolean, s->c, null_vr ? NULL : vr, n, null_values ? NULL : b));
        break;
    default:
        n = (size_t)below(3);
        for (i = 0; i < n; i++) {
            vr[i] = odd_ref();
            str[i] = "x";
        }
        if (below(2)) CALL("SetString", s, SET(String, s->c, vr, n, str));
        else CALL("GetString", s, GET(String, s->c, vr, n, str));
        break;
    }
}

/* an input set to a value, and the step, most of the time with good arguments */
static void do_step(slot_t *s)
{
    int i;
    if (chance(60)) {
        for (i = 0; i < HOSM_N_VARS; i++)
            if (HOSM_VARS[i].causality == HOSM_INPUT && chance(70)) {
                vr_t vr = (vr_t)i;
                real_t x = chance(95) ? uniform(-2.0, 2.0) : odd_real();
                CALL("SetReal (input)", s, api_set_real(s->c, &vr, 1, &x));
            }
    }
    CALL("DoStep", s, api_do_step(s->c, odd_time(s), odd_step()));
}

/* a tunable parameter (if the model has one) to a good or a bad value */
static void do_tune(slot_t *s)
{
    int i, tries;
    for (tries = 0; tries < 32; tries++) {
        i = below(HOSM_N_VARS);
        if (HOSM_VARS[i].variability == HOSM_TUNABLE) {
            vr_t vr = (vr_t)i;
            real_t x = chance(50) ? uniform(0.1, 10.0) : odd_real();
            CALL("SetReal (tunable)", s, api_set_real(s->c, &vr, 1, &x));
            return;
        }
    }
}

static void do_logging(slot_t *s)
{
    static const char *const pool[] = {"logStatusError", "logStatusDiscard", "nope", NULL};
    string_t cats[3];
    size_t n = (size_t)below(3), i;
    int on = below(2), st, discard = 0, bad = 0;
    for (i = 0; i < n; i++) {
        cats[i] = pool[chance(85) ? below(2) : below(4)];
        if (cats[i] == NULL || strcmp(cats[i], "nope") == 0) bad = 1;
        else if (strcmp(cats[i], "logStatusDiscard") == 0) discard = 1;
    }
    call_lines = 0;
    st = (int)api_debug_logging(s->c, on ? API_TRUE : API_FALSE, n,
                                chance(3) && n ? NULL : cats);
    check("SetDebugLogging", st, s->c, s->logging, 1);
    if (st == API_OK && (n == 0 || discard) && !bad) s->logging = on;
    after_call(s, st);
}

static state_t *state_slot(slot_t *s) { return &s->states[below(MAX_STATES)]; }

/* a state pointer: one of this slot's, another slot's, NULL or bogus */
static state_t odd_state(slot_t *s)
{
    int k = below(100);
    if (k < 70) return *state_slot(s);
    if (k < 85) return *state_slot(&slots[below(SLOTS)]);
    if (k < 95) return NULL;
    return (state_t)(uintptr_t)(0x1000u + 16u * (unsigned)below(64));
}

static void do_states(slot_t *s)
{
    state_t *p = state_slot(s);
    switch (below(6)) {
    case 0:
        CALL("GetFMUState", s, api_get_state(s->c, chance(3) ? NULL : p));
        break;
    case 1:
        CALL("SetFMUState", s, api_set_state(s->c, odd_state(s)));
        break;
    case 2: {
        state_t q = chance(80) ? *p : odd_state(s);
        CALL("FreeFMUState", s, api_free_state(s->c, &q));
        if (q == NULL && *p != NULL && !chance(30)) *p = NULL; /* else keep it dangling */
        break;
    }
    case 3: {
        size_t size = 0;
        CALL("SerializedFMUStateSize", s, api_state_size(s->c, odd_state(s),
                                                          chance(3) ? NULL : &size));
        break;
    }
    case 4: {
        size_t size = HOSM_SERIALIZED_SIZE + (size_t)(chance(10) ? below(3) : 0);
        byte_t *buf = (byte_t *)malloc(size);
        size_t pass = chance(90) ? size : (size_t)below((int)size);
        int st;
        call_lines = 0;
        st = (int)api_serialize(s->c, odd_state(s), buf, pass);
        check("SerializeFMUState", st, s->c, s->logging, 1);
        if (st == API_OK) {
            free(blob);
            blob = buf;
            blob_size = size;
        } else {
            free(buf);
        }
        after_call(s, st);
        break;
    }
    default: {
        byte_t *copy;
        size_t size = blob_size, i;
        if (blob == NULL) return;
        copy = (byte_t *)malloc(size);
        memcpy(copy, blob, size);
        if (chance(40))
            for (i = 0; i < (size_t)(1 + below(3)); i++)
                copy[below((int)size)] ^= (byte_t)(1 + below(255));
        if (chance(10)) size = (size_t)below((int)size);
        CALL("DeserializeFMUState", s,
             api_deserialize(s->c, chance(3) ? NULL : copy, size, chance(3) ? NULL : p));
        free(copy);
        break;
    }
    }
}

/* what one version has and the other not: the functions of modes and interfaces the FMU
   does not have, derivatives, status, and the other variable types */
static void do_other(slot_t *s)
{
    vr_t vr[MAX_REFS] = {0};
    real_t x[MAX_REFS] = {0};
    size_t n = fill_refs(vr, HOSM_REAL);
#if API_FMI3
    fmi3Boolean f[MAX_REFS];
    fmi3Float64 t;
    fmi3Int32 orders[MAX_REFS] = {1, 1, 1, 1, 1, 1, 1, 1};
    fmi3UInt8 u8[MAX_REFS];
    size_t k;
    switch (below(14)) {
    case 0: CALL("EnterEventMode", s, fmi3EnterEventMode(s->c)); break;
    case 1: CALL("EnterStepMode", s, fmi3EnterStepMode(s->c)); break;
    case 2: CALL("GetClock", s, fmi3GetClock(s->c, vr, n, f)); break;
    case 3: CALL("SetIntervalDecimal", s, fmi3SetIntervalDecimal(s->c, vr, n, x)); break;
    case 4: CALL("EnterConfigurationMode", s, fmi3EnterConfigurationMode(s->c)); break;
    case 5: CALL("UpdateDiscreteStates", s,
                 fmi3UpdateDiscreteStates(s->c, f, f, f, f, f, &t)); break;
    case 6: CALL("SetTime", s, fmi3SetTime(s->c, odd_real())); break;
    case 7: CALL("GetContinuousStates", s, fmi3GetContinuousStates(s->c, x, n)); break;
    case 8: CALL("GetOutputDerivatives", s,
                 fmi3GetOutputDerivatives(s->c, vr, n, orders, x, n)); break;
    case 9: CALL("GetDirectionalDerivative", s,
                 fmi3GetDirectionalDerivative(s->c, vr, n, vr, n, x, n, x, n)); break;
    case 10: CALL("GetNumberOfVariableDependencies", s,
                  fmi3GetNumberOfVariableDependencies(s->c, vr[0], &k)); break;
    case 11: CALL("GetUInt8", s, fmi3GetUInt8(s->c, vr, n, u8, NVALUES(n))); break;
    case 12: CALL("SetUInt8", s, fmi3SetUInt8(s->c, vr, n, u8, NVALUES(n))); break;
    default: CALL("DoStep (NULL flags)", s,
                  fmi3DoStep(s->c, odd_time(s), odd_step(), true, f, f, NULL, &t)); break;
    }
#else
    fmi2Integer orders[MAX_REFS] = {1, 1, 1, 1, 1, 1, 1, 1};
    fmi2Status st;
    fmi2Real r;
    fmi2Boolean b;
    switch (below(8)) {
    case 0: CALL("CancelStep", s, fmi2CancelStep(s->c)); break;
    case 1: CALL("GetStatus", s, fmi2GetStatus(s->c, fmi2DoStepStatus, &st)); break;
    case 2: CALL("GetRealStatus", s,
                 fmi2GetRealStatus(s->c, (fmi2StatusKind)below(4), &r)); break;
    case 3: CALL("GetBooleanStatus", s,
                 fmi2GetBooleanStatus(s->c, (fmi2StatusKind)below(4), &b)); break;
    case 4: CALL("SetRealInputDerivatives", s,
                 fmi2SetRealInputDerivatives(s->c, vr, n, orders, x)); break;
    case 5: CALL("GetRealOutputDerivatives", s,
                 fmi2GetRealOutputDerivatives(s->c, vr, n, orders, x)); break;
    case 6: CALL("GetDirectionalDerivative", s,
                 fmi2GetDirectionalDerivative(s->c, vr, n, vr, n, x, x)); break;
    default: CALL("SetupExperiment", s,
                  fmi2SetupExperiment(s->c, below(2), odd_real(), odd_real(), below(2),
                                      odd_real())); break;
    }
#endif
}

/* The call that moves the instance on from the state it is in (read from the instance: the
   driver sees the FMU's struct): out of an error by fmi*Reset, into Step Mode, a good step
   there (or a tunable value, or an FMU state saved). */
static void progress(slot_t *s)
{
    hosm_instance *h = (hosm_instance *)s->c;
    switch (h->s.fmi_state) {
    case ST_INSTANTIATED:
        CALL("EnterInitializationMode (good)", s, api_enter_init(s->c, 0.0));
        break;
    case ST_INIT:
        CALL("ExitInitializationMode (good)", s, api_exit_init(s->c));
        break;
    case ST_STEP:
        if (chance(15)) do_tune(s);
        else if (chance(5)) CALL("GetFMUState (good)", s, api_get_state(s->c, state_slot(s)));
        else {
            vr_t vr = (vr_t)below(HOSM_N_VARS);
            real_t x = uniform(-2.0, 2.0);
            if (HOSM_VARS[vr].causality == HOSM_INPUT)
                CALL("SetReal (good input)", s, api_set_real(s->c, &vr, 1, &x));
            CALL("DoStep (good)", s, api_do_step(s->c, expected_time(s), 1e-3));
        }
        break;
    default: /* Terminated, error */
        CALL("Reset (good)", s, api_reset(s->c));
        break;
    }
}

static void one_call(void)
{
    slot_t *s = &slots[below(SLOTS)];
    int k = below(100);
    current = s;
    if (s->c != NULL && chance(50)) {
        progress(s);
        return;
    }
    if (s->c == NULL && k < 90) k = 0; /* mostly a new instance where there is none */
    if (k < 3) do_instantiate(s);
    else if (k < 5) {
        api_free(s->c);
        clear_slot(s);
    } else if (k < 10) do_enter_init(s);
    else if (k < 14) CALL("ExitInitializationMode", s, api_exit_init(s->c));
    else if (k < 40) do_step(s);
    else if (k < 42) CALL("Terminate", s, api_terminate(s->c));
    else if (k < 46) CALL("Reset", s, api_reset(s->c));
    else if (k < 62) do_variables(s);
    else if (k < 70) do_tune(s);
    else if (k < 73) do_logging(s);
    else if (k < 88) do_states(s);
    else do_other(s);
}

int main(int argc, char **argv)
{
    long sequences = argc > 1 ? atol(argv[1]) : 1000, seq;
    uint64_t seed = argc > 2 ? (uint64_t)strtoull(argv[2], NULL, 10) : 1;
    int i, n;
    for (seq = 0; seq < sequences; seq++) {
        rng_state = seed * 0x2545f4914f6cdd1dULL + (uint64_t)seq;
        for (i = 0; i < SLOTS; i++) clear_slot(&slots[i]);
        n = 10 + below(71);
        for (i = 0; i < n; i++) one_call();
        for (i = 0; i < SLOTS; i++) api_free(slots[i].c); /* with live states */
    }
    free(blob);
    printf("%s (%s): %ld sequences, %ld calls, %ld rejections (%ld Error, %ld Discard), %ld "
           "calls on no instance, %ld logged lines, %ld failed checks\n", HOSM_MODEL_NAME,
           API_NAME, sequences, calls, errors + discards, errors, discards, null_calls, lines,
           failures);
#if API_FMI3
    printf("%ld intermediate updates, %ld with a refused call\n", updates, misused_updates);
#endif
    return failures ? 1 : 0;
}
