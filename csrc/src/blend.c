/* blend.c - the bind-side state of SKL_METHOD_BLEND (per-vertex LBS/DQS factors) and the free of what the extra
 * methods add to a bind. */
#include "internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int32_t check_factor(float f)
{
    if (!isfinite(f)) return SKL_ERR_NOT_FINITE;
    if (!(f >= 0.0f && f <= 1.0f)) return SKL_ERR_OUT_OF_RANGE;
    return SKL_OK;
}

int32_t skl_blend_check(const skl_bind_options *o, size_t n_vertices)
{
    if (!o || o->layout == 0) return SKL_OK;
    if (o->layout != SKL_BIND_OPTIONS_LAYOUT_2) return SKL_ERR_OPTIONS;
    int32_t rc = check_factor(o->blend_factor);
    if (rc != SKL_OK) return rc;
    if (o->blend_weights) {
        /* NaN first, whatever comes later, as check_values in bind.c does for positions */
        for (size_t v = 0; v < n_vertices; v++)
            if (!isfinite(o->blend_weights[v])) return SKL_ERR_NOT_FINITE;
        for (size_t v = 0; v < n_vertices; v++)
            if (check_factor(o->blend_weights[v]) != SKL_OK) return SKL_ERR_OUT_OF_RANGE;
    }
    return SKL_OK;
}

/* 0: every factor of the chunk is 0, 1: every one is 1, 2: mixed. */
static uint8_t chunk_class(const float *f, size_t n)
{
    size_t zeros = 0, ones = 0;
    for (size_t i = 0; i < n; i++) {
        zeros += f[i] == 0.0f;
        ones += f[i] == 1.0f;
    }
    return zeros == n ? 0u : ones == n ? 1u : 2u;
}

int32_t skl_blend_store(struct skl_bind *b, const skl_bind_options *o)
{
    const int ext = o && o->layout == SKL_BIND_OPTIONS_LAYOUT_2;
    b->blend_factor = ext ? o->blend_factor : 0.0f;
    b->blend_chunk = malloc(b->n_chunks);
    if (!b->blend_chunk) return SKL_ERR_OUT_OF_MEMORY;
    if (ext && o->blend_weights) {
        const size_t n8 = skl_round8(b->n_vertices);
        b->blend = skl_aligned_alloc((n8 * sizeof(float) + 63u) & ~(size_t)63u);
        if (!b->blend) return SKL_ERR_OUT_OF_MEMORY;
        memcpy(b->blend, o->blend_weights, b->n_vertices * sizeof(float));
        for (size_t v = b->n_vertices; v < n8; v++) b->blend[v] = 0.0f;
        for (size_t c = 0; c < b->n_chunks; c++)
            b->blend_chunk[c] = chunk_class(b->blend + c * SKL_CHUNK, skl_chunk_vertices(b, c));
    } else {
        const uint8_t k = chunk_class(&b->blend_factor, 1);
        memset(b->blend_chunk, k, b->n_chunks);
    }
    /* The same classes for the shared-bone blocks (16 vertices), so a pure block reads no factors at all. */
    if (b->blocks) {
        b->blend_block = malloc(b->n_blocks ? b->n_blocks : 1);
        if (!b->blend_block) return SKL_ERR_OUT_OF_MEMORY;
        for (size_t c = 0; c < b->n_chunks; c++) {
            if (b->chunk_block[c] == SKL_NO_BLOCK) continue;
            const size_t v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
            size_t blk = b->chunk_block[c];
            for (size_t g = 0; g < nv; g += SKL_BLOCK, blk++) {
                const size_t n = nv - g < SKL_BLOCK ? nv - g : SKL_BLOCK;
                b->blend_block[blk] = b->blend ? chunk_class(b->blend + v0 + g, n) : b->blend_chunk[c];
            }
        }
    }
    return SKL_OK;
}

void skl_bind_free_methods(struct skl_bind *b)
{
    skl_aligned_free(b->blend);
    free(b->blend_chunk);
    free(b->blend_block);
    skl_aligned_free(b->cor_centers);
    b->blend = NULL;
    b->blend_chunk = NULL;
    b->blend_block = NULL;
    b->cor_centers = NULL;
}
