/* kernels_neon.c - arm64 NEON LBS and DQS on the shared-bone blocks (blocks.c), the same blocks the AVX2 and AVX-512
 * kernels read: a block of 16 vertices as four quarters of 4 lanes. Per entry (one bone of the block) the bone's 4
 * table columns are loaded once and each of its values multiplies the 4 lanes' weights (vfmaq_laneq_f32), so a bone
 * costs 12 FMAs (LBS) or 8 (DQS) for 4 vertices; then the quarter is transformed as structure of arrays (vld3q /
 * vst3q). Chunks left in the slot layout, and the other methods, take the portable kernels. Advanced SIMD is part of
 * every arm64 CPU, so nothing is detected at run time. The formulas and the order of every sum are those of
 * kernels_avx2.c. */
#include "internal.h"

#if defined(__aarch64__)
#include <arm_neon.h>

#define NEON_INLINE static inline __attribute__((always_inline))

typedef struct quarter_ref {
    const skl_block *B;
    const skl_block_entry *E;
    const float *W; /* the block's weights, 16 an entry, already offset to this quarter */
    size_t v;       /* first vertex */
    size_t n;       /* lanes in use (1..4) */
    unsigned q;     /* which quarter: lanes 4q .. 4q+3 of the block */
} quarter_ref;

NEON_INLINE unsigned quarter_bits(uint16_t mask, unsigned q) { return (unsigned)(mask >> (4u * q)) & 0xFu; }

/* 4 bits to 4 lanes of all ones or zero. */
NEON_INLINE uint32x4_t lane_mask4(unsigned bits)
{
    const uint32_t b[4] = {1, 2, 4, 8};
    const uint32x4_t bit = vld1q_u32(b);
    return vtstq_u32(vdupq_n_u32(bits), bit);
}

/* xyz of the first n vertices at p (n < 4: the padded rest arrays hold whole groups of 8) */
NEON_INLINE float32x4x3_t load3(const float *p) { return vld3q_f32(p); }

NEON_INLINE void store3(float *o, float32x4_t x, float32x4_t y, float32x4_t z, size_t n)
{
    float32x4x3_t v = {{x, y, z}};
    if (n == 4) {
        vst3q_f32(o, v);
        return;
    }
    /* lane by lane: nothing past the n vertices is written */
    if (n > 0) vst3q_lane_f32(o, v, 0);
    if (n > 1) vst3q_lane_f32(o + 3, v, 1);
    if (n > 2) vst3q_lane_f32(o + 6, v, 2);
}

/* Unit vector or zero, as unit_or_zero8 (avx2_util.h): scale by the largest component's exponent, then true
 * square root and division. */
NEON_INLINE float32x4_t unit_or_zero4(float32x4_t x, float32x4_t y, float32x4_t z, float32x4_t *oy, float32x4_t *oz)
{
    const float32x4_t tiny = vdupq_n_f32(1e-30f), one = vdupq_n_f32(1.0f);
    const float32x4_t m = vmaxq_f32(vabsq_f32(x), vmaxq_f32(vabsq_f32(y), vabsq_f32(z)));
    const uint32x4_t ok = vcgtq_f32(m, tiny);
    const uint32x4_t e = vandq_u32(vreinterpretq_u32_f32(vmaxq_f32(m, tiny)), vdupq_n_u32(0x7F800000u));
    const float32x4_t s = vreinterpretq_f32_u32(vsubq_u32(vdupq_n_u32(254u << 23), e));
    x = vmulq_f32(x, s);
    y = vmulq_f32(y, s);
    z = vmulq_f32(z, s);
    const float32x4_t l2 = vfmaq_f32(vfmaq_f32(vmulq_f32(x, x), y, y), z, z);
    const float32x4_t il =
        vreinterpretq_f32_u32(vandq_u32(vreinterpretq_u32_f32(vdivq_f32(one, vsqrtq_f32(l2))), ok));
    *oy = vmulq_f32(y, il);
    *oz = vmulq_f32(z, il);
    return vmulq_f32(x, il);
}

/* LBS: m[0..2] column 0 xyz, m[3..5] column 1, m[6..8] column 2, m[9..11] translation, per lane. */
NEON_INLINE void lbs_blend4(const skl_kernel_args *a, const quarter_ref *r, float32x4_t m[12])
{
    for (int e = 0; e < 12; e++) m[e] = vdupq_n_f32(0.0f);
    for (size_t u = 0; u < r->B->n; u++) {
        if (!quarter_bits(r->E[u].lanes, r->q)) continue;
        const float *M = a->mats + SKL_MAT_FLOATS * r->E[u].bone;
        const float32x4_t w = vld1q_f32(r->W + SKL_BLOCK * u);
        const float32x4_t c0 = vld1q_f32(M), c1 = vld1q_f32(M + 4), c2 = vld1q_f32(M + 8), c3 = vld1q_f32(M + 12);
        m[0] = vfmaq_laneq_f32(m[0], w, c0, 0);
        m[1] = vfmaq_laneq_f32(m[1], w, c0, 1);
        m[2] = vfmaq_laneq_f32(m[2], w, c0, 2);
        m[3] = vfmaq_laneq_f32(m[3], w, c1, 0);
        m[4] = vfmaq_laneq_f32(m[4], w, c1, 1);
        m[5] = vfmaq_laneq_f32(m[5], w, c1, 2);
        m[6] = vfmaq_laneq_f32(m[6], w, c2, 0);
        m[7] = vfmaq_laneq_f32(m[7], w, c2, 1);
        m[8] = vfmaq_laneq_f32(m[8], w, c2, 2);
        m[9] = vfmaq_laneq_f32(m[9], w, c3, 0);
        m[10] = vfmaq_laneq_f32(m[10], w, c3, 1);
        m[11] = vfmaq_laneq_f32(m[11], w, c3, 2);
    }
}

/* acc[e] += w * D[e], e < 8 */
NEON_INLINE void fma_dq(float32x4_t acc[8], float32x4_t w, const float *D)
{
    const float32x4_t r = vld1q_f32(D), d = vld1q_f32(D + 4);
    acc[0] = vfmaq_laneq_f32(acc[0], w, r, 0);
    acc[1] = vfmaq_laneq_f32(acc[1], w, r, 1);
    acc[2] = vfmaq_laneq_f32(acc[2], w, r, 2);
    acc[3] = vfmaq_laneq_f32(acc[3], w, r, 3);
    acc[4] = vfmaq_laneq_f32(acc[4], w, d, 0);
    acc[5] = vfmaq_laneq_f32(acc[5], w, d, 1);
    acc[6] = vfmaq_laneq_f32(acc[6], w, d, 2);
    acc[7] = vfmaq_laneq_f32(acc[7], w, d, 3);
}

/* DQS: each entry signed against the lane's strongest bone (the pair table where the block shares it), the dot
 * summed (0+2)+(1+3) as the other kernels do. */
NEON_INLINE void dq_blend4(const skl_kernel_args *a, const quarter_ref *r, float32x4_t acc[8])
{
    for (int e = 0; e < 8; e++) acc[e] = vdupq_n_f32(0.0f);
    const skl_block_entry *E = r->E;
    if (r->B->uniform) {
        for (size_t u = 0; u < r->B->n; u++) {
            if (!quarter_bits(E[u].lanes, r->q)) continue;
            fma_dq(acc, vld1q_f32(r->W + SKL_BLOCK * u), a->pair_dqs + SKL_DQ_FLOATS * E[u].pair);
        }
        return;
    }
    float32x4_t q0[4];
    for (int e = 0; e < 4; e++) q0[e] = vdupq_n_f32(0.0f);
    for (size_t u = 0; u < r->B->n; u++) {
        const unsigned bits = quarter_bits(E[u].strong, r->q);
        if (!bits) continue;
        const float *D = a->dqs + SKL_DQ_FLOATS * E[u].bone;
        const uint32x4_t mk = lane_mask4(bits);
        for (int e = 0; e < 4; e++) q0[e] = vbslq_f32(mk, vdupq_n_f32(D[e]), q0[e]);
    }
    for (size_t u = 0; u < r->B->n; u++) {
        if (!quarter_bits(E[u].lanes, r->q)) continue;
        const float *D = a->dqs + SKL_DQ_FLOATS * E[u].bone;
        const float32x4_t dot = vaddq_f32(vaddq_f32(vmulq_n_f32(q0[0], D[0]), vmulq_n_f32(q0[2], D[2])),
                                          vaddq_f32(vmulq_n_f32(q0[1], D[1]), vmulq_n_f32(q0[3], D[3])));
        const uint32x4_t neg = vandq_u32(vcltq_f32(dot, vdupq_n_f32(0.0f)), vdupq_n_u32(0x80000000u));
        const float32x4_t w = vreinterpretq_f32_u32(veorq_u32(vreinterpretq_u32_f32(vld1q_f32(r->W + SKL_BLOCK * u)), neg));
        fma_dq(acc, w, D);
    }
}

/* 2 / |q|^2 of the blend's real part */
NEON_INLINE float32x4_t dq_inv2_4(const float32x4_t q[4])
{
    const float32x4_t l2 = vfmaq_f32(vfmaq_f32(vfmaq_f32(vmulq_f32(q[0], q[0]), q[1], q[1]), q[2], q[2]), q[3], q[3]);
    return vdivq_f32(vdupq_n_f32(2.0f), vmaxq_f32(l2, vdupq_n_f32(1e-30f)));
}

/* a*b - c*d, as _mm256_fmsub_ps(a, b, c * d) */
NEON_INLINE float32x4_t fmsub(float32x4_t a, float32x4_t b, float32x4_t cd) { return vnegq_f32(vfmsq_f32(cd, a, b)); }

/* x + inv2 v x (v x x + w x) (rotate8 in avx2_util.h) */
NEON_INLINE void rotate4(const float32x4_t q[4], float32x4_t inv2, float32x4_t *x, float32x4_t *y, float32x4_t *z)
{
    const float32x4_t W = q[0], X = q[1], Y = q[2], Z = q[3];
    const float32x4_t tx = vfmaq_f32(fmsub(Y, *z, vmulq_f32(Z, *y)), W, *x);
    const float32x4_t ty = vfmaq_f32(fmsub(Z, *x, vmulq_f32(X, *z)), W, *y);
    const float32x4_t tz = vfmaq_f32(fmsub(X, *y, vmulq_f32(Y, *x)), W, *z);
    *x = vfmaq_f32(*x, inv2, fmsub(Y, tz, vmulq_f32(Z, ty)));
    *y = vfmaq_f32(*y, inv2, fmsub(Z, tx, vmulq_f32(X, tz)));
    *z = vfmaq_f32(*z, inv2, fmsub(X, ty, vmulq_f32(Y, tx)));
}

/* p' = p + inv2 (v x u + w e_v - e_w v), u = v x p + w p + e_v (dq_point8 in avx2_util.h) */
NEON_INLINE void dq_point4(const float32x4_t q[8], float32x4_t inv2, float32x4_t px, float32x4_t py, float32x4_t pz,
                           float32x4_t o[3])
{
    const float32x4_t W = q[0], X = q[1], Y = q[2], Z = q[3], EW = q[4], EX = q[5], EY = q[6], EZ = q[7];
    const float32x4_t ux = vaddq_f32(vfmaq_f32(fmsub(Y, pz, vmulq_f32(Z, py)), W, px), EX);
    const float32x4_t uy = vaddq_f32(vfmaq_f32(fmsub(Z, px, vmulq_f32(X, pz)), W, py), EY);
    const float32x4_t uz = vaddq_f32(vfmaq_f32(fmsub(X, py, vmulq_f32(Y, px)), W, pz), EZ);
    const float32x4_t rx = fmsub(W, EX, fmsub(EW, X, fmsub(Y, uz, vmulq_f32(Z, uy))));
    const float32x4_t ry = fmsub(W, EY, fmsub(EW, Y, fmsub(Z, ux, vmulq_f32(X, uz))));
    const float32x4_t rz = fmsub(W, EZ, fmsub(EW, Z, fmsub(X, uy, vmulq_f32(Y, ux))));
    o[0] = vfmaq_f32(px, inv2, rx);
    o[1] = vfmaq_f32(py, inv2, ry);
    o[2] = vfmaq_f32(pz, inv2, rz);
}

enum { N_LBS, N_DQS };

NEON_INLINE void one_quarter(const skl_kernel_args *a, const quarter_ref *r, const int method, const int with_normals)
{
    const skl_bind *b = a->bind;
    const float32x4x3_t p = load3(b->rest_pos + 3 * r->v);
    if (method == N_LBS) {
        float32x4_t m[12], o[3];
        lbs_blend4(a, r, m);
        for (int row = 0; row < 3; row++)
            o[row] = vfmaq_f32(vfmaq_f32(vfmaq_f32(m[9 + row], m[6 + row], p.val[2]), m[3 + row], p.val[1]), m[row],
                               p.val[0]);
        store3(a->out_pos + 3 * r->v, o[0], o[1], o[2], r->n);
        if (with_normals) {
            const float32x4x3_t nn = load3(b->rest_nrm + 3 * r->v);
            const float32x4_t *a0 = m, *a1 = m + 3, *a2 = m + 6;
            float32x4_t c[3];
            for (int i = 0; i < 3; i++) {
                const int j = (i + 1) % 3, k = (i + 2) % 3;
                const float32x4_t c12 = fmsub(a1[j], a2[k], vmulq_f32(a1[k], a2[j]));
                const float32x4_t c20 = fmsub(a2[j], a0[k], vmulq_f32(a2[k], a0[j]));
                const float32x4_t c01 = fmsub(a0[j], a1[k], vmulq_f32(a0[k], a1[j]));
                c[i] = vfmaq_f32(vfmaq_f32(vmulq_f32(nn.val[2], c01), nn.val[1], c20), nn.val[0], c12);
            }
            float32x4_t uy, uz;
            const float32x4_t ux = unit_or_zero4(c[0], c[1], c[2], &uy, &uz);
            store3(a->out_nrm + 3 * r->v, ux, uy, uz, r->n);
        }
    } else {
        float32x4_t q[8], o[3];
        dq_blend4(a, r, q);
        const float32x4_t inv2 = dq_inv2_4(q);
        dq_point4(q, inv2, p.val[0], p.val[1], p.val[2], o);
        store3(a->out_pos + 3 * r->v, o[0], o[1], o[2], r->n);
        if (with_normals) {
            float32x4x3_t nn = load3(b->rest_nrm + 3 * r->v);
            rotate4(q, inv2, &nn.val[0], &nn.val[1], &nn.val[2]);
            store3(a->out_nrm + 3 * r->v, nn.val[0], nn.val[1], nn.val[2], r->n);
        }
    }
}

NEON_INLINE void run_blocks4(const skl_kernel_args *a, size_t c0, size_t c1, const int method, const int with_normals)
{
    const skl_bind *b = a->bind;
    for (size_t c = c0; c < c1; c++) {
        uint32_t blk = b->chunk_block ? b->chunk_block[c] : SKL_NO_BLOCK;
        if (blk == SKL_NO_BLOCK) {
            if (method == N_LBS) (with_normals ? skl_lbs_n_scalar : skl_lbs_scalar)(a, c, c + 1);
            else (with_normals ? skl_dqs_n_scalar : skl_dqs_scalar)(a, c, c + 1);
            continue;
        }
        const size_t v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
        for (size_t g = 0; g < nv; g += SKL_BLOCK, blk++) {
            const skl_block *B = b->blocks + blk;
            for (unsigned q = 0; q < 4; q++) {
                const size_t first = g + 4u * q;
                if (first >= nv) break;
                const quarter_ref r = {B, b->entries + B->first, b->entry_w + SKL_BLOCK * (size_t)B->first + 4u * q,
                                       v0 + first, nv - first < 4 ? nv - first : 4, q};
                one_quarter(a, &r, method, with_normals);
            }
        }
    }
}

void skl_lbs_neon(const skl_kernel_args *a, size_t c0, size_t c1) { run_blocks4(a, c0, c1, N_LBS, 0); }
void skl_lbs_n_neon(const skl_kernel_args *a, size_t c0, size_t c1) { run_blocks4(a, c0, c1, N_LBS, 1); }
void skl_dqs_neon(const skl_kernel_args *a, size_t c0, size_t c1) { run_blocks4(a, c0, c1, N_DQS, 0); }
void skl_dqs_n_neon(const skl_kernel_args *a, size_t c0, size_t c1) { run_blocks4(a, c0, c1, N_DQS, 1); }

#endif
