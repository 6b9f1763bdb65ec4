/* t.h: the minimal test runner used by the firmware tests: TEST() registers a case, CHECK*
 * fail it with file:line. The runner's last line is "C: N passed, M failed". */
#ifndef T_H
#define T_H

#include <stddef.h>

typedef void (*t_fn)(void);
void t_register(const char *name, t_fn fn);
void t_fail(const char *file, int line, const char *fmt, ...);
int t_failed(void);    /* the running case has failed */

#define TEST(name)                                                                   \
    static void name(void);                                                          \
    static void __attribute__((constructor)) reg_##name(void) { t_register(#name, name); } \
    static void name(void)

#define CHECK(c)                                                                     \
    do {                                                                             \
        if (!(c)) {                                                                  \
            t_fail(__FILE__, __LINE__, "%s", #c);                                    \
            return;                                                                  \
        }                                                                            \
    } while (0)

#define CHECK_INT(a, b)                                                              \
    do {                                                                             \
        long long t_a_ = (long long)(a), t_b_ = (long long)(b);                      \
        if (t_a_ != t_b_) {                                                          \
            t_fail(__FILE__, __LINE__, "%s is %lld, want %lld", #a, t_a_, t_b_);     \
            return;                                                                  \
        }                                                                            \
    } while (0)

#endif
