/* skinlab.h - the public ABI of libskinlab: Linear Blend and Dual Quaternion Skinning.
 *
 * Data path: bind once (validate, normalise, lay out), then deform every frame.
 *
 *   skl_context *ctx;  skl_context_create(0, 0, &ctx);            // worker pool, 0 = all cores
 *   skl_bind *bind;    skl_bind_create(n_vertices, rest, NULL, offsets, bones, weights, n_bones, NULL, &bind);
 *   skl_deform(ctx, bind, SKL_METHOD_DQS, matrices, n_bones, out_positions, NULL, n_vertices);
 *   skl_bind_destroy(bind); skl_context_destroy(ctx);
 *
 * Conventions, for every function:
 * - Every function that can fail returns an int32_t skl_result; SKL_OK is 0. skl_result_string() names a code.
 * - On any error nothing is written to the caller's output buffers.
 * - The caller owns every buffer it passes; the library copies what it keeps (a bind never points into caller memory).
 * - Positions and normals are float32 xyz triples, tightly packed (3 floats a vertex).
 * - Alignment: every array is aligned to its element type (float and uint32_t arrays to 4 bytes, an options struct
 *   to alignof(skl_bind_options)); a misaligned pointer is SKL_ERR_ALIGNMENT, checked before anything is read.
 * - A bone matrix is 3x4 row-major float32 (12 floats): p' = M[0..2][0..2] * p + M[0..2][3]; it maps the rest mesh to
 *   the posed mesh, both in the mesh's own space (the caller folds the object and armature transforms in).
 * - Finite values only: NaN or infinity anywhere is SKL_ERR_NOT_FINITE; a magnitude above SKL_MAX_ABS_VALUE is
 *   SKL_ERR_OUT_OF_RANGE (so that no finite input can overflow to a NaN output).
 * - Thread safety: a bind is immutable once created (skl_bind_compute_cor and skl_bind_set_order aside, which add
 *   its centres and vertices' orders) and may be used by several contexts at once. A context runs one
 *   call at a time; a second concurrent call on the same context returns SKL_ERR_BUSY instead of racing.
 * - Results are bitwise identical whatever the context's thread count. They do not depend on the order of a vertex's
 *   influences either, except through the DQS sign rule (skl_bind_options.dq_sign): Blender's rule, the default,
 *   takes each vertex's influences in the caller's order, as Blender's Armature modifier takes v.groups.
 */
#ifndef SKINLAB_H
#define SKINLAB_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(_WIN32)
#define SKL_API __declspec(dllexport)
#else
#define SKL_API __attribute__((visibility("default")))
#endif

/* Bumped whenever a signature, a struct or a constant below changes meaning. */
#define SKL_ABI_VERSION 3u

/* Largest magnitude accepted for any position, normal, weight or matrix entry. */
#define SKL_MAX_ABS_VALUE 1.0e15f
/* Most influences one vertex may keep (after merging duplicate bones and dropping zero weights). */
#define SKL_MAX_INFLUENCES 64u
/* Most bones a bind may have. */
#define SKL_MAX_BONES 65535u
/* A vertex whose weight sum is at or below this stays at rest (Blender's Armature modifier does the same). */
#define SKL_MIN_WEIGHT_SUM 1.0e-4f
/* Most keys a set of shape keys may have (skl_shapes_create). */
#define SKL_MAX_SHAPE_KEYS 65535u

typedef enum skl_result {
    SKL_OK = 0,
    SKL_ERR_NULL_ARGUMENT = 1,       /* a required pointer is NULL */
    SKL_ERR_INVALID_SIZE = 2,        /* a count is zero, too large, or disagrees with the bind */
    SKL_ERR_BONE_INDEX = 3,          /* an influence names a bone >= n_bones */
    SKL_ERR_OFFSETS = 4,             /* CSR offsets do not start at 0, decrease, or overrun */
    SKL_ERR_NOT_FINITE = 5,          /* NaN or infinity in an input */
    SKL_ERR_OUT_OF_RANGE = 6,        /* a negative weight, or a magnitude above SKL_MAX_ABS_VALUE */
    SKL_ERR_TOO_MANY_INFLUENCES = 7, /* a vertex keeps more than SKL_MAX_INFLUENCES (set max_influences) */
    SKL_ERR_METHOD = 8,              /* unknown skinning method */
    SKL_ERR_NO_NORMALS = 9,          /* normals requested from a bind made without rest normals */
    SKL_ERR_OPTIONS = 10,            /* an option is out of its range */
    SKL_ERR_OUT_OF_MEMORY = 11,
    SKL_ERR_THREADS = 12,            /* the worker pool could not be started */
    SKL_ERR_BUSY = 13,               /* the context is already running a call on another thread */
    SKL_ERR_NO_CENTERS = 14,         /* SKL_METHOD_COR on a bind whose centres were never computed */
    SKL_ERR_TRIANGLES = 15,          /* a triangle names a vertex >= n_vertices, or one vertex twice */
    SKL_ERR_ALIGNMENT = 16,          /* an array is not aligned to its element type (ABI 3) */
    SKL_ERR_BATCH = 17,              /* skl_deform_batch: some items failed; each item's result says why (ABI 3) */
    SKL_ERR_ORDER_NEEDED = 18,       /* a bind made with SKL_DQ_SIGN_BLENDER_LAZY needs some vertices' own order of
                                      * influences for this pose: skl_bind_order_needed, skl_bind_set_order (ABI 3) */
    SKL_RESULT_COUNT_ = 19
} skl_result;

typedef enum skl_method {
    SKL_METHOD_LBS = 0, /* linear blend skinning; normals by the cofactor of the blended 3x3 */
    SKL_METHOD_DQS = 1, /* dual quaternion linear blending (Kavan et al. 2007), scale as Blender 5.2 does it */
    /* Per-vertex mix p' = (1 - b) LBS(p) + b DQS(p), b the vertex's blend factor from the bind options (0 = LBS,
     * 1 = DQS; ufbx's BLENDED_DQ_LINEAR, Maya's Weight Blended); unit normals mixed the same way, then unit length.
     * A run of 64 vertices (by index, from 0; of 16 on the AVX-512 kernels' blocks) whose factors are all 0, or all 1,
     * is LBS's or DQS's own result at that method's cost; elsewhere b = 0 or 1 agrees with LBS or DQS to float
     * rounding, and a mixed run costs about LBS plus DQS (1.5-2.4 times DQS, measured on AVX-512). */
    SKL_METHOD_BLEND = 2,
    /* Optimized Centers of Rotation (Le and Hodgins, SIGGRAPH 2016): p' = R(q) (p - c) + sum_j w_j M_j c, with c the
     * vertex's centre from skl_bind_compute_cor and q the normalised blend of the bones' rotation quaternions (each
     * signed by the bind's DQS sign rule, as DQS; the rotation of a scaled bone as DQS splits it); normals R(q) n.
     * SKL_ERR_NO_CENTERS until skl_bind_compute_cor has run on the bind. */
    SKL_METHOD_COR = 3
} skl_method;

/* Context flags. */
#define SKL_CONTEXT_FORCE_SCALAR 1u /* only the portable kernels (tests, benchmarks) */
#define SKL_CONTEXT_FORCE_AVX2 2u   /* no AVX-512 kernels (tests, benchmarks): AVX2 on x86-64 (scalar on a CPU without
                                     * it); on arm64 NEON, as without the flag */

/* SIMD levels reported by skl_context_simd(). */
#define SKL_SIMD_SCALAR 0u
#define SKL_SIMD_AVX2 1u
#define SKL_SIMD_AVX512 2u /* AVX-512 kernels on shared-bone blocks (every method); AVX2 where a chunk has none */
#define SKL_SIMD_NEON 3u   /* arm64: NEON LBS and DQS on shared-bone blocks; the portable kernels for the rest */

typedef struct skl_context skl_context;
typedef struct skl_bind skl_bind;
typedef struct skl_shapes skl_shapes;

/* skl_bind_options.layout: the struct includes the fields after bone_rest. */
#define SKL_BIND_OPTIONS_LAYOUT_2 2u

/* Defaults of skl_bind_compute_cor (Le and Hodgins 2016): the similarity's sigma and the largest weight difference
 * along a triangle edge before the edge is subdivided. */
#define SKL_COR_SIGMA 0.1f
#define SKL_COR_SUBDIVIDE 0.1f

/* Optional bind settings. Zero-initialise, then set what you need; pass NULL for all defaults. */
typedef struct skl_bind_options {
    /* Keep only this many largest influences a vertex, renormalised; 0 keeps all (up to SKL_MAX_INFLUENCES). */
    uint32_t max_influences;
    /* 0: the struct ends at bone_rest (ABI 1's layout; the fields after it are not read). SKL_BIND_OPTIONS_LAYOUT_2:
     * the fields after bone_rest are read too. Any other value is SKL_ERR_OPTIONS. */
    union {
        uint32_t reserved0; /* ABI 1's name */
        uint32_t layout;
    };
    /* Optional, n_bones x 12 floats: each bone's rest matrix (bone space to mesh space, 3x4 row-major). DQS uses it
     * to split a posed bone into rotation and scale in the bone's own frame, as Blender does; NULL splits each
     * deform matrix in mesh space. Only bones whose deform matrix has scale, shear or reflection are affected. */
    const float *bone_rest;
    /* ---- read only when layout == SKL_BIND_OPTIONS_LAYOUT_2 (an ABI-1 caller's struct ends above) ---- */
    /* Optional, n_vertices floats, each finite and in [0, 1]: SKL_METHOD_BLEND's per-vertex factor (0 = LBS,
     * 1 = DQS). NULL: every vertex uses blend_factor. A bad value is SKL_ERR_NOT_FINITE or SKL_ERR_OUT_OF_RANGE. */
    const float *blend_weights;
    /* SKL_METHOD_BLEND's factor for every vertex when blend_weights is NULL; finite, in [0, 1]; 0 = LBS. */
    float blend_factor;
    /* The DQS sign rule (DQS, and the dual-quaternion parts of BLEND and COR): SKL_DQ_SIGN_BLENDER (0, also the
     * rule for NULL options and layout 0), SKL_DQ_SIGN_STRONGEST or SKL_DQ_SIGN_BLENDER_LAZY; anything else is
     * SKL_ERR_OPTIONS. ABI 2 named this field reserved1 and required 0. */
    uint32_t dq_sign;
} skl_bind_options;

/* skl_bind_options.dq_sign. Blending q and -q (the same rotation) must not cancel, so each bone's dual quaternion is
 * negated where it points away from the others; the rules differ in what it is compared with.
 * - SKL_DQ_SIGN_BLENDER: Blender's Armature modifier (Preserve Volume, add_weighted_dq_dq): a vertex's influences in
 *   the order the caller passed them (the add-on passes v.groups' order), each compared with the running sum of
 *   those before it, and negated where the dot product is < 0 (not at 0: the first influence is never negated).
 *   Duplicate bones of a vertex count at their first entry, and max_influences keeps the caller's order of those it
 *   keeps. Equal to Blender's result wherever Blender's own float sums make the same choices.
 * - SKL_DQ_SIGN_STRONGEST: each compared with the vertex's strongest influence (ties: the lower bone index); does
 *   not depend on the influences' order.
 * The two agree on every vertex whose bones' quaternions can be signed to lie in one half of quaternion space, with
 * room (every pair's signed dot above 1e-3, about 0.1 degree of rotation short of 180 degrees apart): most vertices
 * of most poses. There the results are bitwise the same. A per-call test finds the 64-vertex chunks where the rules
 * may part; only those pay for SKL_DQ_SIGN_BLENDER's sequential choices (bench/run.sh kernel measures both rules). */
#define SKL_DQ_SIGN_BLENDER 0u
#define SKL_DQ_SIGN_STRONGEST 1u
/* Blender's rule for a caller that does not know each vertex's own order yet (a bulk read of vertex groups gives them
 * in group order). The bind takes the influences in the order passed and marks every vertex's order unknown. Where a
 * pose makes the result depend on the order (a vertex the per-call test above finds: bones about 180 degrees apart),
 * a deform (skl_deform, a batch item) of a vertex whose order is still unknown fails with SKL_ERR_ORDER_NEEDED and
 * writes nothing; skl_bind_order_needed lists those vertices, skl_bind_set_order gives their order, and the deform
 * then equals, bit for bit, that of a SKL_DQ_SIGN_BLENDER bind made with every vertex's own order. Everywhere else the
 * order changes no bit of the result. LBS never needs it. (ABI 3) */
#define SKL_DQ_SIGN_BLENDER_LAZY 2u

/* Returns SKL_ABI_VERSION of the library actually loaded; a binding checks it before any other call. ABI 3 added
 * SKL_ERR_ALIGNMENT and skl_bind_options.dq_sign (Blender's sign rule by default: DQS results move where a vertex's
 * bones are more than 180 degrees apart), shape keys (skl_shapes_*, skl_deform_shapes) and skl_deform_positions. */
SKL_API uint32_t skl_abi_version(void);

/* Returns a static, NUL-terminated English message for a result code (never NULL; unknown codes get one too). */
SKL_API const char *skl_result_string(int32_t code);

/* Creates a context with a persistent worker pool of n_threads threads (0 = one a core; capped at 256).
 * flags: 0, SKL_CONTEXT_FORCE_SCALAR or SKL_CONTEXT_FORCE_AVX2 (others: SKL_ERR_OPTIONS). The environment variable
 * SKINLAB_SIMD caps the level the same way: =scalar on every CPU, =avx2 on x86-64 (=neon on arm64 is the default
 * level there). Writes the new context to *out_ctx (NULL on error). */
SKL_API int32_t skl_context_create(uint32_t n_threads, uint32_t flags, skl_context **out_ctx);

/* Stops the workers and frees the context. NULL is a no-op. Must not run while a call on ctx is in progress. */
SKL_API void skl_context_destroy(skl_context *ctx);

/* Returns the number of threads the context computes with (>= 1), or 0 for a NULL context. */
SKL_API uint32_t skl_context_threads(const skl_context *ctx);

/* Returns the SIMD level the context's kernels use (SKL_SIMD_SCALAR, SKL_SIMD_AVX2, SKL_SIMD_AVX512 or
 * SKL_SIMD_NEON), chosen at run time from the CPU, the flags and SKINLAB_SIMD. */
SKL_API uint32_t skl_context_simd(const skl_context *ctx);

/* Validates the skin and builds the kernels' layout.
 * Reads: rest_positions[3*n_vertices]; rest_normals[3*n_vertices] (may be NULL: then no normals can be deformed);
 *        offsets[n_vertices+1] (offsets[0] == 0, non-decreasing; vertex i's influences are offsets[i]..offsets[i+1]-1);
 *        bone_indices[offsets[n_vertices]] (each < n_bones); weights[offsets[n_vertices]] (finite, >= 0);
 *        options (may be NULL). Duplicate bones in one vertex are summed, zero weights dropped, weights normalised;
 *        a vertex whose weight sum is <= SKL_MIN_WEIGHT_SUM stays at rest.
 * Writes: *out_bind (NULL on error). Sizes: 1 <= n_vertices <= 2^31-1, 1 <= n_bones <= SKL_MAX_BONES. */
SKL_API int32_t skl_bind_create(size_t n_vertices, const float *rest_positions, const float *rest_normals,
                                const uint32_t *offsets, const uint32_t *bone_indices, const float *weights,
                                size_t n_bones, const skl_bind_options *options, skl_bind **out_bind);

/* Frees a bind. NULL is a no-op. */
SKL_API void skl_bind_destroy(skl_bind *bind);

/* Bind facts, for status displays and size checks; all return 0 for a NULL bind. */
SKL_API size_t skl_bind_vertex_count(const skl_bind *bind);
SKL_API size_t skl_bind_bone_count(const skl_bind *bind);
/* Influences kept after merging, dropping and truncation (a vertex at rest counts 0). */
SKL_API size_t skl_bind_influence_count(const skl_bind *bind);
/* 1 if the bind holds rest normals, else 0. */
SKL_API uint32_t skl_bind_has_normals(const skl_bind *bind);
/* The bytes one LBS or DQS deform on the default kernels reads from the bind (its kernel layout): what a streaming
 * reference should copy. Where the SIMD kernels run (x86-64 with AVX2, arm64; unless SKINLAB_SIMD=scalar when the bind
 * was made) the bind also holds shared-bone blocks, read in place of the slot layout of the chunks they cover. Not
 * counted: the bind's second index array and pair table, the caller's order of each vertex's influences (Blender's
 * DQS sign rule; read only where the sign rules may part), the rest matrices, BLEND's per-vertex factors and COR's
 * centres (4 and 12 bytes a vertex when present). */
SKL_API size_t skl_bind_memory_bytes(const skl_bind *bind);

/* Deforms the bound mesh by one pose.
 * Reads: bone_matrices[12*n_bones] (n_bones must equal the bind's), the bind.
 * Writes: out_positions[3*n_vertices]; out_normals[3*n_vertices] if not NULL (unit length, or zero where the
 *         deformation is degenerate). n_vertices must equal the bind's. Outputs must not overlap the matrices.
 * Returns SKL_ERR_NO_NORMALS if out_normals is given and the bind has no rest normals; SKL_ERR_NO_CENTERS for
 * SKL_METHOD_COR on a bind without centres (skl_bind_compute_cor). */
SKL_API int32_t skl_deform(skl_context *ctx, const skl_bind *bind, int32_t method, const float *bone_matrices,
                           size_t n_bones, float *out_positions, float *out_normals, size_t n_vertices);

/* Optimized Centers of Rotation: computes and stores in the bind each vertex's centre of rotation (SKL_METHOD_COR).
 * Reads: triangles[3*n_triangles] (vertex indices < the bind's n_vertices; no triangle names a vertex twice; zero
 *        area is fine and adds nothing), the bind's rest positions and weights. sigma: the similarity kernel's width,
 *        0 = SKL_COR_SIGMA, else finite in [1e-3, 10]; subdivide: the largest weight difference (max over bones)
 *        along a triangle edge, longer edges are cut so each piece stays below it, 0 = SKL_COR_SUBDIVIDE, else
 *        finite in [0.05, 1]. The paper's integral, evaluated per bone pair: triangle pieces whose two weights of a
 *        pair fall in the same 1/32 cell are merged (summed area, area-weighted centroid and mean weights); the
 *        kernel's exp is a polynomial good to 1e-8 relative. Only each vertex's 8 strongest influences (of those
 *        the bind kept) enter the similarity.
 * Writes: the bind's centres (replacing earlier ones). A vertex with one bone, or no triangle that shares two of
 *        its bones, keeps its rest position as centre. Runs on ctx's threads; results bitwise identical whatever
 *        the thread count. n_triangles may be 0 (every centre is then the rest position).
 * This is the one call that changes a bind: it must not run while another call uses the bind (on any context).
 * Errors: SKL_ERR_TRIANGLES (bad index), SKL_ERR_OPTIONS (sigma, subdivide), SKL_ERR_INVALID_SIZE (n_triangles
 *        above 2^31-1); on error the bind keeps the centres it had (or none). */
SKL_API int32_t skl_bind_compute_cor(skl_context *ctx, skl_bind *bind, size_t n_triangles, const uint32_t *triangles,
                                     float sigma, float subdivide);

/* 1 if skl_bind_compute_cor has stored centres in the bind, else 0 (also for NULL). */
SKL_API uint32_t skl_bind_has_centers(const skl_bind *bind);

/* Copies the bind's centres of rotation to out_centers[3*n_vertices] (n_vertices must equal the bind's).
 * Returns SKL_ERR_NO_CENTERS if none were computed (nothing written). */
SKL_API int32_t skl_bind_get_centers(const skl_bind *bind, float *out_centers, size_t n_vertices);

/* ---- Influence order on demand (SKL_DQ_SIGN_BLENDER_LAZY, ABI 3) ---- */

/* The vertices of a SKL_DQ_SIGN_BLENDER_LAZY bind whose order a deform by this pose and method would need and does
 * not know yet (ascending; none for SKL_METHOD_LBS, for a pose that needs no order, or for another kind of bind).
 * Validates its arguments as skl_deform does and uses ctx's scratch (one call at a time, as skl_deform).
 * Writes: *out_count, the vertices needed; out_vertices[0 .. *out_count) when capacity >= *out_count (else
 * SKL_ERR_INVALID_SIZE and only *out_count is written). out_vertices NULL (capacity 0): only the count. */
SKL_API int32_t skl_bind_order_needed(skl_context *ctx, const skl_bind *bind, int32_t method,
                                      const float *bone_matrices, size_t n_bones, uint32_t *out_vertices,
                                      size_t capacity, size_t *out_count);

/* Gives vertices' own order of influences to a bind made with Blender's rule (SKL_DQ_SIGN_BLENDER or
 * SKL_DQ_SIGN_BLENDER_LAZY): for vertex vertices[j] (< n_vertices), bone_indices[offsets[j] .. offsets[j+1]) are its
 * bones in the caller's order (as skl_bind_create takes them: a bone that the bind did not keep for the vertex, a
 * zero weight dropped say, is skipped, and a repeated bone counts at its first entry). Every bone the bind kept for
 * the vertex must be listed (SKL_ERR_INVALID_SIZE otherwise: the weights changed since the bind; bind again). Each
 * vertex's order is then known. Everything is checked before anything changes. It changes the bind: no other call
 * may use the bind meanwhile. SKL_ERR_OPTIONS for a bind under the strongest-influence rule. */
SKL_API int32_t skl_bind_set_order(skl_bind *bind, size_t n, const uint32_t *vertices, const uint32_t *offsets,
                                   const uint32_t *bone_indices);

/* ---- Many binds in one call (ABI 3): a shot's meshes, one call a frame ---- */

/* Where a batch item's bone matrices come from when it passes none: an armature's pose, read once a frame and
 * shared by every mesh it deforms, and the mesh's own placement. For bind bone i, with P = pose[bone_map[i]]:
 *   D_i = ((to_mesh @ P) @ rest_inv_i) @ to_armature
 * each product computed as Blender's Python (mathutils) computes `@`: every term a float product, the four summed
 * in double in index order, the sum rounded to float. So D_i is bit for bit what
 * `A @ pose_bone.matrix @ bone.matrix_local.inverted() @ B` gives in Blender; its top 3 rows are the deform
 * matrix (rest mesh space to posed mesh space, as skl_deform takes). */
typedef struct skl_pose_source {
    const float *pose;        /* n_pose x 16: each pose bone's 4x4 matrix (armature space), column-major: the layout
                               * `pose.bones.foreach_get("matrix", ...)` gives (4 floats a column) */
    size_t n_pose;
    const uint32_t *bone_map; /* n_bones: each bind bone's index into pose (each < n_pose) */
    const float *rest_inv;    /* n_bones x 16: each bind bone's inverse rest matrix, armature space, row-major 4x4 */
    const float *to_mesh;     /* 16, row-major 4x4: armature space to mesh space (A) */
    const float *to_armature; /* 16, row-major 4x4: mesh space to armature space (B, A's inverse) */
} skl_pose_source;

typedef struct skl_batch_item {
    const skl_bind *bind;
    const float *bone_matrices;  /* 12 x n_bones, as skl_deform takes them; or NULL: composed from pose */
    const skl_pose_source *pose; /* read only when bone_matrices is NULL */
    float *out_matrices;         /* optional, 12 x n_bones: written with the deform matrices used (also when the
                                  * item fails with SKL_ERR_ORDER_NEEDED: the pose to ask skl_bind_order_needed) */
    float *out_positions;        /* 3 x n_vertices */
    float *out_normals;          /* optional, 3 x n_vertices (the bind must hold rest normals) */
    size_t n_bones;              /* must equal the bind's */
    size_t n_vertices;           /* must equal the bind's */
    int32_t method;              /* skl_method */
    int32_t result;              /* written: SKL_OK, or why this item was not deformed */
} skl_batch_item;

/* Deforms every item's bind by its own pose in one call: the items' chunks share the context's threads, so many
 * small meshes cost one wake-up of the pool instead of one each.
 * Each item is validated on its own, as skl_deform validates (and its pose source: NULL arrays, a bone_map entry
 * >= n_pose, or composed matrices that are not finite or above SKL_MAX_ABS_VALUE); an item that fails gets its code
 * in `result` and nothing is written to its outputs, and the other items are still deformed. Items whose output
 * buffers overlap each other's, or the item's own inputs, fail with SKL_ERR_INVALID_SIZE.
 * Every item's output is bitwise what skl_deform gives for the same bind, method and matrices.
 * Returns SKL_OK when every item succeeded (n_items may be 0), SKL_ERR_BATCH when some failed; SKL_ERR_NULL_ARGUMENT
 * (ctx NULL, or items NULL with n_items > 0), SKL_ERR_ALIGNMENT (items misaligned), SKL_ERR_INVALID_SIZE (n_items
 * above 2^24): nothing is read or written; SKL_ERR_BUSY (another call is running on ctx) or SKL_ERR_OUT_OF_MEMORY:
 * no item is deformed and each item's result holds that code. A misaligned array of an item (its pose source's
 * too) fails that item with SKL_ERR_ALIGNMENT. */
SKL_API int32_t skl_deform_batch(skl_context *ctx, skl_batch_item *items, size_t n_items);

/* Dense vertex-group weights to the CSR influences skl_bind_create takes (a bulk read gives one dense array a group).
 * Reads: groups[g][v], the weight of vertex v in group g (finite, >= 0; 0 = not in the group), for g < n_groups and
 *        v < n_vertices; group_bone[g], group g's bone (< n_bones), or SKL_NO_BONE: the group is skipped (its array
 *        is not read and may be NULL).
 * Writes: out_offsets[n_vertices + 1]; when out_bones and out_weights are not NULL, also the kept influences
 *        (weight > 0, groups in index order a vertex) into out_bones[capacity] / out_weights[capacity].
 *        *out_count: the influences kept (offsets[n_vertices]). Call once with NULL buffers to learn the count, then
 *        again with buffers of that capacity; or pass buffers of a guessed capacity: when it is too small the call
 *        returns SKL_ERR_INVALID_SIZE with *out_count set to the count needed (and writes nothing else). Each used
 *        group's array is read from memory twice (the check, then the scatter). SKL_ERR_INVALID_SIZE: capacity too
 *        small, n_vertices or n_groups 0 or
 *        above 2^31-1, n_bones 0 or above SKL_MAX_BONES, or more than 2^32-1 influences; SKL_ERR_NOT_FINITE /
 *        SKL_ERR_OUT_OF_RANGE for a bad weight; SKL_ERR_BONE_INDEX for a group_bone >= n_bones (not SKL_NO_BONE);
 *        SKL_ERR_NULL_ARGUMENT for a NULL array of a used group. On error nothing is written to the outputs. */
#define SKL_NO_BONE 0xFFFFFFFFu
SKL_API int32_t skl_sparsify_weights(size_t n_vertices, size_t n_groups, const float *const *groups,
                                     const uint32_t *group_bone, size_t n_bones, uint32_t *out_offsets,
                                     uint32_t *out_bones, float *out_weights, size_t capacity, size_t *out_count);

/* Do two CSR influence sets over the same vertices hold the same influences (ABI 3)? The check of a script's weight
 * edit: a = the vertex groups read now, b = what a bind was made of; either may come vertex by vertex (each vertex's
 * own entry order, zero weights kept) or in bulk (skl_sparsify_weights' form: group order, zero weights dropped).
 * Reads: a_offsets[n_vertices + 1] (starting at 0, never decreasing), a_bones[] and a_weights[] up to
 *        a_offsets[n_vertices] (bones < n_bones; weights finite and >= 0); b_* the same.
 * flags: 0 = each vertex's influences compared as a set of (bone, weight) pairs (a bone listed twice counts twice);
 *        SKL_COMPARE_ORDER = also in the same order: what Blender's DQS sign rule follows. Either way an entry of
 *        weight 0 counts as none (Blender's modifier skips it; a bulk read drops it), and weights compare exactly.
 * Writes: *out_vertex, the first vertex whose influences differ, or n_vertices when none does.
 * Errors (nothing written): SKL_ERR_NULL_ARGUMENT (offsets or out_vertex NULL, or a NULL array with entries),
 * SKL_ERR_ALIGNMENT, SKL_ERR_OPTIONS (another flag), SKL_ERR_INVALID_SIZE (n_vertices 0 or above 2^31-1, n_bones 0
 * or above SKL_MAX_BONES), SKL_ERR_OFFSETS, SKL_ERR_BONE_INDEX, SKL_ERR_NOT_FINITE, SKL_ERR_OUT_OF_RANGE (a negative
 * weight), SKL_ERR_OUT_OF_MEMORY. */
#define SKL_COMPARE_ORDER 1u
SKL_API int32_t skl_influences_differ(size_t n_vertices, const uint32_t *a_offsets, const uint32_t *a_bones,
                                      const float *a_weights, const uint32_t *b_offsets, const uint32_t *b_bones,
                                      const float *b_weights, size_t n_bones, uint32_t flags, size_t *out_vertex);
/* Deforms other positions than the bind's rest by one pose: a shape-key mix (skl_shapes_mix), or a mesh as other
 * deformers leave it. Everything but the input is the bind's: its weights, and for COR its centres (made from its
 * rest). Reads: positions[3*n_vertices] (finite, magnitude <= SKL_MAX_ABS_VALUE), bone_matrices[12*n_bones].
 * Writes: out_positions[3*n_vertices]; it may be positions itself (the input is read before anything is written).
 * Sizes and errors as skl_deform; a bad input position is SKL_ERR_NOT_FINITE or SKL_ERR_OUT_OF_RANGE. */
SKL_API int32_t skl_deform_positions(skl_context *ctx, const skl_bind *bind, int32_t method,
                                     const float *bone_matrices, size_t n_bones, const float *positions,
                                     float *out_positions, size_t n_vertices);

/* Relative shape keys, mixed as Blender mixes them (key_evaluate_relative): start from the basis, then for each key
 * in order whose value is not 0, p -= (w * value) * (reference - key), w the key's vertex-group weight of the vertex.
 * Each key keeps only the vertices where it differs from its reference (and w is not 0), so a key costs in
 * proportion to the vertices it moves, and a key at 0 costs nothing.
 *
 * Creates a set of n_keys keys over n_vertices vertices, each key empty (moving nothing) until skl_shapes_set_key.
 * Reads: basis[3*n_vertices] (the positions before any key; copied). Sizes: 1 <= n_vertices <= 2^31-1,
 * n_keys <= SKL_MAX_SHAPE_KEYS. Writes *out_shapes (NULL on error). */
SKL_API int32_t skl_shapes_create(size_t n_vertices, const float *basis, size_t n_keys, skl_shapes **out_shapes);

/* Frees a set of shape keys. NULL is a no-op. */
SKL_API void skl_shapes_destroy(skl_shapes *shapes);

/* Set facts; all return 0 for a NULL set. skl_shapes_key_vertices: the vertices key moves (0 for a key past the
 * end). */
SKL_API size_t skl_shapes_vertex_count(const skl_shapes *shapes);
SKL_API size_t skl_shapes_key_count(const skl_shapes *shapes);
SKL_API size_t skl_shapes_key_vertices(const skl_shapes *shapes, size_t key);

/* Stores key number `key` (< the set's n_keys) as its difference from its reference key, replacing what it held.
 * Reads: positions[3*n_vertices] (the key's own positions) and reference[3*n_vertices] (its relative key's; the
 * basis for most keys), both finite with magnitude <= SKL_MAX_ABS_VALUE; weights[n_vertices] (the key's vertex
 * group, each finite in [0, 1]) or NULL for none. Keeps each vertex whose three differences are not all 0 and
 * whose weight is not 0. n_vertices must equal the set's. On error the key keeps what it held. */
SKL_API int32_t skl_shapes_set_key(skl_shapes *shapes, size_t key, const float *positions, const float *reference,
                                   const float *weights, size_t n_vertices);

/* Mixes the keys with one value a key into out_positions[3*n_vertices] (the basis moved by every key).
 * Reads: values[n_keys] (n_keys must equal the set's; finite, magnitude <= SKL_MAX_ABS_VALUE; a muted key reads
 * 0). The result may exceed SKL_MAX_ABS_VALUE for extreme values, which skl_deform_positions then refuses. Runs on
 * ctx's threads (SKL_ERR_BUSY as skl_deform); results bitwise identical whatever the thread count. */
SKL_API int32_t skl_shapes_mix(skl_context *ctx, const skl_shapes *shapes, const float *values, size_t n_keys,
                               float *out_positions, size_t n_vertices);

/* Deforms the shape-key mix of shapes (as skl_shapes_mix with values) by one pose, in one call: what
 * skl_shapes_mix followed by skl_deform_positions computes, to the bit, without the mix passing through the caller.
 * The set keeps its last mix in the layout the kernels read, and the next call only puts the basis back under the
 * keys it applied and applies the new values, range by range just before the kernel skins that range: a key at 0
 * costs nothing, and vertices no key moves cost nothing beyond the skinning. So a set is used by one call at a time
 * (as skl_bind_compute_cor for a bind). n_vertices must equal the bind's and the set's, n_keys the set's. Errors as
 * those two calls; a mix that passes SKL_MAX_ABS_VALUE is SKL_ERR_OUT_OF_RANGE (nothing written). */
SKL_API int32_t skl_deform_shapes(skl_context *ctx, const skl_bind *bind, int32_t method, const float *bone_matrices,
                                  size_t n_bones, skl_shapes *shapes, const float *values, size_t n_keys,
                                  float *out_positions, size_t n_vertices);

/* ---- The Armature modifier around the skinning (stack.c) ----
 * Blender's Armature modifier skins the positions that come into it (after the shape keys and the modifiers before
 * it), not the mesh's own coordinates; masks its effect by a vertex group; with Multi Modifier mixes with the
 * previous Armature modifier's result; and can weigh bones by their envelopes. These calls do the same around a
 * bind. Every method's result at a vertex is an affine map of that vertex's input position, fixed by the weights
 * and the pose (B-Bone splits and envelope weights depend on the positions: the caller makes them first, e.g. with
 * skl_envelope_weights, and binds). */

/* skl_stack.mix: how the result is mixed with what came into the modifier ("in"); m is the vertex's mask weight
 * (Invert already applied; 1 without a mask). */
#define SKL_MIX_MASK 0u      /* out = in + m (skin(in) - in) */
#define SKL_MIX_MULTI 1u     /* Multi Modifier, Blender 4.x: out = (1 - m) in + m skin(first) */
#define SKL_MIX_MULTI_OLD 2u /* Multi Modifier, Blender 3.4: out = m in + (1 - m) skin(first) */

/* What comes into the skinning and how its result is mixed. Zero-initialise, then set what you need. All positions
 * here are 3 floats a vertex in mesh space (the space of to_mesh's output). */
typedef struct skl_stack {
    /* skl_deform_stack: what comes into the modifier (3n): with SKL_MIX_MASK the positions to skin in place of the
     * bind's rest (NULL = the rest); with a Multi Modifier mix the previous result (required). */
    const float *input;
    /* n weights in [0, 1], or NULL = 1 for every vertex. */
    const float *mask;
    /* SKL_MIX_MULTI*: the positions the first Armature modifier of the Multi Modifier chain was given (3n), which
     * the skinning deforms; NULL = the bind's rest. Must be NULL with SKL_MIX_MASK. */
    const float *first;
    /* Optional 3x4 row-major: the bind's space to mesh space (a bind made in armature space). Entries up to 1e6 in
     * magnitude, its 3x3 part invertible with |det| > 1e-9 * (largest entry)^3 (else SKL_ERR_OUT_OF_RANGE or
     * SKL_ERR_OPTIONS). NULL: the bind is in mesh space. */
    const float *to_mesh;
    uint32_t mix;      /* SKL_MIX_* */
    uint32_t reserved; /* must be 0 */
} skl_stack;

/* The modifier's result for what comes into it (stack->input): SKL_MIX_MASK skins the input (or the bind's rest)
 * and mixes by the mask, out = in + m (skin(in) - in); the Multi Modifier mixes skin stack->first (or the rest) and
 * mix it with the input, the previous result, as skl_stack.mix says.
 * Reads: bone_matrices[12*n_bones], the bind, *stack. Positions must be finite with magnitudes up to
 *        SKL_MAX_ABS_VALUE; mask weights in [0, 1].
 * Writes: out_positions[3*n_vertices] (must not overlap any input). Same errors as skl_deform, and
 *         SKL_ERR_OPTIONS for a bad mix, reserved or a singular to_mesh. */
SKL_API int32_t skl_deform_stack(skl_context *ctx, const skl_bind *bind, int32_t method, const float *bone_matrices,
                                 size_t n_bones, const skl_stack *stack, float *out_positions, size_t n_vertices);

/* Per vertex, the affine map from whatever position comes in (p) to the modifier's result:
 *   out(p) = out_x * p.x + out_y * p.y + out_z * p.z + out_t      (each output 3n: one column a vertex)
 * SKL_MIX_MASK: I + m (S - I), S the skinning's own map at the vertex (measured from the bind's rest and three
 *   offsets of it through the same kernels as skl_deform, so it is the same method, signs and SIMD level);
 * SKL_MIX_MULTI: columns (1 - m) I, out_t = m skin(first); SKL_MIX_MULTI_OLD: columns m I, out_t = (1 - m)
 *   skin(first).
 * stack->input must be NULL. Costs 4 deforms (1 with a Multi Modifier mix). The four outputs must not overlap each
 * other or any input. Errors as skl_deform_stack. */
SKL_API int32_t skl_deform_affine(skl_context *ctx, const skl_bind *bind, int32_t method, const float *bone_matrices,
                                  size_t n_bones, const skl_stack *stack, float *out_x, float *out_y, float *out_z,
                                  float *out_t, size_t n_vertices);

/* skl_envelope.flags */
#define SKL_ENVELOPE_DEFORM 1u   /* the bone deforms by its envelope (Blender: a deform bone) */
#define SKL_ENVELOPE_MULTIPLY 2u /* its vertex-group weights are multiplied by the envelope (use_envelope_multiply) */

/* One bone's envelope, in armature space (Blender's rest head_local / tail_local). */
typedef struct skl_envelope {
    float head[3], tail[3];
    float head_radius, tail_radius; /* >= 0 */
    float distance;                 /* the falloff past the radius (envelope_distance), >= 0 */
    float weight;                   /* envelope_weight, >= 0 */
    uint32_t bone;                  /* the bind's bone index it deforms with; each bone at most once */
    uint32_t flags;                 /* SKL_ENVELOPE_* */
} skl_envelope;

/* The influences Blender's Armature modifier uses for each vertex at the given positions:
 * - a vertex with an entry in offsets / bone_indices / weights (its groups of deform bones, zero weights kept)
 *   keeps them, each multiplied by its bone's envelope factor where that bone has SKL_ENVELOPE_MULTIPLY;
 * - any other vertex, when use_envelopes is 1: one entry a SKL_ENVELOPE_DEFORM envelope whose factor times weight
 *   is > 0, in the order of envelopes[] (Blender's pose-channel order);
 * where the factor is Blender's: 1 inside the radius (interpolated head to tail, spherical past the ends), then
 * 1 - (d / distance)^2 over the distance, 0 beyond, measured from to_armature (3x4, NULL = identity) times the
 * position. offsets may be NULL (no vertex groups: every vertex uses the envelopes).
 * Reads: positions[3*n_vertices]; offsets[n_vertices+1], bone_indices / weights [offsets[n_vertices]] (weights
 *        finite, >= 0); envelopes[n_envelopes] (n_envelopes <= n_bones; values finite, radii, distance and weight
 *        >= 0).
 * Writes: *out_count = the entries of the result. With out_offsets, out_bones and out_weights all NULL only the
 *        count; otherwise all three: out_offsets[n_vertices+1], out_bones / out_weights[capacity], and
 *        SKL_ERR_INVALID_SIZE (nothing written) when capacity is below the count. */
SKL_API int32_t skl_envelope_weights(size_t n_vertices, const float *positions, const float *to_armature,
                                     const uint32_t *offsets, const uint32_t *bone_indices, const float *weights,
                                     size_t n_bones, size_t n_envelopes, const skl_envelope *envelopes,
                                     uint32_t use_envelopes, uint32_t *out_offsets, uint32_t *out_bones,
                                     float *out_weights, size_t capacity, size_t *out_count);

#ifdef __cplusplus
}
#endif

#endif /* SKINLAB_H */
