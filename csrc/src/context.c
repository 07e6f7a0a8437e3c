/* context.c - contexts (worker pool + per-call scratch) and skl_deform. */
#include "internal.h"

#include <stdlib.h>
#include <string.h>

#define MAX_THREADS 256u

static void *alloc_table(size_t floats)
{
    /* Large and mostly untouched for small rigs: the pages cost nothing until a pose writes them. */
    return skl_aligned_alloc(floats * sizeof(float));
}

static void free_tables(skl_context *ctx)
{
    skl_aligned_free(ctx->mats);
    skl_aligned_free(ctx->dqs);
    skl_aligned_free(ctx->scales);
    skl_aligned_free(ctx->pair_dqs);
    skl_aligned_free(ctx->bone_scaled);
    free(ctx->suspect);
    free(ctx->sigma);
    skl_aligned_free(ctx->batch_tab);
    skl_aligned_free(ctx->batch_work);
}

static uint32_t detect_simd(uint32_t flags)
{
    if (flags & SKL_CONTEXT_FORCE_SCALAR) return SKL_SIMD_SCALAR;
    const char *env = getenv("SKINLAB_SIMD");
    if (env && strcmp(env, "scalar") == 0) return SKL_SIMD_SCALAR;
#if SKL_ARM64
    return SKL_SIMD_NEON; /* Advanced SIMD is part of every arm64 CPU */
#else
    if (!skl_cpu_has_avx2()) return SKL_SIMD_SCALAR;
    if ((flags & SKL_CONTEXT_FORCE_AVX2) || (env && strcmp(env, "avx2") == 0)) return SKL_SIMD_AVX2;
    return skl_cpu_has_avx512() ? SKL_SIMD_AVX512 : SKL_SIMD_AVX2;
#endif
}

SKL_API int32_t skl_context_create(uint32_t n_threads, uint32_t flags, skl_context **out_ctx)
{
    if (!out_ctx) return SKL_ERR_NULL_ARGUMENT;
    *out_ctx = NULL;
    if (flags & ~(SKL_CONTEXT_FORCE_SCALAR | SKL_CONTEXT_FORCE_AVX2)) return SKL_ERR_OPTIONS;
    if (n_threads == 0) n_threads = skl_cpu_count();
    if (n_threads > MAX_THREADS) n_threads = MAX_THREADS;

    skl_context *ctx = calloc(1, sizeof *ctx);
    if (!ctx) return SKL_ERR_OUT_OF_MEMORY;
    ctx->n_threads = n_threads;
    ctx->simd = detect_simd(flags);
    const size_t n_tab = (size_t)SKL_MAX_BONES + 1u;
    ctx->mats = alloc_table(n_tab * SKL_MAT_FLOATS);
    ctx->dqs = alloc_table(n_tab * SKL_DQ_FLOATS);
    ctx->scales = alloc_table(n_tab * SKL_MAT_FLOATS);
    ctx->pair_dqs = alloc_table((size_t)SKL_MAX_PAIRS * SKL_PAIR_SCALED_FLOATS);
    ctx->bone_scaled = alloc_table(n_tab * SKL_PAIR_SCALED_FLOATS);
    ctx->suspect = malloc(n_tab);
    ctx->sigma = malloc(n_tab);
    if (!ctx->mats || !ctx->dqs || !ctx->scales || !ctx->pair_dqs || !ctx->bone_scaled || !ctx->suspect ||
        !ctx->sigma) {
        free_tables(ctx);
        free(ctx);
        return SKL_ERR_OUT_OF_MEMORY;
    }
    if (skl_mutex_init(&ctx->call_lock) != 0) {
        free_tables(ctx);
        free(ctx);
        return SKL_ERR_THREADS;
    }
    int32_t rc = skl_pool_start(&ctx->pool, n_threads);
    if (rc != SKL_OK) {
        skl_mutex_destroy(&ctx->call_lock);
        free_tables(ctx);
        free(ctx);
        return rc;
    }
    *out_ctx = ctx;
    return SKL_OK;
}

SKL_API void skl_context_destroy(skl_context *ctx)
{
    if (!ctx) return;
    skl_pool_stop(&ctx->pool);
    skl_mutex_destroy(&ctx->call_lock);
    free_tables(ctx);
    free(ctx->scratch_pos);
    free(ctx);
}

SKL_API uint32_t skl_context_threads(const skl_context *ctx)
{
    return ctx ? ctx->n_threads : 0;
}

SKL_API uint32_t skl_context_simd(const skl_context *ctx)
{
    return ctx ? ctx->simd : SKL_SIMD_SCALAR;
}

int skl_overlaps(const void *a, size_t na, const void *b, size_t nb)
{
    uintptr_t x = (uintptr_t)a, y = (uintptr_t)b;
    return x < y + nb && y < x + na;
}

/* The kernels by method, SIMD level (SKL_SIMD_*) and normals. A NULL entry has no kernel at that level (or none in
 * this build: X86 and ARM name a kernel only where it is compiled): the scalar one runs, and BLEND, whose scalar
 * entry is NULL, mixes the level's LBS and DQS kernels chunk by chunk (skl_blend_chunks). */
enum { K_LBS, K_DQS, K_DQS_SCALED, K_COR, K_BLEND, K_COUNT };
#define N_LEVELS 4u
#if SKL_X86_64
#define X86(f) f
#else
#define X86(f) NULL
#endif
#if SKL_ARM64
#define ARM(f) f
#else
#define ARM(f) NULL
#endif
static const skl_kernel_fn kernels[K_COUNT][N_LEVELS][2] = {
    [K_LBS] = {{skl_lbs_scalar, skl_lbs_n_scalar},
               {X86(skl_lbs_avx2), X86(skl_lbs_n_avx2)},
               {X86(skl_lbs_avx512), X86(skl_lbs_n_avx512)},
               {ARM(skl_lbs_neon), ARM(skl_lbs_n_neon)}},
    [K_DQS] = {{skl_dqs_scalar, skl_dqs_n_scalar},
               {X86(skl_dqs_avx2), X86(skl_dqs_n_avx2)},
               {X86(skl_dqs_avx512), X86(skl_dqs_n_avx512)},
               {ARM(skl_dqs_neon), ARM(skl_dqs_n_neon)}},
    [K_DQS_SCALED] = {{skl_dqs_scaled_scalar, skl_dqs_scaled_n_scalar},
                      {X86(skl_dqs_scaled_avx2), X86(skl_dqs_scaled_n_avx2)},
                      {X86(skl_dqs_scaled_avx512), X86(skl_dqs_scaled_n_avx512)},
                      {NULL, NULL}},
    /* COR and BLEND's mixed kernel read the pair tables: only with bind->pairs */
    [K_COR] = {{skl_cor_scalar, skl_cor_n_scalar},
               {X86(skl_cor_avx2), X86(skl_cor_n_avx2)},
               {X86(skl_cor_avx512), X86(skl_cor_n_avx512)},
               {NULL, NULL}},
    [K_BLEND] = {{NULL, NULL},
                 {X86(skl_blend_avx2), X86(skl_blend_n_avx2)},
                 {X86(skl_blend_avx512), X86(skl_blend_n_avx512)},
                 {NULL, NULL}},
};

static int has(int kind, uint32_t level, int nrm) { return kernels[kind][level][nrm] != NULL; }

static skl_kernel_fn pick(int kind, uint32_t level, int nrm)
{
    return has(kind, level, nrm) ? kernels[kind][level][nrm] : kernels[kind][SKL_SIMD_SCALAR][nrm];
}

/* Is fn a portable kernel (which follows either sign rule itself)? */
static int is_scalar(skl_kernel_fn fn, int nrm)
{
    for (int k = 0; k < K_COUNT; k++)
        if (fn == kernels[k][SKL_SIMD_SCALAR][nrm]) return 1;
    return 0;
}

/* DQS's tables beyond skl_pose_dqs (the pair tables of the SIMD kernels, the per-bone scaled rows of AVX-512) and
 * its kernel. */
static skl_kernel_fn dqs_kernel(const skl_tables *t, const skl_bind *b, uint32_t level, int nrm, int scaled)
{
    if (level > SKL_SIMD_SCALAR && b->pairs) {
        if (scaled) skl_pose_pairs_scaled(t->pair_dqs, t->dqs, t->scales, b);
        else skl_pose_pairs(t->pair_dqs, t->dqs, b);
    }
    if (scaled && level == SKL_SIMD_AVX512) skl_pose_bones_scaled(t->bone_scaled, t->dqs, t->scales, b->n_bones);
    return pick(scaled ? K_DQS_SCALED : K_DQS, level, nrm);
}

/* Blender's sign rule on top of the chosen kernel fn (dq_sign.c): scalar kernels follow it themselves (ordered); the
 * AVX-512 and AVX2 DQS and BLEND kernels take per-lane masks on the chunks where the rules may part (sign_suspect);
 * the other SIMD kernels sign against the strongest, so such a chunk goes to the scalar kernel (skl_sign_dispatch). */
static skl_kernel_fn blender_signs(const skl_tables *tb, const skl_bind *b, int method, int scaled, int nrm,
                                   skl_sign_args *s, skl_kernel_fn fn, int fn_scalar)
{
    if (fn_scalar) {
        s->fast.base.ordered = 1;
        return fn;
    }
    const int t = skl_sign_test(tb->suspect, tb->sigma, tb->dqs, b);
    if (t == 0) return fn;
    if (fn == kernels[K_DQS][SKL_SIMD_AVX512][nrm] || fn == kernels[K_BLEND][SKL_SIMD_AVX512][nrm] ||
        fn == kernels[K_DQS][SKL_SIMD_AVX2][nrm] || fn == kernels[K_BLEND][SKL_SIMD_AVX2][nrm]) {
        /* the AVX-512 and AVX2 DQS and BLEND kernels sign by Blender's rule themselves, on the chunks that need it */
        s->fast.base.sign_suspect = tb->suspect;
        s->fast.base.sign_all = t == 2;
        return fn;
    }
    s->slow = s->fast;
    s->slow.base.ordered = 1;
    const skl_kernel_fn dqs = pick(scaled ? K_DQS_SCALED : K_DQS, SKL_SIMD_SCALAR, nrm);
    if (method == SKL_METHOD_DQS) {
        s->slow_fn = dqs;
    } else if (method == SKL_METHOD_COR) {
        s->slow_fn = pick(K_COR, SKL_SIMD_SCALAR, nrm);
    } else {
        s->slow.lbs = pick(K_LBS, SKL_SIMD_SCALAR, nrm);
        s->slow.dqs = dqs;
        s->slow_fn = skl_blend_chunks;
    }
    s->fast_fn = fn;
    s->suspect = tb->suspect;
    s->all = t == 2;
    s->blend = method == SKL_METHOD_BLEND;
    return skl_sign_dispatch;
}

static int misaligned(const void *p) { return ((uintptr_t)p & (sizeof(float) - 1)) != 0; }

int32_t skl_deform_prepare(const skl_tables *t, uint32_t simd, const skl_bind *bind, int32_t method, const float *m,
                           size_t n_bones, float *out_pos, float *out_nrm, size_t n_vertices, skl_kernel_fn *out_fn,
                           skl_sign_args *out_args)
{
    if (!bind || !m || !out_pos) return SKL_ERR_NULL_ARGUMENT;
    if (misaligned(m) || misaligned(out_pos) || misaligned(out_nrm)) return SKL_ERR_ALIGNMENT;
    if (method < SKL_METHOD_LBS || method > SKL_METHOD_COR) return SKL_ERR_METHOD;
    if (n_bones != bind->n_bones || n_vertices != bind->n_vertices) return SKL_ERR_INVALID_SIZE;
    if (out_nrm && !bind->rest_nrm) return SKL_ERR_NO_NORMALS;
    if (method == SKL_METHOD_COR && !bind->cor_centers) return SKL_ERR_NO_CENTERS;
    const size_t vbytes = 3 * n_vertices * sizeof(float), mbytes = 12 * n_bones * sizeof(float);
    if (skl_overlaps(out_pos, vbytes, m, mbytes) || (out_nrm && (skl_overlaps(out_nrm, vbytes, m, mbytes) ||
                                                             skl_overlaps(out_nrm, vbytes, out_pos, vbytes))))
        return SKL_ERR_INVALID_SIZE;
    int32_t rc = skl_validate_matrices(m, n_bones);
    if (rc != SKL_OK) return rc;

    /* AVX-512 where the bind built shared-bone blocks (it does on a CPU with AVX-512) */
    uint32_t level = simd;
    if (level == SKL_SIMD_AVX512 && !bind->chunk_block) level = SKL_SIMD_AVX2;
    const int nrm = out_nrm != NULL;
    int scaled = 0;
    if (method != SKL_METHOD_LBS) {
        rc = skl_pose_dqs(t->dqs, t->scales, &scaled, m, bind);
        if (rc != SKL_OK) return rc;
    }
    if (method != SKL_METHOD_LBS && bind->n_unknown) {
        /* A lazy bind: refuse, writing nothing, where this pose needs an order it was not given (dq_sign.c). */
        const int st = skl_sign_test(t->suspect, t->sigma, t->dqs, bind);
        if (st && skl_sign_order_needed(bind, t->dqs, t->suspect, st == 2, method == SKL_METHOD_BLEND, NULL, 0))
            return SKL_ERR_ORDER_NEEDED;
    }
    if (method != SKL_METHOD_DQS) skl_pose_lbs(t->mats, m, n_bones);
    skl_sign_args s = {{{bind, t->mats, t->dqs, t->scales, t->pair_dqs, t->bone_scaled, out_pos, out_nrm, 0,
                         NULL, 0},
                        NULL, NULL},
                       NULL,
                       {{NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, 0, NULL, 0}, NULL, NULL},
                       NULL,
                       NULL,
                       0,
                       0};
    skl_kernel_fn fn;
    if (method == SKL_METHOD_LBS) {
        fn = pick(K_LBS, level, nrm);
    } else if (method == SKL_METHOD_DQS) {
        fn = dqs_kernel(t, bind, level, nrm, scaled);
    } else if (method == SKL_METHOD_COR) {
        /* LBS(c) from the matrices, R(q) from the rotations; the SIMD kernels read both from the COR pair table */
        const int cor_simd = has(K_COR, level, nrm) && level > SKL_SIMD_SCALAR && bind->pairs;
        if (cor_simd) skl_pose_cor_pairs(t->pair_dqs, t->dqs, t->mats, bind);
        fn = pick(K_COR, cor_simd ? level : SKL_SIMD_SCALAR, nrm);
    } else {
        s.fast.lbs = pick(K_LBS, level, nrm);
        s.fast.dqs = dqs_kernel(t, bind, level, nrm, scaled);
        fn = skl_blend_chunks;
        if (has(K_BLEND, level, nrm) && bind->pairs && !scaled) {
            /* one pass blends both (its table after DQS's); pure chunks run the level's LBS and DQS kernels */
            skl_pose_blend_pairs(t->pair_dqs + SKL_DQ_FLOATS * bind->n_pairs, t->dqs, t->mats, bind);
            fn = pick(K_BLEND, level, nrm);
        }
    }
    if (method != SKL_METHOD_LBS && bind->dq_sign == SKL_DQ_SIGN_BLENDER) {
        const int fn_scalar = method == SKL_METHOD_BLEND && fn == skl_blend_chunks ? is_scalar(s.fast.dqs, nrm)
                                                                                     : is_scalar(fn, nrm);
        fn = blender_signs(t, bind, method, scaled, nrm, &s, fn, fn_scalar);
    }
    *out_fn = fn;
    *out_args = s;
    return SKL_OK;
}

int32_t skl_deform_locked(skl_context *ctx, const skl_bind *bind, int32_t method, const float *m, size_t n_bones,
                          float *out_pos, float *out_nrm, size_t n_vertices)
{
    const skl_tables t = {ctx->mats, ctx->dqs, ctx->scales, ctx->pair_dqs, ctx->bone_scaled, ctx->suspect,
                          ctx->sigma};
    skl_kernel_fn fn;
    skl_sign_args s;
    int32_t rc = skl_deform_prepare(&t, ctx->simd, bind, method, m, n_bones, out_pos, out_nrm, n_vertices, &fn, &s);
    if (rc != SKL_OK) return rc;
    skl_pool_run(&ctx->pool, fn, &s.fast.base, bind->n_chunks);
    return SKL_OK;
}

SKL_API int32_t skl_deform(skl_context *ctx, const skl_bind *bind, int32_t method, const float *bone_matrices,
                           size_t n_bones, float *out_positions, float *out_normals, size_t n_vertices)
{
    if (!ctx) return SKL_ERR_NULL_ARGUMENT;
    /* One call at a time: a second caller is told so instead of racing on the scratch tables. */
    if (!skl_mutex_trylock(&ctx->call_lock)) return SKL_ERR_BUSY;
    int32_t rc = skl_deform_locked(ctx, bind, method, bone_matrices, n_bones, out_positions, out_normals, n_vertices);
    skl_mutex_unlock(&ctx->call_lock);
    return rc;
}

SKL_API int32_t skl_bind_order_needed(skl_context *ctx, const skl_bind *bind, int32_t method,
                                      const float *bone_matrices, size_t n_bones, uint32_t *out_vertices,
                                      size_t capacity, size_t *out_count)
{
    if (!ctx || !bind || !bone_matrices || !out_count || (!out_vertices && capacity > 0)) return SKL_ERR_NULL_ARGUMENT;
    if (misaligned(bone_matrices) || misaligned(out_vertices) || ((uintptr_t)out_count & (_Alignof(size_t) - 1)))
        return SKL_ERR_ALIGNMENT;
    if (method < SKL_METHOD_LBS || method > SKL_METHOD_COR) return SKL_ERR_METHOD;
    if (n_bones != bind->n_bones) return SKL_ERR_INVALID_SIZE;
    int32_t rc = skl_validate_matrices(bone_matrices, n_bones);
    if (rc != SKL_OK) return rc;
    if (method == SKL_METHOD_LBS || !bind->n_unknown) {
        *out_count = 0;
        return SKL_OK;
    }
    if (!skl_mutex_trylock(&ctx->call_lock)) return SKL_ERR_BUSY;
    int scaled = 0;
    rc = skl_pose_dqs(ctx->dqs, ctx->scales, &scaled, bone_matrices, bind);
    size_t n = 0;
    if (rc == SKL_OK) {
        const int st = skl_sign_test(ctx->suspect, ctx->sigma, ctx->dqs, bind);
        const int blend = method == SKL_METHOD_BLEND;
        n = st ? skl_sign_order_needed(bind, ctx->dqs, ctx->suspect, st == 2, blend, NULL, 0) : 0;
        if (n > capacity && out_vertices) rc = SKL_ERR_INVALID_SIZE;
        else if (n && out_vertices)
            skl_sign_order_needed(bind, ctx->dqs, ctx->suspect, st == 2, blend, out_vertices, capacity);
    }
    skl_mutex_unlock(&ctx->call_lock);
    if (rc == SKL_OK || rc == SKL_ERR_INVALID_SIZE) *out_count = n;
    return rc;
}
