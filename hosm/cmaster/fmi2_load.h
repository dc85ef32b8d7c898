/* fmi2_load.h: the FMI 2.0 host library under the project's three C hosts (the C master
   hosm/cmaster/cmaster.c, the tests' scripted host tests/native/fmi2_host.h and the C-tool
   host tests/chost/host.c), so that each writes only its own job:

   - the loader: open a co-simulation binary (dlopen, or LoadLibrary on Windows) and take the
     functions every host calls by name (fmi2_load, fmi2_unload); a missing library or
     function is one line of text, not a crash;
   - the callbacks: calloc and free, and a logger that formats the FMU's printf-style message
     (FMI 2.0, section 2.1.5) and hands the text to the host's sink (fmi2_callbacks);
   - the status checks: FMI2_FAILED (worse than fmi2Warning: what every host treats as a
     failure) and the status names (fmi2_status_name).

   Header only (static inline functions: a host that uses a part only compiles clean), C99 with -Wall -Wextra -Werror -pedantic; it needs the
   standard's fmi2FunctionTypes.h on the include path (fmpy ships it: fmpy/c-code). */
#ifndef HOSM_FMI2_LOAD_H
#define HOSM_FMI2_LOAD_H

#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

/* printf into a message buffer: a text cut at the buffer's end is still one line (through
   vsnprintf, so that gcc's -Wformat-truncation does not take the cut for a defect) */
#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
static inline void fmi2_text(char *out, size_t size, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    vsnprintf(out, size, format, ap);
    va_end(ap);
}

#ifdef _WIN32
#include <windows.h>
typedef HMODULE fmi2_library;
static inline fmi2_library fmi2_open_library(const char *path) { return LoadLibraryA(path); }
static inline void fmi2_close_library(fmi2_library lib) { FreeLibrary(lib); }
static inline void fmi2_library_error(char *error, size_t size)
{
    fmi2_text(error, size, "LoadLibrary error %lu", (unsigned long)GetLastError());
}
static inline void *fmi2_library_symbol(fmi2_library lib, const char *name)
{
    FARPROC p = GetProcAddress(lib, name);
    void *q;
    memcpy(&q, &p, sizeof q);
    return q;
}
#else
#include <dlfcn.h>
typedef void *fmi2_library;
static inline fmi2_library fmi2_open_library(const char *path)
{
    return dlopen(path, RTLD_NOW | RTLD_LOCAL);
}
static inline void fmi2_close_library(fmi2_library lib) { dlclose(lib); }
static inline void fmi2_library_error(char *error, size_t size)
{
    const char *why = dlerror();
    fmi2_text(error, size, "%s", why ? why : "dlopen failed");
}
static inline void *fmi2_library_symbol(fmi2_library lib, const char *name)
{
    return dlsym(lib, name);
}
#endif

/* A loaded binary and the FMI 2.0 co-simulation functions the hosts call. */
typedef struct {
    fmi2_library lib;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_initialization_mode;
    fmi2ExitInitializationModeTYPE *exit_initialization_mode;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
} fmi2_api;

/* the symbol `name` into the function pointer at `fn` (an object pointer's bits: ISO C has no
   cast between the two); 0 if the binary does not export it */
static inline int fmi2_bind(fmi2_library lib, const char *name, void *fn)
{
    void *p = fmi2_library_symbol(lib, name);
    if (p == NULL) return 0;
    memcpy(fn, &p, sizeof p);
    return 1;
}

/* Open the binary at `path` into `api`. 1 on success; 0 with the reason in `error` (the
   library that does not open, or the first function it lacks), and nothing left open. */
static inline int fmi2_load(fmi2_api *api, const char *path, char *error, size_t size)
{
#define FMI2_FIELD(name, field) {name, offsetof(fmi2_api, field)}
    static const struct {
        const char *name;
        size_t offset; /* of its function pointer in fmi2_api */
    } functions[] = {
        FMI2_FIELD("fmi2Instantiate", instantiate),
        FMI2_FIELD("fmi2FreeInstance", free_instance),
        FMI2_FIELD("fmi2SetupExperiment", setup_experiment),
        FMI2_FIELD("fmi2EnterInitializationMode", enter_initialization_mode),
        FMI2_FIELD("fmi2ExitInitializationMode", exit_initialization_mode),
        FMI2_FIELD("fmi2Terminate", terminate),
        FMI2_FIELD("fmi2Reset", reset),
        FMI2_FIELD("fmi2SetReal", set_real),
        FMI2_FIELD("fmi2SetInteger", set_integer),
        FMI2_FIELD("fmi2SetBoolean", set_boolean),
        FMI2_FIELD("fmi2GetReal", get_real),
        FMI2_FIELD("fmi2DoStep", do_step)};
#undef FMI2_FIELD
    size_t k;
    memset(api, 0, sizeof *api);
    api->lib = fmi2_open_library(path);
    if (api->lib == NULL) {
        char why[512];
        fmi2_library_error(why, sizeof why);
        fmi2_text(error, size, "cannot open %s: %s", path, why);
        return 0;
    }
    for (k = 0; k < sizeof functions / sizeof functions[0]; k++) {
        if (!fmi2_bind(api->lib, functions[k].name, (char *)api + functions[k].offset)) {
            fmi2_text(error, size, "%s does not export %s", path, functions[k].name);
            fmi2_close_library(api->lib);
            memset(api, 0, sizeof *api);
            return 0;
        }
    }
    return 1;
}

/* Close the binary (its instances freed first, by the host). */
static inline void fmi2_unload(fmi2_api *api)
{
    if (api->lib != NULL) fmi2_close_library(api->lib);
    memset(api, 0, sizeof *api);
}

/* A status worse than fmi2Warning: what every host treats as a failed call. */
#define FMI2_FAILED(status) ((status) > fmi2Warning)

static inline const char *fmi2_status_name(fmi2Status s)
{
    static const char *const names[] = {"OK", "Warning", "Discard", "Error", "Fatal",
                                        "Pending"};
    return s >= fmi2OK && s <= fmi2Pending ? names[s] : "?";
}

/* Where an FMU's log lines go: sink(context, instance, status, category, text), the text
   formatted from the message and its arguments. */
typedef void fmi2_log_sink(void *context, fmi2String instance, fmi2Status status,
                           fmi2String category, const char *text);
typedef struct {
    fmi2_log_sink *sink;
    void *context;
} fmi2_log_target;

static inline void fmi2_logger(fmi2ComponentEnvironment env, fmi2String instance,
                               fmi2Status status, fmi2String category, fmi2String message, ...)
{
    const fmi2_log_target *target = (const fmi2_log_target *)env;
    char text[4096];
    va_list ap;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message ? message : "(null)", ap);
    va_end(ap);
    if (target != NULL && target->sink != NULL)
        target->sink(target->context, instance ? instance : "(null)", status,
                     category ? category : "(null)", text);
}

static inline void *fmi2_allocate(size_t n, size_t size) { return calloc(n, size); }
static inline void fmi2_release(void *p) { free(p); }

/* The callbacks of fmi2Instantiate: the logger above sending to `target` (which must outlive
   the instances), calloc and free; no stepFinished (the hosts step synchronously). */
static inline fmi2CallbackFunctions fmi2_callbacks(fmi2_log_target *target)
{
    fmi2CallbackFunctions cb;
    memset(&cb, 0, sizeof cb);
    cb.logger = fmi2_logger;
    cb.allocateMemory = fmi2_allocate;
    cb.freeMemory = fmi2_release;
    cb.componentEnvironment = target;
    return cb;
}

#endif
