/* stack.c - what Blender's Armature modifier does around the skinning itself: it skins the positions that come
 * into it (after the shape keys and the modifiers before it), masks its effect by a vertex group (Invert), mixes
 * with the previous Armature modifier's result (Multi Modifier), and weighs bones by their envelopes.
 *
 * Every method's result at a vertex is an affine map of that vertex's input position (the weights, the pose, the
 * bind's centres of rotation and blend factors fix it; the B-Bone split and envelope weights are made by the caller
 * from the positions first). So:
 * - skl_deform_stack skins given input positions (a copy of the bind with its rest swapped for them runs through
 *   the kernels of skl_deform, so every method, SIMD level and sign rule is the same code);
 * - skl_deform_affine returns each vertex's map itself, from the bind's rest and three offsets of it, for a
 *   consumer that only sees the input positions later (Skinlab's Geometry Nodes modifier after deformers);
 * - skl_envelope_weights turns vertex groups, envelopes and positions into the influences Blender uses. */
#include "internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- checks ---- */

static int32_t check_floats(const float *v, size_t n, float lo, float hi)
{
    for (size_t i = 0; i < n; i++) {
        float x = v[i];
        if (!isfinite(x)) return SKL_ERR_NOT_FINITE;
        if (!(x >= lo && x <= hi)) return SKL_ERR_OUT_OF_RANGE;
    }
    return SKL_OK;
}

static int misaligned(const void *p, size_t align) { return ((uintptr_t)p & (align - 1)) != 0; }

static int overlaps(const void *a, size_t na, const void *b, size_t nb)
{
    if (!a || !b) return 0;
    uintptr_t x = (uintptr_t)a, y = (uintptr_t)b;
    return x < y + nb && y < x + na;
}

/* ---- 3x4 affine matrices in double, row-major ---- */

static void load34(double o[12], const float *m)
{
    for (int k = 0; k < 12; k++) o[k] = (double)m[k];
}

/* Largest magnitude of a to_mesh entry, and the smallest |det| / norm^3 of its 3x3 part: within these the maps
 * T A inv(T) of any valid pose stay far inside float range. */
#define MAX_SPACE_VALUE 1.0e6
#define MIN_SPACE_CONDITION 1.0e-9

/* Inverse of a 3x4 affine map; 0 if its 3x3 part is singular or too badly conditioned to trust. */
static int invert34(double o[12], const double m[12])
{
    const double a = m[0], b = m[1], c = m[2], d = m[4], e = m[5], f = m[6], g = m[8], h = m[9], i = m[10];
    const double A = e * i - f * h, B = f * g - d * i, C = d * h - e * g;
    const double det = a * A + b * B + c * C;
    double norm = 0.0;
    for (size_t r = 0; r < 3; r++)
        for (size_t k = 0; k < 3; k++) norm = fmax(norm, fabs(m[4 * r + k]));
    if (!(fabs(det) > MIN_SPACE_CONDITION * norm * norm * norm) || !isfinite(det)) return 0;
    const double s = 1.0 / det;
    double r3[9] = {A * s, (c * h - b * i) * s, (b * f - c * e) * s, B * s, (a * i - c * g) * s,
                    (c * d - a * f) * s, C * s, (b * g - a * h) * s, (a * e - b * d) * s};
    for (size_t r = 0; r < 3; r++) {
        for (size_t k = 0; k < 3; k++) o[4 * r + k] = r3[3 * r + k];
        o[4 * r + 3] = -(r3[3 * r] * m[3] + r3[3 * r + 1] * m[7] + r3[3 * r + 2] * m[11]);
    }
    return 1;
}

static void apply34(double out[3], const double m[12], double x, double y, double z)
{
    for (size_t r = 0; r < 3; r++) out[r] = m[4 * r] * x + m[4 * r + 1] * y + m[4 * r + 2] * z + m[4 * r + 3];
}

/* ---- scratch input positions in the kernels' padded layout ---- */

static float *padded(size_t n)
{
    size_t floats = 3 * skl_round8(n) + 4, bytes = floats * sizeof(float);
    float *p = skl_aligned_alloc(bytes);
    if (p) memset(p + 3 * n, 0, (floats - 3 * n) * sizeof(float));
    return p;
}

/* The bind's kernels on positions q (padded, the bind's space) instead of its rest: a copy of the bind whose rest
 * is q. Everything else (weights, layout, blocks, centres, factors) is the bind's own, read only. */
static int32_t skin_at(skl_context *ctx, const skl_bind *bind, int32_t method, const float *m, size_t n_bones,
                       float *q, float *out)
{
    skl_bind view = *bind;
    view.rest_pos = q;
    return skl_deform_locked(ctx, &view, method, m, n_bones, out, NULL, bind->n_vertices);
}

/* ---- validation shared by both deforms ---- */

static int32_t check_stack(const skl_context *ctx, const skl_bind *bind, int32_t method, const float *m,
                           size_t n_bones, const skl_stack *st, size_t n_vertices, int absolute)
{
    if (!ctx || !bind || !m || !st) return SKL_ERR_NULL_ARGUMENT;
    if (misaligned(st, _Alignof(skl_stack)) || misaligned(m, sizeof(float)) || misaligned(st->input, sizeof(float)) ||
        misaligned(st->mask, sizeof(float)) || misaligned(st->first, sizeof(float)) ||
        misaligned(st->to_mesh, sizeof(float)))
        return SKL_ERR_ALIGNMENT;
    if (method < SKL_METHOD_LBS || method > SKL_METHOD_COR) return SKL_ERR_METHOD;
    if (n_bones != bind->n_bones || n_vertices != bind->n_vertices) return SKL_ERR_INVALID_SIZE;
    if (method == SKL_METHOD_COR && !bind->cor_centers) return SKL_ERR_NO_CENTERS;
    if (st->reserved != 0 || st->mix > SKL_MIX_MULTI_OLD) return SKL_ERR_OPTIONS;
    /* the Multi Modifier's mixes need the previous result: skl_deform_stack takes it as the input */
    if (absolute && st->mix != SKL_MIX_MASK && !st->input) return SKL_ERR_OPTIONS;
    if (st->mix == SKL_MIX_MASK && st->first) return SKL_ERR_OPTIONS;
    int32_t rc = skl_validate_matrices(m, n_bones);
    if (rc != SKL_OK) return rc;
    const float big = SKL_MAX_ABS_VALUE;
    if (st->input && (rc = check_floats(st->input, 3 * n_vertices, -big, big)) != SKL_OK) return rc;
    if (st->first && (rc = check_floats(st->first, 3 * n_vertices, -big, big)) != SKL_OK) return rc;
    if (st->mask && (rc = check_floats(st->mask, n_vertices, 0.0f, 1.0f)) != SKL_OK) return rc;
    if (st->to_mesh) {
        if ((rc = check_floats(st->to_mesh, 12, -(float)MAX_SPACE_VALUE, (float)MAX_SPACE_VALUE)) != SKL_OK)
            return rc;
        double t[12], inv[12];
        load34(t, st->to_mesh);
        if (!invert34(inv, t)) return SKL_ERR_OPTIONS;
    }
    return SKL_OK;
}

/* q = the bind-space positions of mesh-space p (3n), or p itself copied, into a padded buffer. */
static void to_bind_space(float *q, const float *p, size_t n, const double *inv)
{
    if (!inv) {
        memcpy(q, p, 3 * n * sizeof(float));
        return;
    }
    for (size_t v = 0; v < n; v++) {
        double o[3];
        apply34(o, inv, p[3 * v], p[3 * v + 1], p[3 * v + 2]);
        for (size_t k = 0; k < 3; k++) q[3 * v + k] = (float)o[k];
    }
}

static void to_mesh_space(float *p, size_t n, const double *t)
{
    for (size_t v = 0; v < n; v++) {
        double o[3];
        apply34(o, t, p[3 * v], p[3 * v + 1], p[3 * v + 2]);
        for (size_t k = 0; k < 3; k++) p[3 * v + k] = (float)o[k];
    }
}

/* ---- skl_deform_stack ---- */

static int32_t deform_stack_locked(skl_context *ctx, const skl_bind *bind, int32_t method, const float *m,
                                   size_t n_bones, const skl_stack *st, float *out, size_t n)
{
    int32_t rc = check_stack(ctx, bind, method, m, n_bones, st, n, 1);
    if (rc != SKL_OK) return rc;
    if (!out) return SKL_ERR_NULL_ARGUMENT;
    if (misaligned(out, sizeof(float))) return SKL_ERR_ALIGNMENT;
    const size_t vb = 3 * n * sizeof(float);
    if (overlaps(out, vb, m, 12 * n_bones * sizeof(float)) || overlaps(out, vb, st->input, vb) ||
        overlaps(out, vb, st->first, vb) ||
        overlaps(out, vb, st->mask, n * sizeof(float)) || overlaps(out, vb, st->to_mesh, 12 * sizeof(float)))
        return SKL_ERR_INVALID_SIZE;
    double t[12], inv[12];
    if (st->to_mesh) {
        load34(t, st->to_mesh);
        invert34(inv, t);
    }
    /* what the skinning deforms: the input, or with a Multi Modifier mix the chain's first input (or the rest) */
    const float *skinned = st->mix == SKL_MIX_MASK ? st->input : st->first;
    float *q = NULL;
    if (skinned) {
        q = padded(n);
        if (!q) return SKL_ERR_OUT_OF_MEMORY;
        to_bind_space(q, skinned, n, st->to_mesh ? inv : NULL);
        rc = skin_at(ctx, bind, method, m, n_bones, q, out);
        skl_aligned_free(q);
    } else {
        rc = skl_deform_locked(ctx, bind, method, m, n_bones, out, NULL, n);
    }
    if (rc != SKL_OK) return rc; /* cannot happen after the checks above; nothing useful was written */
    if (st->to_mesh) to_mesh_space(out, n, t);
    if (st->mix != SKL_MIX_MASK) {
        /* out = a prev + b skin(first): a = 1 - m, b = m (4.x); a = m, b = 1 - m (3.4); m = 1 without a mask */
        for (size_t v = 0; v < n; v++) {
            const float w = st->mask ? st->mask[v] : 1.0f;
            const float a = st->mix == SKL_MIX_MULTI ? 1.0f - w : w, b = 1.0f - a;
            for (size_t k = 0; k < 3; k++)
                out[3 * v + k] = (float)((double)a * st->input[3 * v + k] + (double)b * out[3 * v + k]);
        }
        return SKL_OK;
    }
    if (st->mask) {
        /* out = in + m (skin(in) - in), in mesh space (the bind's rest mapped there when no input was given) */
        for (size_t v = 0; v < n; v++) {
            const float w = st->mask[v];
            if (w == 1.0f) continue;
            double in[3];
            if (st->input) {
                for (size_t k = 0; k < 3; k++) in[k] = st->input[3 * v + k];
            } else {
                const float *r = bind->rest_pos + 3 * v;
                if (st->to_mesh) apply34(in, t, r[0], r[1], r[2]);
                else for (size_t k = 0; k < 3; k++) in[k] = r[k];
            }
            for (size_t k = 0; k < 3; k++) out[3 * v + k] = (float)(in[k] + (double)w * ((double)out[3 * v + k] - in[k]));
        }
    }
    return SKL_OK;
}

SKL_API int32_t skl_deform_stack(skl_context *ctx, const skl_bind *bind, int32_t method, const float *bone_matrices,
                                 size_t n_bones, const skl_stack *stack, float *out_positions, size_t n_vertices)
{
    if (!ctx) return SKL_ERR_NULL_ARGUMENT;
    if (!skl_mutex_trylock(&ctx->call_lock)) return SKL_ERR_BUSY;
    int32_t rc = deform_stack_locked(ctx, bind, method, bone_matrices, n_bones, stack, out_positions, n_vertices);
    skl_mutex_unlock(&ctx->call_lock);
    return rc;
}

/* ---- skl_deform_affine ---- */

static int32_t deform_affine_locked(skl_context *ctx, const skl_bind *bind, int32_t method, const float *m,
                                    size_t n_bones, const skl_stack *st, float *c[4], size_t n)
{
    int32_t rc = check_stack(ctx, bind, method, m, n_bones, st, n, 0);
    if (rc != SKL_OK) return rc;
    if (st->input) return SKL_ERR_OPTIONS; /* the maps are of whatever comes in: no input to give */
    const size_t vb = 3 * n * sizeof(float);
    for (int i = 0; i < 4; i++) {
        if (!c[i]) return SKL_ERR_NULL_ARGUMENT;
        if (misaligned(c[i], sizeof(float))) return SKL_ERR_ALIGNMENT;
        if (overlaps(c[i], vb, m, 12 * n_bones * sizeof(float)) || overlaps(c[i], vb, st->first, vb) ||
            overlaps(c[i], vb, st->mask, n * sizeof(float)) || overlaps(c[i], vb, st->to_mesh, 12 * sizeof(float)))
            return SKL_ERR_INVALID_SIZE;
        for (int j = 0; j < i; j++)
            if (overlaps(c[i], vb, c[j], vb)) return SKL_ERR_INVALID_SIZE;
    }
    double t[12], inv[12];
    if (st->to_mesh) {
        load34(t, st->to_mesh);
        invert34(inv, t);
    }
    float *q = padded(n);
    if (!q) return SKL_ERR_OUT_OF_MEMORY;
    const float *rest = bind->rest_pos;

    if (st->mix != SKL_MIX_MASK) {
        /* Multi Modifier: out = a in + b skin(first), a = 1 - m and b = m (4.x), a = m and b = 1 - m (3.4);
         * no mask: m = 1. The skin's own map is not needed, only its result at the first input. */
        if (st->first) to_bind_space(q, st->first, n, st->to_mesh ? inv : NULL);
        else memcpy(q, rest, 3 * n * sizeof(float));
        rc = skin_at(ctx, bind, method, m, n_bones, q, c[3]);
        skl_aligned_free(q);
        if (rc != SKL_OK) return rc;
        if (st->to_mesh) to_mesh_space(c[3], n, t);
        for (size_t v = 0; v < n; v++) {
            const float w = st->mask ? st->mask[v] : 1.0f;
            const float a = st->mix == SKL_MIX_MULTI ? 1.0f - w : w, b = 1.0f - a;
            for (size_t col = 0; col < 3; col++)
                for (size_t k = 0; k < 3; k++) c[col][3 * v + k] = col == k ? a : 0.0f;
            for (size_t k = 0; k < 3; k++) c[3][3 * v + k] *= b;
        }
        return SKL_OK;
    }

    /* The skin at the rest R (into c[3]) and at R + s_v e_k (into c[k]); the columns are the differences over s_v.
     * |s| follows the mesh's size so that the differences keep float precision; its sign, per vertex and axis,
     * points to the origin, so the offset positions stay within the rest's magnitude (and the kernels' range). */
    float s = 0.0f;
    for (size_t i = 0; i < 3 * n; i++) s = fmaxf(s, fabsf(rest[i]));
    if (!(s > 1e-3f)) s = 1.0f;
    memcpy(q, rest, 3 * n * sizeof(float));
    rc = skin_at(ctx, bind, method, m, n_bones, q, c[3]);
    for (size_t col = 0; col < 3 && rc == SKL_OK; col++) {
        memcpy(q, rest, 3 * n * sizeof(float));
        for (size_t v = 0; v < n; v++) q[3 * v + col] += rest[3 * v + col] > 0.0f ? -s : s;
        rc = skin_at(ctx, bind, method, m, n_bones, q, c[col]);
    }
    skl_aligned_free(q);
    if (rc != SKL_OK) return rc;
    for (size_t v = 0; v < n; v++) {
        /* bind-space map: A (columns) and t = skin(R) - A R */
        double A[12];
        for (size_t col = 0; col < 3; col++) {
            const double inv_s = rest[3 * v + col] > 0.0f ? -1.0 / (double)s : 1.0 / (double)s;
            for (size_t k = 0; k < 3; k++)
                A[4 * k + col] = ((double)c[col][3 * v + k] - (double)c[3][3 * v + k]) * inv_s;
        }
        const float *r = rest + 3 * v;
        for (size_t k = 0; k < 3; k++)
            A[4 * k + 3] = (double)c[3][3 * v + k] - (A[4 * k] * r[0] + A[4 * k + 1] * r[1] + A[4 * k + 2] * r[2]);
        if (st->to_mesh) {
            /* mesh-space map: T A inv(T) */
            double TA[12], M[12];
            for (size_t row = 0; row < 3; row++)
                for (size_t col = 0; col < 4; col++) {
                    double acc = t[4 * row] * A[col] + t[4 * row + 1] * A[4 + col] + t[4 * row + 2] * A[8 + col];
                    TA[4 * row + col] = col == 3 ? acc + t[4 * row + 3] : acc;
                }
            for (size_t row = 0; row < 3; row++)
                for (size_t col = 0; col < 4; col++) {
                    double acc = TA[4 * row] * inv[col] + TA[4 * row + 1] * inv[4 + col] + TA[4 * row + 2] * inv[8 + col];
                    M[4 * row + col] = col == 3 ? acc + TA[4 * row + 3] : acc;
                }
            memcpy(A, M, sizeof A);
        }
        if (st->mask) {
            /* I + w (A - I): the modifier moves the vertex by w of its offset */
            const double w = st->mask[v];
            for (int k = 0; k < 12; k++) A[k] *= w;
            for (size_t k = 0; k < 3; k++) A[5 * k] += 1.0 - w;
        }
        for (size_t col = 0; col < 4; col++)
            for (size_t k = 0; k < 3; k++) c[col][3 * v + k] = (float)A[4 * k + col];
    }
    return SKL_OK;
}

SKL_API int32_t skl_deform_affine(skl_context *ctx, const skl_bind *bind, int32_t method, const float *bone_matrices,
                                  size_t n_bones, const skl_stack *stack, float *out_x, float *out_y, float *out_z,
                                  float *out_t, size_t n_vertices)
{
    if (!ctx) return SKL_ERR_NULL_ARGUMENT;
    if (!skl_mutex_trylock(&ctx->call_lock)) return SKL_ERR_BUSY;
    float *c[4] = {out_x, out_y, out_z, out_t};
    int32_t rc = deform_affine_locked(ctx, bind, method, bone_matrices, n_bones, stack, c, n_vertices);
    skl_mutex_unlock(&ctx->call_lock);
    return rc;
}

/* ---- skl_envelope_weights ---- */

/* Blender's distfactor_to_bone, in float as Blender computes it: 1 inside the radius (interpolated from head to tail
 * along the bone, spherical past either end), falling off as 1 - (d / dist)^2 over the distance past it. */
static float envelope_factor(const float p[3], const skl_envelope *e)
{
    float bd[3] = {e->tail[0] - e->head[0], e->tail[1] - e->head[1], e->tail[2] - e->head[2]};
    float l = sqrtf(bd[0] * bd[0] + bd[1] * bd[1] + bd[2] * bd[2]);
    if (l > 1e-35f) {
        for (size_t k = 0; k < 3; k++) bd[k] /= l;
    } else {
        bd[0] = bd[1] = bd[2] = 0.0f;
        l = 0.0f;
    }
    const float pd[3] = {p[0] - e->head[0], p[1] - e->head[1], p[2] - e->head[2]};
    const float a = bd[0] * pd[0] + bd[1] * pd[1] + bd[2] * pd[2];
    const float hsqr = pd[0] * pd[0] + pd[1] * pd[1] + pd[2] * pd[2];
    float dist_sq, rad;
    if (a < 0.0f) {
        dist_sq = hsqr;
        rad = e->head_radius;
    } else if (a > l) {
        const float td[3] = {p[0] - e->tail[0], p[1] - e->tail[1], p[2] - e->tail[2]};
        dist_sq = td[0] * td[0] + td[1] * td[1] + td[2] * td[2];
        rad = e->tail_radius;
    } else {
        dist_sq = hsqr - a * a;
        if (l != 0.0f) {
            const float f = a / l;
            rad = f * e->tail_radius + (1.0f - f) * e->head_radius;
        } else {
            rad = e->head_radius;
        }
    }
    if (dist_sq < rad * rad) return 1.0f;
    const float outer = (rad + e->distance) * (rad + e->distance);
    if (e->distance == 0.0f || dist_sq >= outer) return 0.0f;
    const float d = sqrtf(fmaxf(dist_sq, 0.0f)) - rad;
    return 1.0f - (d * d) / (e->distance * e->distance);
}

static int32_t check_envelopes(const skl_envelope *env, size_t n, size_t n_bones, uint32_t *seen)
{
    for (size_t i = 0; i < n; i++) {
        const skl_envelope *e = env + i;
        const float vals[10] = {e->head[0], e->head[1], e->head[2], e->tail[0], e->tail[1], e->tail[2],
                                e->head_radius, e->tail_radius, e->distance, e->weight};
        int32_t rc = check_floats(vals, 6, -SKL_MAX_ABS_VALUE, SKL_MAX_ABS_VALUE);
        if (rc == SKL_OK) rc = check_floats(vals + 6, 4, 0.0f, SKL_MAX_ABS_VALUE);
        if (rc != SKL_OK) return rc;
        if (e->flags & ~(SKL_ENVELOPE_DEFORM | SKL_ENVELOPE_MULTIPLY)) return SKL_ERR_OPTIONS;
        if (e->bone >= n_bones) return SKL_ERR_BONE_INDEX;
        if (seen[e->bone]++) return SKL_ERR_BONE_INDEX; /* one envelope a bone */
    }
    return SKL_OK;
}

SKL_API int32_t skl_envelope_weights(size_t n_vertices, const float *positions, const float *to_armature,
                                     const uint32_t *offsets, const uint32_t *bone_indices, const float *weights,
                                     size_t n_bones, size_t n_envelopes, const skl_envelope *envelopes,
                                     uint32_t use_envelopes, uint32_t *out_offsets, uint32_t *out_bones,
                                     float *out_weights, size_t capacity, size_t *out_count)
{
    if (!positions || !out_count || (n_envelopes && !envelopes)) return SKL_ERR_NULL_ARGUMENT;
    if (n_vertices == 0 || n_vertices > (size_t)INT32_MAX || n_bones == 0 || n_bones > SKL_MAX_BONES ||
        n_envelopes > n_bones)
        return SKL_ERR_INVALID_SIZE;
    if (use_envelopes > 1) return SKL_ERR_OPTIONS;
    const int fill = out_bones != NULL || out_weights != NULL || out_offsets != NULL;
    if (fill && (!out_bones || !out_weights || !out_offsets)) return SKL_ERR_NULL_ARGUMENT;
    if (misaligned(positions, sizeof(float)) || misaligned(to_armature, sizeof(float)) ||
        misaligned(offsets, sizeof(uint32_t)) || misaligned(bone_indices, sizeof(uint32_t)) ||
        misaligned(weights, sizeof(float)) || misaligned(envelopes, _Alignof(skl_envelope)) ||
        misaligned(out_offsets, sizeof(uint32_t)) || misaligned(out_bones, sizeof(uint32_t)) ||
        misaligned(out_weights, sizeof(float)) || misaligned(out_count, _Alignof(size_t)))
        return SKL_ERR_ALIGNMENT;
    int32_t rc = check_floats(positions, 3 * n_vertices, -SKL_MAX_ABS_VALUE, SKL_MAX_ABS_VALUE);
    if (rc != SKL_OK) return rc;
    double pre[12];
    if (to_armature) {
        if ((rc = check_floats(to_armature, 12, -SKL_MAX_ABS_VALUE, SKL_MAX_ABS_VALUE)) != SKL_OK) return rc;
        load34(pre, to_armature);
    }
    size_t n_in = 0;
    if (offsets) {
        if (offsets[0] != 0) return SKL_ERR_OFFSETS;
        for (size_t v = 0; v < n_vertices; v++)
            if (offsets[v + 1] < offsets[v]) return SKL_ERR_OFFSETS;
        n_in = offsets[n_vertices];
        if (n_in && (!bone_indices || !weights)) return SKL_ERR_NULL_ARGUMENT;
        for (size_t j = 0; j < n_in; j++)
            if (bone_indices[j] >= n_bones) return SKL_ERR_BONE_INDEX;
        if ((rc = check_floats(weights, n_in, 0.0f, SKL_MAX_ABS_VALUE)) != SKL_OK) return rc;
    }
    uint32_t *seen = calloc(n_bones, sizeof *seen);
    int32_t *env_of = malloc(n_bones * sizeof *env_of);
    if (!seen || !env_of) {
        free(seen);
        free(env_of);
        return SKL_ERR_OUT_OF_MEMORY;
    }
    rc = check_envelopes(envelopes, n_envelopes, n_bones, seen);
    for (size_t b = 0; b < n_bones; b++) env_of[b] = -1;
    for (size_t i = 0; i < n_envelopes && rc == SKL_OK; i++) env_of[envelopes[i].bone] = (int32_t)i;
    free(seen);
    if (rc != SKL_OK) {
        free(env_of);
        return rc;
    }
    /* Two passes over the vertices: count (and check the room), then write, so that an error writes nothing. */
    size_t total = 0;
    const int passes = fill ? 2 : 1;
    for (int pass = 0; pass < passes; pass++) {
        size_t k = 0;
        for (size_t v = 0; v < n_vertices; v++) {
            if (pass == 1) out_offsets[v] = (uint32_t)k;
            float p[3];
            const float *pv = positions + 3 * v;
            if (to_armature) {
                double o[3];
                apply34(o, pre, pv[0], pv[1], pv[2]);
                for (size_t c = 0; c < 3; c++) p[c] = (float)o[c];
            } else {
                p[0] = pv[0];
                p[1] = pv[1];
                p[2] = pv[2];
            }
            const size_t lo = offsets ? offsets[v] : 0, hi = offsets ? offsets[v + 1] : 0;
            if (hi > lo) {
                /* a vertex with a group of a deform bone: its groups, each scaled by the bone's envelope factor
                 * when the bone multiplies (zero weights stay: they keep the envelopes off this vertex) */
                for (size_t j = lo; j < hi; j++) {
                    float w = weights[j];
                    const int32_t e = env_of[bone_indices[j]];
                    if (e >= 0 && (envelopes[e].flags & SKL_ENVELOPE_MULTIPLY)) w *= envelope_factor(p, envelopes + e);
                    if (pass == 1) {
                        out_bones[k] = bone_indices[j];
                        out_weights[k] = w;
                    }
                    k++;
                }
            } else if (use_envelopes) {
                for (size_t i = 0; i < n_envelopes; i++) {
                    const skl_envelope *e = envelopes + i;
                    if (!(e->flags & SKL_ENVELOPE_DEFORM)) continue;
                    const float f = envelope_factor(p, e) * e->weight;
                    if (!(f > 0.0f)) continue;
                    if (pass == 1) {
                        out_bones[k] = e->bone;
                        out_weights[k] = f;
                    }
                    k++;
                }
            }
            if (k > (size_t)UINT32_MAX) {
                free(env_of);
                return SKL_ERR_INVALID_SIZE;
            }
        }
        if (pass == 0) {
            total = k;
            if (fill && total > capacity) {
                free(env_of);
                return SKL_ERR_INVALID_SIZE;
            }
        } else {
            out_offsets[n_vertices] = (uint32_t)k;
        }
    }
    free(env_of);
    *out_count = total;
    return SKL_OK;
}
