/* Python's float semantics where the doubles need them: the C functions whose results must
   be CPython's, bit for bit.

   - py_pow is CPython's float.__pow__ (Objects/floatobject.c): the special cases it decides
     itself, then the C library's pow, and a failure where Python raises (a finite power that
     overflows, 0 to a negative power); the powers of the equations go through
     hosm_powers.c, which falls back to it;
   - py_sin, py_cos, py_tan are math.sin/cos/tan: libm, and "math domain error" for +-inf;
   - hosm_factorial is math.factorial(k) as the double Python makes of it;
   - each libm call goes through a local volatile function pointer (libm_pow, ...): the compiler
     cannot see which function it calls, so it cannot replace it. Python calls pow even for
     y = 2, and glibc's pow(x, 2.0) is not always x * x (230 of 300 000 random x differ by one
     ulp), but clang folds pow(x, 2.0) into x * x, and GCC and clang may merge sin(x) and
     cos(x) into one sincos call, which another C library may round differently. */
#include "hosm_model.h"

HOSM_HELPER static int py_is_odd_integer(double y)
{
    return fmod(fabs(y), 2.0) == 1.0;
}

/* x ** y for Python floats (CPython float_pow). */
HOSM_HELPER static double py_pow(hosm_err *e, double x, double y)
{
    double (*volatile libm_pow)(double, double) = pow;  /* the libm call, unfolded */
    char bx[HOSM_NUM_SIZE], by[HOSM_NUM_SIZE];
    int negate = 0;
    double r;
    if (y == 0.0) return 1.0;
    if (x != x) return x;
    if (y != y) return x == 1.0 ? 1.0 : y;
    if (isinf(y)) {
        x = fabs(x);
        if (x == 1.0) return 1.0;
        return ((y > 0.0) == (x > 1.0)) ? fabs(y) : 0.0;
    }
    if (isinf(x)) {
        int odd = py_is_odd_integer(y);
        if (y > 0.0) return odd ? x : fabs(x);
        return odd ? copysign(0.0, x) : 0.0;
    }
    if (x == 0.0) {
        if (y < 0.0) {
            hosm_fail(e, "ZeroDivisionError: 0.0 cannot be raised to a negative power");
            return NAN;
        }
        return py_is_odd_integer(y) ? x : 0.0;
    }
    if (x < 0.0) {
        if (y != floor(y)) {
            hosm_fail(e, "a negative number raised to a fractional power (a complex number)");
            return NAN;
        }
        x = -x;
        negate = py_is_odd_integer(y);
    }
    if (x == 1.0) return negate ? -1.0 : 1.0;
    r = libm_pow(x, y);
    if (isinf(r)) {
        hosm_fail(e, "OverflowError: |x| ** y is out of the doubles (|x| = %s, y = %s)",
                  hosm_num(x, bx), hosm_num(y, by));
        return r;
    }
    return negate ? -r : r;
}

HOSM_HELPER static double py_sin(hosm_err *e, double x)
{
    double (*volatile libm_sin)(double) = sin;  /* the libm call, never merged into sincos */
    if (isinf(x)) { hosm_fail(e, "math domain error"); return NAN; }
    return libm_sin(x);
}

HOSM_HELPER static double py_cos(hosm_err *e, double x)
{
    double (*volatile libm_cos)(double) = cos;  /* the libm call, never merged into sincos */
    if (isinf(x)) { hosm_fail(e, "math domain error"); return NAN; }
    return libm_cos(x);
}

HOSM_HELPER static double py_tan(hosm_err *e, double x)
{
    double (*volatile libm_tan)(double) = tan;  /* the libm call, never merged into sincos */
    if (isinf(x)) { hosm_fail(e, "math domain error"); return NAN; }
    return libm_tan(x);
}

/* math.factorial(k) as the double Python converts it to (exact for k <= 18). */
HOSM_HELPER static double hosm_factorial(int k)
{
    double f = 1.0;
    int i;
    for (i = 2; i <= k; i++) f *= (double)i;
    return f;
}
