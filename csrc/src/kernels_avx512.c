/* kernels_avx512.c - AVX-512 LBS and DQS on shared-bone blocks (blocks.c): 16 vertices a block, one a lane. Each
 * entry (a bone of the block) costs one 16-wide FMA for each of the 12 matrix entries (LBS) or 8 dual-quaternion
 * floats (DQS), with the bone's value broadcast straight from the per-call table; then the whole block is
 * transformed as structure of arrays. Chunks the bind left in the slot layout go to the AVX2 kernels, so this file
 * only adds a faster path. As in kernels_avx2.c only these functions carry the target attribute. */
#include "internal.h"

#include <immintrin.h>

#define AVX512 __attribute__((target("avx512f,avx512dq,avx512vl,avx512bw,avx2,fma")))
#define AVX512_INLINE static inline __attribute__((always_inline, target("avx512f,avx512dq,avx512vl,avx512bw,avx2,fma")))

int skl_cpu_has_avx512(void)
{
    __builtin_cpu_init();
    return skl_cpu_has_avx2() && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
           __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw");
}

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

#define BCAST(p) _mm512_set1_ps(p)

AVX512_INLINE void lbs_blocks(const skl_kernel_args *a, size_t c0, size_t c1, const int with_normals)
{
    const skl_bind *b = a->bind;
    soa_perm P;
    soa_perm_init(&P);
    for (size_t c = c0; c < c1; c++) {
        uint32_t blk = b->chunk_block ? b->chunk_block[c] : SKL_NO_BLOCK;
        if (blk == SKL_NO_BLOCK) {
            if (with_normals) skl_lbs_n_avx2(a, c, c + 1);
            else skl_lbs_avx2(a, c, c + 1);
            continue;
        }
        const size_t v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
        for (size_t g = 0; g < nv; g += SKL_BLOCK, blk++) {
            const size_t n = nv - g < SKL_BLOCK ? nv - g : SKL_BLOCK;
            const skl_block *B = b->blocks + blk;
            const skl_block_entry *E = b->entries + B->first;
            const float *W = b->entry_w + SKL_BLOCK * (size_t)B->first;
            /* m[0..2] column 0 xyz, m[3..5] column 1, m[6..8] column 2, m[9..11] translation */
            __m512 m[12];
            _Pragma("GCC unroll 16") for (int e = 0; e < 12; e++) m[e] = _mm512_setzero_ps();
            for (size_t u = 0; u < B->n; u++) {
                const float *M = a->mats + SKL_MAT_FLOATS * E[u].bone;
                const __m512 w = _mm512_load_ps(W + SKL_BLOCK * u);
                _Pragma("GCC unroll 16") for (int col = 0; col < 4; col++)
                    _Pragma("GCC unroll 16") for (int r = 0; r < 3; r++)
                        m[3 * col + r] = _mm512_fmadd_ps(w, BCAST(M[4 * col + r]), m[3 * col + r]);
            }
            const size_t v = v0 + g;
            __m512 p[3];
            load16(&P, b->rest_pos + 3 * v, n, p);
            __m512 o[3];
            _Pragma("GCC unroll 16") for (int r = 0; r < 3; r++)
                o[r] = _mm512_fmadd_ps(m[r], p[0], _mm512_fmadd_ps(m[3 + r], p[1], _mm512_fmadd_ps(m[6 + r], p[2], m[9 + r])));
            store16(&P, a->out_pos + 3 * v, n, o[0], o[1], o[2]);
            if (with_normals) {
                __m512 nn[3];
                load16(&P, b->rest_nrm + 3 * v, n, nn);
                /* cof(A) n = n.x (a1 x a2) + n.y (a2 x a0) + n.z (a0 x a1), a0 a1 a2 the columns */
                const __m512 *a0 = m, *a1 = m + 3, *a2 = m + 6;
                __m512 r[3];
                _Pragma("GCC unroll 16") for (int i = 0; i < 3; i++) {
                    const int j = (i + 1) % 3, k = (i + 2) % 3;
                    const __m512 c12 = _mm512_fmsub_ps(a1[j], a2[k], _mm512_mul_ps(a1[k], a2[j]));
                    const __m512 c20 = _mm512_fmsub_ps(a2[j], a0[k], _mm512_mul_ps(a2[k], a0[j]));
                    const __m512 c01 = _mm512_fmsub_ps(a0[j], a1[k], _mm512_mul_ps(a0[k], a1[j]));
                    r[i] = _mm512_fmadd_ps(nn[0], c12, _mm512_fmadd_ps(nn[1], c20, _mm512_mul_ps(nn[2], c01)));
                }
                __m512 uy, uz;
                const __m512 ux = unit_or_zero16(r[0], r[1], r[2], &uy, &uz);
                store16(&P, a->out_nrm + 3 * v, n, ux, uy, uz);
            }
        }
    }
}

AVX512_INLINE void dqs_blocks(const skl_kernel_args *a, size_t c0, size_t c1, const int with_normals)
{
    const skl_bind *b = a->bind;
    const __m512 two = _mm512_set1_ps(2.0f), tiny = _mm512_set1_ps(1e-30f), zero = _mm512_setzero_ps();
    const __m512 sign = _mm512_set1_ps(-0.0f);
    soa_perm P;
    soa_perm_init(&P);
    for (size_t c = c0; c < c1; c++) {
        uint32_t blk = b->chunk_block ? b->chunk_block[c] : SKL_NO_BLOCK;
        if (blk == SKL_NO_BLOCK) {
            if (with_normals) skl_dqs_n_avx2(a, c, c + 1);
            else skl_dqs_avx2(a, c, c + 1);
            continue;
        }
        const size_t v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
        for (size_t g = 0; g < nv; g += SKL_BLOCK, blk++) {
            const size_t n = nv - g < SKL_BLOCK ? nv - g : SKL_BLOCK;
            const skl_block *B = b->blocks + blk;
            const skl_block_entry *E = b->entries + B->first;
            const float *W = b->entry_w + SKL_BLOCK * (size_t)B->first;
            __m512 acc[8];
            _Pragma("GCC unroll 16") for (int e = 0; e < 8; e++) acc[e] = _mm512_setzero_ps();
            if (B->uniform) {
                /* one strongest bone for all lanes: each entry's pair is already signed against it */
                for (size_t u = 0; u < B->n; u++) {
                    const float *D = a->pair_dqs + SKL_DQ_FLOATS * E[u].pair;
                    const __m512 w = _mm512_load_ps(W + SKL_BLOCK * u);
                    _Pragma("GCC unroll 16") for (int e = 0; e < 8; e++) acc[e] = _mm512_fmadd_ps(w, BCAST(D[e]), acc[e]);
                }
            } else {
                /* each lane's strongest real part, then each entry signed per lane against it, with the dot
                 * summed (0+2)+(1+3) as skl_pose_pairs and the other kernels do */
                __m512 q0[4] = {zero, zero, zero, zero};
                for (size_t u = 0; u < B->n; u++) {
                    if (!E[u].strong) continue;
                    const float *D = a->dqs + SKL_DQ_FLOATS * E[u].bone;
                    _Pragma("GCC unroll 16") for (int e = 0; e < 4; e++) q0[e] = _mm512_mask_mov_ps(q0[e], E[u].strong, BCAST(D[e]));
                }
                for (size_t u = 0; u < B->n; u++) {
                    const float *D = a->dqs + SKL_DQ_FLOATS * E[u].bone;
                    const __m512 dot = _mm512_add_ps(
                        _mm512_add_ps(_mm512_mul_ps(BCAST(D[0]), q0[0]), _mm512_mul_ps(BCAST(D[2]), q0[2])),
                        _mm512_add_ps(_mm512_mul_ps(BCAST(D[1]), q0[1]), _mm512_mul_ps(BCAST(D[3]), q0[3])));
                    const __mmask16 neg = _mm512_cmp_ps_mask(dot, zero, _CMP_LT_OQ);
                    const __m512 w0 = _mm512_load_ps(W + SKL_BLOCK * u);
                    const __m512 w = _mm512_mask_xor_ps(w0, neg, w0, sign);
                    _Pragma("GCC unroll 16") for (int e = 0; e < 8; e++) acc[e] = _mm512_fmadd_ps(w, BCAST(D[e]), acc[e]);
                }
            }
            const __m512 Wq = acc[0], X = acc[1], Y = acc[2], Z = acc[3];
            const __m512 EW = acc[4], EX = acc[5], EY = acc[6], EZ = acc[7];
            const __m512 l2 =
                _mm512_fmadd_ps(Z, Z, _mm512_fmadd_ps(Y, Y, _mm512_fmadd_ps(X, X, _mm512_mul_ps(Wq, Wq))));
            const __m512 inv2 = _mm512_div_ps(two, _mm512_max_ps(l2, tiny));
            const size_t v = v0 + g;
            __m512 p[3];
            load16(&P, b->rest_pos + 3 * v, n, p);
            const __m512 px = p[0], py = p[1], pz = p[2];
            /* p' = p + inv2 (v x u + w e_v - e_w v), u = v x p + w p + e_v (as kernels_avx2.c) */
            const __m512 ux = _mm512_add_ps(_mm512_fmadd_ps(Wq, px, _mm512_fmsub_ps(Y, pz, _mm512_mul_ps(Z, py))), EX);
            const __m512 uy = _mm512_add_ps(_mm512_fmadd_ps(Wq, py, _mm512_fmsub_ps(Z, px, _mm512_mul_ps(X, pz))), EY);
            const __m512 uz = _mm512_add_ps(_mm512_fmadd_ps(Wq, pz, _mm512_fmsub_ps(X, py, _mm512_mul_ps(Y, px))), EZ);
            const __m512 rx =
                _mm512_fmsub_ps(Wq, EX, _mm512_fmsub_ps(EW, X, _mm512_fmsub_ps(Y, uz, _mm512_mul_ps(Z, uy))));
            const __m512 ry =
                _mm512_fmsub_ps(Wq, EY, _mm512_fmsub_ps(EW, Y, _mm512_fmsub_ps(Z, ux, _mm512_mul_ps(X, uz))));
            const __m512 rz =
                _mm512_fmsub_ps(Wq, EZ, _mm512_fmsub_ps(EW, Z, _mm512_fmsub_ps(X, uy, _mm512_mul_ps(Y, ux))));
            store16(&P, a->out_pos + 3 * v, n, _mm512_fmadd_ps(inv2, rx, px), _mm512_fmadd_ps(inv2, ry, py),
                    _mm512_fmadd_ps(inv2, rz, pz));
            if (with_normals) {
                __m512 nn[3];
                load16(&P, b->rest_nrm + 3 * v, n, nn);
                const __m512 nx = nn[0], ny = nn[1], nz = nn[2];
                const __m512 tx = _mm512_fmadd_ps(Wq, nx, _mm512_fmsub_ps(Y, nz, _mm512_mul_ps(Z, ny)));
                const __m512 ty = _mm512_fmadd_ps(Wq, ny, _mm512_fmsub_ps(Z, nx, _mm512_mul_ps(X, nz)));
                const __m512 tz = _mm512_fmadd_ps(Wq, nz, _mm512_fmsub_ps(X, ny, _mm512_mul_ps(Y, nx)));
                const __m512 sx = _mm512_fmsub_ps(Y, tz, _mm512_mul_ps(Z, ty));
                const __m512 sy = _mm512_fmsub_ps(Z, tx, _mm512_mul_ps(X, tz));
                const __m512 sz = _mm512_fmsub_ps(X, ty, _mm512_mul_ps(Y, tx));
                store16(&P, a->out_nrm + 3 * v, n, _mm512_fmadd_ps(inv2, sx, nx), _mm512_fmadd_ps(inv2, sy, ny),
                        _mm512_fmadd_ps(inv2, sz, nz));
            }
        }
    }
}

AVX512 void skl_lbs_avx512(const skl_kernel_args *a, size_t c0, size_t c1) { lbs_blocks(a, c0, c1, 0); }
AVX512 void skl_lbs_n_avx512(const skl_kernel_args *a, size_t c0, size_t c1) { lbs_blocks(a, c0, c1, 1); }
AVX512 void skl_dqs_avx512(const skl_kernel_args *a, size_t c0, size_t c1) { dqs_blocks(a, c0, c1, 0); }
AVX512 void skl_dqs_n_avx512(const skl_kernel_args *a, size_t c0, size_t c1) { dqs_blocks(a, c0, c1, 1); }
