/* The C twin of hosm_core/implicit.py on a list of cases, for tests/test_implicit_native.py:
       gcc -std=c99 -O2 -Wall -Wextra -Werror -pedantic -ffp-contract=off
           -I fmu_src/native -o implicit_check implicit_check.c -lm
   Reads one case per line, the numbers in C99 hex (%la):
       nested R P ALPHA TAU GAIN RELAX beta_1..beta_{R-1} reach_1..reach_{R-1} d_0..d_{R-1}
       qc     R P ALPHA TAU GAIN RELAX beta.. reach.. d..
   and prints "u phi evaluations" (qc: "u phi"), with %a, or "ERROR <message>";
       reach R
   prints the default reach factors of the C table for r = R;
       pole R Z
   prints the reach factors of the pole Z (hosm_implicit_reach_of_pole);
       repeat N nested|qc ...
   computes that case N times and prints it once (benchmarks/implicit_instructions.py);
       loop R LAW DISCRETE K LAMBDA ALPHA GAIN RELAX P TAU STEPS beta.. reach.. x_0..x_{R-K-1}
   runs STEPS steps of the chain x^(R-K) = u (hosm_chain_step) under hosm_implicit_output
   and K control integrators (hosm_chain_mean, hosm_chain_step), the law fed the chain's
   x_0..x_{R-K-1} and the integrators (eq. (4): all but the last), and prints the last u,
   phi and the chain's state. */
#include "hosm_model.h"

#include "hosm_pymath.c"
#include "hosm_powers.c"
#include "hosm_zoh.c"
#include "hosm_implicit.c"

static int read_doubles(char **cursor, double *out, int n)
{
    int i, used;
    for (i = 0; i < n; i++) {
        if (sscanf(*cursor, " %la%n", &out[i], &used) != 1) return 0;
        *cursor += used;
    }
    return 1;
}

static void law_case(const char *op, char *rest, long repeat)
{
    double head[6], beta[8], reach[8], d[8], u, phi;
    int r, evaluations = 0;
    hosm_implicit_law law;
    hosm_err e;
    e.failed = 0;
    if (!read_doubles(&rest, head, 6)) {
        printf("BAD\n");
        return;
    }
    r = (int)head[0];
    if (r < 1 || r > HOSM_IMPLICIT_MAX_R || !read_doubles(&rest, beta, r - 1) ||
        !read_doubles(&rest, reach, r - 1) || !read_doubles(&rest, d, r)) {
        printf("BAD\n");
        return;
    }
    hosm_implicit_setup(&law, r, head[1], beta, reach);
    do {
        if (!strcmp(op, "nested"))
            u = hosm_implicit_nested(&e, &law, d, head[3], head[2], head[4], head[5], &phi,
                                     &evaluations);
        else
            u = hosm_implicit_qc(&e, &law, d, head[3], head[2], head[4], head[5], &phi);
    } while (--repeat > 0);
    if (e.failed)
        printf("ERROR %s\n", e.message);
    else if (!strcmp(op, "nested"))
        printf("%a %a %d\n", u, phi, evaluations);
    else
        printf("%a %a\n", u, phi);
}

static void loop_case(char *rest)
{
    double head[11], beta[8], reach[8], x[8], integ[8], ds[8], weights[8];
    double magnitude, gain, tau, u = 0.0, w, phi = 0.0, prev_top = NAN, prev_w = 0.0;
    int r, kind, discrete, k, n, steps, i, j;
    hosm_implicit_law law;
    hosm_err e;
    e.failed = 0;
    if (!read_doubles(&rest, head, 11)) {
        printf("BAD\n");
        return;
    }
    r = (int)head[0];
    kind = (int)head[1];
    discrete = (int)head[2];
    k = (int)head[3];
    n = r - k;
    steps = (int)head[10];
    if (r < 1 || r > HOSM_IMPLICIT_MAX_R || k < 0 || n < 1 || !read_doubles(&rest, beta, r - 1) ||
        !read_doubles(&rest, reach, r - 1) || !read_doubles(&rest, x, n)) {
        printf("BAD\n");
        return;
    }
    hosm_implicit_setup(&law, r, head[8], beta, reach);
    /* SlidingController: magnitude lambda^r alpha, weights lambda^-j, gain g_n lambda^-r */
    magnitude = py_pow(&e, head[4], (double)r) * head[5];
    for (j = 0; j < r; j++) weights[j] = py_pow(&e, head[4], (double)(-j));
    gain = head[4] == 1.0 ? head[6] : head[6] * py_pow(&e, head[4], (double)(-r));
    tau = head[9];
    for (j = 0; j < k; j++) integ[j] = 0.0;
    for (i = 0; i < steps && !e.failed; i++) {
        double d[8];
        for (j = 0; j < n; j++) d[j] = x[j];
        for (j = 0; j < k; j++) d[n + j] = integ[j];
        for (j = 0; j < r; j++) ds[j] = head[4] == 1.0 ? d[j] : d[j] * weights[j];
        w = hosm_implicit_output(&e, &law, kind, discrete, ds, head[4] * tau, magnitude, gain,
                                 head[7], &prev_top, prev_w, &phi);
        prev_w = w;
        if (k) {
            u = hosm_chain_mean(&e, integ, k, w, tau);
            hosm_chain_step(&e, integ, k, w, tau);
        } else {
            u = w;
        }
        hosm_chain_step(&e, x, n, u, tau);
    }
    if (e.failed) {
        printf("ERROR %s\n", e.message);
        return;
    }
    printf("%a %a", u, phi);
    for (j = 0; j < n; j++) printf(" %a", x[j]);
    printf("\n");
}

int main(void)
{
    char line[4096], op[16];
    int used;
    while (fgets(line, sizeof line, stdin)) {
        if (sscanf(line, "%15s%n", op, &used) != 1) continue;
        if (!strcmp(op, "nested") || !strcmp(op, "qc")) {
            law_case(op, line + used, 1);
        } else if (!strcmp(op, "reach")) { /* reach R: HOSM_IMPLICIT_REACH[R] */
            int r, j;
            if (sscanf(line + used, "%d", &r) != 1 || r < 1 || r > HOSM_IMPLICIT_MAX_R) {
                printf("BAD %s", line);
                continue;
            }
            for (j = 0; j < r - 1; j++) printf("%s%a", j ? " " : "", HOSM_IMPLICIT_REACH[r][j]);
            printf("\n");
        } else if (!strcmp(op, "pole")) { /* pole R Z: hosm_implicit_reach_of_pole */
            double z, reach[HOSM_IMPLICIT_MAX_R];
            int r, j;
            if (sscanf(line + used, "%d %la", &r, &z) != 2 || r < 1 || r > HOSM_IMPLICIT_MAX_R) {
                printf("BAD %s", line);
                continue;
            }
            hosm_implicit_reach_of_pole(r, z, reach);
            for (j = 0; j < r - 1; j++) printf("%s%a", j ? " " : "", reach[j]);
            printf("\n");
        } else if (!strcmp(op, "repeat")) { /* repeat N nested|qc ...: the case N times */
            long n;
            int more;
            if (sscanf(line + used, "%ld %15s%n", &n, op, &more) != 2 || n < 1) {
                printf("BAD %s", line);
                continue;
            }
            law_case(op, line + used + more, n);
        }
        else if (!strcmp(op, "loop"))
            loop_case(line + used);
        else
            printf("BAD %s", line);
    }
    return 0;
}
