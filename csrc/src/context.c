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
}

static uint32_t detect_simd(uint32_t flags)
{
    if (flags & SKL_CONTEXT_FORCE_SCALAR) return SKL_SIMD_SCALAR;
    const char *env = getenv("SKINLAB_SIMD");
    if (env && strcmp(env, "scalar") == 0) return SKL_SIMD_SCALAR;
    if (!skl_cpu_has_avx2()) return SKL_SIMD_SCALAR;
    if ((flags & SKL_CONTEXT_FORCE_AVX2) || (env && strcmp(env, "avx2") == 0)) return SKL_SIMD_AVX2;
    return skl_cpu_has_avx512() ? SKL_SIMD_AVX512 : SKL_SIMD_AVX2;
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
    if (!ctx->mats || !ctx->dqs || !ctx->scales || !ctx->pair_dqs || !ctx->bone_scaled) {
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

/* Do [a, a+na) and [b, b+nb) (in bytes) share a byte? */
static int overlaps(const void *a, size_t na, const void *b, size_t nb)
{
    uintptr_t x = (uintptr_t)a, y = (uintptr_t)b;
    return x < y + nb && y < x + na;
}

static int32_t deform_locked(skl_context *ctx, const skl_bind *bind, int32_t method, const float *m,
                             size_t n_bones, float *out_pos, float *out_nrm, size_t n_vertices)
{
    if (!bind || !m || !out_pos) return SKL_ERR_NULL_ARGUMENT;
    if (method < SKL_METHOD_LBS || method > SKL_METHOD_COR) return SKL_ERR_METHOD;
    if (n_bones != bind->n_bones || n_vertices != bind->n_vertices) return SKL_ERR_INVALID_SIZE;
    if (out_nrm && !bind->rest_nrm) return SKL_ERR_NO_NORMALS;
    if (method == SKL_METHOD_COR && !bind->cor_centers) return SKL_ERR_NO_CENTERS;
    const size_t vbytes = 3 * n_vertices * sizeof(float), mbytes = 12 * n_bones * sizeof(float);
    if (overlaps(out_pos, vbytes, m, mbytes) || (out_nrm && (overlaps(out_nrm, vbytes, m, mbytes) ||
                                                             overlaps(out_nrm, vbytes, out_pos, vbytes))))
        return SKL_ERR_INVALID_SIZE;
    int32_t rc = skl_validate_matrices(m, n_bones);
    if (rc != SKL_OK) return rc;

    const int nrm = out_nrm != NULL;
#if SKL_X86_64
    const int avx2 = ctx->simd >= SKL_SIMD_AVX2;
    /* AVX-512 where the bind built shared-bone blocks (it does on a CPU with AVX-512) */
    const int avx512 = ctx->simd == SKL_SIMD_AVX512 && bind->chunk_block != NULL;
    const skl_kernel_fn lbs_fast = avx512 ? (nrm ? skl_lbs_n_avx512 : skl_lbs_avx512)
                                          : (nrm ? skl_lbs_n_avx2 : skl_lbs_avx2);
#endif
    /* Each method takes the portable kernel, and on x86-64 the AVX2 or AVX-512 one where the context's level
     * allows (other CPUs compile only the portable kernels: platform.h). */
    skl_kernel_fn fn;
    if (method == SKL_METHOD_COR) {
        /* the bones' matrices for LBS(c), their rotations (DQS's real parts) for R(q) */
        int scaled = 0;
        rc = skl_pose_dqs(ctx->dqs, ctx->scales, &scaled, m, bind);
        if (rc != SKL_OK) return rc;
        skl_pose_lbs(ctx->mats, m, n_bones);
        fn = nrm ? skl_cor_n_scalar : skl_cor_scalar;
#if SKL_X86_64
        if (avx2 && bind->pairs) {
            skl_pose_cor_pairs(ctx->pair_dqs, ctx->dqs, ctx->mats, bind);
            fn = avx512 ? (nrm ? skl_cor_n_avx512 : skl_cor_avx512) : (nrm ? skl_cor_n_avx2 : skl_cor_avx2);
        }
#endif
    } else if (method == SKL_METHOD_LBS) {
        skl_pose_lbs(ctx->mats, m, n_bones);
        fn = nrm ? skl_lbs_n_scalar : skl_lbs_scalar;
#if SKL_X86_64
        if (avx2) fn = lbs_fast;
#endif
    } else {
        int scaled = 0;
        rc = skl_pose_dqs(ctx->dqs, ctx->scales, &scaled, m, bind);
        if (rc != SKL_OK) return rc;
        if (scaled) fn = nrm ? skl_dqs_scaled_n_scalar : skl_dqs_scaled_scalar;
        else fn = nrm ? skl_dqs_n_scalar : skl_dqs_scalar;
#if SKL_X86_64
        if (scaled && avx512) {
            skl_pose_bones_scaled(ctx->bone_scaled, ctx->dqs, ctx->scales, n_bones);
            fn = nrm ? skl_dqs_scaled_n_avx512 : skl_dqs_scaled_avx512;
        } else if (scaled && avx2)
            fn = nrm ? skl_dqs_scaled_n_avx2 : skl_dqs_scaled_avx2;
        else if (avx512)
            fn = nrm ? skl_dqs_n_avx512 : skl_dqs_avx512;
        else if (avx2)
            fn = nrm ? skl_dqs_n_avx2 : skl_dqs_avx2;
        if (avx2 && bind->pairs) {
            if (scaled) skl_pose_pairs_scaled(ctx->pair_dqs, ctx->dqs, ctx->scales, bind);
            else skl_pose_pairs(ctx->pair_dqs, ctx->dqs, bind);
        }
#endif
    }
    skl_blend_args args = {
        {bind, ctx->mats, ctx->dqs, ctx->scales, ctx->pair_dqs, ctx->bone_scaled, out_pos, out_nrm}, NULL, NULL};
    if (method == SKL_METHOD_BLEND) {
        /* fn is DQS's kernel (tables filled above); LBS's tables are per bone, cheap */
        skl_pose_lbs(ctx->mats, m, n_bones);
        args.lbs = nrm ? skl_lbs_n_scalar : skl_lbs_scalar;
        args.dqs = fn;
        fn = skl_blend_chunks;
#if SKL_X86_64
        const int unscaled_fast = args.dqs == skl_dqs_avx2 || args.dqs == skl_dqs_n_avx2 ||
                                  args.dqs == skl_dqs_avx512 || args.dqs == skl_dqs_n_avx512;
        if (avx2) args.lbs = lbs_fast;
        if (bind->pairs && unscaled_fast) {
            /* unscaled, with the pair table: one pass blends both (its table after DQS's); pure chunks run the
             * fastest LBS and DQS kernels */
            skl_pose_blend_pairs(ctx->pair_dqs + SKL_DQ_FLOATS * bind->n_pairs, ctx->dqs, ctx->mats, bind);
            fn = avx512 ? (nrm ? skl_blend_n_avx512 : skl_blend_avx512) : (nrm ? skl_blend_n_avx2 : skl_blend_avx2);
        }
#endif
    }
    skl_pool_run(&ctx->pool, fn, &args.base, bind->n_chunks);
    return SKL_OK;
}

SKL_API int32_t skl_deform(skl_context *ctx, const skl_bind *bind, int32_t method, const float *bone_matrices,
                           size_t n_bones, float *out_positions, float *out_normals, size_t n_vertices)
{
    if (!ctx) return SKL_ERR_NULL_ARGUMENT;
    /* One call at a time: a second caller is told so instead of racing on the scratch tables. */
    if (!skl_mutex_trylock(&ctx->call_lock)) return SKL_ERR_BUSY;
    int32_t rc = deform_locked(ctx, bind, method, bone_matrices, n_bones, out_positions, out_normals, n_vertices);
    skl_mutex_unlock(&ctx->call_lock);
    return rc;
}
