/* internal.h - shared between the library's translation units; nothing here is exported. */
#ifndef SKINLAB_INTERNAL_H
#define SKINLAB_INTERNAL_H

#include "skinlab.h"
#include "platform.h"

#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

/* Vertices a layout chunk holds; a chunk is padded to its largest influence count, and it is also the unit of work
 * the threads share, so a vertex is computed by the same code whatever thread runs it. */
#define SKL_CHUNK 64u
/* Work sharing (pool.c): below SKL_MIN_PARALLEL_CHUNKS chunks the calling thread does all; otherwise each thread
 * takes about SKL_TASKS_PER_THREAD ranges of consecutive chunks (at least SKL_MIN_TASK_CHUNKS each). */
#define SKL_MIN_PARALLEL_CHUNKS 32u
#define SKL_TASKS_PER_THREAD 4u
#define SKL_MIN_TASK_CHUNKS 8u
/* Floats one bone takes in the expanded per-call tables (4 columns x 4 floats, or a padded dual quaternion). */
#define SKL_MAT_FLOATS 16u
/* Most distinct (strongest bone, bone) pairs a bind keeps a sign table for (uint16 indices). */
#define SKL_MAX_PAIRS 65536u
/* Floats a pair takes in the scaled-DQS pair table (see skl_pose_pairs_scaled). */
#define SKL_PAIR_SCALED_FLOATS 32u
#define SKL_DQ_FLOATS 8u
/* Bounds on values derived per call for scaled DQS bones (scale matrix entries, dual parts): keeping them below
 * these keeps every later product in a vertex finite (see pose.c). */
#define SKL_MAX_SCALE_VALUE 1.0e16
#define SKL_MAX_DUAL_VALUE 1.0e31

struct skl_bind {
    size_t n_vertices;
    size_t n_bones;
    size_t n_chunks;
    size_t n_influences; /* kept influences (rest vertices count 0) */
    size_t n_slots;      /* influence slots in the layout, padding included */
    size_t memory_bytes;
    float *rest_pos;     /* 3 * round8(n_vertices) + 4: whole groups of 8, and a 16-byte load of the last one
                          * stays inside */
    float *rest_nrm;     /* unit or zero rest normals, same size, or NULL */
    float *weights;      /* n_slots: per chunk, groups of 8 vertices, in a group slot-major (see skl_slot);
                          * a vertex's k_c slots sorted by weight descending, then bone ascending */
    uint16_t *bones;     /* n_slots: bone indices; n_bones is the identity bone (vertices at rest) */
    /* DQS sign pairs: slot -> index of the pair (the vertex's strongest bone, this slot's bone). Per call each pair
     * gets that bone's dual quaternion with the sign chosen against the strongest, so the AVX2 kernel blends without
     * a dot product per influence. NULL when a skin has more than SKL_MAX_PAIRS pairs (then the kernel signs). */
    uint16_t *pairs;     /* n_slots, or NULL */
    uint16_t *pair_bones; /* n_pairs x 2: strongest bone, slot bone */
    size_t n_pairs;
    /* DQS sign rule (dq_sign.c). Blender's rule needs each vertex's influences in the caller's order: order[slot(i, r,
     * k)] is the canonical slot (0..k-1) of vertex i's r-th influence in that order (padding slots: r itself). The
     * distinct pairs of bones that share a vertex (lo << 16 | hi, ascending) and each bone's lowest such partner let a
     * call find, per bone, whether the two rules can differ at all; cooc_all: too many pairs kept, assume they can. */
    uint32_t dq_sign;    /* SKL_DQ_SIGN_BLENDER or SKL_DQ_SIGN_STRONGEST (a lazy bind is SKL_DQ_SIGN_BLENDER) */
    uint8_t *order;      /* n_slots with SKL_DQ_SIGN_BLENDER, else NULL */
    /* SKL_DQ_SIGN_BLENDER_LAZY: n_vertices flags, 1 where the vertex's order is the caller's own (skl_bind_set_order),
     * and how many are still 0; NULL for other binds (every order known). */
    uint8_t *order_known;
    size_t n_unknown;
    uint32_t *cooc;
    size_t n_cooc;
    int cooc_all;
    uint16_t *cooc_parent; /* n_bones: lowest co-occurring bone below, or SKL_NO_PARENT */
    uint32_t *chunk_union_at; /* n_chunks + 1: chunk c's distinct bones are chunk_union[at[c] .. at[c+1]) */
    uint16_t *chunk_union;
    uint8_t *chunk_k;    /* n_chunks: slots a vertex in this chunk */
    size_t *chunk_base;  /* n_chunks: first slot of the chunk */
    double *rest;        /* n_bones x 12: bone rest matrices (3x4 row-major), or NULL = identity */
    double *rest_inv;    /* n_bones x 12: their inverses, or NULL */
    /* SKL_METHOD_BLEND (blend.c): per-vertex factors (round8(n_vertices), 0 past the end) or NULL = blend_factor
     * for all; per chunk 0 (every factor 0), 1 (every factor 1) or 2 (mixed), so pure chunks run one kernel. */
    float *blend;
    float blend_factor;
    uint8_t *blend_chunk;
    uint8_t *blend_block; /* n_blocks, the same classes a shared-bone block, or NULL without blocks */
    /* SKL_METHOD_COR (cor.c): centres of rotation, laid out as rest_pos (padded), or NULL before
     * skl_bind_compute_cor. */
    float *cor_centers;
    /* Shared-bone blocks (blocks.c) for the AVX-512 kernels, or all NULL. A block is 16 consecutive
     * vertices of a chunk, one a lane; its entries are the union of their bones, ascending, each with 16 weights
     * (0 for a lane without that bone), so one bone's matrix is loaded once for 16 vertices. Chunks whose vertices
     * share too few bones keep to the slot layout (chunk_block[c] == SKL_NO_BLOCK). */
    uint32_t *chunk_block; /* n_chunks: index of the chunk's first block, or SKL_NO_BLOCK */
    struct skl_block *blocks;
    struct skl_block_entry *entries;
    float *entry_w;        /* 16 a entry, 64-byte aligned */
    /* Blender's sign rule on the blocks (with order): ord_entry[slot(i, r, k)] is the index, among the entries of
     * vertex i's block, of its r-th influence in the caller's order (0 for a padding slot), so a SIMD kernel can
     * follow each lane's own order with in-register lookups. n_slots bytes, or NULL. */
    uint8_t *ord_entry;
    size_t n_blocks, n_entries;
};

#define SKL_NO_PARENT UINT16_MAX
/* Most co-occurring bone pairs a bind keeps for the sign test (4 MB); beyond, every chunk takes Blender's rule the
 * slow way (exact, scalar). */
#define SKL_MAX_COOC (1u << 20)

#define SKL_BLOCK 16u
#define SKL_NO_BLOCK UINT32_MAX
typedef struct skl_block {
    uint32_t first;     /* first entry */
    uint16_t n;         /* entries */
    uint16_t uniform;   /* 1: every lane has the same strongest bone and the bind has pairs: entries' pair is set */
} skl_block;
typedef struct skl_block_entry {
    uint16_t bone;
    uint16_t pair;      /* uniform blocks: the pair (strongest, bone), for its pre-signed dual quaternion */
    uint16_t strong;    /* lanes (bit l) whose strongest bone this is */
    uint16_t lanes;     /* lanes (bit l) with a nonzero weight: NEON skips a quarter block without any */
} skl_block_entry;

/* What one kernel call needs; the per-bone tables live in the context, computed for this pose. */
typedef struct skl_kernel_args {
    const struct skl_bind *bind;
    const float *mats;   /* LBS: (n_bones+1) x 16, column layout c0 c1 c2 c3, 4th row 0 */
    const float *dqs;    /* DQS: (n_bones+1) x 8, real (w x y z) then dual (w x y z) */
    const float *scales; /* scaled DQS: (n_bones+1) x 16 column layout of each bone's scale matrix SC */
    const float *pair_dqs; /* DQS with bind->pairs: n_pairs x 8, each pair's signed dual quaternion; scaled DQS:
                            * n_pairs x 32 (skl_pose_pairs_scaled) */
    const float *bone_scaled; /* scaled DQS on AVX-512: (n_bones + 1) x 32 (skl_pose_bones_scaled), else unused */
    float *out_pos;
    float *out_nrm; /* may be NULL */
    /* Scalar kernels: 1 = sign by Blender's rule (bind->order), 0 = against the strongest. The SIMD kernels always
     * sign against the strongest; context.c sends them only the chunks where both rules agree (dq_sign.c). */
    int ordered;
    /* The AVX-512 DQS kernels under Blender's rule, where skl_sign_test found pairs that may part: the marked bones
     * (sign_all: every chunk may part). Chunks that may part take per-lane sign masks (skl_sign_block_masks) on
     * their blocks, or the scalar kernel where they have none. NULL: sign against the strongest. */
    const uint8_t *sign_suspect;
    int sign_all;
} skl_kernel_args;

typedef void (*skl_kernel_fn)(const skl_kernel_args *args, size_t chunk_begin, size_t chunk_end);

/* Worker pool: n_threads - 1 workers plus the calling thread. */
typedef struct skl_pool {
    uint32_t n_threads;
    uint32_t n_workers; /* threads actually started */
    skl_thread *threads;
    skl_mutex mutex;
    skl_cond work_cv;
    skl_cond done_cv;
    uint64_t generation;
    uint32_t joined; /* workers inside the current call */
    int open;        /* the current call still takes workers (until its caller ran out of chunks) */
    int stop;
    /* the current job */
    skl_kernel_fn fn;
    const skl_kernel_args *args;
    size_t n_chunks;
    size_t task; /* chunks a range */
    atomic_size_t next_chunk;
} skl_pool;

struct skl_context {
    uint32_t n_threads;
    uint32_t simd;
    skl_mutex call_lock;
    skl_pool pool;
    float *mats;   /* (SKL_MAX_BONES + 1) x 16, aligned */
    float *dqs;    /* (SKL_MAX_BONES + 1) x 8, aligned */
    float *scales; /* (SKL_MAX_BONES + 1) x 16, aligned */
    float *pair_dqs; /* SKL_MAX_PAIRS x SKL_PAIR_SCALED_FLOATS, aligned */
    float *bone_scaled; /* (SKL_MAX_BONES + 1) x SKL_PAIR_SCALED_FLOATS, aligned (skl_pose_bones_scaled) */
    uint8_t *suspect;   /* SKL_MAX_BONES + 1: per call, bones in a pair the sign rules may treat differently */
    int8_t *sigma;      /* SKL_MAX_BONES + 1: per call, the sign test's choice of q or -q a bone */
    /* skl_deform_batch (batch.c): per-item tables and work records, grown as needed and kept between calls */
    float *batch_tab;
    size_t batch_tab_cap; /* bytes */
    void *batch_work;
    size_t batch_work_cap; /* bytes */
    float *scratch_pos;   /* shapes.c: an input to deform, padded as a bind's rest_pos; grown on demand */
    size_t scratch_floats;
};

/* context.c: skl_deform with ctx's call lock already held (stack.c runs it on copies of a bind whose rest is
 * swapped for other positions). */
int32_t skl_deform_locked(skl_context *ctx, const struct skl_bind *bind, int32_t method, const float *m,
                          size_t n_bones, float *out_pos, float *out_nrm, size_t n_vertices);

/* pool.c */
int32_t skl_pool_start(skl_pool *pool, uint32_t n_threads);
void skl_pool_stop(skl_pool *pool);
void skl_pool_run(skl_pool *pool, skl_kernel_fn fn, const skl_kernel_args *args, size_t n_chunks);

/* pose.c: per-call bone tables. Return SKL_OK or an error (nothing written to the caller). */
int32_t skl_validate_matrices(const float *m, size_t n_bones);
void skl_pose_lbs(float *mats, const float *m, size_t n_bones);
/* The sign of pair p: its slot bone's rotation against its strongest bone's, the dot in the kernels' order. */
float skl_pair_sign(const float *dqs, const struct skl_bind *bind, size_t p);
/* Each sign pair's dual quaternion, signed against its strongest bone's (after skl_pose_dqs). */
void skl_pose_pairs(float *pair_dqs, const float *dqs, const struct skl_bind *bind);
/* Scaled DQS: per pair, 32 floats: the signed real part (4); the signed dual part as an affine map of the rest
 * position, dual(p) = G [p; 1], 4 columns of (w x y z) (16); the bone's SC 3x3 columns, unsigned (3 x 4). */
void skl_pose_pairs_scaled(float *pair_tab, const float *dqs, const float *scales, const struct skl_bind *bind);
/* The same rows per bone, unsigned, identity bone included ((n_bones + 1) x 32): the AVX-512 kernel signs them per
 * lane where a block's vertices have different strongest bones. */
void skl_pose_bones_scaled(float *tab, const float *dqs, const float *scales, size_t n_bones);
/* Fills dqs (and scales, for every bone) and sets *any_scaled when some bone needs the scale split. */
int32_t skl_pose_dqs(float *dqs, float *scales, int *any_scaled, const float *m, const struct skl_bind *bind);

/* kernels_scalar.c */
void skl_lbs_scalar(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_lbs_n_scalar(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_dqs_scalar(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_dqs_n_scalar(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_dqs_scaled_scalar(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_dqs_scaled_n_scalar(const skl_kernel_args *a, size_t c0, size_t c1);

/* kernels_avx2.c (only called when the CPU has AVX2 and FMA: skl_cpu_has_avx2 in platform.h) */
void skl_lbs_avx2(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_lbs_n_avx2(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_dqs_avx2(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_dqs_n_avx2(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_dqs_scaled_avx2(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_dqs_scaled_n_avx2(const skl_kernel_args *a, size_t c0, size_t c1);

/* blocks.c: builds the blocks from the slot layout (after the pairs) when the CPU has AVX2 (x86-64) or NEON (arm64),
 * unless SKINLAB_SIMD=scalar; returns the bytes a deform reads from them in place of the slots they stand for. */
int32_t skl_blocks_build(struct skl_bind *b, size_t *slot_bytes_saved, size_t *block_bytes);
void skl_blocks_free(struct skl_bind *b);
/* bind->ord_entry of vertex v from bind->order (at bind time, and again when skl_bind_set_order changes an order). */
void skl_blocks_order_vertex(struct skl_bind *b, size_t v);

/* kernels_avx512.c (called when the CPU has AVX-512F/DQ/VL/BW; chunks without blocks go to the AVX2 kernels) */
void skl_lbs_avx512(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_lbs_n_avx512(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_dqs_avx512(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_dqs_n_avx512(const skl_kernel_args *a, size_t c0, size_t c1);
/* DQS with scaled bones: bone_scaled filled, and pair_dqs from skl_pose_pairs_scaled when the bind has pairs */
void skl_dqs_scaled_avx512(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_dqs_scaled_n_avx512(const skl_kernel_args *a, size_t c0, size_t c1);
/* BLEND, unscaled, with the pair tables of skl_blend_avx2 (a is a skl_blend_args): per block LBS, DQS or both */
void skl_blend_avx512(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_blend_n_avx512(const skl_kernel_args *a, size_t c0, size_t c1);
/* COR with bind->pairs and the table of skl_pose_cor_pairs, as skl_cor_avx2 */
void skl_cor_avx512(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_cor_n_avx512(const skl_kernel_args *a, size_t c0, size_t c1);

/* kernels_neon.c (arm64 only): LBS and DQS on blocks; chunks without blocks go to the scalar kernels */
void skl_lbs_neon(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_lbs_n_neon(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_dqs_neon(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_dqs_n_neon(const skl_kernel_args *a, size_t c0, size_t c1);

/* blend.c: SKL_METHOD_BLEND's bind options (validated before anything is allocated) and their layout. */
int32_t skl_blend_check(const skl_bind_options *o, size_t n_vertices);
int32_t skl_blend_store(struct skl_bind *b, const skl_bind_options *o);
void skl_bind_free_methods(struct skl_bind *b);

/* kernels_blend.c (BLEND) and kernels_cor.c (COR): the portable kernels and the SIMD ones' pair tables. The BLEND
 * kernel receives a skl_blend_args (base first). */
typedef struct skl_blend_args {
    skl_kernel_args base;
    skl_kernel_fn lbs, dqs; /* the kernels whose results are mixed (already chosen for SIMD, normals, scale) */
} skl_blend_args;
void skl_blend_chunks(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_cor_scalar(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_cor_n_scalar(const skl_kernel_args *a, size_t c0, size_t c1);
/* BLEND per pair: the slot bone's dual quaternion signed against the strongest (8), its LBS columns (16). */
#define SKL_BLEND_PAIR_FLOATS 24u
void skl_pose_blend_pairs(float *tab, const float *dqs, const float *mats, const struct skl_bind *bind);
/* COR per pair: the signed rotation (4), then the LBS matrix's columns packed xyz (12): two 8-float rows. */
#define SKL_COR_PAIR_FLOATS 16u
void skl_pose_cor_pairs(float *tab, const float *dqs, const float *mats, const struct skl_bind *bind);
/* kernels_cor_avx2.c and kernels_blend_avx2.c (bind->pairs required) */
void skl_cor_avx2(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_cor_n_avx2(const skl_kernel_args *a, size_t c0, size_t c1);
/* BLEND, unscaled poses (a is a skl_blend_args): pure chunks run its lbs or dqs kernel (pair_dqs holds DQS's pair
 * table), mixed ones blend LBS and DQS together from the table skl_pose_blend_pairs wrote at
 * pair_dqs + SKL_DQ_FLOATS * n_pairs. */
void skl_blend_avx2(const skl_kernel_args *a, size_t c0, size_t c1);
void skl_blend_n_avx2(const skl_kernel_args *a, size_t c0, size_t c1);

/* dq_sign.c: the DQS sign rules. */
/* Bind time: the co-occurring pairs and lowest partners (after the slot layout). */
int32_t skl_sign_build(struct skl_bind *b);
void skl_sign_free(struct skl_bind *b);
/* Blender's rule for one vertex (w, bo, ord at its slot 0, k slots 8 apart): bit j set where canonical slot j's
 * dual quaternion is negated. */
uint64_t skl_sign_blender(const float *dqs, const float *w, const uint16_t *bo, const uint8_t *ord, size_t k);
/* Per call, after skl_pose_dqs: 0 when the rules agree on every vertex (then the strongest rule's kernels give
 * Blender's result bitwise), else 1 with suspect[] marking the bones of pairs that may differ, or 2: assume every
 * chunk may differ. */
int skl_sign_test(uint8_t *suspect, int8_t *sigma, const float *dqs, const struct skl_bind *b);
/* May the rules part on some vertex of chunk c (after skl_sign_test returned 1)? Depends on c's vertices only. */
int skl_sign_chunk_differs(const struct skl_bind *b, const float *dqs, const uint8_t *suspect, size_t c);
/* Its first, cheap half: does chunk c hold two marked bones at all? Where it does not, the rules agree on every
 * vertex of c. The block kernels take Blender's rule on every marked chunk, which costs them less than the exact test
 * (where the rules agree they give the strongest rule's result then, bitwise: see the top of dq_sign.c). */
int skl_sign_chunk_marked(const struct skl_bind *b, const uint8_t *suspect, size_t c);
/* Blender's rule on the lanes of one block (vertices g .. g+n-1 of chunk c, entries E[0..m)): bit l of neg[u] set
 * where entry u's dual quaternion is negated for lane l (each lane signed against its own first influence). */
void skl_sign_block_masks(const struct skl_bind *b, const float *dqs, size_t c, size_t g, size_t n,
                          const struct skl_block_entry *E, size_t m, uint16_t *neg);
/* After skl_sign_test returned t != 0: the vertices of a lazy bind whose order the rule needs and does not know
 * (blend: skip BLEND's pure-LBS chunks). Writes the first cap of them, ascending, to out (may be NULL); returns how
 * many there are. */
size_t skl_sign_order_needed(const struct skl_bind *b, const float *dqs, const uint8_t *suspect, int all, int blend,
                             uint32_t *out, size_t cap);
/* Chunk by chunk: fast_fn where the rules agree, slow_fn (a scalar kernel with ordered = 1) elsewhere. */
typedef struct skl_sign_args {
    skl_blend_args fast; /* first: the pool passes &fast.base */
    skl_kernel_fn fast_fn;
    skl_blend_args slow;
    skl_kernel_fn slow_fn;
    const uint8_t *suspect;
    int all;
    int blend; /* SKL_METHOD_BLEND: chunks whose factors are all 0 (pure LBS) never need the rule */
} skl_sign_args;
void skl_sign_dispatch(const skl_kernel_args *a, size_t c0, size_t c1);

/* The per-call tables one deform fills (a context's own, or one batch item's share of the batch scratch). */
typedef struct skl_tables {
    float *mats, *dqs, *scales, *pair_dqs, *bone_scaled;
    uint8_t *suspect;
    int8_t *sigma;
} skl_tables;

/* context.c: validates one deform's arguments (as skl_deform documents), fills the tables t for its pose and picks
 * its kernel; on SKL_OK, running *fn over the bind's chunks with &args->fast.base writes the result. Nothing is
 * written to the outputs here. skl_deform and skl_deform_batch share it, so a batch item computes exactly what
 * skl_deform computes for the same arguments. */
int32_t skl_deform_prepare(const skl_tables *t, uint32_t simd, const struct skl_bind *bind, int32_t method,
                           const float *m, size_t n_bones, float *out_pos, float *out_nrm, size_t n_vertices,
                           skl_kernel_fn *fn, skl_sign_args *args);
/* Do [a, a+na) and [b, b+nb) (bytes) share a byte? */
int skl_overlaps(const void *a, size_t na, const void *b, size_t nb);

/* Slot j of vertex i (0..63) of a chunk whose vertices have k slots: groups of 8 vertices, slot-major inside a
 * group, so an 8-wide kernel loads one slot of 8 vertices with one load. */
static inline size_t skl_slot(size_t i, size_t j, size_t k)
{
    return (i >> 3) * 8u * k + j * 8u + (i & 7u);
}

static inline size_t skl_round8(size_t n)
{
    return (n + 7u) & ~(size_t)7u;
}

/* Vertices in chunk c. */
static inline size_t skl_chunk_vertices(const struct skl_bind *b, size_t c)
{
    size_t v0 = c * SKL_CHUNK;
    size_t left = b->n_vertices - v0;
    return left < SKL_CHUNK ? left : SKL_CHUNK;
}

#endif
