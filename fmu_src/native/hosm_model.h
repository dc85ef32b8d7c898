/* The contract between the shared FMI plumbing (hosm_cosim.c under hosm_fmi2.c or
   hosm_fmi3.c) and one model (model.c).

   The native FMUs are compiled as one translation unit, all.c (written by
   hosm/builder/native.py), one per FMI version, the model's sources the same in both:
       #include "variables.h"     generated from fmu_src/<Model>/interface.csv
       #include "model.c"         the model's equations: ModelData and the model_* functions
       #include "hosm_fmi2.c"     every fmi2 function (or hosm_fmi3.c: every fmi3 function),
                                  over hosm_cosim.c: state machine, FMU state, logger
   so everything but the fmiN functions is static.

   A model defines model_setup (check the parameters, start), model_step (one communication
   step), model_check (is a ModelData from serialized bytes one it can run) and, when its
   table has tunable parameters (HOSM_N_TUNABLE > 0), model_tune: check their new values in
   the full value array and update what follows from them, or fail through hosm_fail.

   A model sees its variables as one array of doubles indexed by value reference
   (Integer and Boolean values are stored exactly as doubles) and reports a failure through
   hosm_fail(), which keeps the first message; the plumbing logs it as one line,
   "<model> '<instance>': <call> failed: <message>", the same text as the pythonfmu FMU. */
#ifndef HOSM_MODEL_H
#define HOSM_MODEL_H

#include <float.h>
#include <stdint.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* No fused multiply-add: each * and + rounds, as in Python. -std=c99 already implies it for
   gcc; this also covers a build in GNU mode (fmpy's CMake) on a target with FMA (ARM64,
   -march=native) and clang, whose default contracts within an expression. */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif

enum { HOSM_PARAMETER = 0, HOSM_INPUT = 1, HOSM_OUTPUT = 2 };
enum { HOSM_REAL = 0, HOSM_INTEGER = 1, HOSM_BOOLEAN = 2 };
enum { HOSM_FIXED = 0, HOSM_TUNABLE = 1, HOSM_CONTINUOUS = 2 };

/* One row of the generated variable table; the value reference is the row index. */
typedef struct {
    const char *name;
    int causality;
    int type;
    int variability;
    double start;
} hosm_var;

#define HOSM_MESSAGE_SIZE 1024

/* Where a model reports why a call failed; the first failure wins. */
typedef struct {
    int failed;
    char message[HOSM_MESSAGE_SIZE];
} hosm_err;

/* The helpers of hosm_pymath.c that a model does not call are not warnings. */
#if defined(__GNUC__)
#define HOSM_HELPER __attribute__((unused))
#else
#define HOSM_HELPER
#endif

/* Python's repr() of a float, written into a buffer of this size. */
#define HOSM_REPR_SIZE 40

#endif
