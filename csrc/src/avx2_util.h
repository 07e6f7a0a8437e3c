/* avx2_util.h - the small AVX2/FMA helpers both AVX2 kernel files use: stores of 3 floats, in-register
 * transposes, and the DQS point and rotation formulas. Only functions with the target attribute use AVX2, so the library still loads on a CPU without it. */
#ifndef SKINLAB_AVX2_UTIL_H
#define SKINLAB_AVX2_UTIL_H

#include <immintrin.h>

#define AVX2        __attribute__((target("avx2,fma")))
#define AVX2_INLINE static inline __attribute__((always_inline, target("avx2,fma")))

/* xyz of r to o; the full 16-byte store when the 4th float may be clobbered. */
AVX2_INLINE void store3(float *o, __m128 r, int full) {
    if (full) {
        _mm_storeu_ps(o, r);
    } else {
        _mm_storel_pi((__m64 *)(void *)o, r);
        _mm_store_ss(o + 2, _mm_movehl_ps(r, r));
    }
}

/* 8x8 transpose: on return r[e] lane l = input r[l] lane e. */
AVX2_INLINE void transpose8(__m256 r[8]) {
    __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
    __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
    __m256 t4 = _mm256_unpacklo_ps(r[4], r[5]), t5 = _mm256_unpackhi_ps(r[4], r[5]);
    __m256 t6 = _mm256_unpacklo_ps(r[6], r[7]), t7 = _mm256_unpackhi_ps(r[6], r[7]);
    __m256 u0 = _mm256_shuffle_ps(t0, t2, 0x44), u1 = _mm256_shuffle_ps(t0, t2, 0xEE);
    __m256 u2 = _mm256_shuffle_ps(t1, t3, 0x44), u3 = _mm256_shuffle_ps(t1, t3, 0xEE);
    __m256 u4 = _mm256_shuffle_ps(t4, t6, 0x44), u5 = _mm256_shuffle_ps(t4, t6, 0xEE);
    __m256 u6 = _mm256_shuffle_ps(t5, t7, 0x44), u7 = _mm256_shuffle_ps(t5, t7, 0xEE);
    r[0] = _mm256_permute2f128_ps(u0, u4, 0x20);
    r[1] = _mm256_permute2f128_ps(u1, u5, 0x20);
    r[2] = _mm256_permute2f128_ps(u2, u6, 0x20);
    r[3] = _mm256_permute2f128_ps(u3, u7, 0x20);
    r[4] = _mm256_permute2f128_ps(u0, u4, 0x31);
    r[5] = _mm256_permute2f128_ps(u1, u5, 0x31);
    r[6] = _mm256_permute2f128_ps(u2, u6, 0x31);
    r[7] = _mm256_permute2f128_ps(u3, u7, 0x31);
}

/* xyz of 8 consecutive vertices (24 floats, nothing read past them) into x, y, z (lane l = vertex l): per 128-bit
 * half, r0 = x0 y0 z0 x1, r1 = y1 z1 x2 y2, r2 = z2 x3 y3 z3 (vertices 4-7 in the upper half), then 5 shuffles. */
AVX2_INLINE void load_soa3(const float *p, __m256 *x, __m256 *y, __m256 *z) {
    const __m256 r0 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p)), _mm_loadu_ps(p + 12), 1);
    const __m256 r1 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p + 4)), _mm_loadu_ps(p + 16), 1);
    const __m256 r2 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p + 8)), _mm_loadu_ps(p + 20), 1);
    const __m256 yz = _mm256_shuffle_ps(r0, r1, _MM_SHUFFLE(1, 0, 2, 1)); /* y0 z0 y1 z1 */
    const __m256 xy = _mm256_shuffle_ps(r1, r2, _MM_SHUFFLE(2, 1, 3, 2)); /* x2 y2 x3 y3 */
    *x = _mm256_shuffle_ps(r0, xy, _MM_SHUFFLE(2, 0, 3, 0));
    *y = _mm256_shuffle_ps(yz, xy, _MM_SHUFFLE(3, 1, 2, 0));
    *z = _mm256_shuffle_ps(yz, r2, _MM_SHUFFLE(3, 0, 3, 1));
}

/* The first n (1..8) vertices of x, y, z to o. A whole group goes out as three 32-byte stores (the inverse of
 * load_soa3's shuffles); a shorter one vertex by vertex, in vertex order so each 16-byte store's overhang is
 * rewritten by the next, the last one stored as 3 floats. */
AVX2_INLINE void store_soa3(float *o, __m256 x, __m256 y, __m256 z, size_t n) {
    const __m256 t0 = _mm256_shuffle_ps(x, y, _MM_SHUFFLE(2, 0, 2, 0)); /* x0 x2 y0 y2 */
    const __m256 t1 = _mm256_shuffle_ps(y, z, _MM_SHUFFLE(3, 1, 3, 1)); /* y1 y3 z1 z3 */
    const __m256 t2 = _mm256_shuffle_ps(z, x, _MM_SHUFFLE(3, 1, 2, 0)); /* z0 z2 x1 x3 */
    const __m256 a0 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(2, 0, 2, 0)); /* x0 y0 z0 x1 */
    const __m256 a1 = _mm256_shuffle_ps(t1, t0, _MM_SHUFFLE(3, 1, 2, 0)); /* y1 z1 x2 y2 */
    const __m256 a2 = _mm256_shuffle_ps(t2, t1, _MM_SHUFFLE(3, 1, 3, 1)); /* z2 x3 y3 z3 */
    if (n == 8) {
        _mm256_storeu_ps(o, _mm256_permute2f128_ps(a0, a1, 0x20));
        _mm256_storeu_ps(o + 8, _mm256_permute2f128_ps(a2, a0, 0x30));
        _mm256_storeu_ps(o + 16, _mm256_permute2f128_ps(a1, a2, 0x31));
        return;
    }
    const __m256 t4 = _mm256_unpacklo_ps(x, y), t5 = _mm256_unpackhi_ps(x, y);
    const __m256 t6 = _mm256_unpacklo_ps(z, z), t7 = _mm256_unpackhi_ps(z, z);
    const __m256 r0 = _mm256_shuffle_ps(t4, t6, _MM_SHUFFLE(1, 0, 1, 0));
    const __m256 r1 = _mm256_shuffle_ps(t4, t6, _MM_SHUFFLE(3, 2, 3, 2));
    const __m256 r2 = _mm256_shuffle_ps(t5, t7, _MM_SHUFFLE(1, 0, 1, 0));
    const __m256 r3 = _mm256_shuffle_ps(t5, t7, _MM_SHUFFLE(3, 2, 3, 2));
    __m128 v[8] = {_mm256_castps256_ps128(r0),   _mm256_castps256_ps128(r1),   _mm256_castps256_ps128(r2),
                   _mm256_castps256_ps128(r3),   _mm256_extractf128_ps(r0, 1), _mm256_extractf128_ps(r1, 1),
                   _mm256_extractf128_ps(r2, 1), _mm256_extractf128_ps(r3, 1)};
    for (size_t l = 0; l < n; l++) store3(o + 3 * l, v[l], l + 1 < n);
}

/* x + inv2 v x (v x x + w x), lane-wise: the rotation by the unnormalised quaternion (W, X, Y, Z). */
AVX2_INLINE void rotate8(__m256 W, __m256 X, __m256 Y, __m256 Z, __m256 inv2, __m256 *x, __m256 *y, __m256 *z) {
    const __m256 tx = _mm256_fmadd_ps(W, *x, _mm256_fmsub_ps(Y, *z, _mm256_mul_ps(Z, *y)));
    const __m256 ty = _mm256_fmadd_ps(W, *y, _mm256_fmsub_ps(Z, *x, _mm256_mul_ps(X, *z)));
    const __m256 tz = _mm256_fmadd_ps(W, *z, _mm256_fmsub_ps(X, *y, _mm256_mul_ps(Y, *x)));
    *x = _mm256_fmadd_ps(inv2, _mm256_fmsub_ps(Y, tz, _mm256_mul_ps(Z, ty)), *x);
    *y = _mm256_fmadd_ps(inv2, _mm256_fmsub_ps(Z, tx, _mm256_mul_ps(X, tz)), *y);
    *z = _mm256_fmadd_ps(inv2, _mm256_fmsub_ps(X, ty, _mm256_mul_ps(Y, tx)), *z);
}

/* 2 / |q|^2 of an unnormalised real part: the normalisation the DQS formulas fold in. */
AVX2_INLINE __m256 dq_inv2_8(__m256 W, __m256 X, __m256 Y, __m256 Z) {
    const __m256 l2 = _mm256_fmadd_ps(Z, Z, _mm256_fmadd_ps(Y, Y, _mm256_fmadd_ps(X, X, _mm256_mul_ps(W, W))));
    return _mm256_div_ps(_mm256_set1_ps(2.0f), _mm256_max_ps(l2, _mm256_set1_ps(1e-30f)));
}

/* DQS of a point by the blended dual quaternion q = (W X Y Z | EW EX EY EZ), lane-wise:
 * p' = p + inv2 (v x u + w e_v - e_w v), u = v x p + w p + e_v. */
AVX2_INLINE void dq_point8(const __m256 q[8], __m256 inv2, __m256 px, __m256 py, __m256 pz, __m256 *ox, __m256 *oy,
                           __m256 *oz) {
    const __m256 W = q[0], X = q[1], Y = q[2], Z = q[3], EW = q[4], EX = q[5], EY = q[6], EZ = q[7];
    const __m256 ux = _mm256_add_ps(_mm256_fmadd_ps(W, px, _mm256_fmsub_ps(Y, pz, _mm256_mul_ps(Z, py))), EX);
    const __m256 uy = _mm256_add_ps(_mm256_fmadd_ps(W, py, _mm256_fmsub_ps(Z, px, _mm256_mul_ps(X, pz))), EY);
    const __m256 uz = _mm256_add_ps(_mm256_fmadd_ps(W, pz, _mm256_fmsub_ps(X, py, _mm256_mul_ps(Y, px))), EZ);
    const __m256 rx = _mm256_fmsub_ps(W, EX, _mm256_fmsub_ps(EW, X, _mm256_fmsub_ps(Y, uz, _mm256_mul_ps(Z, uy))));
    const __m256 ry = _mm256_fmsub_ps(W, EY, _mm256_fmsub_ps(EW, Y, _mm256_fmsub_ps(Z, ux, _mm256_mul_ps(X, uz))));
    const __m256 rz = _mm256_fmsub_ps(W, EZ, _mm256_fmsub_ps(EW, Z, _mm256_fmsub_ps(X, uy, _mm256_mul_ps(Y, ux))));
    *ox = _mm256_fmadd_ps(inv2, rx, px);
    *oy = _mm256_fmadd_ps(inv2, ry, py);
    *oz = _mm256_fmadd_ps(inv2, rz, pz);
}

/* Unit vector or zero, as store_unit in the scalar kernels: scale by the largest component, then normalise (true
 * division and square root, so a unit rest normal comes back unchanged). */
AVX2_INLINE __m256 unit_or_zero8(__m256 x, __m256 y, __m256 z, __m256 *oy, __m256 *oz) {
    const __m256 abs_mask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7FFFFFFF));
    const __m256 tiny = _mm256_set1_ps(1e-30f), one = _mm256_set1_ps(1.0f);
    __m256 m = _mm256_max_ps(_mm256_and_ps(x, abs_mask),
                             _mm256_max_ps(_mm256_and_ps(y, abs_mask), _mm256_and_ps(z, abs_mask)));
    __m256 ok = _mm256_cmp_ps(m, tiny, _CMP_GT_OQ);
    /* s = 2^-e with e the exponent of m: an exact scaling (no division), largest component in [1, 2) */
    const __m256i e = _mm256_and_si256(_mm256_castps_si256(_mm256_max_ps(m, tiny)), _mm256_set1_epi32(0x7F800000));
    __m256 s = _mm256_castsi256_ps(_mm256_sub_epi32(_mm256_set1_epi32(254 << 23), e));
    x = _mm256_mul_ps(x, s);
    y = _mm256_mul_ps(y, s);
    z = _mm256_mul_ps(z, s);
    __m256 l2 = _mm256_fmadd_ps(z, z, _mm256_fmadd_ps(y, y, _mm256_mul_ps(x, x)));
    __m256 il = _mm256_and_ps(_mm256_div_ps(one, _mm256_sqrt_ps(l2)), ok);
    *oy = _mm256_mul_ps(y, il);
    *oz = _mm256_mul_ps(z, il);
    return _mm256_mul_ps(x, il);
}

#endif /* SKINLAB_AVX2_UTIL_H */
