/* methods.c - benchmark of SKL_METHOD_BLEND and SKL_METHOD_COR beside LBS and DQS, and of the COR precompute.
 *
 *   build/bench/bench_methods [--vertices N] [--small N] [--runs R] [--threads 1,2] [--out DIR]
 *
 * Mesh: the kernel benchmark's synthetic tree tube (bench_mesh_tree, 64 bones), with the triangles of its per-bone
 * grids. Kernels: for each output set and thread count (one context each) the streaming reference, LBS, DQS, BLEND
 * (factor 0.5 on every vertex: every chunk mixes, the costly case) and COR are timed round-robin, median of R rounds
 * after warm-up. Precompute: skl_bind_compute_cor on the N-vertex tree and on a --small one, each thread count.
 * Writes OUT/methods.json and OUT/methods.md. */
#define _DEFAULT_SOURCE
#define _POSIX_C_SOURCE 200809L
#include "bench.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "skinlab.h"

#define DIE(what, rc) bench_die_skl("bench_methods", what, rc)

#define MAX_RUNS 101
#define MAX_THREADS 8
#define N_POSES 4
#define WARMUP 2
#define SEED ((uint64_t)0x5EED2026u)
#define N_KINDS 8
#define KIND_STREAM 4 /* the methods are 0..3 */
#define KIND_PAINTED 5 /* BLEND with per-vertex factors: 1 where the strongest weight is below 0.5, else 0 */
#define KIND_REGION 6  /* BLEND with a painted region: 1 on one side of a plane, 0 on the other, a smooth band between */
#define KIND_SCALED 7  /* DQS on the same poses with one bone stretched 1.2 times along its y: Blender's scale split */

static const char *const kind_names[N_KINDS] = {"LBS", "DQS", "BLEND", "COR", "stream", "BLEND painted",
                                                "BLEND region", "DQS scaled"};

typedef struct options {
    size_t n_vertices, n_small;
    int runs;
    unsigned threads[MAX_THREADS];
    int n_threads;
    int precompute_only; /* --precompute-only 1: skip the kernel timings */
    const char *out_dir;
} options;

typedef struct row {
    int normals;
    unsigned threads;
    double median_ms[N_KINDS], min_ms[N_KINDS];
} row;

typedef struct pre_row {
    size_t n_vertices, n_triangles;
    unsigned threads;
    double median_s, min_s;
    int runs;
} pre_row;

static options parse_args(int argc, char **argv)
{
    const long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    options o = {1000000, 50000, 11, {1}, 1, 0, "build/bench"};
    if (ncpu > 1) o.threads[o.n_threads++] = (unsigned)ncpu;
    for (int i = 1; i + 1 < argc; i += 2) {
        const char *a = argv[i], *v = argv[i + 1];
        if (!strcmp(a, "--vertices")) o.n_vertices = (size_t)strtoull(v, NULL, 10);
        else if (!strcmp(a, "--small")) o.n_small = (size_t)strtoull(v, NULL, 10);
        else if (!strcmp(a, "--runs")) o.runs = atoi(v);
        else if (!strcmp(a, "--out")) o.out_dir = v;
        else if (!strcmp(a, "--precompute-only")) o.precompute_only = atoi(v);
        else if (!strcmp(a, "--threads")) {
            o.n_threads = bench_parse_threads("bench_methods", v, o.threads, MAX_THREADS);
        } else {
            fprintf(stderr, "usage: bench_methods [--vertices N] [--small N] [--runs R] [--threads 1,2] [--out DIR]\n");
            exit(2);
        }
    }
    if (argc % 2 == 0 || o.n_vertices < 1000 || o.n_small < 1000 || o.runs < 1 || o.runs > MAX_RUNS || !o.n_threads) {
        fprintf(stderr, "bench_methods: --vertices and --small >= 1000, --runs 1..%d\n", MAX_RUNS);
        exit(2);
    }
    return o;
}

/* The triangles of bench_mesh_tree's tubes: per bone a grid of rings x around vertices, in that order (the same
 * split of the vertices among the bones as mesh.c), two triangles a quad between full rings; tubes stay open. */
static uint32_t *tree_triangles(size_t n_vertices, size_t n_bones, size_t *n_out)
{
    uint32_t *t = malloc(6 * n_vertices * sizeof *t + 12);
    if (!t) {
        fprintf(stderr, "bench_methods: out of memory\n");
        exit(1);
    }
    size_t n = 0;
    for (size_t b = 0, v0 = 0; b < n_bones; b++) {
        const size_t count = n_vertices / n_bones + (b < n_vertices % n_bones ? 1u : 0u);
        size_t around = 1;
        while (around * around < count) around++; /* ceil(sqrt(count)), as mesh.c */
        for (size_t r = 0; (r + 2) * around <= count; r++)
            for (size_t s = 0; s < around; s++) {
                const uint32_t a = (uint32_t)(v0 + r * around + s), c = (uint32_t)(v0 + r * around + (s + 1) % around);
                const uint32_t q[6] = {a, c, (uint32_t)(a + around), c, (uint32_t)(c + around), (uint32_t)(a + around)};
                memcpy(t + 3 * n, q, sizeof q);
                n += 2;
            }
        v0 += count;
    }
    *n_out = n;
    return t;
}

static skl_bind *bind_tree(const bench_mesh *m, int normals, float blend, const float *factors)
{
    skl_bind_options o;
    memset(&o, 0, sizeof o);
    o.layout = SKL_BIND_OPTIONS_LAYOUT_2;
    o.blend_factor = blend;
    o.blend_weights = factors;
    skl_bind *b = NULL;
    const int32_t rc = skl_bind_create(m->n_vertices, m->positions, normals ? m->normals : NULL, m->offsets, m->bones,
                                       m->weights, m->n_bones, &o, &b);
    if (rc != SKL_OK) DIE("skl_bind_create", rc);
    return b;
}

/* Median (and best) seconds of skl_bind_compute_cor over runs. */
static pre_row time_precompute(const bench_mesh *m, const uint32_t *tri, size_t n_tri, skl_context *ctx,
                               unsigned threads, int runs)
{
    skl_bind *b = bind_tree(m, 0, 0.0f, NULL);
    double t[MAX_RUNS];
    for (int r = 0; r < runs; r++) {
        const double t0 = bench_now();
        const int32_t rc = skl_bind_compute_cor(ctx, b, n_tri, tri, 0.0f, 0.0f);
        t[r] = bench_now() - t0;
        if (rc != SKL_OK) DIE("skl_bind_compute_cor", rc);
    }
    skl_bind_destroy(b);
    pre_row p = {m->n_vertices, n_tri, threads, 0.0, 0.0, runs};
    p.median_s = bench_median_min(t, runs, &p.min_s);
    return p;
}

static row time_kernels(const bench_mesh *m, const skl_bind *b, const skl_bind *painted, const skl_bind *region,
                        int normals, skl_context *ctx, unsigned threads, const float *poses, int runs)
{
    const size_t n = m->n_vertices;
    const size_t bytes_read = skl_bind_memory_bytes(b) + 12 * sizeof(float) * m->n_bones;
    const size_t bytes_written = (normals ? 6u : 3u) * sizeof(float) * n;
    float *pos = bench_alloc(3 * n * sizeof(float)), *nrm = normals ? bench_alloc(3 * n * sizeof(float)) : NULL;
    bench_stream *s = bench_stream_create(threads, bytes_read, bytes_written);
    if (!s) {
        fprintf(stderr, "bench_methods: cannot start the stream pool\n");
        exit(1);
    }
    static double t[N_KINDS][MAX_RUNS], t_nt[MAX_RUNS];
    int order[N_KINDS + 1]; /* the cases, N_KINDS = the stream with non-temporal stores; shuffled every round */
    for (int k = 0; k <= N_KINDS; k++) order[k] = k;
    uint64_t rng = 0x5EED5EEDu + threads + (uint64_t)normals;
    for (int r = -WARMUP; r < runs; r++) {
        const float *mtx = poses + 12 * m->n_bones * (size_t)((r + WARMUP) % N_POSES);
        float *stretched = bench_alloc(12 * m->n_bones * sizeof(float));
        memcpy(stretched, mtx, 12 * m->n_bones * sizeof(float));
        for (int i = 0; i < 3; i++) stretched[12 * 3 + 4 * i + 1] *= 1.2f; /* bone 3's y column */
        bench_shuffle(order, N_KINDS + 1, &rng);
        for (int c = 0; c <= N_KINDS; c++) {
            const int k = order[c];
            const double t0 = bench_now();
            if (k == N_KINDS) {
                bench_stream_run(s, 1);
                if (r >= 0) t_nt[r] = 1e3 * (bench_now() - t0);
                continue;
            }
            if (k == KIND_STREAM) {
                bench_stream_run(s, 0);
            } else {
                const skl_bind *bk = k == KIND_PAINTED ? painted : k == KIND_REGION ? region : b;
                const int32_t method = k == KIND_PAINTED || k == KIND_REGION ? SKL_METHOD_BLEND
                                       : k == KIND_SCALED                    ? SKL_METHOD_DQS
                                                                             : k;
                const int32_t rc =
                    skl_deform(ctx, bk, method, k == KIND_SCALED ? stretched : mtx, m->n_bones, pos, nrm, n);
                if (rc != SKL_OK) DIE("skl_deform", rc);
            }
            if (r >= 0) t[k][r] = 1e3 * (bench_now() - t0);
        }
        free(stretched);
    }
    row w = {normals, threads, {0}, {0}};
    for (int k = 0; k < N_KINDS; k++) w.median_ms[k] = bench_median_min(t[k], runs, &w.min_ms[k]);
    double nt_min;
    const double nt = bench_median_min(t_nt, runs, &nt_min);
    if (bench_stream_has_nontemporal(s) && nt < w.median_ms[KIND_STREAM]) { /* the faster variant is the limit */
        w.median_ms[KIND_STREAM] = nt;
        w.min_ms[KIND_STREAM] = nt_min;
    }
    bench_stream_destroy(s);
    free(pos);
    free(nrm);
    return w;
}

int main(int argc, char **argv)
{
    const options o = parse_args(argc, argv);
    char date[32], path[1024];
    const time_t now = time(NULL);
    strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", gmtime(&now));
    double load[2] = {-1, -1};
    if (getloadavg(load, 1) != 1) load[0] = -1;

    skl_context *ctx[MAX_THREADS];
    for (int i = 0; i < o.n_threads; i++) {
        const int32_t rc = skl_context_create(o.threads[i], 0, &ctx[i]);
        if (rc != SKL_OK) DIE("skl_context_create", rc);
    }
    printf("methods benchmark: threads");
    for (int i = 0; i < o.n_threads; i++) printf(" %u", o.threads[i]);
    printf(", kernels %s, %d runs\n", skl_context_simd(ctx[0]) == SKL_SIMD_AVX512 ? "avx512"
           : skl_context_simd(ctx[0]) == SKL_SIMD_AVX2                          ? "avx2"
                                                                                  : "scalar", o.runs);

    /* precompute: the small tree, then the large one */
    static pre_row pre[2 * MAX_THREADS];
    int n_pre = 0;
    const size_t sizes[2] = {o.n_small, o.n_vertices};
    for (int si = 0; si < 2; si++) {
        bench_mesh m;
        if (bench_mesh_tree(sizes[si], 64, SEED, &m) != 0) return 1;
        size_t n_tri;
        uint32_t *tri = tree_triangles(m.n_vertices, m.n_bones, &n_tri);
        for (int ti = 0; ti < o.n_threads; ti++) {
            pre[n_pre] = time_precompute(&m, tri, n_tri, ctx[ti], o.threads[ti], si == 0 ? 5 : o.precompute_only ? 1 : 3);
            printf("  COR precompute, tree %zu vertices %zu triangles, %u thr: %.3f s (best %.3f s)\n",
                   pre[n_pre].n_vertices, n_tri, o.threads[ti], pre[n_pre].median_s, pre[n_pre].min_s);
            n_pre++;
        }
        free(tri);
        bench_mesh_free(&m);
    }

    /* kernels on the large tree */
    bench_mesh m;
    if (bench_mesh_tree(o.n_vertices, 64, SEED, &m) != 0) return 1;
    size_t n_tri;
    uint32_t *tri = tree_triangles(m.n_vertices, m.n_bones, &n_tri);
    float *poses = bench_poses(m.n_bones, N_POSES, m.extent, SEED);
    static row rows[2 * MAX_THREADS];
    int n_rows = 0;
    float *paint = malloc(m.n_vertices * sizeof(float));
    size_t n_painted = 0;
    if (!paint) return 1;
    for (size_t v = 0; v < m.n_vertices; v++) {
        float top = 0.0f;
        for (uint32_t j = m.offsets[v]; j < m.offsets[v + 1]; j++) top = m.weights[j] > top ? m.weights[j] : top;
        paint[v] = top < 0.5f ? 1.0f : 0.0f;
        n_painted += top < 0.5f;
    }
    /* A region as a rigger paints one: DQS above the middle of the tallest axis, LBS below, a smooth 5% band */
    float *region = malloc(m.n_vertices * sizeof(float));
    size_t n_region_dqs = 0, n_region_band = 0;
    if (!region) return 1;
    {
        float lo[3], hi[3];
        for (int e = 0; e < 3; e++) lo[e] = hi[e] = m.positions[e];
        for (size_t v = 0; v < m.n_vertices; v++)
            for (int e = 0; e < 3; e++) {
                const float x = m.positions[3 * v + (size_t)e];
                lo[e] = x < lo[e] ? x : lo[e];
                hi[e] = x > hi[e] ? x : hi[e];
            }
        int ax = 0;
        for (int e = 1; e < 3; e++) ax = hi[e] - lo[e] > hi[ax] - lo[ax] ? e : ax;
        const float mid = 0.5f * (lo[ax] + hi[ax]), band = 0.05f * (hi[ax] - lo[ax]);
        for (size_t v = 0; v < m.n_vertices; v++) {
            float t = (m.positions[3 * v + (size_t)ax] - mid) / band + 0.5f;
            t = t < 0.0f ? 0.0f : t > 1.0f ? 1.0f : t;
            region[v] = t * t * (3.0f - 2.0f * t);
            n_region_dqs += region[v] == 1.0f;
            n_region_band += region[v] > 0.0f && region[v] < 1.0f;
        }
    }
    for (int nr = 0; nr < 2 && !o.precompute_only; nr++) {
        skl_bind *b = bind_tree(&m, nr, 0.5f, NULL), *bp = bind_tree(&m, nr, 0.0f, paint),
                 *br = bind_tree(&m, nr, 0.0f, region);
        const int32_t rc = skl_bind_compute_cor(ctx[o.n_threads - 1], b, n_tri, tri, 0.0f, 0.0f);
        if (rc != SKL_OK) DIE("skl_bind_compute_cor", rc);
        for (int ti = 0; ti < o.n_threads; ti++) {
            row *w = &rows[n_rows++];
            *w = time_kernels(&m, b, bp, br, nr, ctx[ti], o.threads[ti], poses, o.runs);
            printf("  %-17s %u thr: LBS %.2f  DQS %.2f  BLEND %.2f (%.2f x DQS)  painted %.2f (%.2f)  region %.2f (%.2f)"
                   "  COR %.2f (%.2f x DQS)  DQS scaled %.2f (%.2f)  stream %.2f ms\n",
                   nr ? "positions+normals" : "positions", o.threads[ti], w->median_ms[0], w->median_ms[1],
                   w->median_ms[2], w->median_ms[2] / w->median_ms[1], w->median_ms[KIND_PAINTED],
                   w->median_ms[KIND_PAINTED] / w->median_ms[1], w->median_ms[KIND_REGION],
                   w->median_ms[KIND_REGION] / w->median_ms[1], w->median_ms[3], w->median_ms[3] / w->median_ms[1],
                   w->median_ms[KIND_SCALED], w->median_ms[KIND_SCALED] / w->median_ms[1], w->median_ms[KIND_STREAM]);
        }
        skl_bind_destroy(b);
        skl_bind_destroy(bp);
        skl_bind_destroy(br);
    }
    if (getloadavg(load + 1, 1) != 1) load[1] = -1;

    snprintf(path, sizeof path, "%s/methods.md", o.out_dir);
    FILE *f = fopen(path, "w");
    if (!f) {
        perror(path);
        return 1;
    }
    fprintf(f, "# Skinlab BLEND and COR benchmark\n\n%s, %ld logical CPUs (1-minute load %.1f at the start, %.1f at the "
               "end). Mesh: %s, %zu vertices, %zu bones, %zu triangles. Poses: rigid, random (up to 90 degrees), "
               "fixed seed. BLEND: factor 0.5 on every vertex (every block of 16 vertices, or 64-vertex chunk on the "
               "AVX2 kernels, runs LBS and DQS: the costly case; one whose factors are all 0 or all 1 costs LBS or "
               "DQS alone); BLEND painted: factor 1 on the vertices whose "
               "strongest weight is below 0.5 (%.1f%% of them, scattered: the worst case for per-vertex factors), 0 "
               "elsewhere; BLEND region: a region as a rigger paints one, factor 1 above the middle of the mesh's "
               "tallest axis (%.1f%% of the vertices), 0 below, a smooth band of 5%% of the height between (%.1f%% "
               "of the vertices); DQS scaled: DQS on the same poses with one bone stretched 1.2 times along its y axis, so "
               "every vertex takes Blender's scale split (as a stretchy rig does). Median of %d rounds after %d "
               "warm-up rounds, the eight cases round-robin. \"of stream\" = streaming-reference time / kernel time (the "
               "reference moves the bind's bytes; COR reads 12 bytes a vertex more, its centres).\n\n",
            date, sysconf(_SC_NPROCESSORS_ONLN), load[0], load[1], m.description, m.n_vertices, m.n_bones, n_tri,
            100.0 * (double)n_painted / (double)m.n_vertices, 100.0 * (double)n_region_dqs / (double)m.n_vertices,
            100.0 * (double)n_region_band / (double)m.n_vertices, o.runs, WARMUP);
    fprintf(f, "| outputs | threads | method | ms | best ms | Mvert/s | of stream | / DQS |\n"
               "|---|---|---|---|---|---|---|---|\n");
    for (int i = 0; i < n_rows; i++)
        for (int k = 0; k < N_KINDS; k++)
            if (k != KIND_STREAM) fprintf(f, "| %s | %u | %s | %.2f | %.2f | %.0f | %.2f | %.2f |\n",
                    rows[i].normals ? "positions+normals" : "positions", rows[i].threads, kind_names[k],
                    rows[i].median_ms[k], rows[i].min_ms[k], (double)m.n_vertices / (1e3 * rows[i].median_ms[k]),
                    rows[i].median_ms[KIND_STREAM] / rows[i].median_ms[k], rows[i].median_ms[k] / rows[i].median_ms[1]);
    fprintf(f, "\n## COR precompute (skl_bind_compute_cor; targets: <= 1 s at 50k vertices, <= 10 s at 1M)\n\n"
               "| vertices | triangles | threads | median s | best s | runs | target |\n|---|---|---|---|---|---|---|\n");
    for (int i = 0; i < n_pre; i++) {
        const double limit = pre[i].n_vertices <= 50000 ? 1.0 : pre[i].n_vertices <= 1000000 ? 10.0 : 0.0;
        fprintf(f, "| %zu | %zu | %u | %.3f | %.3f | %d | %s |\n", pre[i].n_vertices, pre[i].n_triangles,
                pre[i].threads, pre[i].median_s, pre[i].min_s, pre[i].runs,
                limit == 0.0 ? "-" : pre[i].median_s <= limit ? "PASS" : "FAIL");
    }
    fclose(f);
    printf("wrote %s\n", path);

    snprintf(path, sizeof path, "%s/methods.json", o.out_dir);
    f = fopen(path, "w");
    if (!f) {
        perror(path);
        return 1;
    }
    fprintf(f, "{\n  \"benchmark\": \"skinlab methods\",\n  \"date\": \"%s\",\n  \"logical_cpus\": %ld,\n"
               "  \"load_average_1min\": [%.2f, %.2f],\n  \"mesh\": {\"name\": \"%s\", \"vertices\": %zu, \"bones\": %zu, "
               "\"triangles\": %zu},\n  \"blend_factor\": 0.5,\n  \"runs\": %d,\n  \"kernels\": [\n",
            date, sysconf(_SC_NPROCESSORS_ONLN), load[0], load[1], m.name, m.n_vertices, m.n_bones, n_tri, o.runs);
    for (int i = 0; i < n_rows; i++)
        for (int k = 0; k < N_KINDS; k++)
            fprintf(f, "    {\"outputs\": \"%s\", \"threads\": %u, \"kind\": \"%s\", \"median_ms\": %.4f, \"min_ms\": %.4f, "
                       "\"mverts_per_s\": %.2f, \"fraction_of_stream\": %.4f, \"over_dqs\": %.4f}%s\n",
                    rows[i].normals ? "positions+normals" : "positions", rows[i].threads, kind_names[k],
                    rows[i].median_ms[k], rows[i].min_ms[k], (double)m.n_vertices / (1e3 * rows[i].median_ms[k]),
                    rows[i].median_ms[KIND_STREAM] / rows[i].median_ms[k], rows[i].median_ms[k] / rows[i].median_ms[1],
                    i + 1 < n_rows || k + 1 < N_KINDS ? "," : "");
    fprintf(f, "  ],\n  \"cor_precompute\": [\n");
    for (int i = 0; i < n_pre; i++)
        fprintf(f, "    {\"vertices\": %zu, \"triangles\": %zu, \"threads\": %u, \"median_s\": %.4f, \"min_s\": %.4f, "
                   "\"runs\": %d}%s\n",
                pre[i].n_vertices, pre[i].n_triangles, pre[i].threads, pre[i].median_s, pre[i].min_s, pre[i].runs,
                i + 1 < n_pre ? "," : "");
    fprintf(f, "  ]\n}\n");
    fclose(f);
    printf("wrote %s\n", path);

    free(poses);
    free(paint);
    free(region);
    free(tri);
    bench_mesh_free(&m);
    for (int i = 0; i < o.n_threads; i++) skl_context_destroy(ctx[i]);
    return 0;
}
