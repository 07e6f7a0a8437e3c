/* kernels_avx512.c - AVX-512 LBS, DQS (rigid and scaled), BLEND and COR on shared-bone blocks (blocks.c): 16 vertices a block, one a lane.
 * Each entry (a bone of the block) costs one 16-wide FMA for each of the 12 matrix entries (LBS) or 8 dual-quaternion
 * floats (DQS), with the bone's value broadcast straight from the per-call table; then the whole block is
 * transformed as structure of arrays. Chunks the bind left in the slot layout go to the AVX2 kernels, so this file
 * only adds a faster path. As in kernels_avx2.c only these functions carry the target attribute. Fixed-count loops
 * are unrolled by pragma: GCC -O2 otherwise keeps the accumulator arrays on the stack (measured 4x slower). */
#include "internal.h"
#if SKL_X86_64 /* the whole file: x86-64 only (platform.h) */

#include <immintrin.h>

#define AVX512 __attribute__((target("avx512f,avx512dq,avx512vl,avx512bw,avx2,fma")))
#define AVX512_INLINE static inline __attribute__((always_inline, target("avx512f,avx512dq,avx512vl,avx512bw,avx2,fma")))

/* Permutations between 16 xyz triples (3 registers, as stored) and x, y, z registers (lane l = vertex l). */
typedef struct soa_perm {
    __m512i in1[3], in2[3];   /* component c: from the first two registers, then the third */
    __m512i out1[3], out2[3]; /* register o: x with y, then z */
} soa_perm;

AVX512_INLINE __m512i idx16(const int32_t v[16]) { return _mm512_loadu_si512((const void *)v); }

AVX512_INLINE void soa_perm_init(soa_perm *p)
{
    _Pragma("GCC unroll 16") for (int c = 0; c < 3; c++) {
        int32_t a[16], b[16];
        _Pragma("GCC unroll 16") for (int i = 0; i < 16; i++) {
            const int f = 3 * i + c; /* float of component c of vertex i */
            a[i] = f < 32 ? f : 0;
            b[i] = f < 32 ? i : 16 + (f - 32);
        }
        p->in1[c] = idx16(a);
        p->in2[c] = idx16(b);
    }
    _Pragma("GCC unroll 16") for (int o = 0; o < 3; o++) {
        int32_t a[16], b[16];
        _Pragma("GCC unroll 16") for (int l = 0; l < 16; l++) {
            const int f = 16 * o + l, v = f / 3, c = f % 3;
            a[l] = c == 0 ? v : c == 1 ? 16 + v : 0;
            b[l] = c == 2 ? 16 + v : l;
        }
        p->out1[o] = idx16(a);
        p->out2[o] = idx16(b);
    }
}

/* The first n (1..16) xyz triples at src into x, y, z; masked loads, so nothing past them is read. */
AVX512_INLINE void load16(const soa_perm *p, const float *src, size_t n, __m512 xyz[3])
{
    __m512 r[3];
    _Pragma("GCC unroll 16") for (int o = 0; o < 3; o++) {
        const size_t first = 16u * (size_t)o, left = 3 * n > first ? 3 * n - first : 0;
        const __mmask16 m = (__mmask16)(left >= 16 ? 0xFFFFu : (1u << left) - 1u);
        r[o] = _mm512_maskz_loadu_ps(m, src + first);
    }
    _Pragma("GCC unroll 16") for (int c = 0; c < 3; c++)
        xyz[c] = _mm512_permutex2var_ps(_mm512_permutex2var_ps(r[0], p->in1[c], r[1]), p->in2[c], r[2]);
}

/* x, y, z of the first n (1..16) lanes to dst as xyz triples; masked stores, so nothing past them is written. */
AVX512_INLINE void store16(const soa_perm *p, float *dst, size_t n, __m512 x, __m512 y, __m512 z)
{
    _Pragma("GCC unroll 16") for (int o = 0; o < 3; o++) {
        const size_t first = 16u * (size_t)o;
        if (3 * n <= first) break;
        const size_t left = 3 * n - first;
        const __mmask16 m = (__mmask16)(left >= 16 ? 0xFFFFu : (1u << left) - 1u);
        const __m512 r = _mm512_permutex2var_ps(_mm512_permutex2var_ps(x, p->out1[o], y), p->out2[o], z);
        _mm512_mask_storeu_ps(dst + first, m, r);
    }
}

/* Unit vector or zero, as unit_or_zero8 (avx2_util.h) and the scalar store_unit. */
AVX512_INLINE __m512 unit_or_zero16(__m512 x, __m512 y, __m512 z, __m512 *oy, __m512 *oz)
{
    const __m512 tiny = _mm512_set1_ps(1e-30f), one = _mm512_set1_ps(1.0f);
    const __m512 m = _mm512_max_ps(_mm512_abs_ps(x), _mm512_max_ps(_mm512_abs_ps(y), _mm512_abs_ps(z)));
    const __mmask16 ok = _mm512_cmp_ps_mask(m, tiny, _CMP_GT_OQ);
    const __m512i e = _mm512_and_si512(_mm512_castps_si512(_mm512_max_ps(m, tiny)), _mm512_set1_epi32(0x7F800000));
    const __m512 s = _mm512_castsi512_ps(_mm512_sub_epi32(_mm512_set1_epi32(254 << 23), e));
    x = _mm512_mul_ps(x, s);
    y = _mm512_mul_ps(y, s);
    z = _mm512_mul_ps(z, s);
    const __m512 l2 = _mm512_fmadd_ps(z, z, _mm512_fmadd_ps(y, y, _mm512_mul_ps(x, x)));
    const __m512 il = _mm512_maskz_div_ps(ok, one, _mm512_sqrt_ps(l2));
    *oy = _mm512_mul_ps(y, il);
    *oz = _mm512_mul_ps(z, il);
    return _mm512_mul_ps(x, il);
}

/* One block's weights, entries and vertex range. */
typedef struct block_ref {
    const skl_block *B;
    const skl_block_entry *E;
    const float *W; /* 16 a entry */
    size_t v;       /* first vertex */
    size_t n;       /* lanes in use (1..16) */
} block_ref;

/* acc[e] += w * T[e] for e < n, T[e] broadcast from memory (one FMA with an embedded broadcast each). A macro, so
 * that n is a constant where the loop is unrolled: as an inline function taking n, the unrolled loop kept its
 * exit tests and BLEND measured 10-20% slower. */
#define FMA_ROW(acc, n, w, T)                                                                                      \
    do {                                                                                                           \
        const __m512 w_ = (w);                                                                                     \
        _Pragma("GCC unroll 16") for (int e_ = 0; e_ < (n); e_++)                                                  \
            (acc)[e_] = _mm512_fmadd_ps(w_, _mm512_set1_ps((T)[e_]), (acc)[e_]);                                   \
    } while (0)

/* The LBS columns of table M (4 columns of 4 floats) into m (4 columns of 3). */
AVX512_INLINE void fma_columns(__m512 m[12], const __m512 w, const float *M)
{
    _Pragma("GCC unroll 16") for (int col = 0; col < 4; col++)
        _Pragma("GCC unroll 16") for (int row = 0; row < 3; row++)
            m[3 * col + row] = _mm512_fmadd_ps(w, _mm512_set1_ps(M[4 * col + row]), m[3 * col + row]);
}

/* LBS: the blended 3x4 matrix of each lane. m[0..2] column 0 xyz, m[3..5] column 1, m[6..8] column 2, m[9..11]
 * translation. One FMA an entry and matrix value, the value broadcast from the per-call table. */
AVX512_INLINE void lbs_blend(const skl_kernel_args *a, const block_ref *r, __m512 m[12])
{
    _Pragma("GCC unroll 16") for (int e = 0; e < 12; e++) m[e] = _mm512_setzero_ps();
    for (size_t u = 0; u < r->B->n; u++) {
        const float *M = a->mats + SKL_MAT_FLOATS * r->E[u].bone;
        fma_columns(m, _mm512_load_ps(r->W + SKL_BLOCK * u), M);
    }
}

AVX512_INLINE void lbs_point(const __m512 m[12], const __m512 p[3], __m512 o[3])
{
    _Pragma("GCC unroll 16") for (int row = 0; row < 3; row++)
        o[row] = _mm512_fmadd_ps(m[row], p[0],
                                 _mm512_fmadd_ps(m[3 + row], p[1], _mm512_fmadd_ps(m[6 + row], p[2], m[9 + row])));
}

/* cof(A) n = n.x (a1 x a2) + n.y (a2 x a0) + n.z (a0 x a1), a0 a1 a2 the columns m[0..2], m[3..5], m[6..8]. */
AVX512_INLINE void cofactor_normal(const __m512 m[9], const __m512 nn[3], __m512 r[3])
{
    const __m512 *a0 = m, *a1 = m + 3, *a2 = m + 6;
    _Pragma("GCC unroll 16") for (int i = 0; i < 3; i++) {
        const int j = (i + 1) % 3, k = (i + 2) % 3;
        const __m512 c12 = _mm512_fmsub_ps(a1[j], a2[k], _mm512_mul_ps(a1[k], a2[j]));
        const __m512 c20 = _mm512_fmsub_ps(a2[j], a0[k], _mm512_mul_ps(a2[k], a0[j]));
        const __m512 c01 = _mm512_fmsub_ps(a0[j], a1[k], _mm512_mul_ps(a0[k], a1[j]));
        r[i] = _mm512_fmadd_ps(nn[0], c12, _mm512_fmadd_ps(nn[1], c20, _mm512_mul_ps(nn[2], c01)));
    }
}

/* LBS's normal: the cofactor normal, unit or zero. */
AVX512_INLINE void lbs_normal(const __m512 m[12], const __m512 nn[3], __m512 o[3])
{
    __m512 r[3];
    cofactor_normal(m, nn, r);
    o[0] = unit_or_zero16(r[0], r[1], r[2], &o[1], &o[2]);
}

/* Blocks whose vertices have different strongest bones sign each entry per lane: q0 is each lane's strongest bone's
 * real part (from the unsigned table), and an entry's weight flips where its real part's dot with q0 is negative,
 * the dot summed (0+2)+(1+3) as skl_pose_pairs and the other kernels do. */
AVX512_INLINE void strongest_real(const skl_kernel_args *a, const block_ref *r, __m512 q0[4])
{
    _Pragma("GCC unroll 16") for (int e = 0; e < 4; e++) q0[e] = _mm512_setzero_ps();
    for (size_t u = 0; u < r->B->n; u++) {
        if (!r->E[u].strong) continue;
        const float *D = a->dqs + SKL_DQ_FLOATS * r->E[u].bone;
        _Pragma("GCC unroll 16") for (int e = 0; e < 4; e++)
            q0[e] = _mm512_mask_mov_ps(q0[e], r->E[u].strong, _mm512_set1_ps(D[e]));
    }
}

AVX512_INLINE __m512 signed_weight(const float *D, const __m512 q0[4], __m512 w)
{
    const __m512 dot = _mm512_add_ps(
        _mm512_add_ps(_mm512_mul_ps(_mm512_set1_ps(D[0]), q0[0]), _mm512_mul_ps(_mm512_set1_ps(D[2]), q0[2])),
        _mm512_add_ps(_mm512_mul_ps(_mm512_set1_ps(D[1]), q0[1]), _mm512_mul_ps(_mm512_set1_ps(D[3]), q0[3])));
    return _mm512_mask_xor_ps(w, _mm512_cmp_ps_mask(dot, _mm512_setzero_ps(), _CMP_LT_OQ), w, _mm512_set1_ps(-0.0f));
}

/* DQS: the blended dual quaternion of each lane (acc: real w x y z, dual w x y z), each entry signed against the
 * lane's strongest bone, or by Blender's rule where neg is given (skl_sign_block_masks: the lanes to negate). */
AVX512_INLINE void dq_blend(const skl_kernel_args *a, const block_ref *r, __m512 acc[8], const uint16_t *neg)
{
    const __m512 zero = _mm512_setzero_ps();
    _Pragma("GCC unroll 16") for (int e = 0; e < 8; e++) acc[e] = zero;
    const skl_block_entry *E = r->E;
    if (neg) {
        const __m512 sign = _mm512_set1_ps(-0.0f);
        for (size_t u = 0; u < r->B->n; u++) {
            const float *D = a->dqs + SKL_DQ_FLOATS * E[u].bone;
            const __m512 w0 = _mm512_load_ps(r->W + SKL_BLOCK * u);
            FMA_ROW(acc, 8, _mm512_mask_xor_ps(w0, (__mmask16)neg[u], w0, sign), D);
        }
        return;
    }
    if (r->B->uniform) {
        /* one strongest bone for all lanes: each entry's pair is already signed against it */
        for (size_t u = 0; u < r->B->n; u++) {
            const float *D = a->pair_dqs + SKL_DQ_FLOATS * E[u].pair;
            FMA_ROW(acc, 8, _mm512_load_ps(r->W + SKL_BLOCK * u), D);
        }
        return;
    }
    __m512 q0[4];
    strongest_real(a, r, q0);
    for (size_t u = 0; u < r->B->n; u++) {
        const float *D = a->dqs + SKL_DQ_FLOATS * E[u].bone;
        const __m512 w0 = _mm512_load_ps(r->W + SKL_BLOCK * u);
        FMA_ROW(acc, 8, signed_weight(D, q0, w0), D);
    }
}

/* COR: LBS's matrix (m, as lbs_blend) and the rotation quaternion (q[0..3], signed as DQS) of each lane; uniform
 * blocks read both from the COR pair table (skl_pose_cor_pairs). */
AVX512_INLINE void cor_blend(const skl_kernel_args *a, const block_ref *r, __m512 m[12], __m512 q[4])
{
    const __m512 zero = _mm512_setzero_ps();
    _Pragma("GCC unroll 16") for (int e = 0; e < 12; e++) m[e] = zero;
    _Pragma("GCC unroll 16") for (int e = 0; e < 4; e++) q[e] = zero;
    const skl_block_entry *E = r->E;
    if (r->B->uniform) {
        for (size_t u = 0; u < r->B->n; u++) {
            const float *T = a->pair_dqs + SKL_COR_PAIR_FLOATS * E[u].pair;
            const __m512 w = _mm512_load_ps(r->W + SKL_BLOCK * u);
            FMA_ROW(q, 4, w, T);
            FMA_ROW(m, 12, w, T + 4); /* packed xyz columns */
        }
        return;
    }
    __m512 q0[4];
    strongest_real(a, r, q0);
    for (size_t u = 0; u < r->B->n; u++) {
        const float *D = a->dqs + SKL_DQ_FLOATS * E[u].bone, *M = a->mats + SKL_MAT_FLOATS * E[u].bone;
        const __m512 w0 = _mm512_load_ps(r->W + SKL_BLOCK * u);
        FMA_ROW(q, 4, signed_weight(D, q0, w0), D);
        fma_columns(m, w0, M);
    }
}

/* Scaled DQS (Blender's scale split, as kernels_avx2.c): each lane's signed real part R and the affine map G of its
 * dual part, dual = G [p; 1] (G[4 col + e], 4 columns of w x y z), from the scaled pair table (uniform blocks) or the
 * per-bone rows signed per lane. */
AVX512_INLINE void scaled_blend(const skl_kernel_args *a, const block_ref *r, __m512 R[4], __m512 G[16])
{
    const __m512 zero = _mm512_setzero_ps();
    _Pragma("GCC unroll 16") for (int e = 0; e < 4; e++) R[e] = zero;
    _Pragma("GCC unroll 16") for (int e = 0; e < 16; e++) G[e] = zero;
    const skl_block_entry *E = r->E;
    if (r->B->uniform) {
        for (size_t u = 0; u < r->B->n; u++) {
            const float *T = a->pair_dqs + SKL_PAIR_SCALED_FLOATS * E[u].pair;
            const __m512 w = _mm512_load_ps(r->W + SKL_BLOCK * u);
            FMA_ROW(R, 4, w, T);
            FMA_ROW(G, 16, w, T + 4);
        }
        return;
    }
    __m512 q0[4];
    strongest_real(a, r, q0);
    for (size_t u = 0; u < r->B->n; u++) {
        const float *D = a->dqs + SKL_DQ_FLOATS * E[u].bone, *T = a->bone_scaled + SKL_PAIR_SCALED_FLOATS * E[u].bone;
        const __m512 w0 = _mm512_load_ps(r->W + SKL_BLOCK * u);
        const __m512 w = signed_weight(D, q0, w0);
        FMA_ROW(R, 4, w, T);
        FMA_ROW(G, 16, w, T + 4);
    }
}

/* Scaled DQS normals: the blended scale matrix's 3x3 (S[3 col + e]), weights unsigned, from the per-bone rows. */
AVX512_INLINE void scale_blend(const skl_kernel_args *a, const block_ref *r, __m512 S[9])
{
    _Pragma("GCC unroll 16") for (int e = 0; e < 9; e++) S[e] = _mm512_setzero_ps();
    for (size_t u = 0; u < r->B->n; u++) {
        const float *T = a->bone_scaled + SKL_PAIR_SCALED_FLOATS * r->E[u].bone + 20;
        const __m512 w = _mm512_load_ps(r->W + SKL_BLOCK * u);
        _Pragma("GCC unroll 16") for (int col = 0; col < 3; col++) FMA_ROW(S + 3 * col, 3, w, T + 4 * col);
    }
}

/* 2 / |real|^2 of the blend: the normalisation the formulas below fold in. */
AVX512_INLINE __m512 dq_inv2(const __m512 q[4])
{
    const __m512 l2 =
        _mm512_fmadd_ps(q[3], q[3], _mm512_fmadd_ps(q[2], q[2], _mm512_fmadd_ps(q[1], q[1], _mm512_mul_ps(q[0], q[0]))));
    return _mm512_div_ps(_mm512_set1_ps(2.0f), _mm512_max_ps(l2, _mm512_set1_ps(1e-30f)));
}

/* p' = p + inv2 (v x u + w e_v - e_w v), u = v x p + w p + e_v (as kernels_avx2.c) */
AVX512_INLINE void dq_point(const __m512 q[8], __m512 inv2, const __m512 p[3], __m512 o[3])
{
    const __m512 W = q[0], X = q[1], Y = q[2], Z = q[3], EW = q[4], EX = q[5], EY = q[6], EZ = q[7];
    const __m512 px = p[0], py = p[1], pz = p[2];
    const __m512 ux = _mm512_add_ps(_mm512_fmadd_ps(W, px, _mm512_fmsub_ps(Y, pz, _mm512_mul_ps(Z, py))), EX);
    const __m512 uy = _mm512_add_ps(_mm512_fmadd_ps(W, py, _mm512_fmsub_ps(Z, px, _mm512_mul_ps(X, pz))), EY);
    const __m512 uz = _mm512_add_ps(_mm512_fmadd_ps(W, pz, _mm512_fmsub_ps(X, py, _mm512_mul_ps(Y, px))), EZ);
    const __m512 rx = _mm512_fmsub_ps(W, EX, _mm512_fmsub_ps(EW, X, _mm512_fmsub_ps(Y, uz, _mm512_mul_ps(Z, uy))));
    const __m512 ry = _mm512_fmsub_ps(W, EY, _mm512_fmsub_ps(EW, Y, _mm512_fmsub_ps(Z, ux, _mm512_mul_ps(X, uz))));
    const __m512 rz = _mm512_fmsub_ps(W, EZ, _mm512_fmsub_ps(EW, Z, _mm512_fmsub_ps(X, uy, _mm512_mul_ps(Y, ux))));
    o[0] = _mm512_fmadd_ps(inv2, rx, px);
    o[1] = _mm512_fmadd_ps(inv2, ry, py);
    o[2] = _mm512_fmadd_ps(inv2, rz, pz);
}

/* n' = n + inv2 v x (v x n + w n): the blended rotation (q[0..3]) */
AVX512_INLINE void dq_normal(const __m512 q[4], __m512 inv2, const __m512 nn[3], __m512 o[3])
{
    const __m512 W = q[0], X = q[1], Y = q[2], Z = q[3];
    const __m512 nx = nn[0], ny = nn[1], nz = nn[2];
    const __m512 tx = _mm512_fmadd_ps(W, nx, _mm512_fmsub_ps(Y, nz, _mm512_mul_ps(Z, ny)));
    const __m512 ty = _mm512_fmadd_ps(W, ny, _mm512_fmsub_ps(Z, nx, _mm512_mul_ps(X, nz)));
    const __m512 tz = _mm512_fmadd_ps(W, nz, _mm512_fmsub_ps(X, ny, _mm512_mul_ps(Y, nx)));
    o[0] = _mm512_fmadd_ps(inv2, _mm512_fmsub_ps(Y, tz, _mm512_mul_ps(Z, ty)), nx);
    o[1] = _mm512_fmadd_ps(inv2, _mm512_fmsub_ps(Z, tx, _mm512_mul_ps(X, tz)), ny);
    o[2] = _mm512_fmadd_ps(inv2, _mm512_fmsub_ps(X, ty, _mm512_mul_ps(Y, tx)), nz);
}

/* 8 bytes at p and 8 at q, as 16. */
AVX512_INLINE __m128i bytes16(const uint8_t *p, const uint8_t *q)
{
    return _mm_unpacklo_epi64(_mm_loadl_epi64((const __m128i *)(const void *)p),
                              _mm_loadl_epi64((const __m128i *)(const void *)q));
}

/* Blender's sign rule for the n lanes of a block (vertices g.. of chunk c), 16 vertices at once: skl_sign_blender's
 * running sums, one a lane, with the same float operations in the same order (so the same choices), each lane's r-th
 * influence in the caller's order looked up in registers: its weight selected among the lane's slots (bind->order),
 * its real part permuted from the block's entries (bind->ord_entry; blocks of up to 16 entries, else the scalar
 * helper). Out: neg[u] bit l where entry u is negated for lane l. */
AVX512_INLINE void block_signs(const skl_kernel_args *a, size_t c, size_t g, size_t n, const block_ref *r, uint16_t *neg)
{
    const skl_bind *b = a->bind;
    const size_t k = b->chunk_k[c], m = r->B->n;
    if (m > 16 || !b->ord_entry) {
        skl_sign_block_masks(b, a->dqs, c, g, n, r->E, m, neg);
        return;
    }
    /* the entries' real parts, lane u = entry u: 16 rows of 4 floats (4 a register, no store to forward), transposed */
    __m512 R4[4];
    _Pragma("GCC unroll 4") for (int q = 0; q < 4; q++) {
        const float *D[4];
        _Pragma("GCC unroll 4") for (int i = 0; i < 4; i++) {
            const size_t u = 4 * (size_t)q + (size_t)i;
            D[i] = a->dqs + SKL_DQ_FLOATS * r->E[u < m ? u : 0].bone;
        }
        const __m256 lo = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_load_ps(D[0])), _mm_load_ps(D[1]), 1);
        const __m256 hi = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_load_ps(D[2])), _mm_load_ps(D[3]), 1);
        R4[q] = _mm512_insertf32x8(_mm512_castps256_ps512(lo), hi, 1);
    }
    __m512 EC[4];
    {
        const __m512 r0 = R4[0], r1 = R4[1], r2 = R4[2], r3 = R4[3];
        _Pragma("GCC unroll 4") for (int e = 0; e < 4; e++) {
            int32_t i1[16], i2[16];
            _Pragma("GCC unroll 16") for (int u = 0; u < 16; u++) {
                i1[u] = 4 * (u & 7) + e;            /* entries 0-7 from r0:r1, 8-15 from r2:r3 */
                i2[u] = u < 8 ? u : 16 + u;
            }
            const __m512 lo = _mm512_permutex2var_ps(r0, idx16(i1), r1), hi = _mm512_permutex2var_ps(r2, idx16(i1), r3);
            EC[e] = _mm512_permutex2var_ps(lo, idx16(i2), hi);
        }
    }
    /* lanes 0-7 and 8-15 are two slot groups of the chunk: slot j of lane l at base[l / 8] + 8 j + l % 8 (a block of
     * up to 8 lanes, the chunk's last, has one group: lanes 8-15 read it again, and are masked off) */
    const size_t base0 = b->chunk_base[c] + skl_slot(g, 0, k), base1 = n > 8 ? base0 + 8 * k : base0;
    const float *w0 = b->weights + base0, *w1 = b->weights + base1;
    const __mmask16 valid = (__mmask16)(n >= 16 ? 0xFFFFu : (1u << n) - 1u);
    const __m512 zero = _mm512_setzero_ps(), sign = _mm512_set1_ps(-0.0f);
    const __m512i one = _mm512_set1_epi32(1);
    __m512 W[SKL_MAX_INFLUENCES], S[4];
    for (size_t j = 0; j < k; j++)
        W[j] = _mm512_insertf32x8(_mm512_castps256_ps512(_mm256_load_ps(w0 + 8 * j)), _mm256_load_ps(w1 + 8 * j), 1);
    __m512i nb = _mm512_setzero_si512(); /* bit u: entry u negated */
    for (size_t rr = 0; rr < k; rr++) {
        const __m512i jr = _mm512_cvtepu8_epi32(bytes16(b->order + base0 + 8 * rr, b->order + base1 + 8 * rr));
        const __m512i er = _mm512_cvtepu8_epi32(bytes16(b->ord_entry + base0 + 8 * rr, b->ord_entry + base1 + 8 * rr));
        __m512 wt = W[0];
        __m512i jv = _mm512_setzero_si512();
        for (size_t j = 1; j < k; j++) {
            jv = _mm512_add_epi32(jv, one);
            wt = _mm512_mask_mov_ps(wt, _mm512_cmpeq_epi32_mask(jr, jv), W[j]);
        }
        __m512 D[4];
        _Pragma("GCC unroll 4") for (int e = 0; e < 4; e++) D[e] = _mm512_permutexvar_ps(er, EC[e]);
        if (rr == 0) { /* the first influence meets a zero sum: never negated */
            _Pragma("GCC unroll 4") for (int e = 0; e < 4; e++) S[e] = _mm512_mul_ps(wt, D[e]);
            continue;
        }
        /* dot with the running sum: ((D0 s0 + D1 s1) + D2 s2) + D3 s3 */
        const __m512 d01 = _mm512_add_ps(_mm512_mul_ps(D[0], S[0]), _mm512_mul_ps(D[1], S[1]));
        const __m512 d = _mm512_add_ps(_mm512_add_ps(d01, _mm512_mul_ps(D[2], S[2])), _mm512_mul_ps(D[3], S[3]));
        const __mmask16 live = _mm512_cmp_ps_mask(wt, zero, _CMP_GT_OQ) & valid;
        const __mmask16 flip = _mm512_cmp_ps_mask(d, zero, _CMP_LT_OQ) & live;
        nb = _mm512_mask_or_epi32(nb, flip, nb, _mm512_sllv_epi32(one, er));
        if (rr + 1 == k) break;
        /* a slot without weight adds ws D = +-0, which leaves a sum as it is (a sum that starts at +0 never becomes
         * -0), as the scalar helper's skip does */
        const __m512 ws = _mm512_mask_xor_ps(wt, flip, wt, sign);
        _Pragma("GCC unroll 4") for (int e = 0; e < 4; e++) S[e] = _mm512_add_ps(S[e], _mm512_mul_ps(ws, D[e]));
    }
    __m512i bit = one;
    for (size_t u = 0; u < m; u++) {
        neg[u] = (uint16_t)_mm512_test_epi32_mask(nb, bit);
        bit = _mm512_slli_epi32(bit, 1);
    }
}

enum { M_LBS, M_DQS, M_BLEND, M_COR, M_DQS_SCALED };

/* BLEND: the block's class from the bind (0: every factor 0, 1: every factor 1, 2: mixed), and for a mixed block
 * each lane's factor, so pure blocks read no factors. */
AVX512_INLINE __m512 blend_factors(const skl_bind *b, const block_ref *r, size_t blk, int *part)
{
    *part = b->blend_block[blk];
    if (*part != 2) return _mm512_setzero_ps();
    const __mmask16 used = (__mmask16)(r->n >= 16 ? 0xFFFFu : (1u << r->n) - 1u);
    return b->blend ? _mm512_maskz_loadu_ps(used, b->blend + r->v) : _mm512_set1_ps(b->blend_factor);
}

/* One block by one method, known at compile time where this is inlined (M_BLEND here means the mixed case). */
AVX512_INLINE void one_block(const skl_kernel_args *a, const soa_perm *P, const block_ref *r, const int method,
                             const int with_normals, const __m512 f, const uint16_t *neg)
{
    const skl_bind *b = a->bind;
    float *op = a->out_pos + 3 * r->v, *on = with_normals ? a->out_nrm + 3 * r->v : NULL;
    __m512 p[3], nn[3];
    load16(P, b->rest_pos + 3 * r->v, r->n, p);
    if (with_normals) load16(P, b->rest_nrm + 3 * r->v, r->n, nn);
    if (method == M_COR) {
        /* R(q) (p - c) + A c, normals R(q) n (as kernels_cor_avx2.c) */
        __m512 m[12], q[4], ctr[3], x[3], xr[3], ac[3];
        cor_blend(a, r, m, q);
        const __m512 inv2 = dq_inv2(q);
        load16(P, b->cor_centers + 3 * r->v, r->n, ctr);
        _Pragma("GCC unroll 16") for (int e = 0; e < 3; e++) x[e] = _mm512_sub_ps(p[e], ctr[e]);
        dq_normal(q, inv2, x, xr);
        lbs_point(m, ctr, ac);
        store16(P, op, r->n, _mm512_add_ps(xr[0], ac[0]), _mm512_add_ps(xr[1], ac[1]), _mm512_add_ps(xr[2], ac[2]));
        if (with_normals) {
            __m512 rn[3];
            dq_normal(q, inv2, nn, rn);
            store16(P, on, r->n, rn[0], rn[1], rn[2]);
        }
    } else if (method == M_DQS_SCALED) {
        __m512 q[8], G[16], o[3];
        scaled_blend(a, r, q, G);
        _Pragma("GCC unroll 16") for (int e = 0; e < 4; e++)
            q[4 + e] = _mm512_fmadd_ps(G[e], p[0], _mm512_fmadd_ps(G[4 + e], p[1], _mm512_fmadd_ps(G[8 + e], p[2], G[12 + e])));
        const __m512 inv2 = dq_inv2(q);
        dq_point(q, inv2, p, o);
        store16(P, op, r->n, o[0], o[1], o[2]);
        if (with_normals) {
            /* cof(S) n, rotated, unit */
            __m512 S[9], c[3];
            scale_blend(a, r, S);
            cofactor_normal(S, nn, c);
            dq_normal(q, inv2, c, o);
            o[0] = unit_or_zero16(o[0], o[1], o[2], &o[1], &o[2]);
            store16(P, on, r->n, o[0], o[1], o[2]);
        }
    } else if (method == M_LBS) {
        __m512 m[12], o[3];
        lbs_blend(a, r, m);
        lbs_point(m, p, o);
        store16(P, op, r->n, o[0], o[1], o[2]);
        if (with_normals) {
            lbs_normal(m, nn, o);
            store16(P, on, r->n, o[0], o[1], o[2]);
        }
    } else if (method == M_DQS) {
        __m512 q[8], o[3];
        dq_blend(a, r, q, neg);
        const __m512 inv2 = dq_inv2(q);
        dq_point(q, inv2, p, o);
        store16(P, op, r->n, o[0], o[1], o[2]);
        if (with_normals) {
            dq_normal(q, inv2, nn, o);
            store16(P, on, r->n, o[0], o[1], o[2]);
        }
    } else {
        /* f DQS + (1 - f) LBS, as kernels_blend_avx2.c; the mixed normal made unit again. Two passes over the
         * entries: one pass holding 12 + 8 accumulators and the strongest real parts measured 2x slower (spills). */
        __m512 m[12], q[8], lp[3], dp[3], o[3];
        lbs_blend(a, r, m);
        lbs_point(m, p, lp);
        dq_blend(a, r, q, neg);
        const __m512 inv2 = dq_inv2(q);
        dq_point(q, inv2, p, dp);
        const __m512 gf = _mm512_sub_ps(_mm512_set1_ps(1.0f), f);
        _Pragma("GCC unroll 16") for (int e = 0; e < 3; e++) o[e] = _mm512_fmadd_ps(f, dp[e], _mm512_mul_ps(gf, lp[e]));
        store16(P, op, r->n, o[0], o[1], o[2]);
        if (with_normals) {
            __m512 ln[3], dn[3];
            lbs_normal(m, nn, ln);
            dq_normal(q, inv2, nn, dn);
            _Pragma("GCC unroll 16") for (int e = 0; e < 3; e++)
                o[e] = _mm512_fmadd_ps(f, dn[e], _mm512_mul_ps(gf, ln[e]));
            __m512 uy, uz;
            const __m512 ux = unit_or_zero16(o[0], o[1], o[2], &uy, &uz);
            store16(P, on, r->n, ux, uy, uz);
        }
    }
}

/* The chunks' blocks by method; chunks without blocks go to the AVX2 kernel of the same method. BLEND takes each
 * block whose factors are all 0 or all 1 through LBS's or DQS's own code. */
AVX512_INLINE void run_blocks(const skl_kernel_args *a, size_t c0, size_t c1, const int method, const int with_normals)
{
    const skl_bind *b = a->bind;
    soa_perm P;
    soa_perm_init(&P);
    for (size_t c = c0; c < c1; c++) {
        uint32_t blk = b->chunk_block ? b->chunk_block[c] : SKL_NO_BLOCK;
        /* DQS under Blender's rule: a chunk where the rules may part signs its lanes by masks, or, without blocks,
         * runs the scalar kernel, which follows the rule itself */
        /* a chunk with blocks takes the rule wherever two of its bones are marked (no exact test: the masks cost less,
         * and where the rules agree they give the strongest rule's result, bitwise) */
        const uint8_t *sus = a->sign_suspect;
        const int blender = (method == M_DQS || (method == M_BLEND && b->blend_chunk[c] != 0)) && sus &&
                            (a->sign_all || (blk != SKL_NO_BLOCK ? skl_sign_chunk_marked(b, sus, c)
                                                                 : skl_sign_chunk_differs(b, a->dqs, sus, c)));
        if (blender && blk == SKL_NO_BLOCK) {
            skl_blend_args t = {*a, NULL, NULL};
            t.base.ordered = 1;
            if (method == M_DQS) {
                (with_normals ? skl_dqs_n_scalar : skl_dqs_scalar)(&t.base, c, c + 1);
            } else { /* a is a skl_blend_args; BLEND from the scalar kernels */
                t.lbs = with_normals ? skl_lbs_n_scalar : skl_lbs_scalar;
                t.dqs = with_normals ? skl_dqs_n_scalar : skl_dqs_scalar;
                skl_blend_chunks(&t.base, c, c + 1);
            }
            continue;
        }
        if (blk == SKL_NO_BLOCK) {
            if (method == M_LBS) (with_normals ? skl_lbs_n_avx2 : skl_lbs_avx2)(a, c, c + 1);
            else if (method == M_DQS) (with_normals ? skl_dqs_n_avx2 : skl_dqs_avx2)(a, c, c + 1);
            else if (method == M_BLEND) (with_normals ? skl_blend_n_avx2 : skl_blend_avx2)(a, c, c + 1);
            else if (method == M_DQS_SCALED) (with_normals ? skl_dqs_scaled_n_avx2 : skl_dqs_scaled_avx2)(a, c, c + 1);
            else (with_normals ? skl_cor_n_avx2 : skl_cor_avx2)(a, c, c + 1);
            continue;
        }
        const size_t v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
        for (size_t g = 0; g < nv; g += SKL_BLOCK, blk++) {
            const skl_block *B = b->blocks + blk;
            const block_ref r = {B, b->entries + B->first, b->entry_w + SKL_BLOCK * (size_t)B->first, v0 + g,
                                 nv - g < SKL_BLOCK ? nv - g : SKL_BLOCK};
            const __m512 zero = _mm512_setzero_ps();
            uint16_t neg_[SKL_BLOCK * SKL_MAX_INFLUENCES];
            const uint16_t *neg = NULL;
            if (blender) {
                block_signs(a, c, g, r.n, &r, neg_);
                neg = neg_;
            }
            if (method != M_BLEND) {
                one_block(a, &P, &r, method, with_normals, zero, neg);
                continue;
            }
            int part;
            const __m512 f = blend_factors(b, &r, blk, &part);
            if (part == 0) one_block(a, &P, &r, M_LBS, with_normals, zero, NULL);
            else if (part == 1) one_block(a, &P, &r, M_DQS, with_normals, zero, neg);
            else one_block(a, &P, &r, M_BLEND, with_normals, f, neg);
        }
    }
}

AVX512 void skl_lbs_avx512(const skl_kernel_args *a, size_t c0, size_t c1) { run_blocks(a, c0, c1, M_LBS, 0); }
AVX512 void skl_lbs_n_avx512(const skl_kernel_args *a, size_t c0, size_t c1) { run_blocks(a, c0, c1, M_LBS, 1); }
AVX512 void skl_dqs_avx512(const skl_kernel_args *a, size_t c0, size_t c1) { run_blocks(a, c0, c1, M_DQS, 0); }
AVX512 void skl_dqs_n_avx512(const skl_kernel_args *a, size_t c0, size_t c1) { run_blocks(a, c0, c1, M_DQS, 1); }
AVX512 void skl_dqs_scaled_avx512(const skl_kernel_args *a, size_t c0, size_t c1)
{
    run_blocks(a, c0, c1, M_DQS_SCALED, 0);
}
AVX512 void skl_dqs_scaled_n_avx512(const skl_kernel_args *a, size_t c0, size_t c1)
{
    run_blocks(a, c0, c1, M_DQS_SCALED, 1);
}
AVX512 void skl_blend_avx512(const skl_kernel_args *a, size_t c0, size_t c1) { run_blocks(a, c0, c1, M_BLEND, 0); }
AVX512 void skl_blend_n_avx512(const skl_kernel_args *a, size_t c0, size_t c1) { run_blocks(a, c0, c1, M_BLEND, 1); }
AVX512 void skl_cor_avx512(const skl_kernel_args *a, size_t c0, size_t c1) { run_blocks(a, c0, c1, M_COR, 0); }
AVX512 void skl_cor_n_avx512(const skl_kernel_args *a, size_t c0, size_t c1) { run_blocks(a, c0, c1, M_COR, 1); }

#else
typedef int skl_iso_c_wants_a_declaration; /* in every file, even one with nothing for this CPU */
#endif
