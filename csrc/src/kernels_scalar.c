/* kernels_scalar.c - portable kernels: the reference path, and the fallback on CPUs without AVX2/FMA.
 * Each kernel deforms whole chunks [c0, c1). Variants (normals or not, scaled DQS or not) are chosen per call. */
#include "internal.h"

#include <math.h>

#define ALWAYS_INLINE static inline __attribute__((always_inline))

/* Unit vector, or zero when the input has no usable direction. Scaling by the largest component first keeps
 * the squared length away from overflow and underflow. */
ALWAYS_INLINE void store_unit(float *o, float x, float y, float z)
{
    float m = fmaxf(fabsf(x), fmaxf(fabsf(y), fabsf(z)));
    if (m > 1e-30f) {
        float r = 1.0f / m;
        x *= r;
        y *= r;
        z *= r;
        float l = 1.0f / sqrtf(x * x + y * y + z * z);
        o[0] = x * l;
        o[1] = y * l;
        o[2] = z * l;
    } else {
        o[0] = o[1] = o[2] = 0.0f;
    }
}

/* cof(A) n, A given by its columns a0 a1 a2: n.x (a1 x a2) + n.y (a2 x a0) + n.z (a0 x a1). */
ALWAYS_INLINE void cofactor_apply(float o[3], const float *a0, const float *a1, const float *a2, const float *n)
{
    float c12[3] = {a1[1] * a2[2] - a1[2] * a2[1], a1[2] * a2[0] - a1[0] * a2[2], a1[0] * a2[1] - a1[1] * a2[0]};
    float c20[3] = {a2[1] * a0[2] - a2[2] * a0[1], a2[2] * a0[0] - a2[0] * a0[2], a2[0] * a0[1] - a2[1] * a0[0]};
    float c01[3] = {a0[1] * a1[2] - a0[2] * a1[1], a0[2] * a1[0] - a0[0] * a1[2], a0[0] * a1[1] - a0[1] * a1[0]};
    for (int r = 0; r < 3; r++) o[r] = n[0] * c12[r] + n[1] * c20[r] + n[2] * c01[r];
}

ALWAYS_INLINE void lbs_chunks(const skl_kernel_args *a, size_t c0, size_t c1, const int with_normals)
{
    const skl_bind *b = a->bind;
    for (size_t c = c0; c < c1; c++) {
        const size_t k = b->chunk_k[c], v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
        const float *wc = b->weights + b->chunk_base[c];
        const uint16_t *bc = b->bones + b->chunk_base[c];
        for (size_t i = 0; i < nv; i++) {
            /* this vertex's slots are 8 apart (see skl_slot) */
            const float *w = wc + skl_slot(i, 0, k);
            const uint16_t *bo = bc + skl_slot(i, 0, k);
            float A[16] = {0};
            for (size_t j = 0; j < k; j++) {
                const float *M = a->mats + SKL_MAT_FLOATS * bo[8 * j];
                const float wj = w[8 * j];
                for (int e = 0; e < 16; e++) A[e] += wj * M[e];
            }
            const size_t v = v0 + i;
            const float *p = b->rest_pos + 3 * v;
            float *op = a->out_pos + 3 * v;
            for (int r = 0; r < 3; r++) op[r] = A[r] * p[0] + A[4 + r] * p[1] + A[8 + r] * p[2] + A[12 + r];
            if (with_normals) {
                float cn[3];
                cofactor_apply(cn, A, A + 4, A + 8, b->rest_nrm + 3 * v);
                store_unit(a->out_nrm + 3 * v, cn[0], cn[1], cn[2]);
            }
        }
    }
}

/* The signed weight of slot j: negated where Blender's rule says (neg, bit j) when ord is set, else where the slot's
 * rotation points away from the vertex's first (strongest) influence q0. Either way the blend then sums the slots in
 * their canonical order, so where the rules agree (neg equals the strongest rule's signs, or their opposite) the
 * result is bitwise the same. */
ALWAYS_INLINE float signed_weight(const float *D, const float *q0, float wj, const uint8_t *ord, uint64_t neg,
                                  size_t j)
{
    if (ord) return (neg >> j) & 1u ? -wj : wj;
    const float d = (D[0] * q0[0] + D[2] * q0[2]) + (D[1] * q0[1] + D[3] * q0[3]); /* the AVX2 kernel's order */
    return d < 0.0f ? -wj : wj;
}

/* Blend of one vertex's dual quaternions, signed by the rule (ord: this vertex's caller order, or NULL). */
ALWAYS_INLINE void dq_blend(float acc[8], const float *dqs, const float *w, const uint16_t *bo, const uint8_t *ord,
                            size_t k)
{
    const float *q0 = dqs + SKL_DQ_FLOATS * bo[0];
    const uint64_t neg = ord ? skl_sign_blender(dqs, w, bo, ord, k) : 0;
    for (int e = 0; e < 8; e++) acc[e] = 0.0f;
    for (size_t j = 0; j < k; j++) {
        const float *D = dqs + SKL_DQ_FLOATS * bo[8 * j];
        const float s = signed_weight(D, q0, w[8 * j], ord, neg, j);
        for (int e = 0; e < 8; e++) acc[e] += s * D[e];
    }
}

/* Applies the blended (not yet normalised) dual quaternion: p' = p + 2/|q|^2 (v x (v x p + w p + e_v) + w e_v -
 * e_w v), the expansion of R(q) p + 2 vec(e conj(q)) divided by |q|^2. */
ALWAYS_INLINE void dq_apply(float o[3], const float acc[8], const float *p, float inv2)
{
    const float w = acc[0], vx = acc[1], vy = acc[2], vz = acc[3];
    const float ew = acc[4], ex = acc[5], ey = acc[6], ez = acc[7];
    const float ux = vy * p[2] - vz * p[1] + w * p[0] + ex;
    const float uy = vz * p[0] - vx * p[2] + w * p[1] + ey;
    const float uz = vx * p[1] - vy * p[0] + w * p[2] + ez;
    const float rx = vy * uz - vz * uy + w * ex - ew * vx;
    const float ry = vz * ux - vx * uz + w * ey - ew * vy;
    const float rz = vx * uy - vy * ux + w * ez - ew * vz;
    o[0] = p[0] + inv2 * rx;
    o[1] = p[1] + inv2 * ry;
    o[2] = p[2] + inv2 * rz;
}

/* Rotation only: n' = n + 2/|q|^2 v x (v x n + w n). */
ALWAYS_INLINE void dq_rotate(float o[3], const float acc[8], const float *n, float inv2)
{
    const float w = acc[0], vx = acc[1], vy = acc[2], vz = acc[3];
    const float ux = vy * n[2] - vz * n[1] + w * n[0];
    const float uy = vz * n[0] - vx * n[2] + w * n[1];
    const float uz = vx * n[1] - vy * n[0] + w * n[2];
    o[0] = n[0] + inv2 * (vy * uz - vz * uy);
    o[1] = n[1] + inv2 * (vz * ux - vx * uz);
    o[2] = n[2] + inv2 * (vx * uy - vy * ux);
}

ALWAYS_INLINE float dq_inv2(const float acc[8])
{
    /* |q| >= the strongest weight (>= 1/64) by the sign choice; the floor only guards rounding. */
    const float len2 = acc[0] * acc[0] + acc[1] * acc[1] + acc[2] * acc[2] + acc[3] * acc[3];
    return 2.0f / fmaxf(len2, 1e-30f);
}

ALWAYS_INLINE void dqs_chunks(const skl_kernel_args *a, size_t c0, size_t c1, const int with_normals)
{
    const skl_bind *b = a->bind;
    for (size_t c = c0; c < c1; c++) {
        const size_t k = b->chunk_k[c], v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
        const float *wc = b->weights + b->chunk_base[c];
        const uint16_t *bc = b->bones + b->chunk_base[c];
        const uint8_t *oc = a->ordered ? b->order + b->chunk_base[c] : NULL;
        for (size_t i = 0; i < nv; i++) {
            /* this vertex's slots are 8 apart (see skl_slot) */
            const float *w = wc + skl_slot(i, 0, k);
            const uint16_t *bo = bc + skl_slot(i, 0, k);
            float acc[8];
            dq_blend(acc, a->dqs, w, bo, oc ? oc + skl_slot(i, 0, k) : NULL, k);
            const float inv2 = dq_inv2(acc);
            const size_t v = v0 + i;
            dq_apply(a->out_pos + 3 * v, acc, b->rest_pos + 3 * v, inv2);
            if (with_normals) dq_rotate(a->out_nrm + 3 * v, acc, b->rest_nrm + 3 * v, inv2);
        }
    }
}

/* DQS with Blender's scale handling: each bone's scale matrix SC moves the vertex first, and the move d = SC p - p
 * is folded into that bone's dual part (dual += 0.5 q (0, d)), so the bone maps p to R(SC p). Normals: the
 * cofactor of the blended scale matrices, then the blended rotation. */
ALWAYS_INLINE void dqs_scaled_chunks(const skl_kernel_args *a, size_t c0, size_t c1, const int with_normals)
{
    const skl_bind *b = a->bind;
    for (size_t c = c0; c < c1; c++) {
        const size_t k = b->chunk_k[c], v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
        const float *wc = b->weights + b->chunk_base[c];
        const uint16_t *bc = b->bones + b->chunk_base[c];
        const uint8_t *oc = a->ordered ? b->order + b->chunk_base[c] : NULL;
        for (size_t i = 0; i < nv; i++) {
            /* this vertex's slots are 8 apart (see skl_slot) */
            const float *w = wc + skl_slot(i, 0, k);
            const uint16_t *bo = bc + skl_slot(i, 0, k);
            const uint8_t *ord = oc ? oc + skl_slot(i, 0, k) : NULL;
            const uint64_t neg = ord ? skl_sign_blender(a->dqs, w, bo, ord, k) : 0;
            const size_t v = v0 + i;
            const float *p = b->rest_pos + 3 * v;
            const float *q0 = a->dqs + SKL_DQ_FLOATS * bo[0];
            float acc[8] = {0}, S[16] = {0};
            for (size_t j = 0; j < k; j++) {
                const float *D = a->dqs + SKL_DQ_FLOATS * bo[8 * j];
                const float *C = a->scales + SKL_MAT_FLOATS * bo[8 * j];
                float d[3];
                for (int r = 0; r < 3; r++) d[r] = C[r] * p[0] + C[4 + r] * p[1] + C[8 + r] * p[2] + C[12 + r] - p[r];
                /* 0.5 * q * (0, d) */
                const float hw = -0.5f * (D[1] * d[0] + D[2] * d[1] + D[3] * d[2]);
                const float hx = 0.5f * (D[0] * d[0] + D[2] * d[2] - D[3] * d[1]);
                const float hy = 0.5f * (D[0] * d[1] + D[3] * d[0] - D[1] * d[2]);
                const float hz = 0.5f * (D[0] * d[2] + D[1] * d[1] - D[2] * d[0]);
                const float s = signed_weight(D, q0, w[8 * j], ord, neg, j);
                for (int e = 0; e < 4; e++) acc[e] += s * D[e];
                acc[4] += s * (D[4] + hw);
                acc[5] += s * (D[5] + hx);
                acc[6] += s * (D[6] + hy);
                acc[7] += s * (D[7] + hz);
                if (with_normals)
                    for (int e = 0; e < 12; e++) S[e] += w[8 * j] * C[e];
            }
            const float inv2 = dq_inv2(acc);
            dq_apply(a->out_pos + 3 * v, acc, p, inv2);
            if (with_normals) {
                float cn[3], rn[3];
                cofactor_apply(cn, S, S + 4, S + 8, b->rest_nrm + 3 * v);
                dq_rotate(rn, acc, cn, inv2);
                store_unit(a->out_nrm + 3 * v, rn[0], rn[1], rn[2]);
            }
        }
    }
}

void skl_lbs_scalar(const skl_kernel_args *a, size_t c0, size_t c1) { lbs_chunks(a, c0, c1, 0); }
void skl_lbs_n_scalar(const skl_kernel_args *a, size_t c0, size_t c1) { lbs_chunks(a, c0, c1, 1); }
void skl_dqs_scalar(const skl_kernel_args *a, size_t c0, size_t c1) { dqs_chunks(a, c0, c1, 0); }
void skl_dqs_n_scalar(const skl_kernel_args *a, size_t c0, size_t c1) { dqs_chunks(a, c0, c1, 1); }
void skl_dqs_scaled_scalar(const skl_kernel_args *a, size_t c0, size_t c1) { dqs_scaled_chunks(a, c0, c1, 0); }
void skl_dqs_scaled_n_scalar(const skl_kernel_args *a, size_t c0, size_t c1) { dqs_scaled_chunks(a, c0, c1, 1); }
