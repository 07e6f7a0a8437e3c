/* batch.c - many binds in one call (skl_deform_batch) and dense vertex-group weights to CSR (skl_sparsify_weights).
 *
 * A shot has one rig and many meshes. Deformed one skl_deform at a time, each small mesh pays a pool wake-up and a
 * trip through the binding; here every item is prepared on the calling thread (validation, its matrices composed
 * from the shared pose, its per-call tables in the batch scratch), then all items' chunks run in one pool job. An
 * item is prepared by the same skl_deform_prepare as skl_deform and its chunks run the same kernels over the same
 * tables, so its output is bitwise skl_deform's. */
#include "internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MAX_ITEMS (1u << 24)
#define ALIGN_FLOATS 16u /* 64 bytes */

/* One prepared item: its kernel and arguments, and where its chunks start in the batch's chunk numbering. */
typedef struct batch_run {
    skl_kernel_fn fn;
    skl_sign_args args;
    size_t first_chunk, n_chunks;
} batch_run;

typedef struct batch_job {
    skl_kernel_args base; /* unused: the pool hands this struct to batch_kernel, which reads the runs */
    const batch_run *runs;
    size_t n_runs;
} batch_job;

/* Chunks [c0, c1) of the batch: each item's share goes to that item's kernel with its local chunk numbers. */
static void batch_kernel(const skl_kernel_args *a, size_t c0, size_t c1)
{
    const batch_job *job = (const batch_job *)a;
    const batch_run *r = job->runs;
    size_t lo = 0, hi = job->n_runs; /* the last run whose first chunk is <= c0 */
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (r[mid].first_chunk <= c0) lo = mid;
        else hi = mid;
    }
    for (size_t k = lo; k < job->n_runs && c0 < c1; k++) {
        const size_t f = r[k].first_chunk, end = f + r[k].n_chunks;
        if (end <= c0) continue;
        const size_t stop = c1 < end ? c1 : end;
        r[k].fn(&r[k].args.fast.base, c0 - f, stop - f);
        c0 = stop;
    }
}

static size_t round_up(size_t n) { return (n + ALIGN_FLOATS - 1) & ~(size_t)(ALIGN_FLOATS - 1); }

/* Floats an item's tables take in the scratch (each table 64-byte aligned), or 0 on overflow. The two byte tables
 * of the sign test (suspect, sigma: one byte a bone) take nb / 4 floats each, rounded up. */
static size_t item_floats(const skl_bind *b)
{
    const size_t nb = b->n_bones + 1, np = b->n_pairs ? b->n_pairs : 1;
    if (nb > SKL_MAX_BONES + 1u || np > SKL_MAX_PAIRS) return 0;
    return round_up(nb * SKL_MAT_FLOATS) + round_up(nb * SKL_DQ_FLOATS) + round_up(nb * SKL_MAT_FLOATS) +
           round_up(nb * SKL_PAIR_SCALED_FLOATS) + round_up(np * SKL_PAIR_SCALED_FLOATS) + round_up(12 * nb) +
           2 * round_up((nb + 3) / 4);
}

/* Blender's mathutils product of two row-major 4x4 matrices: float terms, summed in double in index order. */
static void mul_mathutils(float *o, const float *x, const float *y)
{
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            double d = 0.0;
            for (int k = 0; k < 4; k++) {
                const float t = x[4 * i + k] * y[4 * k + j];
                d += (double)t;
            }
            o[4 * i + j] = (float)d;
        }
}

static int misaligned(const void *p, size_t a) { return ((uintptr_t)p & (a - 1)) != 0; }

static int all_finite(const float *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

/* The item's deform matrices from its pose source into m (12 x n_bones). */
static int32_t compose(float *m, const skl_pose_source *s, size_t n_bones)
{
    if (!s || !s->pose || !s->bone_map || !s->rest_inv || !s->to_mesh || !s->to_armature) return SKL_ERR_NULL_ARGUMENT;
    if (misaligned(s, _Alignof(skl_pose_source)) || misaligned(s->pose, 4) || misaligned(s->bone_map, 4) ||
        misaligned(s->rest_inv, 4) || misaligned(s->to_mesh, 4) || misaligned(s->to_armature, 4))
        return SKL_ERR_ALIGNMENT;
    if (s->n_pose == 0 || s->n_pose > SKL_MAX_BONES) return SKL_ERR_INVALID_SIZE;
    if (!all_finite(s->to_mesh, 16) || !all_finite(s->to_armature, 16)) return SKL_ERR_NOT_FINITE;
    for (size_t i = 0; i < n_bones; i++) {
        const uint32_t p = s->bone_map[i];
        if (p >= s->n_pose) return SKL_ERR_BONE_INDEX;
        const float *c = s->pose + 16 * (size_t)p; /* column-major */
        float pr[16], t1[16], t2[16], d[16];
        for (int r = 0; r < 4; r++)
            for (int k = 0; k < 4; k++) pr[4 * r + k] = c[4 * k + r];
        mul_mathutils(t1, s->to_mesh, pr);
        mul_mathutils(t2, t1, s->rest_inv + 16 * i);
        mul_mathutils(d, t2, s->to_armature);
        memcpy(m + 12 * i, d, 12 * sizeof(float));
    }
    /* NaN or infinity anywhere upstream (pose, rest, placement) shows here; skl_deform_prepare rejects it. */
    return SKL_OK;
}

/* Does item k's output overlap any of its own inputs? */
static int self_overlap(const skl_batch_item *it)
{
    const size_t vb = 3 * it->n_vertices * sizeof(float), mb = 12 * it->n_bones * sizeof(float);
    if (it->out_matrices) {
        if (skl_overlaps(it->out_matrices, mb, it->out_positions, vb)) return 1;
        if (it->out_normals && skl_overlaps(it->out_matrices, mb, it->out_normals, vb)) return 1;
        if (it->bone_matrices && skl_overlaps(it->out_matrices, mb, it->bone_matrices, mb)) return 1;
    }
    const skl_pose_source *s = it->bone_matrices ? NULL : it->pose;
    if (s && s->pose) {
        const void *in[5] = {s->pose, s->bone_map, s->rest_inv, s->to_mesh, s->to_armature};
        const size_t nb[5] = {16 * s->n_pose * sizeof(float), it->n_bones * sizeof(uint32_t),
                              16 * it->n_bones * sizeof(float), 16 * sizeof(float), 16 * sizeof(float)};
        float *out[3] = {it->out_positions, it->out_normals, it->out_matrices};
        const size_t ob[3] = {vb, vb, mb};
        for (int o = 0; o < 3; o++)
            for (int i = 0; i < 5; i++)
                if (out[o] && in[i] && skl_overlaps(out[o], ob[o], in[i], nb[i])) return 1;
    }
    return 0;
}

typedef struct span {
    uintptr_t lo, hi;
    size_t item;
} span;

static int span_cmp(const void *a, const void *b)
{
    const span *x = a, *y = b;
    return x->lo < y->lo ? -1 : x->lo > y->lo ? 1 : 0;
}

/* Fails (SKL_ERR_INVALID_SIZE) every item whose outputs overlap another item's outputs. */
static int32_t cross_overlaps(skl_batch_item *items, size_t n, span *sp)
{
    size_t m = 0;
    for (size_t k = 0; k < n; k++) {
        skl_batch_item *it = &items[k];
        if (it->result != SKL_OK) continue;
        const size_t vb = 3 * it->n_vertices * sizeof(float), mb = 12 * it->n_bones * sizeof(float);
        float *out[3] = {it->out_positions, it->out_normals, it->out_matrices};
        const size_t ob[3] = {vb, vb, mb};
        for (int o = 0; o < 3; o++)
            if (out[o] && ob[o]) sp[m++] = (span){(uintptr_t)out[o], (uintptr_t)out[o] + ob[o], k};
    }
    qsort(sp, m, sizeof *sp, span_cmp);
    uintptr_t reach = 0;
    size_t reach_item = 0;
    for (size_t i = 0; i < m; i++) {
        if (i > 0 && sp[i].lo < reach && sp[i].item != reach_item) {
            items[sp[i].item].result = SKL_ERR_INVALID_SIZE;
            items[reach_item].result = SKL_ERR_INVALID_SIZE;
        }
        if (sp[i].hi > reach) {
            reach = sp[i].hi;
            reach_item = sp[i].item;
        }
    }
    return SKL_OK;
}

static int grow(void **p, size_t *cap, size_t bytes)
{
    if (*cap >= bytes) return 1;
    const size_t want = bytes + bytes / 2;
    void *q = skl_aligned_alloc(want); /* 64-byte aligned */
    if (!q) return 0;
    skl_aligned_free(*p);
    *p = q;
    *cap = want;
    return 1;
}

static int32_t batch_locked(skl_context *ctx, skl_batch_item *items, size_t n)
{
    /* 1. The cheap checks, and the scratch sizes. */
    size_t floats = 0;
    for (size_t k = 0; k < n; k++) {
        skl_batch_item *it = &items[k];
        it->result = SKL_OK;
        if (!it->bind || !it->out_positions || (!it->bone_matrices && !it->pose)) it->result = SKL_ERR_NULL_ARGUMENT;
        else if (misaligned(it->out_matrices, 4)) it->result = SKL_ERR_ALIGNMENT;
        else if (it->n_bones != it->bind->n_bones || it->n_vertices != it->bind->n_vertices)
            it->result = SKL_ERR_INVALID_SIZE;
        else if (self_overlap(it)) it->result = SKL_ERR_INVALID_SIZE;
        else {
            const size_t f = item_floats(it->bind);
            if (f == 0 || floats > SIZE_MAX / sizeof(float) - f) it->result = SKL_ERR_OUT_OF_MEMORY;
            else floats += f;
        }
    }
    const size_t work_bytes = n * (sizeof(batch_run) > 3 * sizeof(span) ? sizeof(batch_run) : 3 * sizeof(span));
    void *tab = ctx->batch_tab;
    const int ok = grow(&tab, &ctx->batch_tab_cap, (floats ? floats : 1) * sizeof(float));
    ctx->batch_tab = tab;
    if (!ok || !grow(&ctx->batch_work, &ctx->batch_work_cap, work_bytes ? work_bytes : 64)) {
        for (size_t k = 0; k < n; k++) items[k].result = SKL_ERR_OUT_OF_MEMORY;
        return SKL_ERR_OUT_OF_MEMORY;
    }
    cross_overlaps(items, n, (span *)ctx->batch_work);

    /* 2. Each item: matrices, tables, kernel. The runs reuse the work area the overlap check is done with. */
    batch_run *runs = (batch_run *)ctx->batch_work;
    size_t n_runs = 0, chunks = 0, off = 0;
    int failed = 0;
    for (size_t k = 0; k < n; k++) {
        skl_batch_item *it = &items[k];
        if (it->result != SKL_OK) {
            failed = 1;
            continue;
        }
        const skl_bind *b = it->bind;
        const size_t nb = b->n_bones + 1, np = b->n_pairs ? b->n_pairs : 1;
        float *base = ctx->batch_tab + off;
        skl_tables t;
        t.mats = base;
        t.dqs = t.mats + round_up(nb * SKL_MAT_FLOATS);
        t.scales = t.dqs + round_up(nb * SKL_DQ_FLOATS);
        t.bone_scaled = t.scales + round_up(nb * SKL_MAT_FLOATS);
        t.pair_dqs = t.bone_scaled + round_up(nb * SKL_PAIR_SCALED_FLOATS);
        float *composed = t.pair_dqs + round_up(np * SKL_PAIR_SCALED_FLOATS);
        t.suspect = (uint8_t *)(composed + round_up(12 * nb));
        t.sigma = (int8_t *)(composed + round_up(12 * nb) + round_up((nb + 3) / 4));
        off += item_floats(b);
        const float *m = it->bone_matrices;
        int32_t rc = SKL_OK;
        if (!m) {
            rc = compose(composed, it->pose, it->n_bones);
            m = composed;
        }
        batch_run *r = &runs[n_runs];
        if (rc == SKL_OK)
            rc = skl_deform_prepare(&t, ctx->simd, b, it->method, m, it->n_bones, it->out_positions, it->out_normals,
                                    it->n_vertices, &r->fn, &r->args);
        /* The matrices also for an item that needs vertices' orders: the pose skl_bind_order_needed then takes. */
        if ((rc == SKL_OK || rc == SKL_ERR_ORDER_NEEDED) && it->out_matrices)
            memcpy(it->out_matrices, m, 12 * it->n_bones * sizeof(float));
        if (rc != SKL_OK) {
            it->result = rc;
            failed = 1;
            continue;
        }
        r->first_chunk = chunks;
        r->n_chunks = b->n_chunks;
        chunks += b->n_chunks;
        n_runs++;
    }

    /* 3. Every prepared item's chunks, in one pool job. */
    if (n_runs) {
        batch_job job;
        memset(&job.base, 0, sizeof job.base);
        job.runs = runs;
        job.n_runs = n_runs;
        skl_pool_run(&ctx->pool, batch_kernel, &job.base, chunks);
    }
    return failed ? SKL_ERR_BATCH : SKL_OK;
}

SKL_API int32_t skl_deform_batch(skl_context *ctx, skl_batch_item *items, size_t n_items)
{
    if (!ctx || (!items && n_items > 0)) return SKL_ERR_NULL_ARGUMENT;
    if (misaligned(items, _Alignof(skl_batch_item))) return SKL_ERR_ALIGNMENT;
    if (n_items > MAX_ITEMS) return SKL_ERR_INVALID_SIZE;
    if (n_items == 0) return SKL_OK;
    if (!skl_mutex_trylock(&ctx->call_lock)) {
        for (size_t k = 0; k < n_items; k++) items[k].result = SKL_ERR_BUSY;
        return SKL_ERR_BUSY;
    }
    int32_t rc = batch_locked(ctx, items, n_items);
    skl_mutex_unlock(&ctx->call_lock);
    return rc;
}

/* Vertices a tile of the scatter: a tile of every used group's weights stays in the cache while it is read twice
 * (its counts, then its influences), so each group's array streams from memory once. */
#define SPARSE_TILE 2048u

SKL_API int32_t skl_sparsify_weights(size_t n_vertices, size_t n_groups, const float *const *groups,
                                     const uint32_t *group_bone, size_t n_bones, uint32_t *out_offsets,
                                     uint32_t *out_bones, float *out_weights, size_t capacity, size_t *out_count)
{
    if (!groups || !group_bone || !out_offsets || !out_count) return SKL_ERR_NULL_ARGUMENT;
    if ((out_bones == NULL) != (out_weights == NULL)) return SKL_ERR_NULL_ARGUMENT;
    if (misaligned(groups, _Alignof(const float *)) || misaligned(group_bone, 4) || misaligned(out_offsets, 4) ||
        misaligned(out_bones, 4) || misaligned(out_weights, 4) || misaligned(out_count, _Alignof(size_t)))
        return SKL_ERR_ALIGNMENT;
    if (n_vertices == 0 || n_vertices > 0x7FFFFFFFu || n_groups == 0 || n_groups > 0x7FFFFFFFu)
        return SKL_ERR_INVALID_SIZE;
    if (n_bones == 0 || n_bones > SKL_MAX_BONES) return SKL_ERR_INVALID_SIZE;
    for (size_t g = 0; g < n_groups; g++) {
        if (group_bone[g] == SKL_NO_BONE) continue;
        if (group_bone[g] >= n_bones) return SKL_ERR_BONE_INDEX;
        if (!groups[g]) return SKL_ERR_NULL_ARGUMENT;
        if (misaligned(groups[g], 4)) return SKL_ERR_ALIGNMENT;
    }
    /* Pass 1: validate and count the used groups, one contiguous stream a group. A group that names no bone is
     * ignored, as Blender ignores it. */
    size_t count = 0;
    for (size_t g = 0; g < n_groups; g++) {
        if (group_bone[g] == SKL_NO_BONE) continue;
        const float *w = groups[g];
        size_t c = 0;
        int bad = 0;
        for (size_t v = 0; v < n_vertices; v++) {
            const float x = w[v];
            bad |= !(x >= 0.0f && x <= SKL_MAX_ABS_VALUE);
            c += x > 0.0f;
        }
        if (bad) {
            for (size_t v = 0; v < n_vertices; v++)
                if (!(w[v] >= 0.0f && w[v] <= SKL_MAX_ABS_VALUE))
                    return isfinite(w[v]) ? SKL_ERR_OUT_OF_RANGE : SKL_ERR_NOT_FINITE;
        }
        count += c;
    }
    if (count > 0xFFFFFFFFu) return SKL_ERR_INVALID_SIZE;
    if (out_bones && capacity < count) {
        *out_count = count; /* what a second call needs */
        return SKL_ERR_INVALID_SIZE;
    }
    /* Pass 2, a tile of vertices at a time: each vertex's count, the offsets, then (with buffers) the influences,
     * groups in index order a vertex. */
    uint32_t cursor[SPARSE_TILE];
    uint32_t at = 0;
    out_offsets[0] = 0;
    for (size_t v0 = 0; v0 < n_vertices; v0 += SPARSE_TILE) {
        const size_t nt = n_vertices - v0 < SPARSE_TILE ? n_vertices - v0 : SPARSE_TILE;
        memset(cursor, 0, nt * sizeof *cursor);
        for (size_t g = 0; g < n_groups; g++) {
            if (group_bone[g] == SKL_NO_BONE) continue;
            const float *w = groups[g] + v0;
            for (size_t i = 0; i < nt; i++) cursor[i] += w[i] > 0.0f;
        }
        for (size_t i = 0; i < nt; i++) {
            const uint32_t c = cursor[i];
            cursor[i] = at;
            at += c;
            out_offsets[v0 + i + 1] = at;
        }
        if (!out_bones) continue;
        for (size_t g = 0; g < n_groups; g++) {
            const uint32_t bone = group_bone[g];
            if (bone == SKL_NO_BONE) continue;
            const float *w = groups[g] + v0;
            for (size_t i = 0; i < nt; i++) {
                if (w[i] > 0.0f) {
                    const uint32_t k = cursor[i]++;
                    out_bones[k] = bone;
                    out_weights[k] = w[i];
                }
            }
        }
    }
    *out_count = count;
    return SKL_OK;
}
