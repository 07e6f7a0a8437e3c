/* util.c - what every kernel-benchmark program needs besides meshes: medians, the --threads list, a failed call. */
#define _POSIX_C_SOURCE 200809L
#include "bench.h"

#include <stdio.h>
#include <stdlib.h>

#include "skinlab.h"

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

double bench_median_min(double *v, int n, double *min)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    if (min) *min = v[0];
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void bench_sort(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
}

int bench_parse_threads(const char *prog, const char *s, unsigned *threads, int max)
{
    int n = 0;
    while (*s && n < max) {
        char *end;
        const unsigned long t = strtoul(s, &end, 10);
        if (end == s || t < 1 || t > 256) {
            fprintf(stderr, "%s: bad --threads list\n", prog);
            exit(2);
        }
        threads[n++] = (unsigned)t;
        s = *end == ',' ? end + 1 : end;
    }
    return n;
}

void bench_die_skl(const char *prog, const char *what, int32_t rc)
{
    fprintf(stderr, "%s: %s failed: %s (%d)\n", prog, what, skl_result_string(rc), (int)rc);
    exit(1);
}
