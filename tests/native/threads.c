/* Thread-safety driver for the native FMUs (tests/test_native_threads.py):
       threads SCRIPT...
   runs each script of fmi2_host.h alone, one after the other, then all of them at once, one
   pthread each (released together), and compares each run's output with its lone run byte
   for byte (every row of every loop in bits, every status and log line). Built with gcc
   -fsanitize=thread against model libraries built the same way, it is also the
   ThreadSanitizer check. Prints one line per script and a summary; exit status 0 when every
   threaded run equals its lone run. */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>

#include "fmi2_host.h"

#define MAX_SCRIPTS 16

typedef struct {
    const char *script;
    host_run run;
    int ok;
} job;

static pthread_mutex_t gate_lock = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t gate_open = PTHREAD_COND_INITIALIZER;
static int gate_is_open = 0;

/* Keep every library a script loads open for the whole run, as a simulation host does: the
   threads' dlopen and dlclose then only count references. (glibc's loader frees its records
   of a library under its own lock, which ThreadSanitizer does not see: a concurrent last
   dlclose is reported as a race inside ld.so, not in the FMU.) */
static void keep_libraries(const char *script)
{
    char line[4096], *tok[8];
    FILE *f = fopen(script, "r");
    if (f == NULL) return;
    while (fgets(line, sizeof line, f) != NULL)
        if (host_split(line, tok, 8) == 4 && strcmp(tok[0], "load") == 0)
            (void)fmi2_open_library(tok[2]);
    fclose(f);
}

static void *worker(void *arg)
{
    job *j = (job *)arg;
    pthread_mutex_lock(&gate_lock);
    while (!gate_is_open) pthread_cond_wait(&gate_open, &gate_lock);
    pthread_mutex_unlock(&gate_lock);
    j->ok = host_run_script(&j->run, j->script);
    return NULL;
}

int main(int argc, char **argv)
{
    static job alone[MAX_SCRIPTS], together[MAX_SCRIPTS];
    pthread_t tid[MAX_SCRIPTS];
    int n = argc - 1, i, equal = 0;
    if (n < 1 || n > MAX_SCRIPTS) {
        fprintf(stderr, "usage: threads SCRIPT... (1 to %d)\n", MAX_SCRIPTS);
        return 2;
    }
    for (i = 0; i < n; i++) keep_libraries(argv[i + 1]);
    for (i = 0; i < n; i++) {
        alone[i].script = together[i].script = argv[i + 1];
        alone[i].ok = host_run_script(&alone[i].run, argv[i + 1]);
    }
    for (i = 0; i < n; i++)
        if (pthread_create(&tid[i], NULL, worker, &together[i]) != 0) {
            fprintf(stderr, "pthread_create failed\n");
            return 1;
        }
    pthread_mutex_lock(&gate_lock);
    gate_is_open = 1;
    pthread_cond_broadcast(&gate_open);
    pthread_mutex_unlock(&gate_lock);
    for (i = 0; i < n; i++) pthread_join(tid[i], NULL);
    for (i = 0; i < n; i++) {
        int same = alone[i].ok && together[i].ok && alone[i].run.len == together[i].run.len &&
                   memcmp(alone[i].run.out, together[i].run.out, alone[i].run.len) == 0;
        long rows = 0;
        size_t k;
        for (k = 0; k + 4 < alone[i].run.len; k++)
            if ((k == 0 || alone[i].run.out[k - 1] == '\n') &&
                memcmp(alone[i].run.out + k, "row ", 4) == 0)
                rows++;
        printf("script %d: %ld rows, %lu bytes, threaded run %s its lone run\n", i, rows,
               (unsigned long)alone[i].run.len, same ? "equal to" : "DIFFERENT from");
        equal += same;
        free(alone[i].run.out);
        free(together[i].run.out);
    }
    printf("%d of %d threaded runs equal to their lone runs\n", equal, n);
    return equal == n ? 0 : 1;
}
