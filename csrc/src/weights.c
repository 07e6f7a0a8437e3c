/* weights.c - two sets of CSR influences compared (skl_influences_differ).
 *
 * The add-on checks a script's weight edit by reading the vertex groups back and comparing them with what the bind
 * was made of. The two reads come in different forms: vertex by vertex (each vertex's own entry order, zero weights
 * kept) or in bulk (group order, zero weights dropped). Compared here as sets a vertex, or in sequence where the
 * order counts (Blender's DQS sign rule follows it), in one pass over the arrays instead of a Python pass that
 * first puts one side into the other's form. */
#include "internal.h"

#include <math.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>

static int misaligned(const void *p, size_t align) { return ((uintptr_t)p & (align - 1)) != 0; }

/* Checks one CSR set; its largest count of entries a vertex into *max_entries. */
static int32_t check_csr(size_t n_vertices, const uint32_t *offsets, const uint32_t *bones, const float *weights,
                         size_t n_bones, size_t *max_entries)
{
    if (offsets[0] != 0) return SKL_ERR_OFFSETS;
    size_t most = 0;
    for (size_t v = 0; v < n_vertices; v++) {
        if (offsets[v + 1] < offsets[v]) return SKL_ERR_OFFSETS;
        const size_t k = offsets[v + 1] - offsets[v];
        if (k > most) most = k;
    }
    const size_t n = offsets[n_vertices];
    if (n > 0 && (!bones || !weights)) return SKL_ERR_NULL_ARGUMENT;
    for (size_t e = 0; e < n; e++) {
        if (bones[e] >= n_bones) return SKL_ERR_BONE_INDEX;
        if (!isfinite(weights[e])) return SKL_ERR_NOT_FINITE;
        if (weights[e] < 0.0f) return SKL_ERR_OUT_OF_RANGE;
    }
    *max_entries = most;
    return SKL_OK;
}

/* The next entry at or after e (below end) with a weight above 0, or end. */
static size_t next_kept(const float *w, size_t e, size_t end)
{
    while (e < end && !(w[e] > 0.0f)) e++;
    return e;
}

/* Vertex influences a[a0..a1) and b[b0..b1) in sequence, zero weights skipped: 1 if they differ. */
static int differ_ordered(const uint32_t *ab, const float *aw, size_t a0, size_t a1, const uint32_t *bb,
                          const float *bw, size_t b0, size_t b1)
{
    size_t i = next_kept(aw, a0, a1), j = next_kept(bw, b0, b1);
    while (i < a1 && j < b1) {
        if (ab[i] != bb[j] || aw[i] != bw[j]) return 1;
        i = next_kept(aw, i + 1, a1);
        j = next_kept(bw, j + 1, b1);
    }
    return i < a1 || j < b1;
}

/* The same as sets of (bone, weight): each kept entry of a matched with an unused kept entry of b (used: scratch
 * of at least b1 - b0 bytes). */
static int differ_as_sets(const uint32_t *ab, const float *aw, size_t a0, size_t a1, const uint32_t *bb,
                          const float *bw, size_t b0, size_t b1, unsigned char *used)
{
    size_t na = 0, nb = 0;
    for (size_t i = a0; i < a1; i++) na += aw[i] > 0.0f;
    for (size_t j = b0; j < b1; j++) nb += bw[j] > 0.0f;
    if (na != nb) return 1;
    memset(used, 0, b1 - b0);
    for (size_t i = a0; i < a1; i++) {
        if (!(aw[i] > 0.0f)) continue;
        size_t j = b0;
        while (j < b1 && (used[j - b0] || !(bw[j] > 0.0f) || bb[j] != ab[i] || bw[j] != aw[i])) j++;
        if (j == b1) return 1;
        used[j - b0] = 1;
    }
    return 0;
}

SKL_API int32_t skl_influences_differ(size_t n_vertices, const uint32_t *a_offsets, const uint32_t *a_bones,
                                      const float *a_weights, const uint32_t *b_offsets, const uint32_t *b_bones,
                                      const float *b_weights, size_t n_bones, uint32_t flags, size_t *out_vertex)
{
    if (!a_offsets || !b_offsets || !out_vertex) return SKL_ERR_NULL_ARGUMENT;
    if (misaligned(a_offsets, 4) || misaligned(a_bones, 4) || misaligned(a_weights, 4) || misaligned(b_offsets, 4) ||
        misaligned(b_bones, 4) || misaligned(b_weights, 4) || misaligned(out_vertex, _Alignof(size_t)))
        return SKL_ERR_ALIGNMENT;
    if (flags & ~SKL_COMPARE_ORDER) return SKL_ERR_OPTIONS;
    if (n_vertices == 0 || n_vertices > 0x7FFFFFFFu || n_bones == 0 || n_bones > SKL_MAX_BONES)
        return SKL_ERR_INVALID_SIZE;
    size_t most_a, most_b;
    int32_t rc = check_csr(n_vertices, a_offsets, a_bones, a_weights, n_bones, &most_a);
    if (rc == SKL_OK) rc = check_csr(n_vertices, b_offsets, b_bones, b_weights, n_bones, &most_b);
    if (rc != SKL_OK) return rc;
    unsigned char *used = NULL;
    if (!(flags & SKL_COMPARE_ORDER) && most_b > 0) {
        used = malloc(most_b);
        if (!used) return SKL_ERR_OUT_OF_MEMORY;
    }
    size_t v = 0;
    for (; v < n_vertices; v++) {
        const size_t a0 = a_offsets[v], a1 = a_offsets[v + 1], b0 = b_offsets[v], b1 = b_offsets[v + 1];
        /* the common case: the same entries in the same order (bitwise) */
        if (a1 - a0 == b1 - b0 && (a1 == a0 || (memcmp(a_bones + a0, b_bones + b0, 4 * (a1 - a0)) == 0 &&
                                                memcmp(a_weights + a0, b_weights + b0, 4 * (a1 - a0)) == 0)))
            continue;
        const int d = (flags & SKL_COMPARE_ORDER)
                          ? differ_ordered(a_bones, a_weights, a0, a1, b_bones, b_weights, b0, b1)
                          : differ_as_sets(a_bones, a_weights, a0, a1, b_bones, b_weights, b0, b1, used);
        if (d) break;
    }
    free(used);
    *out_vertex = v;
    return SKL_OK;
}
