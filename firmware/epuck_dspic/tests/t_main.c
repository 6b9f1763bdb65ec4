/* t_main.c: runs every registered test case (optionally only those whose name contains
 * argv[1]) and prints the summary line the CI parses. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "t.h"

#define T_MAX 400

static struct { const char *name; t_fn fn; } cases[T_MAX];
static int n_cases, current_failed;

void t_register(const char *name, t_fn fn)
{
    if (n_cases < T_MAX) {
        cases[n_cases].name = name;
        cases[n_cases].fn = fn;
        n_cases++;
    }
}

void t_fail(const char *file, int line, const char *fmt, ...)
{
    va_list ap;
    current_failed = 1;
    fprintf(stderr, "  %s:%d: ", file, line);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

int t_failed(void)
{
    return current_failed;
}

static int by_name(const void *a, const void *b)
{
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

int main(int argc, char **argv)
{
    int i, passed = 0, failed = 0;
    qsort(cases, (size_t)n_cases, sizeof cases[0], by_name);
    for (i = 0; i < n_cases; i++) {
        if (argc > 1 && !strstr(cases[i].name, argv[1]))
            continue;
        current_failed = 0;
        cases[i].fn();
        if (current_failed) {
            failed++;
            printf("FAIL %s\n", cases[i].name);
        } else {
            passed++;
            printf("ok   %s\n", cases[i].name);
        }
        fflush(stdout);
    }
    printf("C: %d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
