/* check.h - the small test harness of the C tests: CHECK / CHECK_RC mark the running test failed, RUN runs one
 * test and counts it. Each test program includes it once and prints "N passed, N failed" at the end. */
#ifndef SKINLAB_TEST_CHECK_H
#define SKINLAB_TEST_CHECK_H

#include "skinlab.h"

#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#if defined(_WIN32)
/* The Windows C runtime has _putenv_s in place of POSIX's setenv (an empty value removes the variable). The tests
 * and skinlab.dll share msvcrt's environment, so the library's getenv sees the change. */
static inline int setenv(const char *name, const char *value, int overwrite)
{
    if (!overwrite && getenv(name)) return 0;
    return _putenv_s(name, value);
}
static inline int unsetenv(const char *name) { return _putenv_s(name, ""); }
#endif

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

/* A small fixed-seed generator (xorshift32). Each program defines TEST_SEED before including this file; every test
 * starts from that seed (run_test calls test_setup), so a test's data do not depend on which tests ran before it. */
static uint32_t g_rng = TEST_SEED;
static void test_setup(void) { g_rng = TEST_SEED; }
static uint32_t rnd(void)
{
    g_rng ^= g_rng << 13;
    g_rng ^= g_rng >> 17;
    g_rng ^= g_rng << 5;
    return g_rng;
}
static float rndf(float lo, float hi) { return lo + (hi - lo) * (float)(rnd() & 0xFFFFFF) / 16777216.0f; }

/* A context, or the test marked failed. */
static skl_context *new_ctx(uint32_t threads, uint32_t flags)
{
    skl_context *ctx = NULL;
    int32_t rc = skl_context_create(threads, flags, &ctx);
    if (rc != SKL_OK) {
        fprintf(stderr, "  context failed: %s\n", skl_result_string(rc));
        g_current_failed = 1;
    }
    return ctx;
}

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
