/* kernels_blend.c - SKL_METHOD_BLEND (per-vertex mix of LBS and DQS): the generic chunk kernel and the pair table
 * of the SIMD ones (kernels_blend_avx2.c, kernels_avx512.c). The generic kernel runs the LBS and DQS kernels the
 * context already picked (SIMD, normals, scale) on each chunk, so a factor of 0 or 1 gives exactly their result, and
 * a chunk whose factors are all 0 or all 1 costs one kernel only. */
#include "internal.h"

#include <math.h>
#include <string.h>

#define ALWAYS_INLINE static inline __attribute__((always_inline))

/* Unit vector or zero (as the scalar kernels' store_unit: scaled by the largest component first). */
ALWAYS_INLINE void unit3(float *o, float x, float y, float z)
{
    const float m = fmaxf(fabsf(x), fmaxf(fabsf(y), fabsf(z)));
    if (m > 1e-30f) {
        const float r = 1.0f / m;
        x *= r;
        y *= r;
        z *= r;
        const float l = 1.0f / sqrtf(x * x + y * y + z * z);
        o[0] = x * l;
        o[1] = y * l;
        o[2] = z * l;
    } else {
        o[0] = o[1] = o[2] = 0.0f;
    }
}

void skl_blend_chunks(const skl_kernel_args *a, size_t c0, size_t c1)
{
    /* a is the first member of a skl_blend_args (see context.c) */
    const skl_blend_args *ba = (const skl_blend_args *)(const void *)a;
    const skl_bind *b = a->bind;
    for (size_t c = c0; c < c1; c++) {
        const uint8_t cls = b->blend_chunk[c];
        if (cls == 0) {
            ba->lbs(a, c, c + 1);
            continue;
        }
        if (cls == 1) {
            ba->dqs(a, c, c + 1);
            continue;
        }
        const size_t v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
        float lp[3 * SKL_CHUNK], ln[3 * SKL_CHUNK];
        /* LBS into the output, kept aside (in L1), then DQS into the output, then the mix in place */
        ba->lbs(a, c, c + 1);
        memcpy(lp, a->out_pos + 3 * v0, 3 * nv * sizeof(float));
        if (a->out_nrm) memcpy(ln, a->out_nrm + 3 * v0, 3 * nv * sizeof(float));
        ba->dqs(a, c, c + 1);
        for (size_t i = 0; i < nv; i++) {
            const float f = b->blend ? b->blend[v0 + i] : b->blend_factor, g = 1.0f - f;
            float *op = a->out_pos + 3 * (v0 + i);
            const float *l = lp + 3 * i;
            for (int r = 0; r < 3; r++) op[r] = g * l[r] + f * op[r];
            if (a->out_nrm) {
                float *on = a->out_nrm + 3 * (v0 + i);
                const float *m = ln + 3 * i;
                if (f == 0.0f) {
                    on[0] = m[0], on[1] = m[1], on[2] = m[2];
                } else if (f < 1.0f) {
                    unit3(on, g * m[0] + f * on[0], g * m[1] + f * on[1], g * m[2] + f * on[2]);
                }
            }
        }
    }
}

void skl_pose_blend_pairs(float *tab, const float *dqs, const float *mats, const struct skl_bind *bind)
{
    for (size_t p = 0; p < bind->n_pairs; p++) {
        const size_t bj = bind->pair_bones[2 * p + 1];
        const float *D = dqs + SKL_DQ_FLOATS * bj, *M = mats + SKL_MAT_FLOATS * bj;
        const float s = skl_pair_sign(dqs, bind, p);
        float *o = tab + SKL_BLEND_PAIR_FLOATS * p;
        for (int e = 0; e < 8; e++) o[e] = s * D[e];
        for (int e = 0; e < 16; e++) o[8 + e] = M[e];
    }
}
