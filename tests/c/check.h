/* check.h - the small test harness of the C tests: CHECK / CHECK_RC mark the running test failed, RUN runs one
 * test and counts it. Each test program includes it once and prints "N passed, N failed" at the end. */
#ifndef SKINLAB_TEST_CHECK_H
#define SKINLAB_TEST_CHECK_H

#include "skinlab.h"

#include <stdio.h>
#include <time.h>

static int g_passed, g_failed, g_current_failed;

#define CHECK(cond)                                                                                                \
    do {                                                                                                           \
        if (!(cond)) {                                                                                             \
            fprintf(stderr, "  %s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond);                             \
            g_current_failed = 1;                                                                                  \
        }                                                                                                          \
    } while (0)

#define CHECK_RC(expr, want)                                                                                       \
    do {                                                                                                           \
        int32_t rc_ = (expr);                                                                                      \
        if (rc_ != (want)) {                                                                                       \
            fprintf(stderr, "  %s:%d: %s returned %d (%s), wanted %d\n", __FILE__, __LINE__, #expr, (int)rc_,     \
                    skl_result_string(rc_), (int)(want));                                                          \
            g_current_failed = 1;                                                                                  \
        }                                                                                                          \
    } while (0)

/* Each test program defines it: puts shared state (the random generator) back to its start, so that a test's data
 * do not depend on which tests ran before it. */
static void test_setup(void);

static void run_test(const char *name, void (*fn)(void))
{
    g_current_failed = 0;
    test_setup();
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    fn();
    clock_gettime(CLOCK_MONOTONIC, &t1);
    const double ms = 1e3 * (double)(t1.tv_sec - t0.tv_sec) + 1e-6 * (double)(t1.tv_nsec - t0.tv_nsec);
    if (g_current_failed) {
        fprintf(stderr, "FAIL %s\n", name);
        g_failed++;
    } else {
        printf("ok   %s (%.0f ms)\n", name, ms);
        g_passed++;
    }
}
#define RUN(fn) run_test(#fn, fn)

#endif /* SKINLAB_TEST_CHECK_H */
