/* The C twin of hosm_core's differentiators with a known input, for tests/test_known_input.py:
       gcc -std=c99 -O2 -Wall -Wextra -Werror -pedantic -ffp-contract=off
           -I fmu_src/native -o known_check known_check.c -lm
   Reads lines, the numbers in C99 hex (%la):
       red N DISC L DEGREE          a RobustExactDifferentiator (hosm_red_setup, _set_input)
       rfd ND NF DISC L DEGREE      a FilteringDifferentiator (hosm_rfd_setup, _set_input)
       step F TAU W                 hosm_*_estimate(F, TAU), then hosm_*_hold(W)
       update F TAU                 hosm_*_update(F, TAU) (the FMUs' call, w = 0)
   and prints for each step the estimates with %a, space-separated, or "ERROR <message>" when
   a call failed (the text of the Python error); "ok" after a setup. */
#include "hosm_model.h"

#include "hosm_pymath.c"
#include "hosm_powers.c"
#include "hosm_differentiator.c"

int main(void)
{
    static hosm_red red;
    static hosm_rfd rfd;
    char line[512], op[16];
    int filtering = 0, n = 0, i;
    while (fgets(line, sizeof line, stdin)) {
        hosm_err e;
        double out[HOSM_RED_MAX + 1], f, tau, w, lip;
        int a, b, disc, degree;
        e.failed = 0;
        if (sscanf(line, "%15s", op) != 1) continue;
        if (!strcmp(op, "red") && sscanf(line, "%*s %d %d %la %d", &a, &disc, &lip, &degree) == 4) {
            hosm_red_setup(&e, &red, a, lip, disc);
            hosm_red_set_input(&e, &red, degree);
            filtering = 0;
            n = a;
        } else if (!strcmp(op, "rfd") &&
                   sscanf(line, "%*s %d %d %d %la %d", &a, &b, &disc, &lip, &degree) == 5) {
            hosm_rfd_setup(&e, &rfd, a, b, lip, disc);
            hosm_rfd_set_input(&e, &rfd, degree);
            filtering = 1;
            n = a;
        } else if (!strcmp(op, "step") && sscanf(line, "%*s %la %la %la", &f, &tau, &w) == 3) {
            if (filtering) {
                hosm_rfd_estimate(&e, &rfd, f, tau, out);
                if (!e.failed) hosm_rfd_hold(&e, &rfd, w);
            } else {
                hosm_red_estimate(&e, &red, f, tau, out);
                if (!e.failed) hosm_red_hold(&e, &red, w);
            }
        } else if (!strcmp(op, "update") && sscanf(line, "%*s %la %la", &f, &tau) == 2) {
            if (filtering)
                hosm_rfd_update(&e, &rfd, f, tau, out);
            else
                hosm_red_update(&e, &red, f, tau, out);
        } else {
            printf("BAD %s", line);
            continue;
        }
        if (e.failed) {
            printf("ERROR %s\n", e.message);
        } else if (op[0] == 'r') {
            printf("ok\n");
        } else {
            for (i = 0; i <= n; i++) printf(i ? " %a" : "%a", out[i]);
            printf("\n");
        }
    }
    return 0;
}
