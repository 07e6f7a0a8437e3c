/* flags.c - the block kernels against build flags: one library build per variant (bench/run.sh flags builds them),
 * this program loaded against each in turn (LD_LIBRARY_PATH), several times interleaved, so drifting machine load
 * hits every variant alike.
 *
 *   build/bench/bench_flags [--vertices N] [--runs R] LABEL
 *
 * Prints one line a case: LABEL method outputs level median_ms, where the time is the calling thread's CPU time
 * (1-thread contexts run every chunk on it), so time the machine gives to other processes is not counted. */
#define _POSIX_C_SOURCE 200809L
#include "bench.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "skinlab.h"

#define MAX_RUNS 101

int main(int argc, char **argv)
{
    size_t n = 500000;
    int runs = 15;
    const char *label = NULL;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--vertices") && i + 1 < argc)
            n = (size_t)strtoull(argv[++i], NULL, 10);
        else if (!strcmp(argv[i], "--runs") && i + 1 < argc)
            runs = atoi(argv[++i]);
        else
            label = argv[i];
    }
    if (!label || runs < 1 || runs > MAX_RUNS || n < 1000) {
        fprintf(stderr, "usage: bench_flags [--vertices N] [--runs R] LABEL\n");
        return 2;
    }
    if (skl_abi_version() != SKL_ABI_VERSION) {
        fprintf(stderr, "bench_flags: library ABI %u, header %u\n", skl_abi_version(), SKL_ABI_VERSION);
        return 1;
    }
    bench_mesh m;
    if (bench_mesh_tree(n, 64, 0x5EED2026u, &m) != 0)
        return 1;
    float *poses = bench_poses(m.n_bones, 4, m.extent, 0x5EED2026u);
    skl_bind *b = NULL;
    if (skl_bind_create(m.n_vertices, m.positions, m.normals, m.offsets, m.bones, m.weights, m.n_bones, NULL, &b) !=
        SKL_OK)
        return 1;
    const uint32_t flags[2] = {0u, SKL_CONTEXT_FORCE_AVX2};
    skl_context *ctx[2];
    for (int l = 0; l < 2; l++)
        if (skl_context_create(1, flags[l], &ctx[l]) != SKL_OK)
            return 1;
    float *pos = bench_alloc(3 * m.n_vertices * sizeof(float)), *nrm = bench_alloc(3 * m.n_vertices * sizeof(float));
    for (int l = 0; l < 2; l++)
        for (int method = SKL_METHOD_LBS; method <= SKL_METHOD_DQS; method++)
            for (int normals = 0; normals < 2; normals++) {
                double t[MAX_RUNS];
                for (int r = -2; r < runs; r++) {
                    const double c0 = bench_thread_cpu();
                    if (skl_deform(ctx[l], b, method, poses + 12 * m.n_bones * (size_t)((r + 2) % 4), m.n_bones, pos,
                                   normals ? nrm : NULL, m.n_vertices) != SKL_OK)
                        return 1;
                    if (r >= 0)
                        t[r] = 1e3 * (bench_thread_cpu() - c0);
                }
                bench_sort(t, runs);
                const unsigned simd = skl_context_simd(ctx[l]);
                printf("%s %s %s %s %.4f\n", label, method == SKL_METHOD_LBS ? "LBS" : "DQS",
                       normals ? "positions+normals" : "positions",
                       simd == SKL_SIMD_AVX512 ? "avx512" : simd == SKL_SIMD_AVX2 ? "avx2" : "scalar", t[runs / 2]);
            }
    for (int l = 0; l < 2; l++)
        skl_context_destroy(ctx[l]);
    skl_bind_destroy(b);
    bench_mesh_free(&m);
    free(poses);
    free(pos);
    free(nrm);
    return 0;
}
