/* instr.c - one kernel case for an instruction count under callgrind (bench/run.sh instructions runs it).
 *
 *   build/bench/bench_instr [--vertices N] [--reps R] [--skin FILE] MESH METHOD OUTPUTS LEVEL POSE
 *     MESH tree|cesiumman  METHOD lbs|dqs  OUTPUTS positions|normals  LEVEL default|avx2|scalar
 *     POSE rigid|wide|wide-strongest
 *
 * Binds the mesh, deforms it once untimed (first touch), then R times between CALLGRIND_ZERO_STATS and
 * CALLGRIND_DUMP_STATS, so the dump holds the deforms' instructions only; prints the vertex count and the SIMD
 * level the context chose. Under valgrind the CPU has no AVX-512 (valgrind does not emulate it), so "default" is the
 * AVX2 kernels. Instruction counts do not move with machine load, unlike times. Poses as bench_kernel's (rigid:
 * bench_poses; wide: each rotation applied twice, so the DQS sign rules part on many vertices; wide-strongest: the
 * same with a bind under SKL_DQ_SIGN_STRONGEST). */
#define _POSIX_C_SOURCE 200809L
#include "bench.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <valgrind/callgrind.h>

#include "skinlab.h"

#define SEED ((uint64_t)0x5EED2026u)

static int usage(void)
{
    fprintf(stderr, "usage: bench_instr [--vertices N] [--reps R] [--skin FILE] tree|cesiumman lbs|dqs "
                    "positions|normals default|avx2|scalar rigid|wide|wide-strongest\n");
    return 2;
}

int main(int argc, char **argv)
{
    size_t n = 100000;
    int reps = 4;
    const char *skin = "build/bench/cesiumman.skin", *arg[5];
    int n_arg = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--vertices") && i + 1 < argc)
            n = (size_t)strtoull(argv[++i], NULL, 10);
        else if (!strcmp(argv[i], "--reps") && i + 1 < argc)
            reps = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--skin") && i + 1 < argc)
            skin = argv[++i];
        else if (n_arg < 5)
            arg[n_arg++] = argv[i];
        else
            return usage();
    }
    if (n_arg != 5 || reps < 1 || n < 1000)
        return usage();
    const int method = !strcmp(arg[1], "dqs") ? SKL_METHOD_DQS : SKL_METHOD_LBS;
    const int normals = !strcmp(arg[2], "normals");
    const uint32_t flags = !strcmp(arg[3], "avx2") ? SKL_CONTEXT_FORCE_AVX2
                           : !strcmp(arg[3], "scalar") ? SKL_CONTEXT_FORCE_SCALAR
                                                       : 0u;
    const int wide = !strncmp(arg[4], "wide", 4), strongest = !strcmp(arg[4], "wide-strongest");
    bench_mesh m;
    if ((!strcmp(arg[0], "cesiumman") ? bench_mesh_tiled(skin, n, &m) : bench_mesh_tree(n, 64, SEED, &m)) != 0)
        return 1;
    float *poses = bench_poses(m.n_bones, 1, m.extent, SEED);
    if (wide) { /* M M: the rotation twice, t' = R t + t (as bench_kernel's wide poses) */
        float *w = bench_alloc(12 * m.n_bones * sizeof(float));
        for (size_t i = 0; i < m.n_bones; i++) {
            const float *a = poses + 12 * i;
            float *o = w + 12 * i;
            for (int r = 0; r < 3; r++)
                for (int col = 0; col < 4; col++)
                    o[4 * r + col] = a[4 * r] * a[col] + a[4 * r + 1] * a[4 + col] + a[4 * r + 2] * a[8 + col] +
                                     (col == 3 ? a[4 * r + 3] : 0.0f);
        }
        free(poses);
        poses = w;
    }
    skl_bind_options so;
    memset(&so, 0, sizeof so);
    so.layout = SKL_BIND_OPTIONS_LAYOUT_2;
    so.dq_sign = strongest ? SKL_DQ_SIGN_STRONGEST : SKL_DQ_SIGN_BLENDER;
    skl_bind *b = NULL;
    skl_context *ctx = NULL;
    if (skl_bind_create(m.n_vertices, m.positions, normals ? m.normals : NULL, m.offsets, m.bones, m.weights,
                        m.n_bones, &so, &b) != SKL_OK ||
        skl_context_create(1, flags, &ctx) != SKL_OK)
        return 1;
    float *pos = bench_alloc(3 * m.n_vertices * sizeof(float));
    float *nrm = normals ? bench_alloc(3 * m.n_vertices * sizeof(float)) : NULL;
    if (skl_deform(ctx, b, method, poses, m.n_bones, pos, nrm, m.n_vertices) != SKL_OK)
        return 1;
    CALLGRIND_ZERO_STATS;
    for (int r = 0; r < reps; r++)
        if (skl_deform(ctx, b, method, poses, m.n_bones, pos, nrm, m.n_vertices) != SKL_OK)
            return 1;
    CALLGRIND_DUMP_STATS_AT("deforms");
    const unsigned simd = skl_context_simd(ctx);
    printf("vertices %zu reps %d simd %s\n", m.n_vertices, reps,
           simd == SKL_SIMD_AVX512 ? "avx512" : simd == SKL_SIMD_AVX2 ? "avx2" : "scalar");
    skl_context_destroy(ctx);
    skl_bind_destroy(b);
    bench_mesh_free(&m);
    free(poses);
    free(pos);
    free(nrm);
    return 0;
}
