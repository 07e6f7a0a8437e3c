/* shapes.c - the shape-key benchmark: a skin whose input is a shape-key mix, against the same skin without keys.
 *
 *   build/bench/bench_shapes [--vertices N] [--keys K] [--active A] [--share S] [--runs R] [--threads 1,2]
 *                            [--out DIR]
 *
 * Mesh: the kernel benchmark's tree tube (bench_mesh_tree, 64 bones), 50k vertices by default. Keys: K keys (100),
 * each moving one region of S (5%) of the vertices (a run of consecutive vertices at a random place, as a face
 * shape or a corrective moves one part of a mesh), every other key masked by a vertex group that fades over its
 * region; A of them (10) have a value that is not 0 each frame, the others are at 0. Timed round-robin, median of R
 * rounds of 4 poses (and values) each, per method (LBS, DQS) and thread count (a context each):
 *   keys off:  skl_deform (the skin of the same mesh without keys)
 *   keys on:   skl_deform_shapes (the mix, straight into the buffer the kernels read, then the skin of it)
 *   mix only:  skl_shapes_mix
 * Target: keys on <= 1.3 x keys off. Writes OUT/shapes.json and OUT/shapes.md. */
#define _DEFAULT_SOURCE
#define _POSIX_C_SOURCE 200809L
#include "bench.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "skinlab.h"

#define DIE(what, rc) bench_die_skl("bench_shapes", what, rc)

#define MAX_RUNS 201
#define MAX_THREADS 8
#define N_POSES 4
#define WARMUP 3
#define SEED ((uint64_t)0x5AB3C0DEu)
#define TARGET 1.3

typedef struct options {
    size_t n_vertices, n_keys, n_active;
    double share;
    int runs;
    unsigned threads[MAX_THREADS];
    int n_threads;
    const char *out_dir;
} options;

typedef struct row {
    int method;
    unsigned threads;
    double off_ms, on_ms, mix_ms; /* medians */
    double off_min, on_min, mix_min;
    double ratio; /* median over the rounds of (keys on / keys off) in the same round: the target's figure */
} row;

static options parse_args(int argc, char **argv)
{
    const long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    options o = {50000, 100, 10, 0.05, 41, {1}, 1, "build/bench"};
    if (ncpu > 1) o.threads[o.n_threads++] = (unsigned)ncpu;
    for (int i = 1; i + 1 < argc; i += 2) {
        const char *a = argv[i], *v = argv[i + 1];
        if (!strcmp(a, "--vertices")) o.n_vertices = (size_t)strtoull(v, NULL, 10);
        else if (!strcmp(a, "--keys")) o.n_keys = (size_t)strtoull(v, NULL, 10);
        else if (!strcmp(a, "--active")) o.n_active = (size_t)strtoull(v, NULL, 10);
        else if (!strcmp(a, "--share")) o.share = atof(v);
        else if (!strcmp(a, "--runs")) o.runs = atoi(v);
        else if (!strcmp(a, "--out")) o.out_dir = v;
        else if (!strcmp(a, "--threads")) {
            o.n_threads = bench_parse_threads("bench_shapes", v, o.threads, MAX_THREADS);
        } else {
            fprintf(stderr, "usage: bench_shapes [--vertices N] [--keys K] [--active A] [--share S] [--runs R] "
                            "[--threads 1,2] [--out DIR]\n");
            exit(2);
        }
    }
    if (argc % 2 == 0 || o.n_vertices < 1000 || o.n_keys < 1 || o.n_keys > SKL_MAX_SHAPE_KEYS ||
        o.n_active > o.n_keys || !(o.share > 0.0 && o.share <= 1.0) || o.runs < 1 || o.runs > MAX_RUNS ||
        !o.n_threads) {
        fprintf(stderr, "bench_shapes: --vertices >= 1000, 1 <= --keys <= %u, --active <= --keys, 0 < --share <= 1, "
                        "--runs 1..%d\n", SKL_MAX_SHAPE_KEYS, MAX_RUNS);
        exit(2);
    }
    return o;
}

/* K keys over the mesh, each moving a run of share * n consecutive vertices (a region), every other one masked by
 * a vertex group that fades over the region. Returns the set; *moved gets the vertices moved over all keys. */
static skl_shapes *make_keys(const bench_mesh *m, const options *o, uint64_t *rng, size_t *moved)
{
    const size_t n = m->n_vertices, run = (size_t)(o->share * (double)n);
    skl_shapes *s = NULL;
    int32_t rc = skl_shapes_create(n, m->positions, o->n_keys, &s);
    if (rc != SKL_OK) DIE("skl_shapes_create", rc);
    float *key = malloc(3 * n * sizeof(float)), *w = malloc(n * sizeof(float));
    if (!key || !w) exit(1);
    *moved = 0;
    for (size_t k = 0; k < o->n_keys; k++) {
        memcpy(key, m->positions, 3 * n * sizeof(float));
        memset(w, 0, n * sizeof(float));
        const size_t start = (size_t)(bench_rand01(rng) * (double)(n - run));
        for (size_t v = start; v < start + run; v++) {
            for (int c = 0; c < 3; c++)
                key[3 * v + (size_t)c] += (float)((bench_rand01(rng) - 0.5) * 0.02 * m->extent);
            w[v] = (float)sin(M_PI * (double)(v - start + 1) / (double)(run + 1));
        }
        rc = skl_shapes_set_key(s, k, key, m->positions, (k & 1) ? w : NULL, n);
        if (rc != SKL_OK) DIE("skl_shapes_set_key", rc);
        *moved += skl_shapes_key_vertices(s, k);
    }
    free(key);
    free(w);
    return s;
}

/* N_POSES value sets: n_active keys (a fixed random choice) at a value in (0.1, 1) each, the others at 0. */
static float *make_values(const options *o, uint64_t *rng)
{
    float *v = calloc(N_POSES * o->n_keys, sizeof(float));
    size_t *pick = malloc(o->n_keys * sizeof(size_t));
    if (!v || !pick) exit(1);
    for (size_t k = 0; k < o->n_keys; k++) pick[k] = k;
    for (size_t k = 0; k < o->n_active; k++) { /* the first n_active of a shuffle */
        const size_t j = k + (size_t)(bench_rand01(rng) * (double)(o->n_keys - k));
        const size_t t = pick[k];
        pick[k] = pick[j];
        pick[j] = t;
    }
    for (int p = 0; p < N_POSES; p++)
        for (size_t k = 0; k < o->n_active; k++)
            v[(size_t)p * o->n_keys + pick[k]] = (float)(0.1 + 0.9 * bench_rand01(rng));
    free(pick);
    return v;
}

static row time_row(const bench_mesh *m, const skl_bind *b, skl_shapes *s, const float *poses,
                    const float *values, const options *o, skl_context *ctx, unsigned threads, int method)
{
    const size_t n = m->n_vertices, nb = m->n_bones, nk = o->n_keys;
    float *mix = bench_alloc(3 * n * sizeof(float)), *out = bench_alloc(3 * n * sizeof(float));
    double t_off[MAX_RUNS], t_on[MAX_RUNS], t_mix[MAX_RUNS], t_ratio[MAX_RUNS];
    for (int r = -WARMUP; r < o->runs; r++) {
        double a = 0, c = 0, d = 0;
        for (int p = 0; p < N_POSES; p++) {
            const float *mat = poses + (size_t)p * nb * 12, *val = values + (size_t)p * nk;
            double t0 = bench_now();
            int32_t rc = skl_deform(ctx, b, method, mat, nb, out, NULL, n);
            double t1 = bench_now();
            rc |= skl_deform_shapes(ctx, b, method, mat, nb, s, val, nk, out, n);
            double t2 = bench_now();
            rc |= skl_shapes_mix(ctx, s, val, nk, mix, n);
            double t3 = bench_now();
            if (rc != SKL_OK) DIE("a timed call", rc);
            a += t1 - t0;
            c += t2 - t1;
            d += t3 - t2;
        }
        if (r >= 0) {
            t_off[r] = 1e3 * a / N_POSES;
            t_on[r] = 1e3 * c / N_POSES;
            t_mix[r] = 1e3 * d / N_POSES;
            t_ratio[r] = c / a;
        }
    }
    row w = {method, threads, 0, 0, 0, 0, 0, 0, 0};
    double unused;
    w.ratio = bench_median_min(t_ratio, o->runs, &unused);
    w.off_ms = bench_median_min(t_off, o->runs, &w.off_min);
    w.on_ms = bench_median_min(t_on, o->runs, &w.on_min);
    w.mix_ms = bench_median_min(t_mix, o->runs, &w.mix_min);
    free(mix);
    free(out);
    return w;
}

/* The skin of the mix (skl_deform_shapes, and skl_deform_positions of skl_shapes_mix) against a bind made at the
 * mix, which both must equal to the bit. Returns how far the mix moved the mesh (0 would prove nothing). */
static double check(const bench_mesh *m, const skl_bind *b, skl_shapes *s, const float *poses,
                    const float *values, const options *o, skl_context *ctx, int *bitwise)
{
    const size_t n = m->n_vertices, nb = m->n_bones;
    float *mix = bench_alloc(3 * n * sizeof(float)), *got = bench_alloc(3 * n * sizeof(float));
    float *want = bench_alloc(3 * n * sizeof(float));
    int32_t rc = skl_shapes_mix(ctx, s, values, o->n_keys, mix, n);
    if (rc != SKL_OK) DIE("skl_shapes_mix", rc);
    /* the mix moves only where an active key's region lies: compare to the basis elsewhere, and its size */
    double moved = 0.0;
    for (size_t i = 0; i < 3 * n; i++) moved = fmax(moved, fabs((double)mix[i] - m->positions[i]));
    skl_bind *at_mix = NULL;
    rc = skl_bind_create(n, mix, NULL, m->offsets, m->bones, m->weights, nb, NULL, &at_mix);
    if (rc != SKL_OK) DIE("skl_bind_create", rc);
    *bitwise = 1;
    for (int method = SKL_METHOD_LBS; method <= SKL_METHOD_DQS; method++) {
        rc = skl_deform_positions(ctx, b, method, poses, nb, mix, got, n);
        rc |= skl_deform(ctx, at_mix, method, poses, nb, want, NULL, n);
        if (rc != SKL_OK) DIE("check deform", rc);
        *bitwise &= memcmp(got, want, 3 * n * sizeof(float)) == 0;
        rc = skl_deform_shapes(ctx, b, method, poses, nb, s, values, o->n_keys, got, n);
        if (rc != SKL_OK) DIE("skl_deform_shapes", rc);
        *bitwise &= memcmp(got, want, 3 * n * sizeof(float)) == 0;
    }
    skl_bind_destroy(at_mix);
    free(mix);
    free(got);
    free(want);
    return moved;
}

int main(int argc, char **argv)
{
    const options o = parse_args(argc, argv);
    char date[32], path[1024], cpu[256], flags[256];
    const time_t now = time(NULL);
    strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", gmtime(&now));
    bench_cpu_model(cpu, sizeof cpu);
    bench_cpu_flags(flags, sizeof flags);
    double load[2] = {-1, -1};
    if (getloadavg(load, 1) != 1) load[0] = -1;

    bench_mesh m;
    if (bench_mesh_tree(o.n_vertices, 64, SEED, &m) != 0) return 1;
    uint64_t rng = SEED;
    size_t moved = 0;
    skl_shapes *s = make_keys(&m, &o, &rng, &moved);
    float *values = make_values(&o, &rng);
    float *poses = bench_poses(m.n_bones, N_POSES, m.extent, SEED);
    skl_bind *b = NULL;
    int32_t rc = skl_bind_create(m.n_vertices, m.positions, NULL, m.offsets, m.bones, m.weights, m.n_bones, NULL, &b);
    if (rc != SKL_OK) DIE("skl_bind_create", rc);

    skl_context *ctx[MAX_THREADS];
    for (int i = 0; i < o.n_threads; i++) {
        rc = skl_context_create(o.threads[i], 0, &ctx[i]);
        if (rc != SKL_OK) DIE("skl_context_create", rc);
    }
    const char *simd = skl_context_simd(ctx[0]) == SKL_SIMD_AVX512 ? "avx512"
                       : skl_context_simd(ctx[0]) == SKL_SIMD_AVX2 ? "avx2"
                                                                   : "scalar";
    int bitwise = 0;
    const double mix_size = check(&m, b, s, poses, values, &o, ctx[o.n_threads - 1], &bitwise);
    printf("shape-key benchmark: %s; %zu vertices, %zu keys (%zu at a value), %zu vertex moves in all; kernels %s\n",
           cpu, m.n_vertices, o.n_keys, o.n_active, moved, simd);

    static row rows[2 * MAX_THREADS];
    int n_rows = 0, pass = bitwise && mix_size > 0.0;
    for (int method = SKL_METHOD_LBS; method <= SKL_METHOD_DQS; method++)
        for (int ti = 0; ti < o.n_threads; ti++) {
            row *w = &rows[n_rows++];
            *w = time_row(&m, b, s, poses, values, &o, ctx[ti], o.threads[ti], method);
            pass &= w->ratio <= TARGET;
            printf("  %s %u thr: keys off %.4f ms, keys on %.4f ms (%.2f x, target %.1f; ratio of medians %.2f), "
                   "mix %.4f ms\n", method == SKL_METHOD_LBS ? "LBS" : "DQS", w->threads, w->off_ms, w->on_ms,
                   w->ratio, TARGET, w->on_ms / w->off_ms, w->mix_ms);
        }
    if (getloadavg(load + 1, 1) != 1) load[1] = -1;

    snprintf(path, sizeof path, "%s/shapes.md", o.out_dir);
    FILE *f = fopen(path, "w");
    if (!f) {
        perror(path);
        return 1;
    }
    fprintf(f, "# Skinlab shape-key benchmark\n\n%s (%s), %ld logical CPUs, kernels %s, 1-minute load %.1f at the "
               "start and %.1f at the end, %s. Mesh: %s, %zu vertices, %zu bones. Keys: %zu, each moving a region of "
               "%.0f%% of the vertices (every other one through a fading vertex group), %zu of them at a value each "
               "frame, the others at 0; %zu vertex moves stored in all. Median of %d rounds of %d poses, ms a "
               "frame.\n\n",
            cpu, flags, sysconf(_SC_NPROCESSORS_ONLN), simd, load[0], load[1], date, m.description, m.n_vertices,
            m.n_bones, o.n_keys, 100.0 * o.share, o.n_active, moved, o.runs, N_POSES);
    fprintf(f, "| method | threads | keys off (skl_deform) | keys on (skl_deform_shapes) | ratio | ratio of the "
               "medians | mix alone |\n|---|---|---|---|---|---|---|\n");
    for (int i = 0; i < n_rows; i++)
        fprintf(f, "| %s | %u | %.4f | %.4f | %.2f | %.2f | %.4f |\n",
                rows[i].method == SKL_METHOD_LBS ? "LBS" : "DQS", rows[i].threads, rows[i].off_ms, rows[i].on_ms,
                rows[i].ratio, rows[i].on_ms / rows[i].off_ms, rows[i].mix_ms);
    fprintf(f, "\nratio: the median over the rounds of keys on / keys off timed in the same round (a round's noise hits "
               "both). Target: ratio <= %.1f in every row: %s. Check: skl_deform_shapes, and skl_deform_positions "
               "of skl_shapes_mix, equal skl_deform of a bind made at the mix, to the bit: %s.\n",
            TARGET, pass ? "PASS" : "FAIL", bitwise ? "yes" : "NO");
    fclose(f);

    snprintf(path, sizeof path, "%s/shapes.json", o.out_dir);
    f = fopen(path, "w");
    if (!f) {
        perror(path);
        return 1;
    }
    fprintf(f, "{\n  \"benchmark\": \"skinlab shapes\",\n  \"date\": \"%s\",\n  \"cpu\": \"%s\",\n  \"cpu_flags\": \"%s\",\n"
               "  \"logical_cpus\": %ld,\n  \"kernels\": \"%s\",\n  \"load_average_1min\": [%.2f, %.2f],\n"
               "  \"mesh\": {\"name\": \"%s\", \"vertices\": %zu, \"bones\": %zu},\n"
               "  \"keys\": %zu, \"active_keys\": %zu, \"share\": %.3f, \"vertex_moves\": %zu,\n"
               "  \"runs\": %d, \"poses\": %d, \"target_ratio\": %.2f,\n  \"bitwise_check\": %s,\n  \"rows\": [\n",
            date, cpu, flags, sysconf(_SC_NPROCESSORS_ONLN), simd, load[0], load[1], m.name, m.n_vertices, m.n_bones,
            o.n_keys, o.n_active, o.share, moved, o.runs, N_POSES, TARGET, bitwise ? "true" : "false");
    for (int i = 0; i < n_rows; i++)
        fprintf(f, "    {\"method\": \"%s\", \"threads\": %u, \"keys_off_ms\": %.5f, \"keys_on_ms\": %.5f, "
                   "\"ratio\": %.4f, \"mix_ms\": %.5f, \"keys_off_min_ms\": %.5f, \"keys_on_min_ms\": %.5f}%s\n",
                rows[i].method == SKL_METHOD_LBS ? "LBS" : "DQS", rows[i].threads, rows[i].off_ms, rows[i].on_ms,
                rows[i].ratio, rows[i].mix_ms, rows[i].off_min, rows[i].on_min,
                i + 1 < n_rows ? "," : "");
    fprintf(f, "  ],\n  \"pass\": %s\n}\n", pass ? "true" : "false");
    fclose(f);
    printf("bench_shapes: %s/shapes.json and shapes.md; target %s\n", o.out_dir, pass ? "PASS" : "FAIL");

    for (int i = 0; i < o.n_threads; i++) skl_context_destroy(ctx[i]);
    skl_bind_destroy(b);
    skl_shapes_destroy(s);
    free(values);
    free(poses);
    bench_mesh_free(&m);
    return bitwise ? 0 : 1;
}
