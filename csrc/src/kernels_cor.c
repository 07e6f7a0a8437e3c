/* kernels_cor.c - SKL_METHOD_COR's portable kernel and the pair table of its SIMD kernels (kernels_cor_avx2.c,
 * kernels_avx512.c). The centres themselves are computed once a bind, in cor.c. */
#include "internal.h"

#include <math.h>

#define ALWAYS_INLINE static inline __attribute__((always_inline))

/* x + 2/|q|^2 v x (v x x + w x): the rotation of the unnormalised quaternion q = (w, v). */
ALWAYS_INLINE void rotate(float o[3], const float q[4], const float x[3], float inv2)
{
    const float w = q[0], vx = q[1], vy = q[2], vz = q[3];
    const float ux = vy * x[2] - vz * x[1] + w * x[0];
    const float uy = vz * x[0] - vx * x[2] + w * x[1];
    const float uz = vx * x[1] - vy * x[0] + w * x[2];
    o[0] = x[0] + inv2 * (vy * uz - vz * uy);
    o[1] = x[1] + inv2 * (vz * ux - vx * uz);
    o[2] = x[2] + inv2 * (vx * uy - vy * ux);
}

/* p' = R(q) (p - c) + A c: A the LBS blend of the bones' matrices, q the signed blend of their rotations. */
ALWAYS_INLINE void cor_chunks(const skl_kernel_args *a, size_t c0, size_t c1, const int with_normals)
{
    const skl_bind *b = a->bind;
    for (size_t c = c0; c < c1; c++) {
        const size_t k = b->chunk_k[c], v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
        const float *wc = b->weights + b->chunk_base[c];
        const uint16_t *bc = b->bones + b->chunk_base[c];
        const uint8_t *oc = a->ordered ? b->order + b->chunk_base[c] : NULL;
        for (size_t i = 0; i < nv; i++) {
            const float *w = wc + skl_slot(i, 0, k);
            const uint16_t *bo = bc + skl_slot(i, 0, k);
            const uint8_t *ord = oc ? oc + skl_slot(i, 0, k) : NULL;
            const uint64_t neg = ord ? skl_sign_blender(a->dqs, w, bo, ord, k) : 0;
            const float *q0 = a->dqs + SKL_DQ_FLOATS * bo[0];
            float A[16] = {0}, q[4] = {0};
            for (size_t j = 0; j < k; j++) {
                const float *M = a->mats + SKL_MAT_FLOATS * bo[8 * j];
                const float *D = a->dqs + SKL_DQ_FLOATS * bo[8 * j];
                const float wj = w[8 * j];
                for (int e = 0; e < 16; e++) A[e] += wj * M[e];
                /* Blender's rule (neg), or against the strongest with the dot in the other kernels' order */
                float s = wj;
                if (ord) s = (neg >> j) & 1u ? -wj : wj;
                else if ((D[0] * q0[0] + D[2] * q0[2]) + (D[1] * q0[1] + D[3] * q0[3]) < 0.0f) s = -wj;
                for (int e = 0; e < 4; e++) q[e] += s * D[e];
            }
            const float l2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
            const float inv2 = 2.0f / fmaxf(l2, 1e-30f); /* |q| >= the strongest weight, by the sign choice */
            const size_t v = v0 + i;
            const float *p = b->rest_pos + 3 * v, *cc = b->cor_centers + 3 * v;
            const float x[3] = {p[0] - cc[0], p[1] - cc[1], p[2] - cc[2]};
            float rx[3];
            rotate(rx, q, x, inv2);
            float *op = a->out_pos + 3 * v;
            for (int r = 0; r < 3; r++) op[r] = rx[r] + (A[r] * cc[0] + A[4 + r] * cc[1] + A[8 + r] * cc[2] + A[12 + r]);
            if (with_normals) rotate(a->out_nrm + 3 * v, q, b->rest_nrm + 3 * v, inv2);
        }
    }
}

void skl_cor_scalar(const skl_kernel_args *a, size_t c0, size_t c1) { cor_chunks(a, c0, c1, 0); }
void skl_cor_n_scalar(const skl_kernel_args *a, size_t c0, size_t c1) { cor_chunks(a, c0, c1, 1); }

void skl_pose_cor_pairs(float *tab, const float *dqs, const float *mats, const struct skl_bind *bind)
{
    for (size_t p = 0; p < bind->n_pairs; p++) {
        const size_t bj = bind->pair_bones[2 * p + 1];
        const float *D = dqs + SKL_DQ_FLOATS * bj, *M = mats + SKL_MAT_FLOATS * bj;
        const float s = skl_pair_sign(dqs, bind, p);
        float *o = tab + SKL_COR_PAIR_FLOATS * p;
        for (int e = 0; e < 4; e++) o[e] = s * D[e];
        for (int col = 0; col < 4; col++)
            for (int r = 0; r < 3; r++) o[4 + 3 * col + r] = M[4 * col + r];
    }
}
