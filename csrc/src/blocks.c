/* blocks.c - shared-bone blocks for the AVX-512 kernels, built from the slot layout at bind time.
 * Neighbouring vertices mostly share their bones. A block takes 16 consecutive vertices of a chunk and lists the
 * union of their bones once, ascending, with a weight for each of the 16 lanes (0 where a lane lacks the bone), so
 * the kernel loads each bone's matrix once per block and blends 16 vertices with one FMA an entry: a few
 * instructions a vertex instead of a few per influence. Zero weights add exact zeros, so a vertex gets the same
 * terms as from its own influences (summed in bone order), and the result is the same whatever thread runs it. */
#include "internal.h"

#include <stdlib.h>
#include <string.h>

/* A chunk uses blocks when its blocks hold at most this many entries a block per slot of the chunk (cost of an
 * entry: 12 FMAs for 16 lanes; of a slot in the AVX2 kernel: 2 FMAs and 4 loads for one vertex). */
#define MAX_ENTRIES_PER_SLOT 4u

/* Every SIMD level reads the blocks (AVX-512 16 lanes a block, AVX2 and NEON 8 at a time); only a bind made for the
 * scalar kernels goes without. */
static int blocks_wanted(void)
{
    const char *env = getenv("SKINLAB_SIMD");
    if (env && strcmp(env, "scalar") == 0) return 0;
    return SKL_ARM64 || skl_cpu_has_avx2();
}

void skl_blocks_free(skl_bind *b)
{
    free(b->chunk_block);
    free(b->blocks);
    free(b->entries);
    skl_aligned_free(b->entry_w);
    free(b->ord_entry);
    b->ord_entry = NULL;
    b->chunk_block = NULL;
    b->blocks = NULL;
    b->entries = NULL;
    b->entry_w = NULL;
    b->n_blocks = b->n_entries = 0;
}

/* The distinct bones with nonzero weight of vertices [g, g + n) of chunk c, ascending, into list; returns how many. */
static size_t block_union(const skl_bind *b, size_t c, size_t g, size_t n, uint16_t *list, uint8_t *seen)
{
    const size_t k = b->chunk_k[c];
    const float *w = b->weights + b->chunk_base[c];
    const uint16_t *bo = b->bones + b->chunk_base[c];
    size_t m = 0;
    for (size_t i = g; i < g + n; i++)
        for (size_t j = 0; j < k; j++) {
            const size_t s = skl_slot(i, j, k);
            if (w[s] > 0.0f && !seen[bo[s]]) {
                seen[bo[s]] = 1;
                list[m++] = bo[s];
            }
        }
    for (size_t e = 0; e < m; e++) seen[list[e]] = 0;
    /* insertion sort: a block has a few entries */
    for (size_t e = 1; e < m; e++) {
        uint16_t v = list[e];
        size_t f = e;
        while (f > 0 && list[f - 1] > v) {
            list[f] = list[f - 1];
            f--;
        }
        list[f] = v;
    }
    return m;
}

void skl_blocks_order_vertex(skl_bind *b, size_t v)
{
    const size_t c = v / SKL_CHUNK, i = v % SKL_CHUNK;
    if (!b->ord_entry || b->chunk_block[c] == SKL_NO_BLOCK) return;
    const skl_block *B = b->blocks + b->chunk_block[c] + i / SKL_BLOCK;
    const skl_block_entry *E = b->entries + B->first;
    const size_t k = b->chunk_k[c], base = b->chunk_base[c];
    const float *w = b->weights + base;
    const uint16_t *bo = b->bones + base;
    for (size_t r = 0; r < k; r++) {
        const size_t s = skl_slot(i, b->order[base + skl_slot(i, r, k)], k);
        uint8_t e = 0; /* padding slots (no weight) take entry 0; so does every slot of a block of over 255 entries */
        if (w[s] > 0.0f && B->n <= 255)
            while (E[e].bone != bo[s]) e++; /* present: the block's entries are its lanes' bones */
        b->ord_entry[base + skl_slot(i, r, k)] = e;
    }
}

int32_t skl_blocks_build(skl_bind *b, size_t *slot_bytes_saved, size_t *block_bytes)
{
    *slot_bytes_saved = 0;
    *block_bytes = 0;
    if (!blocks_wanted()) return SKL_OK;
    const size_t max_union = SKL_BLOCK * SKL_MAX_INFLUENCES;
    uint16_t *list = malloc(max_union * sizeof *list);
    uint8_t *seen = calloc(b->n_bones + 1, 1);
    b->chunk_block = malloc(b->n_chunks * sizeof *b->chunk_block);
    if (!list || !seen || !b->chunk_block) goto oom;

    /* First pass: which chunks use blocks, and how many blocks and entries they need. */
    size_t n_blocks = 0, n_entries = 0;
    for (size_t c = 0; c < b->n_chunks; c++) {
        const size_t nv = skl_chunk_vertices(b, c), k = b->chunk_k[c];
        size_t entries = 0, blocks = 0;
        for (size_t g = 0; g < nv; g += SKL_BLOCK, blocks++)
            entries += block_union(b, c, g, nv - g < SKL_BLOCK ? nv - g : SKL_BLOCK, list, seen);
        if (entries <= MAX_ENTRIES_PER_SLOT * k * blocks && n_blocks + blocks < SKL_NO_BLOCK &&
            n_entries + entries < UINT32_MAX) {
            b->chunk_block[c] = (uint32_t)n_blocks;
            n_blocks += blocks;
            n_entries += entries;
            *slot_bytes_saved += skl_round8(nv) * k * (sizeof(float) + sizeof(uint16_t));
        } else {
            b->chunk_block[c] = SKL_NO_BLOCK;
        }
    }
    b->blocks = malloc((n_blocks ? n_blocks : 1) * sizeof *b->blocks);
    b->entries = malloc((n_entries ? n_entries : 1) * sizeof *b->entries);
    b->entry_w = skl_aligned_alloc((n_entries ? n_entries : 1) * SKL_BLOCK * sizeof(float));
    /* Blender's sign rule on x86-64 (the AVX2 and AVX-512 kernels): each vertex's influences in the caller's order as
     * entries of its block */
    const int want_ord = b->order != NULL && SKL_X86_64;
    if (want_ord) b->ord_entry = calloc(b->n_slots ? b->n_slots : 1, 1);
    if (!b->blocks || !b->entries || !b->entry_w || (want_ord && !b->ord_entry)) goto oom;
    b->n_blocks = n_blocks;
    b->n_entries = n_entries;

    /* Second pass: fill them. */
    size_t blk = 0, ent = 0;
    for (size_t c = 0; c < b->n_chunks; c++) {
        if (b->chunk_block[c] == SKL_NO_BLOCK) continue;
        const size_t nv = skl_chunk_vertices(b, c), k = b->chunk_k[c];
        const float *w = b->weights + b->chunk_base[c];
        const uint16_t *bo = b->bones + b->chunk_base[c];
        const uint16_t *pr = b->pairs ? b->pairs + b->chunk_base[c] : NULL;
        for (size_t g = 0; g < nv; g += SKL_BLOCK, blk++) {
            const size_t n = nv - g < SKL_BLOCK ? nv - g : SKL_BLOCK;
            const size_t m = block_union(b, c, g, n, list, seen);
            skl_block *B = b->blocks + blk;
            B->first = (uint32_t)ent;
            B->n = (uint16_t)m;
            /* the strongest bone is slot 0 (slots sort by weight, then bone) */
            int uniform = pr != NULL;
            for (size_t i = g + 1; i < g + n; i++)
                if (bo[skl_slot(i, 0, k)] != bo[skl_slot(g, 0, k)]) uniform = 0;
            B->uniform = (uint16_t)uniform;
            skl_block_entry *E = b->entries + ent;
            float *W = b->entry_w + SKL_BLOCK * ent;
            memset(W, 0, m * SKL_BLOCK * sizeof(float));
            for (size_t e = 0; e < m; e++) {
                E[e].bone = list[e];
                E[e].pair = 0;
                E[e].strong = 0;
                E[e].lanes = 0;
            }
            for (size_t i = g; i < g + n; i++) {
                const size_t l = i - g;
                for (size_t j = 0; j < k; j++) {
                    const size_t s = skl_slot(i, j, k);
                    if (!(w[s] > 0.0f)) continue;
                    size_t e = 0;
                    while (list[e] != bo[s]) e++; /* present: the union holds every nonzero slot's bone */
                    W[SKL_BLOCK * e + l] = w[s];
                    E[e].lanes = (uint16_t)(E[e].lanes | (1u << l));
                    if (uniform) E[e].pair = pr[s];
                    if (j == 0) E[e].strong = (uint16_t)(E[e].strong | (1u << l));
                }
            }
            if (b->ord_entry)
                for (size_t i = g; i < g + n; i++) skl_blocks_order_vertex(b, c * SKL_CHUNK + i);
            ent += m;
        }
    }
    free(list);
    free(seen);
    *block_bytes = n_blocks * sizeof(skl_block) + n_entries * (sizeof(skl_block_entry) + SKL_BLOCK * sizeof(float)) +
                   b->n_chunks * sizeof(uint32_t);
    return SKL_OK;
oom:
    free(list);
    free(seen);
    skl_blocks_free(b);
    return SKL_ERR_OUT_OF_MEMORY;
}
