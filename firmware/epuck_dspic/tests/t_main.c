/* t_main.c: runs every registered test case (optionally only those whose name contains
 * argv[1]), each in a child process so a crash fails that case only, and prints the summary
 * line the CI parses. */
#define _POSIX_C_SOURCE 200809L
#include <stdarg.h>
#include <sys/wait.h>
#include <unistd.h>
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

/* 0 when the case passed; a crash or a non-zero exit of the child is a failure. */
static int run_isolated(t_fn fn)
{
    int status = 0;
    pid_t pid;
    fflush(stdout);
    fflush(stderr);
    pid = fork();
    if (pid == 0) {
        current_failed = 0;
        fn();
        fflush(stderr);
        _exit(current_failed ? 1 : 0);
    }
    if (pid < 0 || waitpid(pid, &status, 0) != pid)
        return 1;
    if (WIFSIGNALED(status)) {
        fprintf(stderr, "  crashed with signal %d\n", WTERMSIG(status));
        return 1;
    }
    return !WIFEXITED(status) || WEXITSTATUS(status) != 0;
}

int main(int argc, char **argv)
{
    int i, passed = 0, failed = 0;
    qsort(cases, (size_t)n_cases, sizeof cases[0], by_name);
    for (i = 0; i < n_cases; i++) {
        if (argc > 1 && !strstr(cases[i].name, argv[1]))
            continue;
        if (run_isolated(cases[i].fn)) {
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
