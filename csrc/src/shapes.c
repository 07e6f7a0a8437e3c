/* shapes.c - relative shape keys, mixed from sparse per-key differences, and skinning input positions other than
 * the bind's rest (skl_deform_positions), so that a skin can deform the shape-key mix.
 *
 * The mix is Blender's (key.cc, key_evaluate_relative): start from the basis, then for each key in order whose
 * value is not 0, p -= (w * value) * (reference - key), w the key's vertex-group weight (1 without a group). A key
 * keeps only the vertices where it differs from its reference and w is not 0, so a key touching 5% of a mesh costs
 * 5% of a dense pass, and a key at 0 costs nothing. The subtraction order and the float operations are Blender's
 * (no contraction into FMAs: -std=c11 turns it off), so the mix agrees with Blender's to the bit. */
#include "internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#if SKL_X86_64
#include <immintrin.h>
#endif

/* A key is stored as runs of consecutive vertices: the differences of a run lie one after the other, so mixing a
 * run is one streaming pass over 3 * length floats (vectorised) instead of a scattered add a vertex. A run bridges
 * gaps of up to RUN_GAP vertices that the key does not move: their differences are 0 (or their weight is), and
 * adding (w * value) * 0 is what Blender does to every vertex anyway. */
#define RUN_GAP 8u

typedef struct shape_key {
    size_t n;          /* vertices the key moves */
    size_t n_runs;
    uint32_t *start;   /* n_runs, ascending: each run's first vertex */
    uint32_t *length;  /* n_runs: vertices in the run */
    size_t *first;     /* n_runs: the run's first vertex in delta / weight3 (a prefix sum of the lengths) */
    float *delta;      /* 3 a stored vertex: reference - key, as Blender subtracts it */
    float *weight3;    /* 3 a stored vertex: the vertex-group weight, once per coordinate; NULL: 1 everywhere */
    float max_delta;   /* largest |delta|, for the mix's bound */
} shape_key;

struct skl_shapes {
    size_t n_vertices;
    size_t n_keys;
    float *basis; /* 3 * n_vertices */
    float max_basis;
    shape_key *keys;
    /* skl_deform_shapes's own mix, padded as a bind's rest positions, and the values it holds: the next call puts
     * back the basis under the runs of the keys applied, and applies the new values, instead of copying the whole
     * basis. Invariant: mixed = the basis moved by the keys at their applied values. */
    float *mixed;
    float *applied; /* n_keys */
};

static int misaligned(const void *p) { return ((uintptr_t)p & (sizeof(float) - 1)) != 0; }

static int32_t check_values(const float *x, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!(fabsf(x[i]) <= SKL_MAX_ABS_VALUE)) return isfinite(x[i]) ? SKL_ERR_OUT_OF_RANGE : SKL_ERR_NOT_FINITE;
    return SKL_OK;
}

static void free_key(shape_key *k)
{
    free(k->start);
    free(k->length);
    free(k->first);
    free(k->delta);
    free(k->weight3);
    memset(k, 0, sizeof *k);
}

/* dst[i] = src[i] for n floats, or SKL_ERR_NOT_FINITE / SKL_ERR_OUT_OF_RANGE at the first that is not finite or
 * passes SKL_MAX_ABS_VALUE. Four at a time: |x| <= max is false for NaN too, so one compare catches both. */
static int32_t copy_checked(float *dst, const float *src, size_t n)
{
    size_t i = 0;
#if SKL_X86_64
    const __m128 max = _mm_set1_ps(SKL_MAX_ABS_VALUE), abs_mask = _mm_castsi128_ps(_mm_set1_epi32(0x7fffffff));
    for (; i + 4 <= n; i += 4) {
        const __m128 x = _mm_loadu_ps(src + i);
        if (_mm_movemask_ps(_mm_cmple_ps(_mm_and_ps(x, abs_mask), max)) != 0xf) break;
        _mm_storeu_ps(dst + i, x);
    }
#endif
    for (; i < n; i++) {
        const float x = src[i];
        if (!(fabsf(x) <= SKL_MAX_ABS_VALUE)) return isfinite(x) ? SKL_ERR_OUT_OF_RANGE : SKL_ERR_NOT_FINITE;
        dst[i] = x;
    }
    return SKL_OK;
}

/* p[i] -= f * d[i], and p[i] -= (w[i] * f) * d[i]: Blender's float operations in Blender's order (a multiply, then
 * a subtraction; never an FMA), so every SIMD width gives the same bits. 16, 8 or 4 floats a step, by the level the
 * context chose (SSE2 is in every x86-64 CPU). */
#if SKL_X86_64
#define SUB_LOOPS(SUFFIX, ATTR, VEC, WIDTH, SET1, LOAD, STORE, MUL, SUB)                                            \
    ATTR static size_t sub_scaled_##SUFFIX(float *p, const float *d, float f, size_t n)                           \
    {                                                                                                              \
        size_t i = 0;                                                                                              \
        const VEC vf = SET1(f);                                                                                    \
        for (; i + WIDTH <= n; i += WIDTH) STORE(p + i, SUB(LOAD(p + i), MUL(vf, LOAD(d + i))));                   \
        return i;                                                                                                  \
    }                                                                                                              \
    ATTR static size_t sub_weighted_##SUFFIX(float *p, const float *d, const float *w, float f, size_t n)         \
    {                                                                                                              \
        size_t i = 0;                                                                                              \
        const VEC vf = SET1(f);                                                                                    \
        for (; i + WIDTH <= n; i += WIDTH) STORE(p + i, SUB(LOAD(p + i), MUL(MUL(LOAD(w + i), vf), LOAD(d + i)))); \
        return i;                                                                                                  \
    }
SUB_LOOPS(sse2, , __m128, 4, _mm_set1_ps, _mm_loadu_ps, _mm_storeu_ps, _mm_mul_ps, _mm_sub_ps)
SUB_LOOPS(avx2, __attribute__((target("avx2"))), __m256, 8, _mm256_set1_ps, _mm256_loadu_ps, _mm256_storeu_ps,
          _mm256_mul_ps, _mm256_sub_ps)
SUB_LOOPS(avx512, __attribute__((target("avx512f"))), __m512, 16, _mm512_set1_ps, _mm512_loadu_ps, _mm512_storeu_ps,
          _mm512_mul_ps, _mm512_sub_ps)
#endif

static void sub_scaled(uint32_t simd, float *p, const float *d, float f, size_t n)
{
    size_t i = 0;
#if SKL_X86_64
    i = simd == SKL_SIMD_AVX512 ? sub_scaled_avx512(p, d, f, n)
        : simd == SKL_SIMD_AVX2 ? sub_scaled_avx2(p, d, f, n)
                                : sub_scaled_sse2(p, d, f, n);
#else
    (void)simd;
#endif
    for (; i < n; i++) p[i] -= f * d[i];
}

static void sub_weighted(uint32_t simd, float *p, const float *d, const float *w, float f, size_t n)
{
    size_t i = 0;
#if SKL_X86_64
    i = simd == SKL_SIMD_AVX512 ? sub_weighted_avx512(p, d, w, f, n)
        : simd == SKL_SIMD_AVX2 ? sub_weighted_avx2(p, d, w, f, n)
                                : sub_weighted_sse2(p, d, w, f, n);
#else
    (void)simd;
#endif
    for (; i < n; i++) p[i] -= (w[i] * f) * d[i];
}

SKL_API int32_t skl_shapes_create(size_t n_vertices, const float *basis, size_t n_keys, skl_shapes **out_shapes)
{
    if (!out_shapes) return SKL_ERR_NULL_ARGUMENT;
    *out_shapes = NULL;
    if (!basis) return SKL_ERR_NULL_ARGUMENT;
    if (misaligned(basis)) return SKL_ERR_ALIGNMENT;
    if (n_vertices < 1 || n_vertices > (size_t)INT32_MAX || n_keys > SKL_MAX_SHAPE_KEYS) return SKL_ERR_INVALID_SIZE;
    int32_t rc = check_values(basis, 3 * n_vertices);
    if (rc != SKL_OK) return rc;
    skl_shapes *s = calloc(1, sizeof *s);
    if (!s) return SKL_ERR_OUT_OF_MEMORY;
    s->n_vertices = n_vertices;
    s->n_keys = n_keys;
    const size_t padded = 3 * ((n_vertices + 7) & ~(size_t)7) + 4;
    s->basis = malloc(3 * n_vertices * sizeof(float));
    s->keys = calloc(n_keys ? n_keys : 1, sizeof *s->keys);
    s->mixed = calloc(padded, sizeof(float));
    s->applied = calloc(n_keys ? n_keys : 1, sizeof(float));
    if (!s->basis || !s->keys || !s->mixed || !s->applied) {
        skl_shapes_destroy(s);
        return SKL_ERR_OUT_OF_MEMORY;
    }
    memcpy(s->basis, basis, 3 * n_vertices * sizeof(float));
    memcpy(s->mixed, basis, 3 * n_vertices * sizeof(float));
    for (size_t i = 0; i < 3 * n_vertices; i++) s->max_basis = fmaxf(s->max_basis, fabsf(basis[i]));
    *out_shapes = s;
    return SKL_OK;
}

SKL_API void skl_shapes_destroy(skl_shapes *shapes)
{
    if (!shapes) return;
    if (shapes->keys)
        for (size_t k = 0; k < shapes->n_keys; k++) free_key(&shapes->keys[k]);
    free(shapes->keys);
    free(shapes->basis);
    free(shapes->mixed);
    free(shapes->applied);
    free(shapes);
}

SKL_API size_t skl_shapes_vertex_count(const skl_shapes *shapes)
{
    return shapes ? shapes->n_vertices : 0;
}

SKL_API size_t skl_shapes_key_count(const skl_shapes *shapes)
{
    return shapes ? shapes->n_keys : 0;
}

SKL_API size_t skl_shapes_key_vertices(const skl_shapes *shapes, size_t key)
{
    return shapes && key < shapes->n_keys ? shapes->keys[key].n : 0;
}

/* Does the key move vertex v (a difference that is not 0, a weight that is not 0)? */
static int moves(const float *positions, const float *reference, const float *weights, size_t v)
{
    if (weights && weights[v] == 0.0f) return 0;
    const float *p = positions + 3 * v, *r = reference + 3 * v;
    return r[0] - p[0] != 0.0f || r[1] - p[1] != 0.0f || r[2] - p[2] != 0.0f;
}

SKL_API int32_t skl_shapes_set_key(skl_shapes *shapes, size_t key, const float *positions, const float *reference,
                                   const float *weights, size_t n_vertices)
{
    if (!shapes || !positions || !reference) return SKL_ERR_NULL_ARGUMENT;
    if (misaligned(positions) || misaligned(reference) || misaligned(weights)) return SKL_ERR_ALIGNMENT;
    if (key >= shapes->n_keys || n_vertices != shapes->n_vertices) return SKL_ERR_INVALID_SIZE;
    int32_t rc = check_values(positions, 3 * n_vertices);
    if (rc == SKL_OK) rc = check_values(reference, 3 * n_vertices);
    if (rc != SKL_OK) return rc;
    if (weights)
        for (size_t v = 0; v < n_vertices; v++) {
            if (!isfinite(weights[v])) return SKL_ERR_NOT_FINITE;
            if (!(weights[v] >= 0.0f && weights[v] <= 1.0f)) return SKL_ERR_OUT_OF_RANGE;
        }
    /* First pass: the runs and their lengths; second: fill them. */
    size_t n = 0, n_runs = 0, stored = 0, last = 0;
    for (size_t v = 0; v < n_vertices; v++) {
        if (!moves(positions, reference, weights, v)) continue;
        if (n == 0 || v - last > RUN_GAP + 1) n_runs++, stored++;
        else stored += v - last;
        n++;
        last = v;
    }
    shape_key k;
    memset(&k, 0, sizeof k);
    k.n = n;
    k.n_runs = n_runs;
    if (n) {
        k.start = malloc(n_runs * sizeof *k.start);
        k.length = malloc(n_runs * sizeof *k.length);
        k.first = malloc(n_runs * sizeof *k.first);
        k.delta = malloc(3 * stored * sizeof *k.delta);
        k.weight3 = weights ? malloc(3 * stored * sizeof *k.weight3) : NULL;
        if (!k.start || !k.length || !k.first || !k.delta || (weights && !k.weight3)) {
            free_key(&k);
            return SKL_ERR_OUT_OF_MEMORY;
        }
        size_t r = 0, j = 0, count = 0;
        for (size_t v = 0; v < n_vertices; v++) {
            if (!moves(positions, reference, weights, v)) continue;
            const int new_run = count == 0 || v - last > RUN_GAP + 1;
            const size_t from = new_run ? v : last + 1;
            if (new_run) {
                k.start[r] = (uint32_t)v;
                k.length[r] = 0;
                k.first[r] = j;
                r++;
            }
            for (size_t u = from; u <= v; u++, j++) { /* the bridged gap, then v */
                for (int c = 0; c < 3; c++) {
                    const float d = reference[3 * u + (size_t)c] - positions[3 * u + (size_t)c];
                    k.delta[3 * j + (size_t)c] = d;
                    k.max_delta = fmaxf(k.max_delta, fabsf(d));
                    if (weights) k.weight3[3 * j + (size_t)c] = weights[u];
                }
                k.length[r - 1]++;
            }
            count++;
            last = v;
        }
    }
    /* The mix of skl_deform_shapes must not keep the old key's moves: start it again from the basis. */
    if (shapes->applied[key] != 0.0f) {
        memcpy(shapes->mixed, shapes->basis, 3 * n_vertices * sizeof(float));
        memset(shapes->applied, 0, shapes->n_keys * sizeof(float));
    }
    free_key(&shapes->keys[key]);
    shapes->keys[key] = k;
    return SKL_OK;
}

typedef struct mix_args {
    skl_kernel_args base; /* unused; first, so that the pool can hand this struct to mix_chunks */
    uint32_t simd;
    int incremental; /* out is the set's own mix (mixed), holding the keys at their applied values */
    const skl_shapes *shapes;
    const float *values;
    float *out;
} mix_args;

/* The first run of a key that ends after vertex v. */
static size_t first_run(const shape_key *k, size_t v)
{
    size_t lo = 0, hi = k->n_runs;
    while (lo < hi) {
        const size_t mid = lo + (hi - lo) / 2;
        if ((size_t)k->start[mid] + k->length[mid] <= v) lo = mid + 1;
        else hi = mid;
    }
    return lo;
}

/* Each key's runs clipped to the vertices [v0, v1): apply (out -= value * difference) or, with reset, put the basis
 * back under them. */
static void key_runs(uint32_t simd, const skl_shapes *s, const shape_key *key, float value, float *out, size_t v0,
                     size_t v1, int reset)
{
    for (size_t r = v0 == 0 ? 0 : first_run(key, v0); r < key->n_runs && key->start[r] < v1; r++) {
        const size_t a0 = key->start[r] > v0 ? key->start[r] : v0;
        const size_t end = (size_t)key->start[r] + key->length[r], a1 = end < v1 ? end : v1;
        const size_t j = key->first[r] + (a0 - key->start[r]);
        if (reset) memcpy(out + 3 * a0, s->basis + 3 * a0, 3 * (a1 - a0) * sizeof(float));
        else if (key->weight3)
            sub_weighted(simd, out + 3 * a0, key->delta + 3 * j, key->weight3 + 3 * j, value, 3 * (a1 - a0));
        else
            sub_scaled(simd, out + 3 * a0, key->delta + 3 * j, value, 3 * (a1 - a0));
    }
}

/* The mix of the vertices of chunks [c0, c1). Into a buffer of the caller: the basis, then each key in order.
 * Into the set's own mix (incremental): the basis back under the keys applied last time, then each key in order. */
static void mix_chunks(const skl_kernel_args *a, size_t c0, size_t c1)
{
    const mix_args *m = (const mix_args *)a;
    const skl_shapes *s = m->shapes;
    const size_t v0 = c0 * SKL_CHUNK, v1 = c1 * SKL_CHUNK < s->n_vertices ? c1 * SKL_CHUNK : s->n_vertices;
    float *out = m->out;
    if (m->incremental) {
        for (size_t k = 0; k < s->n_keys; k++)
            if (s->applied[k] != 0.0f && s->keys[k].n) key_runs(m->simd, s, &s->keys[k], 0.0f, out, v0, v1, 1);
    } else
        memcpy(out + 3 * v0, s->basis + 3 * v0, 3 * (v1 - v0) * sizeof(float));
    for (size_t k = 0; k < s->n_keys; k++)
        if (m->values[k] != 0.0f && s->keys[k].n) key_runs(m->simd, s, &s->keys[k], m->values[k], out, v0, v1, 0);
}

/* A bound on every mixed coordinate: the basis's largest plus each active key's largest move. */
static double mix_bound(const skl_shapes *s, const float *values)
{
    double b = s->max_basis;
    for (size_t k = 0; k < s->n_keys; k++) b += fabs((double)values[k]) * s->keys[k].max_delta;
    return b;
}

/* Mixes into out (3 * n_vertices floats, and may be longer) on ctx's pool; the caller holds ctx->call_lock. */
static void mix_locked(skl_context *ctx, const skl_shapes *s, const float *values, float *out)
{
    mix_args args;
    memset(&args, 0, sizeof args);
    args.simd = ctx->simd;
    args.shapes = s;
    args.values = values;
    args.out = out;
    skl_pool_run(&ctx->pool, mix_chunks, &args.base, (s->n_vertices + SKL_CHUNK - 1) / SKL_CHUNK);
}

/* The context's scratch, padded as a bind's rest positions are (whole groups of 8 vertices, and a 16-byte load
 * past the last), with the padding zeroed; NULL when out of memory. */
static float *scratch(skl_context *ctx, size_t n_vertices)
{
    const size_t n3 = 3 * n_vertices, padded = 3 * ((n_vertices + 7) & ~(size_t)7) + 4;
    if (ctx->scratch_floats < padded) {
        float *p = realloc(ctx->scratch_pos, padded * sizeof(float));
        if (!p) return NULL;
        ctx->scratch_pos = p;
        ctx->scratch_floats = padded;
    }
    memset(ctx->scratch_pos + n3, 0, (padded - n3) * sizeof(float));
    return ctx->scratch_pos;
}

static skl_tables tables_of(skl_context *ctx)
{
    const skl_tables t = {ctx->mats, ctx->dqs, ctx->scales, ctx->pair_dqs, ctx->bone_scaled, ctx->suspect,
                          ctx->sigma};
    return t;
}

/* skl_deform of view (a copy of a bind whose rest_pos is another input: nothing else of a bind depends on its rest
 * positions), for a caller holding ctx->call_lock. */
static int32_t deform_view(skl_context *ctx, const skl_bind *view, int32_t method, const float *m, size_t n_bones,
                           float *out_positions, size_t n_vertices)
{
    const skl_tables t = tables_of(ctx);
    skl_kernel_fn fn;
    skl_sign_args s;
    int32_t rc = skl_deform_prepare(&t, ctx->simd, view, method, m, n_bones, out_positions, NULL, n_vertices, &fn,
                                    &s);
    if (rc == SKL_OK) skl_pool_run(&ctx->pool, fn, &s.fast.base, view->n_chunks);
    return rc;
}

/* Skins the scratch (the input, already checked) with a copy of the bind that reads it as its rest. */
static int32_t deform_scratch(skl_context *ctx, const skl_bind *bind, int32_t method, const float *m,
                              size_t n_bones, float *out_positions, size_t n_vertices)
{
    skl_bind view = *bind;
    view.rest_pos = ctx->scratch_pos;
    return deform_view(ctx, &view, method, m, n_bones, out_positions, n_vertices);
}

SKL_API int32_t skl_shapes_mix(skl_context *ctx, const skl_shapes *shapes, const float *values, size_t n_keys,
                               float *out_positions, size_t n_vertices)
{
    if (!ctx || !shapes || !out_positions || (n_keys && !values)) return SKL_ERR_NULL_ARGUMENT;
    if (misaligned(values) || misaligned(out_positions)) return SKL_ERR_ALIGNMENT;
    if (n_keys != shapes->n_keys || n_vertices != shapes->n_vertices) return SKL_ERR_INVALID_SIZE;
    int32_t rc = check_values(values, n_keys);
    if (rc != SKL_OK) return rc;
    if (!skl_mutex_trylock(&ctx->call_lock)) return SKL_ERR_BUSY;
    mix_locked(ctx, shapes, values, out_positions);
    skl_mutex_unlock(&ctx->call_lock);
    return SKL_OK;
}

/* The fused pass of skl_deform_shapes: each range of chunks is mixed into the scratch, then skinned by the kernel
 * while it is still in cache; a kernel reads only its own chunks' input, so ranges are independent. */
typedef struct fused_args {
    skl_sign_args kernel; /* first: the kernel takes this struct's start as its own arguments */
    skl_kernel_fn fn;
    mix_args mix;
} fused_args;

static void mix_and_deform(const skl_kernel_args *a, size_t c0, size_t c1)
{
    const fused_args *f = (const fused_args *)a;
    mix_chunks(&f->mix.base, c0, c1);
    f->fn(&f->kernel.fast.base, c0, c1);
}

SKL_API int32_t skl_deform_shapes(skl_context *ctx, const skl_bind *bind, int32_t method, const float *bone_matrices,
                                  size_t n_bones, skl_shapes *shapes, const float *values, size_t n_keys,
                                  float *out_positions, size_t n_vertices)
{
    if (!ctx || !bind || !shapes || (n_keys && !values)) return SKL_ERR_NULL_ARGUMENT;
    if (misaligned(values)) return SKL_ERR_ALIGNMENT;
    if (n_vertices != bind->n_vertices || n_vertices != shapes->n_vertices || n_keys != shapes->n_keys)
        return SKL_ERR_INVALID_SIZE;
    int32_t rc = check_values(values, n_keys);
    if (rc != SKL_OK) return rc;
    if (!skl_mutex_trylock(&ctx->call_lock)) return SKL_ERR_BUSY;
    skl_bind view = *bind;
    if (mix_bound(shapes, values) > SKL_MAX_ABS_VALUE) {
        /* extreme values: the mix may pass the largest magnitude the kernels accept; mix into the context's
         * scratch and check it first (the set's own mix stays as it was) */
        float *x = scratch(ctx, n_vertices);
        view.rest_pos = x;
        if (!x) rc = SKL_ERR_OUT_OF_MEMORY;
        else {
            mix_locked(ctx, shapes, values, x);
            rc = check_values(x, 3 * n_vertices);
        }
        if (rc == SKL_OK) rc = deform_view(ctx, &view, method, bone_matrices, n_bones, out_positions, n_vertices);
    } else if (memcmp(values, shapes->applied, n_keys * sizeof(float)) == 0) {
        /* the same values as last time (keys held while the bones move): the set's mix is ready */
        view.rest_pos = shapes->mixed;
        rc = deform_view(ctx, &view, method, bone_matrices, n_bones, out_positions, n_vertices);
    } else {
        view.rest_pos = shapes->mixed;
        const skl_tables t = tables_of(ctx);
        fused_args f;
        memset(&f, 0, sizeof f);
        rc = skl_deform_prepare(&t, ctx->simd, &view, method, bone_matrices, n_bones, out_positions, NULL,
                                n_vertices, &f.fn, &f.kernel);
        if (rc == SKL_OK) {
            f.mix.simd = ctx->simd;
            f.mix.incremental = 1;
            f.mix.shapes = shapes;
            f.mix.values = values;
            f.mix.out = shapes->mixed;
            skl_pool_run(&ctx->pool, mix_and_deform, &f.kernel.fast.base, view.n_chunks);
            memcpy(shapes->applied, values, n_keys * sizeof(float));
        }
    }
    skl_mutex_unlock(&ctx->call_lock);
    return rc;
}

SKL_API int32_t skl_deform_positions(skl_context *ctx, const skl_bind *bind, int32_t method,
                                     const float *bone_matrices, size_t n_bones, const float *positions,
                                     float *out_positions, size_t n_vertices)
{
    if (!ctx || !bind || !positions) return SKL_ERR_NULL_ARGUMENT;
    if (misaligned(positions)) return SKL_ERR_ALIGNMENT;
    if (n_vertices != bind->n_vertices) return SKL_ERR_INVALID_SIZE;
    if (!skl_mutex_trylock(&ctx->call_lock)) return SKL_ERR_BUSY;
    /* The kernels read a bind's rest positions padded to whole groups of 8 (and a 16-byte load past the last):
     * the input goes into the context's padded scratch, checked on the way. */
    int32_t rc = SKL_OK;
    float *x = scratch(ctx, n_vertices);
    if (!x) rc = SKL_ERR_OUT_OF_MEMORY;
    else {
        rc = copy_checked(x, positions, 3 * n_vertices);
        if (rc == SKL_OK) rc = deform_scratch(ctx, bind, method, bone_matrices, n_bones, out_positions, n_vertices);
    }
    skl_mutex_unlock(&ctx->call_lock);
    return rc;
}
