/* bind.c - validate a skin once and lay it out for the kernels. */
#include "internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct influence {
    uint32_t bone;
    float weight;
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
    free(b->chunk_k);
    free(b->chunk_base);
    free(b->rest);
    free(b->rest_inv);
    skl_bind_free_methods(b);
    skl_blocks_free(b);
    free(b);
}

SKL_API void skl_bind_destroy(skl_bind *bind)
{
    bind_free(bind);
}

SKL_API int32_t skl_bind_create(size_t n_vertices, const float *rest_positions, const float *rest_normals,
                                const uint32_t *offsets, const uint32_t *bone_indices, const float *weights,
                                size_t n_bones, const skl_bind_options *options, skl_bind **out_bind)
{
    if (!out_bind) return SKL_ERR_NULL_ARGUMENT;
    *out_bind = NULL;
    if (!rest_positions || !offsets) return SKL_ERR_NULL_ARGUMENT;
    if (n_vertices == 0 || n_vertices > (size_t)INT32_MAX) return SKL_ERR_INVALID_SIZE;
    if (n_bones == 0 || n_bones > SKL_MAX_BONES) return SKL_ERR_INVALID_SIZE;

    uint32_t max_keep = SKL_MAX_INFLUENCES;
    int truncate = 0;
    const float *bone_rest = NULL;
    if (options) {
        if ((options->layout != 0 && options->layout != SKL_BIND_OPTIONS_LAYOUT_2) ||
            options->max_influences > SKL_MAX_INFLUENCES)
            return SKL_ERR_OPTIONS;
        if (options->max_influences) {
            max_keep = options->max_influences;
            truncate = 1;
        }
        bone_rest = options->bone_rest;
    }

    /* Offsets: start at 0, never decrease (an offset above the last one is an overrun, caught as a decrease). */
    if (offsets[0] != 0) return SKL_ERR_OFFSETS;
    size_t max_raw = 0;
    for (size_t v = 0; v < n_vertices; v++) {
        if (offsets[v + 1] < offsets[v]) return SKL_ERR_OFFSETS;
        size_t raw = (size_t)offsets[v + 1] - offsets[v];
        if (raw > max_raw) max_raw = raw;
    }
    size_t total = offsets[n_vertices];
    if (total > 0 && (!bone_indices || !weights)) return SKL_ERR_NULL_ARGUMENT;

    for (size_t j = 0; j < total; j++) {
        if (bone_indices[j] >= n_bones) return SKL_ERR_BONE_INDEX;
        float w = weights[j];
        if (!isfinite(w)) return SKL_ERR_NOT_FINITE;
        if (w < 0.0f || w > SKL_MAX_ABS_VALUE) return SKL_ERR_OUT_OF_RANGE;
    }
    int32_t rc = check_values(rest_positions, 3 * n_vertices);
    if (rc != SKL_OK) return rc;
    if (rest_normals) {
        rc = check_values(rest_normals, 3 * n_vertices);
        if (rc != SKL_OK) return rc;
    }
    if (bone_rest) {
        rc = check_values(bone_rest, 12 * n_bones);
        if (rc != SKL_OK) return rc;
    }
    rc = skl_blend_check(options, n_vertices);
    if (rc != SKL_OK) return rc;

    skl_bind *b = calloc(1, sizeof *b);
    if (!b) return SKL_ERR_OUT_OF_MEMORY;
    b->n_vertices = n_vertices;
    b->n_bones = n_bones;
    b->n_chunks = (n_vertices + SKL_CHUNK - 1) / SKL_CHUNK;

    if (bone_rest) {
        b->rest = malloc(12 * n_bones * sizeof(double));
        b->rest_inv = malloc(12 * n_bones * sizeof(double));
        if (!b->rest || !b->rest_inv) {
            bind_free(b);
            return SKL_ERR_OUT_OF_MEMORY;
        }
        for (size_t k = 0; k < 12 * n_bones; k++) b->rest[k] = bone_rest[k];
        for (size_t i = 0; i < n_bones; i++) {
            if (!invert_affine(b->rest_inv + 12 * i, b->rest + 12 * i)) {
                bind_free(b);
                return SKL_ERR_OPTIONS; /* a singular rest matrix cannot split scale from rotation */
            }
        }
    }

    /* Per vertex: merge, drop zeros, sort, truncate, normalise into a compact temporary list. */
    influence *tmp = malloc((max_raw ? max_raw : 1) * sizeof *tmp);
    uint8_t *count = malloc(n_vertices);
    influence *kept = malloc((total + n_vertices) * sizeof *kept);
    if (!tmp || !count || !kept) {
        free(tmp);
        free(count);
        free(kept);
        bind_free(b);
        return SKL_ERR_OUT_OF_MEMORY;
    }
    size_t n_kept = 0, n_influences = 0;
    rc = SKL_OK;
    for (size_t v = 0; v < n_vertices && rc == SKL_OK; v++) {
        size_t raw = (size_t)offsets[v + 1] - offsets[v];
        for (size_t j = 0; j < raw; j++) {
            tmp[j].bone = bone_indices[offsets[v] + j];
            tmp[j].weight = weights[offsets[v] + j];
        }
        sort_influences(tmp, raw, by_bone, by_bone_q);
        size_t m = 0;
        for (size_t j = 0; j < raw;) {
            double sum = 0.0;
            size_t e = j;
            while (e < raw && tmp[e].bone == tmp[j].bone) sum += tmp[e++].weight;
            if (sum > 0.0) {
                tmp[m].bone = tmp[j].bone;
                tmp[m].weight = (float)sum;
                if (tmp[m].weight > 0.0f) m++;
            }
            j = e;
        }
        sort_influences(tmp, m, by_weight, by_weight_q);
        double all = 0.0;
        for (size_t j = 0; j < m; j++) all += tmp[j].weight;
        if (m > max_keep) {
            if (!truncate) {
                rc = SKL_ERR_TOO_MANY_INFLUENCES;
                break;
            }
            m = max_keep;
        }
        influence *dst = kept + n_kept;
        if (!(all > (double)SKL_MIN_WEIGHT_SUM) || m == 0) {
            /* At rest: the identity bone appended after the real ones, weight 1. */
            dst[0].bone = (uint32_t)n_bones;
            dst[0].weight = 1.0f;
            count[v] = 1;
            n_kept += 1;
            continue;
        }
        double keep_sum = 0.0;
        for (size_t j = 0; j < m; j++) keep_sum += tmp[j].weight;
        size_t out = 0;
        for (size_t j = 0; j < m; j++) {
            float w = (float)(tmp[j].weight / keep_sum);
            if (w > 0.0f) {
                dst[out].bone = tmp[j].bone;
                dst[out].weight = w;
                out++;
            }
        }
        if (out == 0) { /* cannot happen (the largest weight is >= 1/m), kept for safety */
            dst[0].bone = (uint32_t)n_bones;
            dst[0].weight = 1.0f;
            out = 1;
        } else {
            n_influences += out;
        }
        count[v] = (uint8_t)out;
        n_kept += out;
    }
    free(tmp);
    if (rc != SKL_OK) {
        free(count);
        free(kept);
        bind_free(b);
        return rc;
    }

    /* Chunks: each padded to its largest count with weight 0 on bone 0. */
    b->chunk_k = malloc(b->n_chunks);
    b->chunk_base = malloc(b->n_chunks * sizeof(size_t));
    if (!b->chunk_k || !b->chunk_base) {
        free(count);
        free(kept);
        bind_free(b);
        return SKL_ERR_OUT_OF_MEMORY;
    }
    size_t slots = 0;
    for (size_t c = 0; c < b->n_chunks; c++) {
        size_t v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
        uint8_t k = 1;
        for (size_t i = 0; i < nv; i++)
            if (count[v0 + i] > k) k = count[v0 + i];
        b->chunk_k[c] = k;
        b->chunk_base[c] = slots;
        slots += skl_round8(nv) * k;
    }
    b->n_slots = slots;
    b->n_influences = n_influences;
    b->weights = alloc_aligned(slots * sizeof(float));
    b->bones = alloc_aligned(slots * sizeof(uint16_t));
    const size_t n_vec = 3 * skl_round8(n_vertices) + 4; /* whole groups of 8, plus a 16-byte load's overhang */
    b->rest_pos = alloc_aligned(n_vec * sizeof(float));
    if (rest_normals) b->rest_nrm = alloc_aligned(n_vec * sizeof(float));
    if (!b->weights || !b->bones || !b->rest_pos || (rest_normals && !b->rest_nrm)) {
        free(count);
        free(kept);
        bind_free(b);
        return SKL_ERR_OUT_OF_MEMORY;
    }
    size_t src = 0;
    for (size_t c = 0; c < b->n_chunks; c++) {
        size_t v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c), k = b->chunk_k[c];
        float *w = b->weights + b->chunk_base[c];
        uint16_t *bo = b->bones + b->chunk_base[c];
        for (size_t i = 0; i < skl_round8(nv); i++) {
            /* lanes past the mesh's end (last group only) get the identity bone, so the 8-wide kernels see a
             * valid vertex there; their results are never stored */
            size_t n = i < nv ? count[v0 + i] : 0;
            for (size_t j = 0; j < k; j++) {
                size_t s_ = skl_slot(i, j, k);
                w[s_] = j < n ? kept[src + j].weight : (i >= nv && j == 0) ? 1.0f : 0.0f;
                bo[s_] = j < n ? (uint16_t)kept[src + j].bone : (i >= nv && j == 0) ? (uint16_t)n_bones : 0;
            }
            src += n;
        }
    }
    free(count);
    free(kept);
    rc = build_pairs(b);
    size_t slot_bytes_saved = 0, block_bytes = 0;
    if (rc == SKL_OK) rc = skl_blocks_build(b, &slot_bytes_saved, &block_bytes);
    if (rc == SKL_OK) rc = skl_blend_store(b, options);
    if (rc != SKL_OK) {
        bind_free(b);
        return rc;
    }

    memcpy(b->rest_pos, rest_positions, 3 * n_vertices * sizeof(float));
    memset(b->rest_pos + 3 * n_vertices, 0, (n_vec - 3 * n_vertices) * sizeof(float));
    if (rest_normals) {
        for (size_t v = 0; v < n_vertices; v++) {
            double x = rest_normals[3 * v], y = rest_normals[3 * v + 1], z = rest_normals[3 * v + 2];
            double l = sqrt(x * x + y * y + z * z);
            double r = l > 0.0 ? 1.0 / l : 0.0;
            b->rest_nrm[3 * v] = (float)(x * r);
            b->rest_nrm[3 * v + 1] = (float)(y * r);
            b->rest_nrm[3 * v + 2] = (float)(z * r);
        }
        memset(b->rest_nrm + 3 * n_vertices, 0, (n_vec - 3 * n_vertices) * sizeof(float));
    }

    size_t vec_bytes = n_vec * sizeof(float);
    /* What one deform reads: rest vectors, weights, one index array (LBS reads the bones, DQS the pairs, both
     * 2 bytes a slot), the chunk table. The bind also keeps the other index array, the pair list and the rest
     * matrices (per bone, read once a call), which are left out so a streaming estimate is not flattered. Chunks
     * with shared-bone blocks are counted by the blocks the AVX-512 kernels read instead of their slots. */
    b->memory_bytes = vec_bytes * (rest_normals ? 2u : 1u) + slots * (sizeof(float) + sizeof(uint16_t)) -
                      slot_bytes_saved + block_bytes + b->n_chunks * (1u + sizeof(size_t));
    *out_bind = b;
    return SKL_OK;
}

SKL_API size_t skl_bind_vertex_count(const skl_bind *bind) { return bind ? bind->n_vertices : 0; }
SKL_API size_t skl_bind_bone_count(const skl_bind *bind) { return bind ? bind->n_bones : 0; }
SKL_API size_t skl_bind_influence_count(const skl_bind *bind) { return bind ? bind->n_influences : 0; }
SKL_API uint32_t skl_bind_has_normals(const skl_bind *bind) { return bind && bind->rest_nrm ? 1u : 0u; }
SKL_API size_t skl_bind_memory_bytes(const skl_bind *bind) { return bind ? bind->memory_bytes : 0; }
