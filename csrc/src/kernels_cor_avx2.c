/* kernels_cor_avx2.c - SKL_METHOD_COR on AVX2/FMA, 8 vertices a group, one vertex a lane. Per slot and lane one
 * pair-table row (skl_pose_cor_pairs: the signed rotation and the packed LBS matrix) is blended with 2 FMAs, then the
 * rows are transposed to lanes: one pass gives both LBS's matrix (for A c) and the blended rotation R(q). The small
 * load/store/transpose helpers are shared with kernels_avx2.c (avx2_util.h). */
#include "internal.h"
#if SKL_X86_64 /* the whole file: x86-64 only (platform.h) */
#include "avx2_util.h"

AVX2_INLINE void cor_chunks(const skl_kernel_args *a, size_t c0, size_t c1, const int with_normals) {
    const skl_bind *b = a->bind;
    const float *tab = a->pair_dqs;
    for (size_t c = c0; c < c1; c++) {
        const size_t k = b->chunk_k[c], v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
        const float *wc = b->weights + b->chunk_base[c];
        const uint16_t *pc = b->pairs + b->chunk_base[c];
        for (size_t g = 0; g < nv; g += 8) {
            const size_t ng = nv - g < 8 ? nv - g : 8;
            const float *w = wc + g * k;
            const uint16_t *pg = pc + g * k;
            __m256 R0[8], R1[8];
            for (size_t l = 0; l < 8; l++) {
                __m256 s0 = _mm256_setzero_ps(), s1 = s0;
                for (size_t j = 0; j < k; j++) {
                    const float *T = tab + SKL_COR_PAIR_FLOATS * pg[8 * j + l];
                    const __m256 wj = _mm256_broadcast_ss(w + 8 * j + l);
                    s0 = _mm256_fmadd_ps(wj, _mm256_load_ps(T), s0);
                    s1 = _mm256_fmadd_ps(wj, _mm256_load_ps(T + 8), s1);
                }
                R0[l] = s0, R1[l] = s1;
            }
            transpose8(R0); /* q (w x y z), column 0 (x y z), column 1 x */
            transpose8(R1); /* column 1 (y z), column 2 (x y z), column 3 (x y z) */
            const __m256 W = R0[0], X = R0[1], Y = R0[2], Z = R0[3];
            const __m256 inv2 = dq_inv2_8(W, X, Y, Z);
            const size_t v = v0 + g;
            __m256 px, py, pz, cx, cy, cz;
            load_soa3(b->rest_pos + 3 * v, &px, &py, &pz);
            load_soa3(b->cor_centers + 3 * v, &cx, &cy, &cz);
            __m256 x = _mm256_sub_ps(px, cx), y = _mm256_sub_ps(py, cy), z = _mm256_sub_ps(pz, cz);
            rotate8(W, X, Y, Z, inv2, &x, &y, &z);
            /* + A c */
            const __m256 ox = _mm256_fmadd_ps(R0[4], cx, _mm256_fmadd_ps(R0[7], cy, _mm256_fmadd_ps(R1[2], cz, R1[5])));
            const __m256 oy = _mm256_fmadd_ps(R0[5], cx, _mm256_fmadd_ps(R1[0], cy, _mm256_fmadd_ps(R1[3], cz, R1[6])));
            const __m256 oz = _mm256_fmadd_ps(R0[6], cx, _mm256_fmadd_ps(R1[1], cy, _mm256_fmadd_ps(R1[4], cz, R1[7])));
            store_soa3(a->out_pos + 3 * v, _mm256_add_ps(x, ox), _mm256_add_ps(y, oy), _mm256_add_ps(z, oz), ng);
            if (with_normals) {
                __m256 nx, ny, nz;
                load_soa3(b->rest_nrm + 3 * v, &nx, &ny, &nz);
                rotate8(W, X, Y, Z, inv2, &nx, &ny, &nz);
                store_soa3(a->out_nrm + 3 * v, nx, ny, nz, ng);
            }
        }
    }
}

AVX2 void skl_cor_avx2(const skl_kernel_args *a, size_t c0, size_t c1) { cor_chunks(a, c0, c1, 0); }
AVX2 void skl_cor_n_avx2(const skl_kernel_args *a, size_t c0, size_t c1) { cor_chunks(a, c0, c1, 1); }

#else
typedef int skl_iso_c_wants_a_declaration; /* in every file, even one with nothing for this CPU */
#endif
