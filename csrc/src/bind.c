/* bind.c - validate a skin once and lay it out for the kernels, in four stages: validate (every check, before
 * anything is allocated), normalise (per vertex: merge, drop, truncate, normalise) and layout (chunks of slots and
 * the rest vectors), these two a chunk at a time, and extras (what the methods and the SIMD kernels add: rest
 * matrices, sign pairs, blocks, BLEND's factors). Any error after validation goes through one cleanup path. */
#include "internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct influence {
    uint32_t bone;
    float weight;
    uint32_t first; /* position of the bone's first entry among the vertex's own (the caller's order) */
} influence;

/* Bone ascending, then weight ascending: the order duplicates are summed in, so the sum does not depend on the
 * caller's order. */
static int by_bone(const influence *a, const influence *b)
{
    if (a->bone != b->bone) return a->bone < b->bone ? -1 : 1;
    if (a->weight != b->weight) return a->weight < b->weight ? -1 : 1;
    return 0;
}

/* Weight descending, then bone ascending: the kernels' canonical order (strongest first). */
static int by_weight(const influence *a, const influence *b)
{
    if (a->weight != b->weight) return a->weight > b->weight ? -1 : 1;
    if (a->bone != b->bone) return a->bone < b->bone ? -1 : 1;
    return 0;
}

static int by_bone_q(const void *a, const void *b) { return by_bone(a, b); }
static int by_weight_q(const void *a, const void *b) { return by_weight(a, b); }

/* Insertion sort for the usual handful of influences; qsort beyond. */
static void sort_influences(influence *v, size_t n, int (*cmp)(const influence *, const influence *),
                            int (*qcmp)(const void *, const void *))
{
    if (n > 16) {
        qsort(v, n, sizeof *v, qcmp);
        return;
    }
    for (size_t i = 1; i < n; i++) {
        influence x = v[i];
        size_t j = i;
        while (j > 0 && cmp(&x, &v[j - 1]) < 0) {
            v[j] = v[j - 1];
            j--;
        }
        v[j] = x;
    }
}

/* SKL_OK, or the error for the first bad value: NaN/inf first, then magnitude. */
static int32_t check_values(const float *v, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        float x = v[i];
        if (!(fabsf(x) <= SKL_MAX_ABS_VALUE)) return isfinite(x) ? SKL_ERR_OUT_OF_RANGE : SKL_ERR_NOT_FINITE;
    }
    return SKL_OK;
}

static void *alloc_aligned(size_t bytes)
{
    size_t rounded = (bytes + 63u) & ~(size_t)63u;
    if (rounded < bytes) return NULL;
    return skl_aligned_alloc(rounded ? rounded : 64);
}

/* Inverts a 3x4 affine matrix (row-major) in double; 0 if it is singular or badly conditioned. */
static int invert_affine(double out[12], const double m[12])
{
    double a = m[0], b = m[1], c = m[2], d = m[4], e = m[5], f = m[6], g = m[8], h = m[9], i = m[10];
    double A = e * i - f * h, B = -(d * i - f * g), C = d * h - e * g;
    double det = a * A + b * B + c * C;
    double l0 = sqrt(a * a + d * d + g * g), l1 = sqrt(b * b + e * e + h * h), l2 = sqrt(c * c + f * f + i * i);
    /* Relative test: the volume of the columns against the product of their lengths. */
    if (!(fabs(det) > 1e-9 * l0 * l1 * l2) || !(l0 * l1 * l2 > 0.0)) return 0;
    double r = 1.0 / det;
    out[0] = A * r;
    out[1] = -(b * i - c * h) * r;
    out[2] = (b * f - c * e) * r;
    out[4] = B * r;
    out[5] = (a * i - c * g) * r;
    out[6] = -(a * f - c * d) * r;
    out[8] = C * r;
    out[9] = -(a * h - b * g) * r;
    out[10] = (a * e - b * d) * r;
    for (int row = 0; row < 3; row++) {
        const double *q = out + 4 * row;
        out[4 * row + 3] = -(q[0] * m[3] + q[1] * m[7] + q[2] * m[11]);
    }
    for (int k = 0; k < 12; k++)
        if (!isfinite(out[k]) || fabs(out[k]) > 1e30) return 0;
    return 1;
}

/* The distinct (strongest bone, slot bone) pairs of the layout, by open addressing on a 32-bit key. A skin with
 * more than SKL_MAX_PAIRS of them keeps no table (the kernels then sign per influence). */
static int32_t build_pairs(skl_bind *b)
{
    /* at most one pair a slot: size the table (a power of two, at most half full) by that */
    const size_t most = b->n_slots < SKL_MAX_PAIRS ? b->n_slots : SKL_MAX_PAIRS;
    size_t cap = 16, shift = 60;
    while (cap < 2 * most) cap <<= 1, shift--;
    uint64_t *keys = malloc(cap * sizeof(uint64_t));
    uint16_t *vals = malloc(cap * sizeof(uint16_t));
    b->pairs = malloc((b->n_slots ? b->n_slots : 1) * sizeof(uint16_t));
    b->pair_bones = malloc(2 * (most ? most : 1) * sizeof(uint16_t));
    if (!keys || !vals || !b->pairs || !b->pair_bones) {
        free(keys);
        free(vals);
        return SKL_ERR_OUT_OF_MEMORY;
    }
    memset(keys, 0xFF, cap * sizeof(uint64_t)); /* UINT64_MAX: empty (real keys fit 32 bits) */
    size_t n_pairs = 0;
    int overflow = 0;
    for (size_t c = 0; c < b->n_chunks && !overflow; c++) {
        const size_t k = b->chunk_k[c], base = b->chunk_base[c], nv8 = skl_round8(skl_chunk_vertices(b, c));
        for (size_t i = 0; i < nv8 && !overflow; i++) {
            const uint16_t b0 = b->bones[base + skl_slot(i, 0, k)];
            for (size_t j = 0; j < k; j++) {
                const size_t s = base + skl_slot(i, j, k);
                const uint64_t key = (uint64_t)b0 << 16 | b->bones[s];
                size_t h = (size_t)((key * 0x9E3779B97F4A7C15ull) >> shift);
                while (keys[h] != key && keys[h] != UINT64_MAX) h = (h + 1) & (cap - 1);
                if (keys[h] == UINT64_MAX) {
                    if (n_pairs == SKL_MAX_PAIRS) {
                        overflow = 1;
                        break;
                    }
                    keys[h] = key;
                    vals[h] = (uint16_t)n_pairs;
                    b->pair_bones[2 * n_pairs] = b0;
                    b->pair_bones[2 * n_pairs + 1] = b->bones[s];
                    n_pairs++;
                }
                b->pairs[s] = vals[h];
            }
        }
    }
    free(keys);
    free(vals);
    if (overflow) {
        free(b->pairs);
        free(b->pair_bones);
        b->pairs = NULL;
        b->pair_bones = NULL;
        n_pairs = 0;
    }
    b->n_pairs = n_pairs;
    return SKL_OK;
}

static void bind_free(skl_bind *b)
{
    if (!b) return;
    skl_aligned_free(b->rest_pos);
    skl_aligned_free(b->rest_nrm);
    skl_aligned_free(b->weights);
    skl_aligned_free(b->bones);
    free(b->pairs);
    free(b->pair_bones);
    free(b->order);
    free(b->order_known);
    free(b->chunk_k);
    free(b->chunk_base);
    free(b->rest);
    free(b->rest_inv);
    skl_bind_free_methods(b);
    skl_blocks_free(b);
    skl_sign_free(b);
    free(b);
}

SKL_API void skl_bind_destroy(skl_bind *bind)
{
    bind_free(bind);
}

/* The arguments of skl_bind_create and what validation derives from them. */
typedef struct bind_input {
    size_t n_vertices, n_bones;
    const float *rest_positions, *rest_normals, *weights, *bone_rest;
    const uint32_t *offsets, *bone_indices;
    const skl_bind_options *options;
    uint32_t max_keep;
    int truncate;
    uint32_t dq_sign;
    int lazy;       /* SKL_DQ_SIGN_BLENDER_LAZY (dq_sign is then SKL_DQ_SIGN_BLENDER) */
    size_t total;   /* offsets[n_vertices] */
    size_t max_raw; /* most entries a vertex */
} bind_input;

static int misaligned(const void *p, size_t align) { return ((uintptr_t)p & (align - 1)) != 0; }

/* Stage 1: every check of the arguments, in the order the header documents; nothing is allocated. */
static int32_t validate(bind_input *in)
{
    const skl_bind_options *o = in->options;
    if (!in->rest_positions || !in->offsets) return SKL_ERR_NULL_ARGUMENT;
    if (misaligned(in->rest_positions, sizeof(float)) || misaligned(in->rest_normals, sizeof(float)) ||
        misaligned(in->offsets, sizeof(uint32_t)) || misaligned(in->bone_indices, sizeof(uint32_t)) ||
        misaligned(in->weights, sizeof(float)) || misaligned(o, _Alignof(skl_bind_options)))
        return SKL_ERR_ALIGNMENT;
    if (in->n_vertices == 0 || in->n_vertices > (size_t)INT32_MAX) return SKL_ERR_INVALID_SIZE;
    if (in->n_bones == 0 || in->n_bones > SKL_MAX_BONES) return SKL_ERR_INVALID_SIZE;

    in->max_keep = SKL_MAX_INFLUENCES;
    in->truncate = 0;
    in->dq_sign = SKL_DQ_SIGN_BLENDER;
    if (o) {
        if ((o->layout != 0 && o->layout != SKL_BIND_OPTIONS_LAYOUT_2) || o->max_influences > SKL_MAX_INFLUENCES)
            return SKL_ERR_OPTIONS;
        if (o->max_influences) {
            in->max_keep = o->max_influences;
            in->truncate = 1;
        }
        in->bone_rest = o->bone_rest;
        if (misaligned(o->bone_rest, sizeof(float))) return SKL_ERR_ALIGNMENT;
        if (o->layout == SKL_BIND_OPTIONS_LAYOUT_2) {
            if (misaligned(o->blend_weights, sizeof(float))) return SKL_ERR_ALIGNMENT;
            if (o->dq_sign != SKL_DQ_SIGN_BLENDER && o->dq_sign != SKL_DQ_SIGN_STRONGEST &&
                o->dq_sign != SKL_DQ_SIGN_BLENDER_LAZY)
                return SKL_ERR_OPTIONS;
            in->lazy = o->dq_sign == SKL_DQ_SIGN_BLENDER_LAZY;
            in->dq_sign = in->lazy ? SKL_DQ_SIGN_BLENDER : o->dq_sign;
        }
    }

    /* Offsets: start at 0, never decrease (an offset above the last one is an overrun, caught as a decrease). */
    const uint32_t *offsets = in->offsets;
    if (offsets[0] != 0) return SKL_ERR_OFFSETS;
    in->max_raw = 0;
    for (size_t v = 0; v < in->n_vertices; v++) {
        if (offsets[v + 1] < offsets[v]) return SKL_ERR_OFFSETS;
        size_t raw = (size_t)offsets[v + 1] - offsets[v];
        if (raw > in->max_raw) in->max_raw = raw;
    }
    in->total = offsets[in->n_vertices];
    if (in->total > 0 && (!in->bone_indices || !in->weights)) return SKL_ERR_NULL_ARGUMENT;

    for (size_t j = 0; j < in->total; j++) {
        if (in->bone_indices[j] >= in->n_bones) return SKL_ERR_BONE_INDEX;
        float w = in->weights[j];
        if (!isfinite(w)) return SKL_ERR_NOT_FINITE;
        if (w < 0.0f || w > SKL_MAX_ABS_VALUE) return SKL_ERR_OUT_OF_RANGE;
    }
    int32_t rc = check_values(in->rest_positions, 3 * in->n_vertices);
    if (rc == SKL_OK && in->rest_normals) rc = check_values(in->rest_normals, 3 * in->n_vertices);
    if (rc == SKL_OK && in->bone_rest) rc = check_values(in->bone_rest, 12 * in->n_bones);
    for (size_t i = 0; rc == SKL_OK && in->bone_rest && i < in->n_bones; i++) {
        double m[12], inv[12];
        for (int k = 0; k < 12; k++) m[k] = in->bone_rest[12 * i + (size_t)k];
        if (!invert_affine(inv, m)) rc = SKL_ERR_OPTIONS; /* a singular rest matrix cannot split scale from rotation */
    }
    if (rc == SKL_OK) rc = skl_blend_check(o, in->n_vertices);
    return rc;
}

/* Stage 2, one vertex: merge duplicate bones, drop zero weights, sort strongest first, truncate, normalise. Writes
 * the kept influences to dst (at most in->max_keep, or one identity entry for a vertex at rest) and their count to
 * *count; tmp holds in->max_raw entries. */
static int32_t normalise_vertex(const bind_input *in, size_t v, influence *tmp, influence *dst, size_t *count,
                                int *kept_any)
{
    const size_t raw = (size_t)in->offsets[v + 1] - in->offsets[v];
    const uint32_t *rb = in->bone_indices + in->offsets[v];
    const float *rw = in->weights + in->offsets[v];
    /* Without a duplicate bone the merge changes nothing (a float summed alone in double comes back exactly), and
     * the strongest-first order is the same from any starting order: skip the bone sort. */
    int dup = raw > 16;
    for (size_t j = 1; j < raw && !dup; j++)
        for (size_t x = 0; x < j; x++)
            if (rb[x] == rb[j]) {
                dup = 1;
                break;
            }
    size_t m = 0;
    if (!dup) {
        for (size_t j = 0; j < raw; j++) {
            if (!(rw[j] > 0.0f)) continue;
            tmp[m].bone = rb[j];
            tmp[m].weight = rw[j];
            tmp[m].first = (uint32_t)j;
            m++;
        }
    } else {
        for (size_t j = 0; j < raw; j++) {
            tmp[j].bone = rb[j];
            tmp[j].weight = rw[j];
            tmp[j].first = (uint32_t)j;
        }
        sort_influences(tmp, raw, by_bone, by_bone_q);
        for (size_t j = 0; j < raw;) {
            double sum = 0.0;
            uint32_t first = tmp[j].first;
            size_t e = j;
            for (; e < raw && tmp[e].bone == tmp[j].bone; e++) {
                sum += tmp[e].weight;
                if (tmp[e].first < first) first = tmp[e].first;
            }
            if (sum > 0.0) {
                tmp[m].bone = tmp[j].bone;
                tmp[m].weight = (float)sum;
                tmp[m].first = first;
                if (tmp[m].weight > 0.0f) m++;
            }
            j = e;
        }
    }
    sort_influences(tmp, m, by_weight, by_weight_q);
    double all = 0.0;
    for (size_t j = 0; j < m; j++) all += tmp[j].weight;
    if (m > in->max_keep) {
        if (!in->truncate) return SKL_ERR_TOO_MANY_INFLUENCES;
        m = in->max_keep;
    }
    size_t out = 0;
    if (all > (double)SKL_MIN_WEIGHT_SUM && m > 0) {
        double keep_sum = 0.0;
        for (size_t j = 0; j < m; j++) keep_sum += tmp[j].weight;
        for (size_t j = 0; j < m; j++) {
            float w = (float)(tmp[j].weight / keep_sum);
            if (w > 0.0f) { /* the largest weight is >= 1/m, so at least one stays */
                dst[out] = tmp[j];
                dst[out].weight = w;
                out++;
            }
        }
    }
    *kept_any = out > 0;
    if (out == 0) { /* at rest: the identity bone appended after the real ones, weight 1 */
        dst[0].bone = (uint32_t)in->n_bones;
        dst[0].weight = 1.0f;
        dst[0].first = 0;
        out = 1;
    }
    *count = out;
    return SKL_OK;
}

/* Stages 2 and 3, a chunk at a time (so no copy of every influence is kept between them): each vertex normalised
 * (normalise_vertex), then the chunk of SKL_CHUNK vertices padded to its largest count with weight 0 on bone 0: the
 * slots, the caller's order of each vertex's slots (Blender's sign rule) and the rest vectors. The slot arrays are
 * reserved for each chunk's largest raw count, an upper bound of what it keeps; the pages past the slots used are
 * never touched. */
static int32_t normalise_layout(skl_bind *b, const bind_input *in)
{
    const size_t n_vertices = in->n_vertices, max_k = in->max_keep;
    b->chunk_k = malloc(b->n_chunks);
    b->chunk_base = malloc(b->n_chunks * sizeof(size_t));
    influence *tmp = malloc((in->max_raw ? in->max_raw : 1) * sizeof *tmp);
    influence *kv = malloc(SKL_CHUNK * max_k * sizeof *kv); /* the chunk's kept influences, max_k a vertex */
    if (!b->chunk_k || !b->chunk_base || !tmp || !kv) {
        free(tmp);
        free(kv);
        return SKL_ERR_OUT_OF_MEMORY;
    }
    size_t bound = 0;
    for (size_t c = 0; c < b->n_chunks; c++) {
        const size_t v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
        size_t k = 1;
        for (size_t i = 0; i < nv; i++) {
            const size_t raw = (size_t)in->offsets[v0 + i + 1] - in->offsets[v0 + i];
            if (raw > k) k = raw;
        }
        bound += skl_round8(nv) * (k < max_k ? k : max_k);
    }
    b->weights = alloc_aligned(bound * sizeof(float));
    b->bones = alloc_aligned(bound * sizeof(uint16_t));
    if (in->dq_sign == SKL_DQ_SIGN_BLENDER) b->order = malloc(bound ? bound : 1);
    const size_t n_vec = 3 * skl_round8(n_vertices) + 4; /* whole groups of 8, plus a 16-byte load's overhang */
    b->rest_pos = alloc_aligned(n_vec * sizeof(float));
    if (in->rest_normals) b->rest_nrm = alloc_aligned(n_vec * sizeof(float));
    if (!b->weights || !b->bones || !b->rest_pos || (in->rest_normals && !b->rest_nrm) ||
        (in->dq_sign == SKL_DQ_SIGN_BLENDER && !b->order)) {
        free(tmp);
        free(kv);
        return SKL_ERR_OUT_OF_MEMORY;
    }
    skl_hint_huge_pages(b->weights, bound * sizeof(float));
    skl_hint_huge_pages(b->bones, bound * sizeof(uint16_t));
    skl_hint_huge_pages(b->rest_pos, n_vec * sizeof(float));
    uint8_t cnt[SKL_CHUNK];
    size_t slots = 0, n_influences = 0;
    int32_t rc = SKL_OK;
    for (size_t c = 0; c < b->n_chunks && rc == SKL_OK; c++) {
        const size_t v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
        uint8_t k = 1;
        for (size_t i = 0; i < nv; i++) {
            size_t n = 0;
            int real = 0;
            rc = normalise_vertex(in, v0 + i, tmp, kv + i * max_k, &n, &real);
            if (rc != SKL_OK) break;
            cnt[i] = (uint8_t)n;
            if (real) n_influences += n;
            if (cnt[i] > k) k = cnt[i];
        }
        if (rc != SKL_OK) break;
        b->chunk_k[c] = k;
        b->chunk_base[c] = slots;
        float *w = b->weights + slots;
        uint16_t *bo = b->bones + slots;
        uint8_t *ord = b->order ? b->order + slots : NULL;
        for (size_t i = 0; i < skl_round8(nv); i++) {
            /* lanes past the mesh's end (last group only) get the identity bone, so the 8-wide kernels see a
             * valid vertex there; their results are never stored */
            const size_t n = i < nv ? cnt[i] : 0;
            const influence *x = kv + i * max_k;
            for (size_t j = 0; j < k; j++) {
                size_t s_ = skl_slot(i, j, k);
                w[s_] = j < n ? x[j].weight : (i >= nv && j == 0) ? 1.0f : 0.0f;
                bo[s_] = j < n ? (uint16_t)x[j].bone : (i >= nv && j == 0) ? (uint16_t)in->n_bones : 0;
            }
            if (ord) {
                /* rank r -> canonical slot: the n kept influences by first entry (distinct), then the padding */
                for (size_t r = 0; r < k; r++) ord[skl_slot(i, r, k)] = (uint8_t)r;
                for (size_t j = 0; j < n; j++) {
                    size_t r = 0;
                    for (size_t y = 0; y < n; y++) r += x[y].first < x[j].first;
                    ord[skl_slot(i, r, k)] = (uint8_t)j;
                }
            }
        }
        slots += skl_round8(nv) * k;
    }
    free(tmp);
    free(kv);
    if (rc != SKL_OK) return rc;
    b->n_slots = slots;
    b->n_influences = n_influences;
    memcpy(b->rest_pos, in->rest_positions, 3 * n_vertices * sizeof(float));
    memset(b->rest_pos + 3 * n_vertices, 0, (n_vec - 3 * n_vertices) * sizeof(float));
    if (in->rest_normals) {
        for (size_t v = 0; v < n_vertices; v++) {
            const float *rn = in->rest_normals + 3 * v;
            double x = rn[0], y = rn[1], z = rn[2];
            double l = sqrt(x * x + y * y + z * z);
            double r = l > 0.0 ? 1.0 / l : 0.0;
            b->rest_nrm[3 * v] = (float)(x * r);
            b->rest_nrm[3 * v + 1] = (float)(y * r);
            b->rest_nrm[3 * v + 2] = (float)(z * r);
        }
        memset(b->rest_nrm + 3 * n_vertices, 0, (n_vec - 3 * n_vertices) * sizeof(float));
    }
    return SKL_OK;
}

/* Stage 4: the rest matrices (scaled DQS), the sign pairs, the shared-bone blocks, BLEND's factors and the sign
 * rule's co-occurring pairs; then the bytes one deform reads. */
static int32_t extras(skl_bind *b, const bind_input *in)
{
    const size_t n_bones = in->n_bones;
    if (in->bone_rest) {
        b->rest = malloc(12 * n_bones * sizeof(double));
        b->rest_inv = malloc(12 * n_bones * sizeof(double));
        if (!b->rest || !b->rest_inv) return SKL_ERR_OUT_OF_MEMORY;
        for (size_t k = 0; k < 12 * n_bones; k++) b->rest[k] = in->bone_rest[k];
        for (size_t i = 0; i < n_bones; i++) invert_affine(b->rest_inv + 12 * i, b->rest + 12 * i); /* validated */
    }
    int32_t rc = build_pairs(b);
    size_t slot_bytes_saved = 0, block_bytes = 0;
    if (rc == SKL_OK) rc = skl_blocks_build(b, &slot_bytes_saved, &block_bytes);
    if (rc == SKL_OK) rc = skl_blend_store(b, in->options);
    if (rc == SKL_OK && b->dq_sign == SKL_DQ_SIGN_BLENDER) rc = skl_sign_build(b);
    if (rc != SKL_OK) return rc;
    /* What one deform reads: rest vectors, weights, one index array (LBS reads the bones, DQS the pairs, both
     * 2 bytes a slot), the chunk table. The bind also keeps the other index array, the pair list, the caller's
     * order (read only where the sign rules part) and the rest matrices (per bone, read once a call), which are
     * left out so a streaming estimate is not flattered. Chunks with shared-bone blocks are counted by the blocks
     * the AVX-512 kernels read instead of their slots. */
    const size_t vec_bytes = (3 * skl_round8(b->n_vertices) + 4) * sizeof(float);
    b->memory_bytes = vec_bytes * (in->rest_normals ? 2u : 1u) + b->n_slots * (sizeof(float) + sizeof(uint16_t)) -
                      slot_bytes_saved + block_bytes + b->n_chunks * (1u + sizeof(size_t));
    return SKL_OK;
}

SKL_API int32_t skl_bind_create(size_t n_vertices, const float *rest_positions, const float *rest_normals,
                                const uint32_t *offsets, const uint32_t *bone_indices, const float *weights,
                                size_t n_bones, const skl_bind_options *options, skl_bind **out_bind)
{
    if (!out_bind) return SKL_ERR_NULL_ARGUMENT;
    if (misaligned(out_bind, _Alignof(skl_bind *))) return SKL_ERR_ALIGNMENT;
    *out_bind = NULL;
    bind_input in = {n_vertices, n_bones, rest_positions, rest_normals, weights, NULL, offsets, bone_indices,
                     options, 0, 0, 0, 0, 0, 0};
    int32_t rc = validate(&in);
    if (rc != SKL_OK) return rc;

    skl_bind *b = calloc(1, sizeof *b);
    if (!b) return SKL_ERR_OUT_OF_MEMORY;
    b->n_vertices = n_vertices;
    b->n_bones = n_bones;
    b->n_chunks = (n_vertices + SKL_CHUNK - 1) / SKL_CHUNK;
    b->dq_sign = in.dq_sign;
    rc = normalise_layout(b, &in);
    if (rc == SKL_OK) rc = extras(b, &in);
    if (rc == SKL_OK && in.lazy) { /* every vertex's order unknown until skl_bind_set_order */
        b->order_known = calloc(n_vertices, 1);
        b->n_unknown = n_vertices;
        if (!b->order_known) rc = SKL_ERR_OUT_OF_MEMORY;
    }
    if (rc != SKL_OK) {
        bind_free(b);
        return rc;
    }
    *out_bind = b;
    return SKL_OK;
}

SKL_API size_t skl_bind_vertex_count(const skl_bind *bind) { return bind ? bind->n_vertices : 0; }
SKL_API size_t skl_bind_bone_count(const skl_bind *bind) { return bind ? bind->n_bones : 0; }
SKL_API size_t skl_bind_influence_count(const skl_bind *bind) { return bind ? bind->n_influences : 0; }
SKL_API uint32_t skl_bind_has_normals(const skl_bind *bind) { return bind && bind->rest_nrm ? 1u : 0u; }
SKL_API size_t skl_bind_memory_bytes(const skl_bind *bind) { return bind ? bind->memory_bytes : 0; }

/* The canonical slots vertex i of chunk c keeps: the leading slots with a weight (strongest first; padding has
 * weight 0, a vertex at rest keeps its identity slot). */
static size_t kept_slots(const skl_bind *b, size_t c, size_t i)
{
    const size_t k = b->chunk_k[c];
    const float *w = b->weights + b->chunk_base[c];
    size_t n = 0;
    while (n < k && w[skl_slot(i, n, k)] > 0.0f) n++;
    return n;
}

/* Vertex v's canonical slots ranked by first appearance in list[0 .. m): rank[j] for kept slot j. 0 if a kept bone
 * is missing from the list (the identity bone of a vertex at rest needs no entry). */
static int rank_slots(const skl_bind *b, size_t v, const uint32_t *list, size_t m, uint8_t *rank, size_t *n_kept)
{
    const size_t c = v / SKL_CHUNK, i = v % SKL_CHUNK, k = b->chunk_k[c];
    const uint16_t *bo = b->bones + b->chunk_base[c];
    const size_t n = kept_slots(b, c, i);
    size_t pos[SKL_MAX_INFLUENCES];
    for (size_t j = 0; j < n; j++) {
        const uint16_t bone = bo[skl_slot(i, j, k)];
        if (bone >= b->n_bones) { /* at rest */
            pos[j] = j;
            continue;
        }
        size_t x = 0;
        while (x < m && list[x] != bone) x++;
        if (x == m) return 0;
        pos[j] = x;
    }
    for (size_t j = 0; j < n; j++) {
        size_t r = 0;
        for (size_t y = 0; y < n; y++) r += pos[y] < pos[j] || (pos[y] == pos[j] && y < j);
        rank[j] = (uint8_t)r;
    }
    *n_kept = n;
    return 1;
}

SKL_API int32_t skl_bind_set_order(skl_bind *bind, size_t n, const uint32_t *vertices, const uint32_t *offsets,
                                   const uint32_t *bone_indices)
{
    if (!bind) return SKL_ERR_NULL_ARGUMENT;
    if (n == 0) return SKL_OK;
    if (!vertices || !offsets) return SKL_ERR_NULL_ARGUMENT;
    if (misaligned(vertices, 4) || misaligned(offsets, 4) || misaligned(bone_indices, 4)) return SKL_ERR_ALIGNMENT;
    if (!bind->order) return SKL_ERR_OPTIONS;
    if (n > bind->n_vertices) return SKL_ERR_INVALID_SIZE;
    if (offsets[0] != 0) return SKL_ERR_OFFSETS;
    for (size_t j = 0; j < n; j++)
        if (offsets[j + 1] < offsets[j]) return SKL_ERR_OFFSETS;
    if (offsets[n] > 0 && !bone_indices) return SKL_ERR_NULL_ARGUMENT;
    for (size_t e = 0; e < offsets[n]; e++)
        if (bone_indices[e] >= bind->n_bones) return SKL_ERR_BONE_INDEX;
    uint8_t rank[SKL_MAX_INFLUENCES];
    size_t kept;
    /* every check first ... */
    for (size_t j = 0; j < n; j++) {
        if (vertices[j] >= bind->n_vertices) return SKL_ERR_INVALID_SIZE;
        if (!rank_slots(bind, vertices[j], bone_indices + offsets[j], offsets[j + 1] - offsets[j], rank, &kept))
            return SKL_ERR_INVALID_SIZE;
    }
    /* ... then the orders: rank r -> canonical slot, as the bind lays them out */
    for (size_t j = 0; j < n; j++) {
        const size_t v = vertices[j], c = v / SKL_CHUNK, i = v % SKL_CHUNK, k = bind->chunk_k[c];
        rank_slots(bind, v, bone_indices + offsets[j], offsets[j + 1] - offsets[j], rank, &kept);
        uint8_t *ord = bind->order + bind->chunk_base[c];
        for (size_t r = 0; r < k; r++) ord[skl_slot(i, r, k)] = (uint8_t)r;
        for (size_t s = 0; s < kept; s++) ord[skl_slot(i, rank[s], k)] = (uint8_t)s;
        skl_blocks_order_vertex(bind, v); /* the block kernels' copy of the order */
        if (bind->order_known && !bind->order_known[v]) {
            bind->order_known[v] = 1;
            bind->n_unknown--;
        }
    }
    return SKL_OK;
}
