/* cpu.c - what the benchmarks record about the CPU they ran on. */
#include "bench.h"

#include <stdio.h>
#include <string.h>

void bench_cpu_model(char *out, size_t size)
{
    snprintf(out, size, "unknown");
    FILE *f = fopen("/proc/cpuinfo", "r");
    if (!f)
        return;
    char line[512];
    while (fgets(line, sizeof line, f)) {
        if (!strncmp(line, "model name", 10)) {
            char *c = strchr(line, ':');
            if (c) {
                c += strspn(c + 1, " \t") + 1;
                c[strcspn(c, "\n")] = 0;
                snprintf(out, size, "%s", c);
            }
            break;
        }
    }
    fclose(f);
}

/* The SIMD flags that matter to the kernels, as /proc/cpuinfo lists them. */
void bench_cpu_flags(char *out, size_t size)
{
    static const char *const wanted[] = {"sse4_2", "avx", "avx2", "fma", "avx512f"};
    static char line[16384];
    out[0] = 0;
    FILE *f = fopen("/proc/cpuinfo", "r");
    if (!f)
        return;
    while (fgets(line, sizeof line, f) && strncmp(line, "flags", 5))
        ;
    fclose(f);
    line[strcspn(line, "\n")] = ' '; /* each flag, the last one too, is followed by a space */
    for (size_t i = 0; i < sizeof wanted / sizeof wanted[0]; i++) {
        char key[32];
        snprintf(key, sizeof key, " %s ", wanted[i]);
        if (!strncmp(line, "flags", 5) && strstr(line, key)) {
            size_t len = strlen(out);
            snprintf(out + len, size - len, "%s%s", len ? " " : "", wanted[i]);
        }
    }
}
