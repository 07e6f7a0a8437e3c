/* main.c - Skinlab's kernel benchmark: LBS and DQS throughput against a streaming reference.
 *
 *   build/bench/bench_kernel [--vertices N] [--runs R] [--threads 1,2] [--skin FILE] [--out DIR]
 *
 * For each mesh (a synthetic tree tube; a real character tiled), each output set (positions; positions+normals),
 * each thread count (one context each) and each SIMD level (default; SKL_CONTEXT_FORCE_AVX2 where the default is
 * AVX-512; SKL_CONTEXT_FORCE_SCALAR), the cases of one group (the stream's two variants, LBS, DQS) are timed in an
 * order shuffled every round, so drifting machine load hits them alike and no case always follows the same
 * neighbour: warm-up rounds first, then the median of R rounds. Writes OUT/kernel.json and OUT/kernel.md. */
#define _DEFAULT_SOURCE /* getloadavg */
#define _POSIX_C_SOURCE 200809L
#include "bench.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "skinlab.h"

#define DIE(what, rc) bench_die_skl("bench", what, rc)

#ifndef BENCH_CFLAGS
#define BENCH_CFLAGS "unknown"
#endif
#if defined(__clang__)
#define BENCH_COMPILER "clang " __clang_version__
#elif defined(__GNUC__)
#define BENCH_COMPILER "gcc " __VERSION__
#else
#define BENCH_COMPILER "unknown"
#endif

#define MAX_RUNS 101
#define MAX_THREADS 8 /* thread counts, not threads */
#define MAX_LEVELS 3  /* SIMD levels timed: default, forced AVX2 (only where the default is AVX-512), forced scalar */
#define MAX_CASES (5 + 2 * MAX_LEVELS)
#define N_POSES 4
#define WARMUP 2
#define SEED ((uint64_t)0x5EED2026u)
#define LBS_STREAM_TARGET 0.5 /* LBS on all threads moves at least half as fast as plain copies */
#define DQS_LBS_TARGET 1.3    /* DQS costs at most 1.3 times LBS */

typedef struct options {
    size_t n_vertices;
    int runs;
    unsigned threads[MAX_THREADS];
    int n_threads;
    const char *skin;
    const char *out_dir;
} options;

/* else an skl_method; KIND_STREAM's result is the faster of the two stream variants */
/* KIND_DQS_WIDE*: DQS under the wide poses (each bone's rotation doubled: up to 180 degrees, so many vertices' bones
 * lie more than 180 degrees apart and the two sign rules part there), Blender's rule and the strongest rule */
enum { KIND_STREAM = -1, KIND_STREAM_NT = -2, KIND_DQS_STRONGEST = -3, KIND_DQS_WIDE = -4, KIND_DQS_WIDE_STRONGEST = -5 };

/* The SIMD levels timed, decided at run time from the default context: level 0 is the default (flags 0), the
 * others forced. The stream is timed once a group and belongs to no level. */
typedef struct level_info {
    uint32_t flags;
    const char *name; /* as a column heading: "AVX2", "scalar" */
    const char *key;  /* in the JSON: "default", "force_avx2", "force_scalar" */
} level_info;

static level_info g_levels[MAX_LEVELS];
static int g_n_levels;
static unsigned g_default_simd; /* skl_context_simd of the default context */

typedef struct result {
    int mesh, normals, level, kind;
    unsigned threads;
    unsigned simd; /* what the context reported */
    double median_ms, min_ms;
    double stream_plain_ms, stream_nt_ms; /* the stream's two variants (medians; 0: not timed) */
    double cpu_ms;                        /* 1 thread: median CPU time of the calling thread (else 0) */
    size_t bytes_read, bytes_written;
} result;

typedef struct check_row {
    int mesh, method, normals;
    bench_check ref;
    int threads_identical;                   /* 1-thread and all-thread outputs bitwise equal, at every level */
    int level_threads_identical[MAX_LEVELS]; /* the same, per level */
    double vs_default[MAX_LEVELS];           /* largest |difference| to the default kernels ([0]: 0) */
    double tolerance;
    int pass;
} check_row;

typedef struct mesh_info {
    bench_mesh mesh;
    bench_set_stats sets;
    size_t influences;
    size_t bind_bytes[2]; /* without, with normals */
    double bind_ms[2];
} mesh_info;

static double g_load[2]; /* 1-minute load average at the start and at the end: how busy the machine was */
static result g_results[512];
static int g_n_results;
static check_row g_checks[16];
static int g_n_checks;

static options parse_args(int argc, char **argv)
{
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    options o = {1000000, 21, {1}, 1, "build/bench/cesiumman.skin", "build/bench"};
    if (ncpu > 1)
        o.threads[o.n_threads++] = (unsigned)ncpu;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!v) {
            fprintf(stderr, "usage: bench_kernel [--vertices N] [--runs R] [--threads 1,2] [--skin F] [--out DIR]\n");
            exit(2);
        }
        if (!strcmp(a, "--vertices"))
            o.n_vertices = (size_t)strtoull(v, NULL, 10);
        else if (!strcmp(a, "--runs"))
            o.runs = atoi(v);
        else if (!strcmp(a, "--threads"))
            o.n_threads = bench_parse_threads("bench", v, o.threads, MAX_THREADS);
        else if (!strcmp(a, "--skin"))
            o.skin = v;
        else if (!strcmp(a, "--out"))
            o.out_dir = v;
        else {
            fprintf(stderr, "bench: unknown option %s\n", a);
            exit(2);
        }
        i++;
    }
    if (o.n_vertices < 1000 || o.runs < 1 || o.runs > MAX_RUNS) {
        fprintf(stderr, "bench: --vertices must be >= 1000 and --runs 1..%d\n", MAX_RUNS);
        exit(2);
    }
    return o;
}

static void bind_mesh(mesh_info *mi, int with_normals, skl_bind **out, skl_bind **out_strongest)
{
    const bench_mesh *m = &mi->mesh;
    double t[3];
    *out = NULL;
    for (int r = 0; r < 3; r++) {
        skl_bind *b = NULL;
        double t0 = bench_now();
        int32_t rc = skl_bind_create(m->n_vertices, m->positions, with_normals ? m->normals : NULL, m->offsets,
                                     m->bones, m->weights, m->n_bones, NULL, &b);
        t[r] = 1e3 * (bench_now() - t0);
        if (rc != SKL_OK)
            DIE("skl_bind_create", rc);
        if (*out)
            skl_bind_destroy(*out);
        *out = b;
    }
    mi->bind_ms[with_normals] = bench_median_min(t, 3, NULL);
    mi->bind_bytes[with_normals] = skl_bind_memory_bytes(*out);
    mi->influences = skl_bind_influence_count(*out);
    skl_bind_options so;
    memset(&so, 0, sizeof so);
    so.layout = SKL_BIND_OPTIONS_LAYOUT_2;
    so.dq_sign = SKL_DQ_SIGN_STRONGEST;
    int32_t rc = skl_bind_create(m->n_vertices, m->positions, with_normals ? m->normals : NULL, m->offsets, m->bones,
                                 m->weights, m->n_bones, &so, out_strongest);
    if (rc != SKL_OK)
        DIE("skl_bind_create", rc);
}

static double max_abs_diff(const float *a, const float *b, size_t n)
{
    double m = 0;
    for (size_t i = 0; i < n; i++) {
        double d = (double)a[i] - (double)b[i];
        d = d < 0 ? -d : d;
        m = d > m ? d : m;
    }
    return m;
}

/* A context on exactly `threads` threads, or exit. */
static skl_context *make_context(unsigned threads, uint32_t flags)
{
    skl_context *c = NULL;
    int32_t rc = skl_context_create(threads, flags, &c);
    if (rc != SKL_OK)
        DIE("skl_context_create", rc);
    if (skl_context_threads(c) != threads) {
        fprintf(stderr, "bench: asked for %u threads, the context has %u\n", threads, skl_context_threads(c));
        exit(1);
    }
    return c;
}

static void deform_or_die(skl_context *ctx, const skl_bind *b, int method, const float *mtx, size_t nb, float *pos,
                          float *nrm, size_t n)
{
    int32_t rc = skl_deform(ctx, b, method, mtx, nb, pos, nrm, n);
    if (rc != SKL_OK)
        DIE("skl_deform", rc);
}

/* Reference check, thread-count invariance at every level and each forced level's difference to the default kernels,
 * for one bind and output set. */
static void run_checks(int mi_index, const mesh_info *mi, const skl_bind *b, int normals,
                       skl_context *ctx[][MAX_LEVELS], int n_ctx, const float *poses)
{
    const bench_mesh *m = &mi->mesh;
    size_t n3 = 3 * m->n_vertices;
    float *p[2][MAX_LEVELS], *nr[2][MAX_LEVELS]; /* [first/last thread count][level] */
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < g_n_levels; j++) {
            p[i][j] = bench_alloc(n3 * sizeof(float));
            nr[i][j] = normals ? bench_alloc(n3 * sizeof(float)) : NULL;
        }
    for (int method = SKL_METHOD_LBS; method <= SKL_METHOD_DQS; method++) {
        for (int i = 0; i < 2; i++)
            for (int j = 0; j < g_n_levels; j++)
                deform_or_die(ctx[i ? n_ctx - 1 : 0][j], b, method, poses, m->n_bones, p[i][j], nr[i][j],
                              m->n_vertices);
        check_row *c = &g_checks[g_n_checks++];
        c->mesh = mi_index, c->method = method, c->normals = normals;
        c->ref = bench_check_deform(m, method, poses, p[1][0], nr[1][0], 4096);
        c->threads_identical = 1;
        for (int j = 0; j < g_n_levels; j++) {
            c->level_threads_identical[j] = !memcmp(p[0][j], p[1][j], n3 * sizeof(float)) &&
                                            (!normals || !memcmp(nr[0][j], nr[1][j], n3 * sizeof(float)));
            c->threads_identical = c->threads_identical && c->level_threads_identical[j];
            c->vs_default[j] = max_abs_diff(p[1][0], p[1][j], n3);
            if (normals) {
                double d = max_abs_diff(nr[1][0], nr[1][j], n3);
                c->vs_default[j] = d > c->vs_default[j] ? d : c->vs_default[j];
            }
        }
        c->tolerance = 1e-5 * m->extent + 1e-6; /* a few float32 ulps of the mesh's size */
        c->pass = c->ref.checked > 0 && c->ref.max_pos_error <= c->tolerance && c->ref.max_normal_error <= 1e-3 &&
                  c->threads_identical;
    }
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < g_n_levels; j++)
            free(p[i][j]), free(nr[i][j]);
}

/* One group: the stream (both variants) and LBS and DQS at each level on one thread count, in an order shuffled
 * every round. The stream moves the
 * bytes the default kernels read (skl_bind_memory_bytes), the reference of every level's "of stream". */
static void run_group(int mi_index, const mesh_info *mi, const skl_bind *b, const skl_bind *strongest, int normals,
                      skl_context *ctx[MAX_LEVELS], unsigned threads, const float *poses, int runs)
{
    const bench_mesh *m = &mi->mesh;
    size_t n = m->n_vertices;
    size_t bytes_read = skl_bind_memory_bytes(b) + 12 * sizeof(float) * m->n_bones;
    size_t bytes_written = (normals ? 6 : 3) * sizeof(float) * n;
    float *pos = bench_alloc(3 * n * sizeof(float)), *nrm = normals ? bench_alloc(3 * n * sizeof(float)) : NULL;
    bench_stream *s = bench_stream_create(threads, bytes_read, bytes_written);
    if (!s) {
        fprintf(stderr, "bench: cannot start the stream pool\n");
        exit(1);
    }
    /* DQS on the default kernels once more with the strongest-influence sign rule (ABI 2's), beside the default rule
     * (Blender's) */
    int kinds[MAX_CASES] = {KIND_STREAM, KIND_STREAM_NT, KIND_DQS_STRONGEST, KIND_DQS_WIDE, KIND_DQS_WIDE_STRONGEST};
    int level[MAX_CASES] = {0}, n_cases = 5;
    float *wide = bench_alloc(12 * m->n_bones * N_POSES * sizeof(float));
    for (size_t i = 0; i < m->n_bones * N_POSES; i++) { /* M M: the rotation twice, t' = R t + t */
        const float *a = poses + 12 * i;
        float *o = wide + 12 * i;
        for (int r = 0; r < 3; r++)
            for (int col = 0; col < 4; col++)
                o[4 * r + col] = a[4 * r] * a[col] + a[4 * r + 1] * a[4 + col] + a[4 * r + 2] * a[8 + col] +
                                 (col == 3 ? a[4 * r + 3] : 0.0f);
    }
    for (int lv = 0; lv < g_n_levels; lv++)
        for (int method = SKL_METHOD_LBS; method <= SKL_METHOD_DQS; method++)
            kinds[n_cases] = method, level[n_cases++] = lv;
    static double t[MAX_CASES][MAX_RUNS], tc[MAX_CASES][MAX_RUNS];
    int order[MAX_CASES];
    for (int c = 0; c < n_cases; c++)
        order[c] = c;
    uint64_t rng = SEED + threads + 17u * (uint64_t)normals + 131u * (uint64_t)mi_index;
    for (int r = -WARMUP; r < runs; r++) {
        const float *mtx = poses + 12 * m->n_bones * (size_t)((r + WARMUP) % N_POSES);
        bench_shuffle(order, n_cases, &rng); /* no case always follows the same neighbour */
        for (int oc = 0; oc < n_cases; oc++) {
            const int c = order[oc];
            const double c0 = bench_thread_cpu();
            double t0 = bench_now();
            if (kinds[c] == KIND_STREAM || kinds[c] == KIND_STREAM_NT)
                bench_stream_run(s, kinds[c] == KIND_STREAM_NT);
            else if (kinds[c] == KIND_DQS_STRONGEST)
                deform_or_die(ctx[0], strongest, SKL_METHOD_DQS, mtx, m->n_bones, pos, nrm, n);
            else if (kinds[c] == KIND_DQS_WIDE || kinds[c] == KIND_DQS_WIDE_STRONGEST)
                deform_or_die(ctx[0], kinds[c] == KIND_DQS_WIDE ? b : strongest, SKL_METHOD_DQS,
                              wide + (mtx - poses), m->n_bones, pos, nrm, n);
            else
                deform_or_die(ctx[level[c]], b, kinds[c], mtx, m->n_bones, pos, nrm, n);
            double dt = 1e3 * (bench_now() - t0);
            if (r >= 0) {
                t[c][r] = dt;
                tc[c][r] = 1e3 * (bench_thread_cpu() - c0);
            }
        }
    }
    double stream_ms[2], stream_min[2], stream_cpu[2];
    for (int c = 0; c < n_cases; c++) {
        double mn;
        const double md = bench_median_min(t[c], runs, &mn);
        const double cpu = threads == 1 ? bench_median_min(tc[c], runs, NULL) : 0.0;
        if (c < 2) {
            stream_ms[c] = md, stream_min[c] = mn, stream_cpu[c] = cpu;
            continue;
        }
        result *res = &g_results[g_n_results++];
        res->mesh = mi_index, res->normals = normals, res->level = level[c], res->kind = kinds[c];
        res->threads = threads;
        res->simd = skl_context_simd(ctx[level[c]]);
        res->stream_plain_ms = res->stream_nt_ms = 0.0;
        res->min_ms = mn;
        res->median_ms = md;
        res->cpu_ms = cpu;
        res->bytes_read = bytes_read, res->bytes_written = bytes_written;
    }
    /* the limit: the faster stream variant (non-temporal stores only where the CPU has them) */
    const int nt = bench_stream_has_nontemporal(s) && stream_ms[1] < stream_ms[0];
    result *res = &g_results[g_n_results++];
    res->mesh = mi_index, res->normals = normals, res->level = 0, res->kind = KIND_STREAM;
    res->threads = threads;
    res->simd = SKL_SIMD_SCALAR;
    res->median_ms = stream_ms[nt];
    res->min_ms = stream_min[nt] < stream_min[!nt] || !bench_stream_has_nontemporal(s) ? stream_min[nt] : stream_min[!nt];
    res->stream_plain_ms = stream_ms[0];
    res->stream_nt_ms = bench_stream_has_nontemporal(s) ? stream_ms[1] : 0.0;
    /* CPU time: the faster variant by its CPU time (1 thread) */
    res->cpu_ms = bench_stream_has_nontemporal(s) && stream_cpu[1] < stream_cpu[0] ? stream_cpu[1] : stream_cpu[0];
    res->bytes_read = bytes_read, res->bytes_written = bytes_written;
    bench_stream_destroy(s);
    free(pos);
    free(nrm);
    free(wide);
}

/* level: an index into g_levels; ignored for the stream. */
static const result *find(int mesh, int normals, unsigned threads, int level, int kind)
{
    for (int i = 0; i < g_n_results; i++) {
        const result *r = &g_results[i];
        if (r->mesh == mesh && r->normals == normals && r->threads == threads && r->kind == kind &&
            (kind == KIND_STREAM || r->level == level))
            return r;
    }
    return NULL;
}

static const char *outputs_name(int normals) { return normals ? "positions+normals" : "positions"; }
static const char *simd_name(unsigned simd)
{
    return simd == SKL_SIMD_AVX512 ? "avx512" : simd == SKL_SIMD_AVX2 ? "avx2" : "scalar";
}
static const char *kind_name(int kind)
{
    return kind == KIND_STREAM               ? "stream"
           : kind == SKL_METHOD_LBS          ? "LBS"
           : kind == KIND_DQS_STRONGEST      ? "DQS strongest"
           : kind == KIND_DQS_WIDE           ? "DQS wide poses"
           : kind == KIND_DQS_WIDE_STRONGEST ? "DQS wide poses strongest"
                                             : "DQS";
}

typedef struct target_row {
    const char *name;
    int mesh, normals;
    unsigned threads;
    double value, limit;
    int pass;
} target_row;

static int collect_targets(const options *o, int n_meshes, target_row *rows)
{
    int n = 0;
    unsigned all = o->threads[o->n_threads - 1];
    for (int mi = 0; mi < n_meshes; mi++)
        for (int nr = 0; nr < 2; nr++) {
            const result *lbs = find(mi, nr, all, 0, SKL_METHOD_LBS), *st = find(mi, nr, all, 0, KIND_STREAM);
            double f = st->median_ms / lbs->median_ms;
            rows[n++] = (target_row){"LBS, all threads, >= 0.5 of the streaming limit", mi, nr, all, f,
                                     LBS_STREAM_TARGET, f >= LBS_STREAM_TARGET};
            for (int ti = 0; ti < o->n_threads; ti++) {
                unsigned th = o->threads[ti];
                double q = find(mi, nr, th, 0, SKL_METHOD_DQS)->median_ms / find(mi, nr, th, 0, SKL_METHOD_LBS)->median_ms;
                rows[n++] = (target_row){"DQS time <= 1.3 x LBS time", mi, nr, th, q, DQS_LBS_TARGET, q <= DQS_LBS_TARGET};
            }
        }
    return n;
}

static void json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; s++) {
        if (*s == '"' || *s == '\\')
            fputc('\\', f), fputc(*s, f);
        else if ((unsigned char)*s < 0x20)
            fprintf(f, "\\u%04x", (unsigned)(unsigned char)*s);
        else
            fputc(*s, f);
    }
    fputc('"', f);
}

static void write_json(const char *path, const options *o, const mesh_info *meshes, int n_meshes, const char *cpu,
                       const char *flags, const char *date, unsigned lib_simd, const target_row *targets, int n_targets)
{
    FILE *f = fopen(path, "w");
    if (!f) {
        perror(path);
        exit(1);
    }
    fprintf(f, "{\n  \"benchmark\": \"skinlab kernel\",\n  \"date\": \"%s\",\n  \"cpu\": ", date);
    json_string(f, cpu);
    fprintf(f, ",\n  \"cpu_flags\": \"%s\",\n  \"logical_cpus\": %ld,\n  \"load_average_1min\": [%.2f, %.2f],"
               "\n  \"compiler\": ", flags, sysconf(_SC_NPROCESSORS_ONLN), g_load[0], g_load[1]);
    json_string(f, BENCH_COMPILER);
    fprintf(f, ",\n  \"cflags\": ");
    json_string(f, BENCH_CFLAGS);
    fprintf(f, ",\n  \"abi_version\": %u,\n  \"library_simd\": \"%s\",\n", skl_abi_version(), simd_name(lib_simd));
    fprintf(f, "  \"poses\": \"rigid: per bone a random rotation (up to 90 degrees, random axis) and translation (up "
               "to 10%% of the extent), seed 0x%llx, %d poses cycled; DQS takes its no-scale path\",\n",
            (unsigned long long)SEED, N_POSES);
    fprintf(f, "  \"warmup_rounds\": %d,\n  \"runs\": %d,\n  \"threads\": [", WARMUP, o->runs);
    for (int i = 0; i < o->n_threads; i++)
        fprintf(f, "%s%u", i ? ", " : "", o->threads[i]);
    fprintf(f, "],\n  \"levels\": [");
    for (int i = 0; i < g_n_levels; i++)
        fprintf(f, "%s\"%s\"", i ? ", " : "", g_levels[i].key);
    fprintf(f, "],\n  \"stream_reference\": \"one pass, each thread over its slice of the input and of the output, "
               "every input line read once (summed) and every output line written once, the reads spread between "
               "the writes; timed with plain and with non-temporal stores, the faster median is the limit (both in "
               "stream_plain_ms, stream_nontemporal_ms); a persistent pool of the same thread count; read = "
               "skl_bind_memory_bytes + 48 bytes a bone, "
               "written = 12 (24 with normals) bytes a vertex: the bytes the default kernels read (with AVX-512 the "
               "shared-bone blocks in place of the slots they replace); the forced levels' fraction_of_stream uses "
               "the same reference\",\n  \"meshes\": [\n");
    for (int i = 0; i < n_meshes; i++) {
        const mesh_info *mi = &meshes[i];
        fprintf(f, "    {\"name\": \"%s\", \"description\": ", mi->mesh.name);
        json_string(f, mi->mesh.description);
        fprintf(f, ", \"vertices\": %zu, \"bones\": %zu, \"influences\": %zu, \"bind_bytes\": %zu, "
                   "\"bind_bytes_with_normals\": %zu, \"bind_ms\": %.3f, \"bind_ms_with_normals\": %.3f, "
                   "\"distinct_bone_sets\": %zu, \"set_same_as_previous_vertex\": %.4f, "
                   "\"bones_shared_with_previous_vertex\": %.3f}%s\n",
                mi->mesh.n_vertices, mi->mesh.n_bones, mi->influences, mi->bind_bytes[0], mi->bind_bytes[1],
                mi->bind_ms[0], mi->bind_ms[1], mi->sets.distinct_sets, mi->sets.same_as_previous,
                mi->sets.shared_bones, i + 1 < n_meshes ? "," : "");
    }
    fprintf(f, "  ],\n  \"results\": [\n");
    for (int i = 0; i < g_n_results; i++) {
        const result *r = &g_results[i];
        const result *st = find(r->mesh, r->normals, r->threads, 0, KIND_STREAM);
        const result *lbs = find(r->mesh, r->normals, r->threads, r->level, SKL_METHOD_LBS);
        fprintf(f, "    {\"mesh\": \"%s\", \"outputs\": \"%s\", \"kind\": \"%s\", \"threads\": %u, "
                   "\"level\": \"%s\", \"simd\": \"%s\", \"median_ms\": %.4f, \"min_ms\": %.4f, "
                   "\"mverts_per_s\": %.2f, \"bytes_read\": %zu, \"bytes_written\": %zu, \"fraction_of_stream\": %.4f",
                meshes[r->mesh].mesh.name, outputs_name(r->normals), kind_name(r->kind), r->threads,
                r->kind == KIND_STREAM ? "none" : g_levels[r->level].key,
                r->kind == KIND_STREAM ? "one-pass" : simd_name(r->simd), r->median_ms, r->min_ms,
                (double)meshes[r->mesh].mesh.n_vertices / (1e3 * r->median_ms), r->bytes_read, r->bytes_written,
                st->median_ms / r->median_ms);
        if (r->kind == SKL_METHOD_DQS)
            fprintf(f, ", \"dqs_over_lbs\": %.4f", r->median_ms / lbs->median_ms);
        if (r->kind == KIND_STREAM)
            fprintf(f, ", \"stream_plain_ms\": %.4f, \"stream_nontemporal_ms\": %.4f", r->stream_plain_ms,
                    r->stream_nt_ms);
        if (r->threads == 1)
            fprintf(f, ", \"thread_cpu_ms\": %.4f, \"fraction_of_stream_cpu\": %.4f", r->cpu_ms,
                    st->cpu_ms / r->cpu_ms);
        fprintf(f, "}%s\n", i + 1 < g_n_results ? "," : "");
    }
    fprintf(f, "  ],\n  \"checks\": [\n");
    for (int i = 0; i < g_n_checks; i++) {
        const check_row *c = &g_checks[i];
        fprintf(f, "    {\"mesh\": \"%s\", \"method\": \"%s\", \"outputs\": \"%s\", \"vertices_checked\": %zu, "
                   "\"max_position_error\": %.3g, \"max_normal_error\": %.3g, \"tolerance\": %.3g, "
                   "\"threads_bitwise_identical\": %s, \"threads_bitwise_identical_by_level\": {",
                meshes[c->mesh].mesh.name, kind_name(c->method), outputs_name(c->normals), c->ref.checked,
                c->ref.max_pos_error, c->ref.max_normal_error, c->tolerance, c->threads_identical ? "true" : "false");
        for (int lv = 0; lv < g_n_levels; lv++)
            fprintf(f, "%s\"%s\": %s", lv ? ", " : "", g_levels[lv].key,
                    c->level_threads_identical[lv] ? "true" : "false");
        fprintf(f, "}, \"max_diff_vs_default\": {");
        for (int lv = 1; lv < g_n_levels; lv++)
            fprintf(f, "%s\"%s\": %.3g", lv > 1 ? ", " : "", g_levels[lv].key, c->vs_default[lv]);
        fprintf(f, "}, \"pass\": %s}%s\n", c->pass ? "true" : "false", i + 1 < g_n_checks ? "," : "");
    }
    fprintf(f, "  ],\n  \"targets\": [\n");
    for (int i = 0; i < n_targets; i++) {
        const target_row *t = &targets[i];
        fprintf(f, "    {\"target\": \"%s\", \"mesh\": \"%s\", \"outputs\": \"%s\", \"threads\": %u, "
                   "\"value\": %.4f, \"limit\": %.2f, \"pass\": %s}%s\n",
                t->name, meshes[t->mesh].mesh.name, outputs_name(t->normals), t->threads, t->value, t->limit,
                t->pass ? "true" : "false", i + 1 < n_targets ? "," : "");
    }
    fprintf(f, "  ]\n}\n");
    fclose(f);
}

static void write_md(const char *path, const options *o, const mesh_info *meshes, int n_meshes, const char *cpu,
                     const char *date, const target_row *targets, int n_targets)
{
    FILE *f = fopen(path, "w");
    if (!f) {
        perror(path);
        exit(1);
    }
    fprintf(f, "# Skinlab kernel benchmark\n\n%s, %ld logical CPUs (1-minute load average %.1f at the start, %.1f at "
               "the end); %s; %s, `%s`.\n", cpu, sysconf(_SC_NPROCESSORS_ONLN), g_load[0], g_load[1], date,
            BENCH_COMPILER, BENCH_CFLAGS);
    fprintf(f, "Poses: rigid (random rotation up to 90 degrees and translation per bone, fixed seed), so DQS takes its "
               "no-scale path. Median of %d rounds after %d warm-up rounds; the stream (two variants), LBS and DQS "
               "timed in an order shuffled every round. \"of stream\" = streaming-reference time / kernel time (1.0 "
               "= as fast as the fastest one-pass loop that reads the same bytes and writes the same bytes, with or "
               "without non-temporal stores, on the same threads).\n",
            o->runs, WARMUP);
    fprintf(f, "Kernels: the default context's (%s)", simd_name(g_default_simd));
    for (int lv = 1; lv < g_n_levels; lv++)
        fprintf(f, ", %s forced (`%s`)", g_levels[lv].name,
                g_levels[lv].flags == SKL_CONTEXT_FORCE_AVX2 ? "SKL_CONTEXT_FORCE_AVX2" : "SKL_CONTEXT_FORCE_SCALAR");
    fprintf(f, ". The stream reference moves the bytes the default kernels read (`skl_bind_memory_bytes`: with "
               "AVX-512 the shared-bone blocks in place of the slots they replace), so the forced rows' \"of "
               "stream\" use the same reference.\n");
    for (int mi = 0; mi < n_meshes; mi++) {
        const mesh_info *m = &meshes[mi];
        fprintf(f, "\n## %s: %s\n\n%zu vertices, %zu bones, %.2f influences a vertex kept; bind %.1f MB (%.1f MB with "
                   "normals), bind time %.1f ms (%.1f ms with normals). Influence sets: %zu distinct; a vertex has "
                   "the previous vertex's set %.0f%% of the time and shares %.2f of its %.2f bones with it.\n\n",
                m->mesh.name, m->mesh.description, m->mesh.n_vertices, m->mesh.n_bones,
                (double)m->influences / (double)m->mesh.n_vertices, (double)m->bind_bytes[0] / 1e6,
                (double)m->bind_bytes[1] / 1e6, m->bind_ms[0], m->bind_ms[1], m->sets.distinct_sets,
                100.0 * m->sets.same_as_previous, m->sets.shared_bones, m->sets.mean_influences);
        fprintf(f, "One deform with the default kernels moves, and the stream reference copies: %.1f MB read (bind + "
                   "matrices) + %.1f MB written (positions); %.1f MB + %.1f MB with normals.\n\n",
                (double)find(mi, 0, o->threads[0], 0, KIND_STREAM)->bytes_read / 1e6,
                (double)find(mi, 0, o->threads[0], 0, KIND_STREAM)->bytes_written / 1e6,
                (double)find(mi, 1, o->threads[0], 0, KIND_STREAM)->bytes_read / 1e6,
                (double)find(mi, 1, o->threads[0], 0, KIND_STREAM)->bytes_written / 1e6);
        fprintf(f, "| outputs | threads | kernels | LBS ms | LBS Mvert/s | LBS of stream | DQS ms | DQS Mvert/s | "
                   "DQS of stream | DQS/LBS | stream ms | stream plain / NT ms |\n"
                   "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
        for (int nr = 0; nr < 2; nr++)
            for (int lv = 0; lv < g_n_levels; lv++)
                for (int ti = 0; ti < o->n_threads; ti++) {
                    unsigned th = o->threads[ti];
                    const result *l = find(mi, nr, th, lv, SKL_METHOD_LBS), *d = find(mi, nr, th, lv, SKL_METHOD_DQS),
                                 *s = find(mi, nr, th, lv, KIND_STREAM);
                    double mv = (double)m->mesh.n_vertices / 1e3;
                    fprintf(f, "| %s | %u | %s | %.2f | %.0f | %.2f | %.2f | %.0f | %.2f | %.2f | %.2f | %.2f / %.2f |\n",
                            outputs_name(nr), th, simd_name(l->simd), l->median_ms, mv / l->median_ms,
                            s->median_ms / l->median_ms, d->median_ms, mv / d->median_ms, s->median_ms / d->median_ms,
                            d->median_ms / l->median_ms, s->median_ms, s->stream_plain_ms, s->stream_nt_ms);
                }
        fprintf(f, "\nDQS sign rule, default kernels: Blender's (the default, `SKL_DQ_SIGN_BLENDER`) against the "
                   "strongest influence's (`SKL_DQ_SIGN_STRONGEST`, ABI 2's only rule).\n\n| outputs | threads | "
                   "DQS Blender's rule ms | DQS strongest rule ms | Blender's / strongest | wide poses: Blender's "
                   "ms | strongest ms | Blender's / strongest |\n|---|---|---|---|---|---|---|---|\n");
        for (int nr = 0; nr < 2; nr++)
            for (int ti = 0; ti < o->n_threads; ti++) {
                unsigned th = o->threads[ti];
                const result *d = find(mi, nr, th, 0, SKL_METHOD_DQS), *ds = find(mi, nr, th, 0, KIND_DQS_STRONGEST);
                const result *w = find(mi, nr, th, 0, KIND_DQS_WIDE), *ws = find(mi, nr, th, 0, KIND_DQS_WIDE_STRONGEST);
                fprintf(f, "| %s | %u | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |\n", outputs_name(nr), th,
                        d->median_ms, ds->median_ms, d->median_ms / ds->median_ms, w->median_ms, ws->median_ms,
                        w->median_ms / ws->median_ms);
            }
        fprintf(f, "\nWide poses: each bone's rotation applied twice (up to 180 degrees), so that many vertices' bones "
                   "lie more than 180 degrees apart; there the block kernels follow Blender's rule lane by lane on "
                   "every chunk holding two bones of a pair that may part (chunks without blocks: the scalar "
                   "kernel).\n");
        if (o->threads[0] == 1) {
            fprintf(f, "\n1 thread by the CPU time of the calling thread, which does all of the work there (time the "
                       "machine gave to other processes is not counted): medians, ms.\n\n| outputs | kernels | LBS | "
                       "LBS of stream | DQS | DQS of stream | DQS strongest rule | wide poses: Blender's / strongest | "
                       "stream |\n|---|---|---|---|---|---|---|---|---|\n");
            for (int nr = 0; nr < 2; nr++)
                for (int lv = 0; lv < g_n_levels; lv++) {
                    const result *l = find(mi, nr, 1, lv, SKL_METHOD_LBS), *d = find(mi, nr, 1, lv, SKL_METHOD_DQS),
                                 *s = find(mi, nr, 1, lv, KIND_STREAM), *ds = find(mi, nr, 1, 0, KIND_DQS_STRONGEST);
                    fprintf(f, "| %s | %s | %.2f | %.2f | %.2f | %.2f | ", outputs_name(nr), simd_name(l->simd),
                            l->cpu_ms, s->cpu_ms / l->cpu_ms, d->cpu_ms, s->cpu_ms / d->cpu_ms);
                    const result *w = find(mi, nr, 1, 0, KIND_DQS_WIDE), *ws = find(mi, nr, 1, 0, KIND_DQS_WIDE_STRONGEST);
                    if (lv == 0)
                        fprintf(f, "%.2f | %.2f / %.2f | %.2f |\n", ds->cpu_ms, w->cpu_ms, ws->cpu_ms, s->cpu_ms);
                    else
                        fprintf(f, " | | %.2f |\n", s->cpu_ms);
                }
        }
    }
    fprintf(f, "\n## Best round of %d (the least disturbed by other load; the targets use the medians above)\n\n"
               "| mesh | outputs | threads | kernels | LBS ms | LBS of stream | DQS ms | DQS of stream | DQS/LBS | "
               "stream ms |\n|---|---|---|---|---|---|---|---|---|---|\n", o->runs);
    for (int mi = 0; mi < n_meshes; mi++)
        for (int nr = 0; nr < 2; nr++)
            for (int lv = 0; lv < g_n_levels; lv++)
                for (int ti = 0; ti < o->n_threads; ti++) {
                    unsigned th = o->threads[ti];
                    const result *l = find(mi, nr, th, lv, SKL_METHOD_LBS), *d = find(mi, nr, th, lv, SKL_METHOD_DQS),
                                 *s = find(mi, nr, th, lv, KIND_STREAM);
                    fprintf(f, "| %s | %s | %u | %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |\n",
                            meshes[mi].mesh.name, outputs_name(nr), th, simd_name(l->simd), l->min_ms,
                            s->min_ms / l->min_ms, d->min_ms, s->min_ms / d->min_ms, d->min_ms / l->min_ms, s->min_ms);
                }
    fprintf(f, "\n## Targets (default kernels)\n\n| target | mesh | outputs | threads | measured | result |\n"
               "|---|---|---|---|---|---|\n");
    for (int i = 0; i < n_targets; i++)
        fprintf(f, "| %s | %s | %s | %u | %.2f | %s |\n", targets[i].name, meshes[targets[i].mesh].mesh.name,
                outputs_name(targets[i].normals), targets[i].threads, targets[i].value,
                targets[i].pass ? "PASS" : "FAIL");
    fprintf(f, "\n## Checks (4096 sampled vertices of the default kernels' output against a double-precision "
               "reference; DQS skips vertices whose quaternions straddle hemispheres; 1 vs all threads bitwise at "
               "every level)\n\n| mesh | method | outputs | checked | max position error | tolerance | max normal "
               "error | 1 vs all threads bitwise |");
    for (int lv = 1; lv < g_n_levels; lv++)
        fprintf(f, " %s vs default max diff |", g_levels[lv].name);
    fprintf(f, " result |\n|---|---|---|---|---|---|---|---|");
    for (int lv = 1; lv < g_n_levels; lv++)
        fprintf(f, "---|");
    fprintf(f, "---|\n");
    for (int i = 0; i < g_n_checks; i++) {
        const check_row *c = &g_checks[i];
        fprintf(f, "| %s | %s | %s | %zu | %.2g | %.2g | %.2g | ", meshes[c->mesh].mesh.name, kind_name(c->method),
                outputs_name(c->normals), c->ref.checked, c->ref.max_pos_error, c->tolerance, c->ref.max_normal_error);
        if (c->threads_identical)
            fprintf(f, "yes");
        else
            for (int lv = 0, n = 0; lv < g_n_levels; lv++)
                if (!c->level_threads_identical[lv])
                    fprintf(f, "%s%s", n++ ? ", " : "NO: ", g_levels[lv].name);
        fprintf(f, " |");
        for (int lv = 1; lv < g_n_levels; lv++)
            fprintf(f, " %.2g |", c->vs_default[lv]);
        fprintf(f, " %s |\n", c->pass ? "PASS" : "FAIL");
    }
    fclose(f);
}

int main(int argc, char **argv)
{
    options o = parse_args(argc, argv);
    if (skl_abi_version() != SKL_ABI_VERSION) {
        fprintf(stderr, "bench: library ABI %u, header %u\n", skl_abi_version(), SKL_ABI_VERSION);
        return 1;
    }
    char cpu[256], flags[128], date[32], path[1024];
    bench_cpu_model(cpu, sizeof cpu);
    bench_cpu_flags(flags, sizeof flags);
    if (getloadavg(g_load, 1) != 1)
        g_load[0] = -1.0;
    time_t now = time(NULL);
    strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", gmtime(&now));

    /* The levels: the default, forced AVX2 only where it differs from the default (AVX-512), forced scalar. */
    skl_context *ctx[MAX_THREADS][MAX_LEVELS];
    ctx[0][0] = make_context(o.threads[0], 0u);
    unsigned lib_simd = skl_context_simd(ctx[0][0]);
    g_default_simd = lib_simd;
    g_levels[g_n_levels++] = (level_info){0u, "default", "default"};
    if (lib_simd == SKL_SIMD_AVX512)
        g_levels[g_n_levels++] = (level_info){SKL_CONTEXT_FORCE_AVX2, "AVX2", "force_avx2"};
    g_levels[g_n_levels++] = (level_info){SKL_CONTEXT_FORCE_SCALAR, "scalar", "force_scalar"};
    for (int i = 0; i < o.n_threads; i++)
        for (int lv = 0; lv < g_n_levels; lv++)
            if (i || lv)
                ctx[i][lv] = make_context(o.threads[i], g_levels[lv].flags);
    printf("kernel benchmark: %s (%s), threads", cpu, flags);
    for (int i = 0; i < o.n_threads; i++)
        printf(" %u", o.threads[i]);
    printf(", default kernels %s, levels", simd_name(lib_simd));
    for (int lv = 0; lv < g_n_levels; lv++)
        printf("%s %s (%s)", lv ? "," : "", g_levels[lv].name, simd_name(skl_context_simd(ctx[0][lv])));
    printf(", %d runs\n", o.runs);

    static mesh_info meshes[2];
    int n_meshes = 0;
    double t0 = bench_now();
    if (bench_mesh_tree(o.n_vertices, 64, SEED, &meshes[n_meshes].mesh) == 0)
        n_meshes++;
    printf("  built %s (%zu vertices) in %.2f s\n", meshes[0].mesh.name, meshes[0].mesh.n_vertices, bench_now() - t0);
    if (bench_mesh_tiled(o.skin, o.n_vertices, &meshes[n_meshes].mesh) == 0)
        n_meshes++;
    else
        return 1;

    for (int mi = 0; mi < n_meshes; mi++) {
        mesh_info *m = &meshes[mi];
        m->sets = bench_mesh_set_stats(&m->mesh);
        skl_bind *binds[2], *strongest[2];
        bind_mesh(m, 0, &binds[0], &strongest[0]);
        bind_mesh(m, 1, &binds[1], &strongest[1]);
        printf("  %s: %zu vertices, %zu bones, bind %.1f ms (%.1f ms with normals)\n", m->mesh.name,
               m->mesh.n_vertices, m->mesh.n_bones, m->bind_ms[0], m->bind_ms[1]);
        float *poses = bench_poses(m->mesh.n_bones, N_POSES, m->mesh.extent, SEED + (uint64_t)mi);
        for (int nr = 0; nr < 2; nr++) {
            run_checks(mi, m, binds[nr], nr, ctx, o.n_threads, poses);
            for (int ti = 0; ti < o.n_threads; ti++) {
                run_group(mi, m, binds[nr], strongest[nr], nr, ctx[ti], o.threads[ti], poses, o.runs);
                const result *l = find(mi, nr, o.threads[ti], 0, SKL_METHOD_LBS),
                             *d = find(mi, nr, o.threads[ti], 0, SKL_METHOD_DQS),
                             *s = find(mi, nr, o.threads[ti], 0, KIND_STREAM);
                printf("    %-17s %u thr: LBS %7.2f ms  DQS %7.2f ms  stream %6.2f ms  LBS %.2f of stream  "
                       "DQS/LBS %.2f\n",
                       outputs_name(nr), o.threads[ti], l->median_ms, d->median_ms, s->median_ms,
                       s->median_ms / l->median_ms, d->median_ms / l->median_ms);
            }
        }
        free(poses);
        skl_bind_destroy(binds[0]);
        skl_bind_destroy(binds[1]);
        skl_bind_destroy(strongest[0]);
        skl_bind_destroy(strongest[1]);
    }
    if (getloadavg(g_load + 1, 1) != 1)
        g_load[1] = -1.0;
    target_row targets[64];
    int n_targets = collect_targets(&o, n_meshes, targets);

    snprintf(path, sizeof path, "%s/kernel.json", o.out_dir);
    write_json(path, &o, meshes, n_meshes, cpu, flags, date, lib_simd, targets, n_targets);
    printf("wrote %s\n", path);
    snprintf(path, sizeof path, "%s/kernel.md", o.out_dir);
    write_md(path, &o, meshes, n_meshes, cpu, date, targets, n_targets);
    printf("wrote %s\n", path);

    int failed_checks = 0;
    for (int i = 0; i < g_n_checks; i++)
        failed_checks += !g_checks[i].pass;
    for (int i = 0; i < o.n_threads; i++)
        for (int lv = 0; lv < g_n_levels; lv++)
            skl_context_destroy(ctx[i][lv]);
    for (int mi = 0; mi < n_meshes; mi++)
        bench_mesh_free(&meshes[mi].mesh);
    if (failed_checks) {
        fprintf(stderr, "bench: %d correctness checks failed (see the tables): the timings are of wrong kernels\n",
                failed_checks);
        return 1;
    }
    return 0;
}
