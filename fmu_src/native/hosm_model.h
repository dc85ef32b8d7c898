/* The contract between the shared FMI plumbing (hosm_cosim.c under hosm_fmi2.c or
   hosm_fmi3.c) and one model (model.c).

   The native FMUs are compiled as one translation unit, all.c (written by
   hosm/builder/native.py), one per FMI version, the model's sources the same in both:
       #include "variables.h"     generated from fmu_src/<Model>/interface.csv
       #include "model.c"         the model's equations: ModelData and the model_* functions
       #include "hosm_fmi2.c"     every fmi2 function (or hosm_fmi3.c: every fmi3 function),
                                  over hosm_cosim.c: state machine, FMU state, logger
   so everything but the fmiN functions is static.

   A model defines model_setup (start from the parameters), model_step (one communication
   step), model_check (is a ModelData from serialized bytes one it can run) and, when its
   table has tunable parameters (HOSM_N_TUNABLE > 0), model_tune: take their new values in
   the full value array and update what follows from them, or fail through hosm_fail.

   The single-variable checks are not the model's: variables.h holds them as a table
   (HOSM_CHECKS, generated from interface.csv's check, min and max columns, with the rule in
   the words the Python component uses), and the plumbing runs it: the parameters' before
   model_setup and before model_tune, the inputs' before every model_step. A model checks
   only what relates variables (an order no larger than another, an input that one setting
   reads).

   A model sees its variables as one array of doubles indexed by value reference
   (Integer and Boolean values are stored exactly as doubles) and reports a failure through
   hosm_fail(), which keeps the first message; the plumbing logs it as one line,
   "<model> '<instance>': <call> failed: <message>", as the pythonfmu FMU does (the same
   failure names the same variable; a number may be written with other digits). */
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

/* The conditions of a check (interface.csv's check column; an Integer's min and max). */
enum { HOSM_FINITE = 1, HOSM_POSITIVE = 2, HOSM_NONNEGATIVE = 4, HOSM_NONZERO = 8,
       HOSM_MIN = 16, HOSM_MAX = 32 };

/* One row of the generated check table: a variable's value must meet every condition of
   `rules`; else the call fails with "<name> = <value>: expected <expected>". */
typedef struct {
    int vr;
    int rules;            /* HOSM_FINITE | ... */
    double min, max;      /* with HOSM_MIN, HOSM_MAX */
    const char *expected; /* the rule in words: "a finite nonzero number", "an integer in 1..8" */
} hosm_check;

#define HOSM_MESSAGE_SIZE 1024

/* Where a model reports why a call failed; the first failure wins. */
typedef struct {
    int failed;
    char message[HOSM_MESSAGE_SIZE];
} hosm_err;

/* The shared helpers that a model does not call are not warnings. */
#if defined(__GNUC__)
#define HOSM_HELPER __attribute__((unused))
#else
#define HOSM_HELPER
#endif

/* Report a failure: the first one wins. */
HOSM_HELPER static void hosm_fail(hosm_err *e, const char *fmt, ...)
{
    va_list ap;
    if (e->failed) return;
    e->failed = 1;
    va_start(ap, fmt);
    vsnprintf(e->message, sizeof e->message, fmt, ap);
    va_end(ap);
}

HOSM_HELPER static int hosm_isfinite(double x)
{
    return x - x == 0.0;
}

/* The size of a buffer for hosm_num. */
#define HOSM_NUM_SIZE 40

/* The digits of the %e text sci and the position of its decimal point (the number is
   0.<digits> * 10^point), raised by one unit in the last digit if up; whether that number
   reads back as x. */
HOSM_HELPER static int hosm_num_digits(const char *sci, char *digits, int *n, int *point,
                                       double x, int up)
{
    char text[HOSM_NUM_SIZE];
    const char *p = sci + (*sci == '-');
    int k;
    *n = 0;
    for (; *p != 'e'; p++)
        if (*p != '.') digits[(*n)++] = *p;
    *point = atoi(p + 1) + 1;
    if (up) {
        for (k = *n - 1; k >= 0 && digits[k] == '9'; k--) digits[k] = '0';
        if (k >= 0) {
            digits[k]++;
        } else {
            memmove(digits + 1, digits, (size_t)*n - 1);
            digits[0] = '1';
            (*point)++;
        }
    }
    snprintf(text, sizeof text, "%s0.%.*se%d", x < 0.0 ? "-" : "", *n, digits, *point);
    return strtod(text, NULL) == x;
}

/* x for a message as Python's repr(x) writes it: the shortest digits that read back as x,
   in positional notation from 1e-4 up to 1e16 with ".0" after an integer ("1.0", "0.0001",
   "1e-05", "1e+16", "-0.0", "nan", "inf"), so that both backends print the same line. */
HOSM_HELPER static const char *hosm_num(double x, char *buf)
{
    char sci[HOSM_NUM_SIZE], digits[20], *out = buf;
    int precision, n = 0, point = 0, k;
    if (!hosm_isfinite(x)) {
        snprintf(buf, HOSM_NUM_SIZE, "%s", x != x ? "nan" : x > 0.0 ? "inf" : "-inf");
        return buf;
    }
    if (x == 0.0) {
        snprintf(buf, HOSM_NUM_SIZE, "%s", signbit(x) ? "-0.0" : "0.0");
        return buf;
    }
    for (precision = 0; precision <= 16; precision++) {
        snprintf(sci, sizeof sci, "%.*e", precision, x);
        if (hosm_num_digits(sci, digits, &n, &point, x, 0)) break;
        /* above a power of 2 the doubles are twice as far apart as below it: the shortest
           text that reads back can be the one a unit above the nearest */
        if (hosm_num_digits(sci, digits, &n, &point, x, 1)) break;
    }
    while (n > 1 && digits[n - 1] == '0') n--;
    if (x < 0.0) *out++ = '-';
    if (point > -4 && point <= 16) {
        if (point <= 0) {
            *out++ = '0';
            *out++ = '.';
            for (k = 0; k < -point; k++) *out++ = '0';
        }
        for (k = 0; k < n || k < point; k++) {
            if (k == point && k > 0) *out++ = '.';
            *out++ = k < n ? digits[k] : '0';
        }
        if (point >= n) {
            *out++ = '.';
            *out++ = '0';
        }
        *out = '\0';
    } else {
        *out++ = digits[0];
        if (n > 1) {
            *out++ = '.';
            memcpy(out, digits + 1, (size_t)n - 1);
            out += n - 1;
        }
        snprintf(out, (size_t)(HOSM_NUM_SIZE - (out - buf)), "e%c%02d",
                 point - 1 < 0 ? '-' : '+', abs(point - 1));
    }
    return buf;
}

#endif
