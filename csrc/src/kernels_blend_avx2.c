/* kernels_blend_avx2.c - SKL_METHOD_BLEND on AVX2/FMA, 8 vertices a group, one vertex a lane. Per slot and lane one
 * pair-table row is blended with FMAs (the signed dual quaternion and the LBS columns, 3), then the rows are
 * transposed to lanes: one pass gives both LBS's matrix and the blended dual quaternion. The small load/store/
 * transpose helpers are shared with kernels_avx2.c (avx2_util.h). */
#include "internal.h"
#if SKL_X86_64 /* the whole file: x86-64 only (platform.h) */
#include "avx2_util.h"

/* One mixed chunk: LBS and DQS from one blend of the pair table, then (1 - f) LBS + f DQS; normals: the unit LBS
 * (cofactor) and DQS normals mixed, then unit length. */
AVX2_INLINE void blend_mixed(const skl_kernel_args *a, size_t c, const float *tab, const int with_normals) {
    const skl_bind *b = a->bind;
    const __m256 one = _mm256_set1_ps(1.0f);
    const size_t k = b->chunk_k[c], v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
    const float *wc = b->weights + b->chunk_base[c];
    const uint16_t *pc = b->pairs + b->chunk_base[c];
    for (size_t g = 0; g < nv; g += 8) {
        const size_t ng = nv - g < 8 ? nv - g : 8;
        const float *w = wc + g * k;
        const uint16_t *pg = pc + g * k;
        __m256 R0[8], R1[8], R2[8];
        for (size_t l = 0; l < 8; l++) {
            __m256 s0 = _mm256_setzero_ps(), s1 = s0, s2 = s0;
            for (size_t j = 0; j < k; j++) {
                const float *T = tab + SKL_BLEND_PAIR_FLOATS * pg[8 * j + l];
                const __m256 wj = _mm256_broadcast_ss(w + 8 * j + l);
                s0 = _mm256_fmadd_ps(wj, _mm256_load_ps(T), s0);
                s1 = _mm256_fmadd_ps(wj, _mm256_load_ps(T + 8), s1);
                s2 = _mm256_fmadd_ps(wj, _mm256_load_ps(T + 16), s2);
            }
            R0[l] = s0, R1[l] = s1, R2[l] = s2;
        }
        transpose8(R0); /* real (w x y z) | dual (w x y z) */
        transpose8(R1); /* column 0 | column 1 */
        transpose8(R2); /* column 2 | column 3 */
        const __m256 W = R0[0], X = R0[1], Y = R0[2], Z = R0[3];
        const __m256 inv2 = dq_inv2_8(W, X, Y, Z);
        const size_t v = v0 + g;
        __m256 px, py, pz, dx, dy, dz;
        load_soa3(b->rest_pos + 3 * v, &px, &py, &pz);
        dq_point8(R0, inv2, px, py, pz, &dx, &dy, &dz);
        /* LBS: A p */
        const __m256 lx = _mm256_fmadd_ps(R1[0], px, _mm256_fmadd_ps(R1[4], py, _mm256_fmadd_ps(R2[0], pz, R2[4])));
        const __m256 ly = _mm256_fmadd_ps(R1[1], px, _mm256_fmadd_ps(R1[5], py, _mm256_fmadd_ps(R2[1], pz, R2[5])));
        const __m256 lz = _mm256_fmadd_ps(R1[2], px, _mm256_fmadd_ps(R1[6], py, _mm256_fmadd_ps(R2[2], pz, R2[6])));
        /* the factors are padded to whole groups of 8 */
        const __m256 f = b->blend ? _mm256_loadu_ps(b->blend + v) : _mm256_set1_ps(b->blend_factor);
        const __m256 gf = _mm256_sub_ps(one, f);
        store_soa3(a->out_pos + 3 * v, _mm256_fmadd_ps(f, dx, _mm256_mul_ps(gf, lx)),
                   _mm256_fmadd_ps(f, dy, _mm256_mul_ps(gf, ly)), _mm256_fmadd_ps(f, dz, _mm256_mul_ps(gf, lz)), ng);
        if (with_normals) {
            __m256 nx, ny, nz;
            load_soa3(b->rest_nrm + 3 * v, &nx, &ny, &nz);
            /* LBS: cof(A) n, unit */
            const __m256 a0x = R1[0], a0y = R1[1], a0z = R1[2], a1x = R1[4], a1y = R1[5], a1z = R1[6];
            const __m256 a2x = R2[0], a2y = R2[1], a2z = R2[2];
            const __m256 cx = _mm256_fmadd_ps(
                nx, _mm256_fmsub_ps(a1y, a2z, _mm256_mul_ps(a1z, a2y)),
                _mm256_fmadd_ps(ny, _mm256_fmsub_ps(a2y, a0z, _mm256_mul_ps(a2z, a0y)),
                                _mm256_mul_ps(nz, _mm256_fmsub_ps(a0y, a1z, _mm256_mul_ps(a0z, a1y)))));
            const __m256 cy = _mm256_fmadd_ps(
                nx, _mm256_fmsub_ps(a1z, a2x, _mm256_mul_ps(a1x, a2z)),
                _mm256_fmadd_ps(ny, _mm256_fmsub_ps(a2z, a0x, _mm256_mul_ps(a2x, a0z)),
                                _mm256_mul_ps(nz, _mm256_fmsub_ps(a0z, a1x, _mm256_mul_ps(a0x, a1z)))));
            const __m256 cz = _mm256_fmadd_ps(
                nx, _mm256_fmsub_ps(a1x, a2y, _mm256_mul_ps(a1y, a2x)),
                _mm256_fmadd_ps(ny, _mm256_fmsub_ps(a2x, a0y, _mm256_mul_ps(a2y, a0x)),
                                _mm256_mul_ps(nz, _mm256_fmsub_ps(a0x, a1y, _mm256_mul_ps(a0y, a1x)))));
            /* unit by rsqrt and one Newton step (1e-7 relative): only an input of the mix, normalised exactly below */
            const __m256 c2 = _mm256_fmadd_ps(cz, cz, _mm256_fmadd_ps(cy, cy, _mm256_mul_ps(cx, cx)));
            const __m256 ok = _mm256_cmp_ps(c2, _mm256_set1_ps(1e-30f), _CMP_GT_OQ);
            __m256 ri = _mm256_rsqrt_ps(_mm256_max_ps(c2, _mm256_set1_ps(1e-30f)));
            ri = _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(0.5f), ri),
                               _mm256_fnmadd_ps(_mm256_mul_ps(c2, ri), ri, _mm256_set1_ps(3.0f)));
            ri = _mm256_and_ps(ri, ok);
            const __m256 lnx = _mm256_mul_ps(cx, ri), lny = _mm256_mul_ps(cy, ri), lnz = _mm256_mul_ps(cz, ri);
            /* DQS: R(q) n */
            rotate8(W, X, Y, Z, inv2, &nx, &ny, &nz);
            __m256 oy, oz;
            const __m256 ox = unit_or_zero8(_mm256_fmadd_ps(f, nx, _mm256_mul_ps(gf, lnx)),
                                            _mm256_fmadd_ps(f, ny, _mm256_mul_ps(gf, lny)),
                                            _mm256_fmadd_ps(f, nz, _mm256_mul_ps(gf, lnz)), &oy, &oz);
            store_soa3(a->out_nrm + 3 * v, ox, oy, oz, ng);
        }
    }
}

/* a is a skl_blend_args: pure chunks go to its lbs and dqs kernels (AVX2 or AVX-512, as the context chose). */
AVX2_INLINE void blend_chunks(const skl_kernel_args *a, size_t c0, size_t c1, const int with_normals) {
    const skl_bind *b = a->bind;
    const skl_blend_args *ba = (const skl_blend_args *)(const void *)a;
    const float *tab = a->pair_dqs + SKL_DQ_FLOATS * b->n_pairs;
    for (size_t c = c0; c < c1; c++) {
        const uint8_t cls = b->blend_chunk[c];
        if (cls == 0) ba->lbs(a, c, c + 1);
        else if (cls == 1) ba->dqs(a, c, c + 1); /* follows Blender's rule itself where a->sign_suspect says */
        else if (a->sign_suspect && (a->sign_all || skl_sign_chunk_differs(b, a->dqs, a->sign_suspect, c))) {
            /* a mixed chunk where the sign rules may part: BLEND from the scalar kernels, by Blender's rule */
            skl_blend_args t = {*a, with_normals ? skl_lbs_n_scalar : skl_lbs_scalar,
                                with_normals ? skl_dqs_n_scalar : skl_dqs_scalar};
            t.base.ordered = 1;
            skl_blend_chunks(&t.base, c, c + 1);
        } else blend_mixed(a, c, tab, with_normals);
    }
}

AVX2 void skl_blend_avx2(const skl_kernel_args *a, size_t c0, size_t c1) { blend_chunks(a, c0, c1, 0); }
AVX2 void skl_blend_n_avx2(const skl_kernel_args *a, size_t c0, size_t c1) { blend_chunks(a, c0, c1, 1); }

#else
typedef int skl_iso_c_wants_a_declaration; /* in every file, even one with nothing for this CPU */
#endif
