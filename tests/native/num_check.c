/* hosm_num on a list of doubles, for tests/test_native_equal.py:
       gcc -std=c99 -O2 -Wall -Wextra -Werror -pedantic -I fmu_src/native
           -o num_check num_check.c -lm
   Reads one number per line in C99 hex (%la); prints hosm_num's text of each, which the test
   holds equal to Python's repr. */
#include "hosm_model.h"

int main(void)
{
    char line[128], buf[HOSM_NUM_SIZE];
    double x;
    while (fgets(line, sizeof line, stdin)) {
        if (sscanf(line, "%la", &x) != 1) {
            printf("BAD %s", line);
            continue;
        }
        printf("%s\n", hosm_num(x, buf));
    }
    return 0;
}
