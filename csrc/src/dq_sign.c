/* dq_sign.c - the DQS sign rules: Blender's (each influence against the running sum, in the caller's order) and
 * the strongest-influence rule the SIMD kernels are built on.
 *
 * Both rules are blind to each bone's own choice of q or -q (flip one bone and its sign flips with it, exactly), and
 * they agree, up to one sign for the whole vertex (which the result does not see), on every vertex whose bones can be
 * signed so that every pair of them has a dot product clearly above 0. A call tests that per pair of bones that share
 * a vertex: each bone takes a sign against its lowest co-occurring bone (a spanning forest), and a pair whose signed
 * dot is below SIGN_MARGIN marks both bones. Only a chunk with a vertex holding two marked bones can differ, and then
 * only if one of its vertices fails the exact test (vertex_agrees). Such a chunk is signed by Blender's rule itself:
 * per-lane masks on the blocks of the AVX-512 and AVX2 DQS and BLEND kernels, the scalar kernels elsewhere (through
 * skl_sign_dispatch). Every other chunk runs the fast kernels unchanged: there Blender's signs are the strongest
 * rule's times one sign, so the output is bitwise the one the strongest rule gives. */
#include "internal.h"

#include <stdlib.h>
#include <string.h>

/* Far above the float error of either rule's dot products (about 1e-6 of the weights), so the test never calls a
 * pair safe where the rules' float decisions could part: a pair is safe when its rotations are more than about 0.1
 * degree short of 180 degrees apart. */
#define SIGN_MARGIN 1e-3f

uint64_t skl_sign_blender(const float *dqs, const float *w, const uint16_t *bo, const uint8_t *ord, size_t k)
{
    float s0 = 0.0f, s1 = 0.0f, s2 = 0.0f, s3 = 0.0f;
    uint64_t neg = 0;
    for (size_t r = 0; r < k; r++) {
        const size_t j = ord[8 * r];
        float wj = w[8 * j];
        if (!(wj > 0.0f)) continue; /* padding (Blender skips a zero weight) */
        const float *D = dqs + SKL_DQ_FLOATS * bo[8 * j];
        /* add_weighted_dq_dq: dot_qtqt(dq, sum) < 0 flips; the first influence meets a zero sum, dot 0 */
        const float d = D[0] * s0 + D[1] * s1 + D[2] * s2 + D[3] * s3;
        const int flip = d < 0.0f; /* no branch: where the rules part, its outcome is a coin toss */
        neg |= (uint64_t)flip << j;
        wj = flip ? -wj : wj;
        s0 += wj * D[0];
        s1 += wj * D[1];
        s2 += wj * D[2];
        s3 += wj * D[3];
    }
    return neg;
}

static float dot4(const float *a, const float *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]; }

int skl_sign_test(uint8_t *suspect, int8_t *sigma, const float *dqs, const skl_bind *b)
{
    if (b->cooc_all) return 2;
    const size_t nb = b->n_bones;
    for (size_t i = 0; i < nb; i++) {
        const uint16_t p = b->cooc_parent[i];
        /* parents are lower, so already signed */
        sigma[i] = p == SKL_NO_PARENT ? 1
                   : dot4(dqs + SKL_DQ_FLOATS * i, dqs + SKL_DQ_FLOATS * p) < 0.0f ? (int8_t)-sigma[p]
                                                                                   : sigma[p];
    }
    int any = 0;
    for (size_t e = 0; e < b->n_cooc; e++) {
        const uint32_t lo = b->cooc[e] >> 16, hi = b->cooc[e] & 0xFFFFu;
        const float d = (float)(sigma[lo] * sigma[hi]) * dot4(dqs + SKL_DQ_FLOATS * lo, dqs + SKL_DQ_FLOATS * hi);
        if (!(d > SIGN_MARGIN)) {
            if (!any) memset(suspect, 0, nb + 1);
            any = 1;
            suspect[lo] = suspect[hi] = 1;
        }
    }
    return any;
}

/* The exact test for one vertex: signed against its strongest influence (slot 0), does every pair of its bones have
 * a signed dot above SIGN_MARGIN? Then both rules give the same signs, or all opposite. */
static int vertex_agrees(const float *dqs, const float *w, const uint16_t *bo, size_t k)
{
    int8_t t[SKL_MAX_INFLUENCES];
    const float *q0 = dqs + SKL_DQ_FLOATS * bo[0];
    for (size_t j = 1; j < k && w[8 * j] > 0.0f; j++) {
        const float *D = dqs + SKL_DQ_FLOATS * bo[8 * j];
        const float d = dot4(D, q0);
        if (!(d > SIGN_MARGIN || d < -SIGN_MARGIN)) return 0;
        t[j] = d < 0.0f ? -1 : 1;
        for (size_t i = 1; i < j; i++)
            if (!((float)(t[i] * t[j]) * dot4(D, dqs + SKL_DQ_FLOATS * bo[8 * i]) > SIGN_MARGIN)) return 0;
    }
    return 1;
}

/* May the rules part on some vertex of chunk c? Only if the chunk holds two marked bones, and then a vertex holding
 * two of them fails the exact test. The answer depends on the chunk's own vertices only (the marks just skip the
 * test where it must pass), whatever else the bind holds. */
int skl_sign_chunk_marked(const skl_bind *b, const uint8_t *suspect, size_t c)
{
    if (b->chunk_k[c] < 2) return 0;
    unsigned marked = 0;
    for (uint32_t e = b->chunk_union_at[c]; e < b->chunk_union_at[c + 1] && marked < 2; e++)
        marked += suspect[b->chunk_union[e]];
    return marked >= 2;
}

int skl_sign_chunk_differs(const skl_bind *b, const float *dqs, const uint8_t *suspect, size_t c)
{
    if (!skl_sign_chunk_marked(b, suspect, c)) return 0;
    const size_t k = b->chunk_k[c], nv = skl_chunk_vertices(b, c);
    const float *w = b->weights + b->chunk_base[c];
    const uint16_t *bo = b->bones + b->chunk_base[c];
    for (size_t i = 0; i < nv; i++) {
        const size_t s0 = skl_slot(i, 0, k);
        unsigned marked = 0;
        for (size_t j = 0; j < k; j++) marked += w[s0 + 8 * j] > 0.0f && suspect[bo[s0 + 8 * j]];
        if (marked >= 2 && !vertex_agrees(dqs, w + s0, bo + s0, k)) return 1;
    }
    return 0;
}

size_t skl_sign_order_needed(const skl_bind *b, const float *dqs, const uint8_t *suspect, int all, int blend,
                             uint32_t *out, size_t cap)
{
    size_t n = 0;
    if (!b->order_known || b->n_unknown == 0) return 0;
    for (size_t c = 0; c < b->n_chunks; c++) {
        if (blend && b->blend_chunk && b->blend_chunk[c] == 0) continue; /* pure LBS: no sign */
        const size_t k = b->chunk_k[c], nv = skl_chunk_vertices(b, c);
        if (k < 2) continue;
        if (!all) { /* as skl_sign_chunk_differs: two marked bones in the chunk, else no vertex can part */
            unsigned marked = 0;
            for (uint32_t e = b->chunk_union_at[c]; e < b->chunk_union_at[c + 1] && marked < 2; e++)
                marked += suspect[b->chunk_union[e]];
            if (marked < 2) continue;
        }
        const float *w = b->weights + b->chunk_base[c];
        const uint16_t *bo = b->bones + b->chunk_base[c];
        const uint8_t *known = b->order_known + c * SKL_CHUNK;
        for (size_t i = 0; i < nv; i++) {
            if (known[i]) continue;
            const size_t s0 = skl_slot(i, 0, k);
            unsigned marked = 0;
            for (size_t j = 0; j < k; j++) marked += w[s0 + 8 * j] > 0.0f && (all || suspect[bo[s0 + 8 * j]]);
            if (marked < 2 || vertex_agrees(dqs, w + s0, bo + s0, k)) continue;
            if (n < cap) out[n] = (uint32_t)(c * SKL_CHUNK + i);
            n++;
        }
    }
    return n;
}

void skl_sign_dispatch(const skl_kernel_args *a, size_t c0, size_t c1)
{
    const skl_sign_args *s = (const skl_sign_args *)(const void *)a;
    const skl_bind *b = a->bind;
    size_t run = c0; /* first chunk of the current run of fast chunks */
    for (size_t c = c0; c < c1; c++) {
        if (s->blend && b->blend_chunk[c] == 0) continue;
        if (!s->all && !skl_sign_chunk_differs(b, a->dqs, s->suspect, c)) continue;
        if (run < c) s->fast_fn(&s->fast.base, run, c);
        s->slow_fn(&s->slow.base, c, c + 1);
        run = c + 1;
    }
    if (run < c1) s->fast_fn(&s->fast.base, run, c1);
}

void skl_sign_block_masks(const skl_bind *b, const float *dqs, size_t c, size_t g, size_t n,
                          const skl_block_entry *E, size_t m, uint16_t *neg)
{
    memset(neg, 0, m * sizeof *neg);
    const size_t k = b->chunk_k[c], base = b->chunk_base[c];
    const float *w = b->weights + base;
    const uint16_t *bo = b->bones + base;
    const uint8_t *ord = b->order + base;
    for (size_t l = 0; l < n; l++) {
        const size_t s0 = skl_slot(g + l, 0, k);
        uint64_t mask = skl_sign_blender(dqs, w + s0, bo + s0, ord + s0, k);
        while (mask) {
            const unsigned j = (unsigned)__builtin_ctzll(mask);
            mask &= mask - 1;
            const uint16_t bone = bo[s0 + 8u * j];
            for (size_t u = 0; u < m; u++) /* present: the block's entries are its lanes' bones */
                if (E[u].bone == bone) {
                    neg[u] = (uint16_t)(neg[u] | (1u << l));
                    break;
                }
        }
    }
}

/* ---- bind time ---- */

static int by_u32(const void *x, const void *y)
{
    const uint32_t a = *(const uint32_t *)x, b = *(const uint32_t *)y;
    return (a > b) - (a < b);
}

void skl_sign_free(skl_bind *b)
{
    free(b->cooc);
    free(b->cooc_parent);
    free(b->chunk_union_at);
    free(b->chunk_union);
    b->cooc = NULL;
    b->cooc_parent = NULL;
    b->chunk_union_at = NULL;
    b->chunk_union = NULL;
    b->n_cooc = 0;
}

/* Each chunk's distinct bones (nonzero weights), for the call's first look at a chunk. */
static int32_t chunk_unions(skl_bind *b)
{
    uint8_t *seen = calloc(b->n_bones + 1, 1);
    b->chunk_union_at = malloc((b->n_chunks + 1) * sizeof *b->chunk_union_at);
    size_t cap = 8 * b->n_chunks + 64, n = 0;
    b->chunk_union = malloc(cap * sizeof *b->chunk_union);
    if (!seen || !b->chunk_union_at || !b->chunk_union) {
        free(seen);
        return SKL_ERR_OUT_OF_MEMORY;
    }
    for (size_t c = 0; c < b->n_chunks; c++) {
        b->chunk_union_at[c] = (uint32_t)n;
        const size_t k = b->chunk_k[c], first = n, ns = skl_round8(skl_chunk_vertices(b, c)) * k;
        const float *w = b->weights + b->chunk_base[c];
        const uint16_t *bo = b->bones + b->chunk_base[c];
        for (size_t s = 0; s < ns; s++) {
            if (!(w[s] > 0.0f) || seen[bo[s]]) continue;
            if (n == cap) {
                uint16_t *big = realloc(b->chunk_union, 2 * cap * sizeof *big);
                if (!big) {
                    free(seen);
                    return SKL_ERR_OUT_OF_MEMORY;
                }
                b->chunk_union = big;
                cap *= 2;
            }
            seen[bo[s]] = 1;
            b->chunk_union[n++] = bo[s];
        }
        for (size_t e = first; e < n; e++) seen[b->chunk_union[e]] = 0;
    }
    b->chunk_union_at[b->n_chunks] = (uint32_t)n;
    free(seen);
    return SKL_OK;
}

int32_t skl_sign_build(skl_bind *b)
{
    b->cooc_parent = malloc(b->n_bones * sizeof *b->cooc_parent);
    if (!b->cooc_parent) return SKL_ERR_OUT_OF_MEMORY;
    /* open addressing on the 32-bit pair key, at most half full; UINT32_MAX is empty (a pair has lo < hi) */
    size_t cap = 1024;
    uint32_t *set = malloc(cap * sizeof *set);
    if (!set) return SKL_ERR_OUT_OF_MEMORY;
    memset(set, 0xFF, cap * sizeof *set);
    size_t n = 0;
    uint16_t cur[SKL_MAX_INFLUENCES], prev[SKL_MAX_INFLUENCES];
    size_t n_prev = 0;
    for (size_t c = 0; c < b->n_chunks && !b->cooc_all; c++) {
        const size_t k = b->chunk_k[c], nv = skl_chunk_vertices(b, c);
        const float *w = b->weights + b->chunk_base[c];
        const uint16_t *bo = b->bones + b->chunk_base[c];
        for (size_t i = 0; i < nv && !b->cooc_all; i++) {
            size_t m = 0;
            for (size_t j = 0; j < k; j++) {
                const size_t s = skl_slot(i, j, k);
                if (!(w[s] > 0.0f) || bo[s] >= b->n_bones) continue;
                size_t p = m++; /* insertion, ascending */
                while (p > 0 && cur[p - 1] > bo[s]) {
                    cur[p] = cur[p - 1];
                    p--;
                }
                cur[p] = bo[s];
            }
            /* neighbours mostly share their bones: skip a vertex with the previous one's set */
            if (m == n_prev && memcmp(cur, prev, m * sizeof *cur) == 0) continue;
            memcpy(prev, cur, m * sizeof *cur);
            n_prev = m;
            for (size_t x = 0; x < m && !b->cooc_all; x++)
                for (size_t y = x + 1; y < m; y++) {
                    const uint32_t key = (uint32_t)cur[x] << 16 | cur[y];
                    size_t h = (size_t)((key * 0x9E3779B1u) & (cap - 1));
                    while (set[h] != key && set[h] != UINT32_MAX) h = (h + 1) & (cap - 1);
                    if (set[h] == key) continue;
                    if (n == SKL_MAX_COOC) {
                        b->cooc_all = 1;
                        break;
                    }
                    set[h] = key;
                    if (2 * ++n > cap) { /* grow: rehash into twice the room */
                        uint32_t *big = malloc(2 * cap * sizeof *big);
                        if (!big) {
                            free(set);
                            return SKL_ERR_OUT_OF_MEMORY;
                        }
                        memset(big, 0xFF, 2 * cap * sizeof *big);
                        for (size_t e = 0; e < cap; e++) {
                            if (set[e] == UINT32_MAX) continue;
                            size_t g = (size_t)((set[e] * 0x9E3779B1u) & (2 * cap - 1));
                            while (big[g] != UINT32_MAX) g = (g + 1) & (2 * cap - 1);
                            big[g] = set[e];
                        }
                        free(set);
                        set = big;
                        cap *= 2;
                    }
                }
        }
    }
    if (b->cooc_all) {
        free(set);
        return SKL_OK;
    }
    int32_t rc = chunk_unions(b);
    if (rc != SKL_OK) {
        free(set);
        return rc;
    }
    b->cooc = malloc((n ? n : 1) * sizeof *b->cooc);
    if (!b->cooc) {
        free(set);
        return SKL_ERR_OUT_OF_MEMORY;
    }
    size_t m = 0;
    for (size_t e = 0; e < cap; e++)
        if (set[e] != UINT32_MAX) b->cooc[m++] = set[e];
    free(set);
    qsort(b->cooc, n, sizeof *b->cooc, by_u32);
    b->n_cooc = n;
    for (size_t i = 0; i < b->n_bones; i++) b->cooc_parent[i] = SKL_NO_PARENT;
    for (size_t e = 0; e < n; e++) { /* ascending: the first pair naming hi has its lowest partner */
        const uint32_t lo = b->cooc[e] >> 16, hi = b->cooc[e] & 0xFFFFu;
        if (b->cooc_parent[hi] == SKL_NO_PARENT) b->cooc_parent[hi] = (uint16_t)lo;
    }
    return SKL_OK;
}
