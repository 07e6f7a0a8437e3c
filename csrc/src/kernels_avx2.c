/* kernels_avx2.c - AVX2/FMA kernels. Compiled with plain flags: only these functions carry the target attribute, so
 * the library still loads and runs (scalar) on a CPU without AVX2; the context picks these at run time.
 * LBS blends one vertex at a time: a bone is 4 columns of 4 floats, so a 256-bit FMA with a broadcast weight
 * blends two columns. DQS and the LBS normals work on groups of 8 vertices, one vertex a lane (structure of
 * arrays): the bind lays a group's slots out slot-major, and 8 bones' dual quaternions are transposed in registers.
 * The 3 floats of a result go out as one 16-byte store whose 4th lane lands on the next vertex (rewritten right
 * after), except for a chunk's last vertex, which another thread's chunk may follow. */
#include "internal.h"
#if SKL_X86_64 /* the whole file: x86-64 only (platform.h) */
#include "avx2_util.h"

AVX2_INLINE void lbs_chunks(const skl_kernel_args *a, size_t c0, size_t c1, const int with_normals) {
    const skl_bind *b = a->bind;
    const __m256i lo_hi = _mm256_setr_epi32(0, 0, 0, 0, 1, 1, 1, 1);
    const __m256i zz = _mm256_set1_epi32(2);
    const __m256 ones = _mm256_set1_ps(1.0f);
    for (size_t c = c0; c < c1; c++) {
        const size_t k = b->chunk_k[c], v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
        const float *wc = b->weights + b->chunk_base[c];
        const uint16_t *bc = b->bones + b->chunk_base[c];
        if (!with_normals) {
            /* positions only: blend and apply one vertex at a time */
            for (size_t i = 0; i < nv; i++) {
                const float *w = wc + skl_slot(i, 0, k);
                const uint16_t *bo = bc + skl_slot(i, 0, k);
                __m256 s01 = _mm256_setzero_ps(), s23 = _mm256_setzero_ps();
                for (size_t j = 0; j < k; j++) {
                    const float *M = a->mats + SKL_MAT_FLOATS * bo[8 * j];
                    const __m256 wj = _mm256_broadcast_ss(w + 8 * j);
                    s01 = _mm256_fmadd_ps(wj, _mm256_load_ps(M), s01);
                    s23 = _mm256_fmadd_ps(wj, _mm256_load_ps(M + 8), s23);
                }
                const __m128 p = _mm_loadu_ps(b->rest_pos + 3 * (v0 + i));
                const __m256 pp = _mm256_insertf128_ps(_mm256_castps128_ps256(p), p, 1);
                const __m256 xy = _mm256_permutevar_ps(pp, lo_hi);
                const __m256 z1 = _mm256_blend_ps(_mm256_permutevar_ps(pp, zz), ones, 0xF0);
                const __m256 s = _mm256_fmadd_ps(s01, xy, _mm256_mul_ps(s23, z1));
                store3(a->out_pos + 3 * (v0 + i), _mm_add_ps(_mm256_castps256_ps128(s), _mm256_extractf128_ps(s, 1)),
                       i + 1 < nv);
            }
            continue;
        }
        /* Two passes over the chunk: all blends first (short dependency chains), then the per-group tails,
         * which are independent of each other, so the core overlaps them. */
        __m256 A01s[SKL_CHUNK], A23s[SKL_CHUNK];
        for (size_t i = 0; i < skl_round8(nv); i++) { /* lanes past the end hold the identity bone */
            const float *w = wc + skl_slot(i, 0, k);
            const uint16_t *bo = bc + skl_slot(i, 0, k);
            __m256 s01 = _mm256_setzero_ps(), s23 = _mm256_setzero_ps();
            for (size_t j = 0; j < k; j++) {
                const float *M = a->mats + SKL_MAT_FLOATS * bo[8 * j];
                const __m256 wj = _mm256_broadcast_ss(w + 8 * j);
                s01 = _mm256_fmadd_ps(wj, _mm256_load_ps(M), s01);
                s23 = _mm256_fmadd_ps(wj, _mm256_load_ps(M + 8), s23);
            }
            A01s[i] = s01;
            A23s[i] = s23;
        }
        for (size_t g = 0; g < nv; g += 8) {
            const size_t ng = nv - g < 8 ? nv - g : 8;
            __m256 *A01 = A01s + g, *A23 = A23s + g;
            const size_t v = v0 + g;
            /* columns to lanes: A01 -> c0x c0y c0z - c1x c1y c1z -, A23 -> c2x c2y c2z - tx ty tz - */
            transpose8(A01);
            transpose8(A23);
            __m256 px, py, pz, nx, ny, nz;
            load_soa3(b->rest_pos + 3 * v, &px, &py, &pz);
            load_soa3(b->rest_nrm + 3 * v, &nx, &ny, &nz);
            const __m256 ox =
                _mm256_fmadd_ps(A01[0], px, _mm256_fmadd_ps(A01[4], py, _mm256_fmadd_ps(A23[0], pz, A23[4])));
            const __m256 oy =
                _mm256_fmadd_ps(A01[1], px, _mm256_fmadd_ps(A01[5], py, _mm256_fmadd_ps(A23[1], pz, A23[5])));
            const __m256 oz =
                _mm256_fmadd_ps(A01[2], px, _mm256_fmadd_ps(A01[6], py, _mm256_fmadd_ps(A23[2], pz, A23[6])));
            store_soa3(a->out_pos + 3 * v, ox, oy, oz, ng);
            /* cof(A) n = n.x (a1 x a2) + n.y (a2 x a0) + n.z (a0 x a1), a0 a1 a2 the columns */
            const __m256 a0x = A01[0], a0y = A01[1], a0z = A01[2], a1x = A01[4], a1y = A01[5], a1z = A01[6];
            const __m256 a2x = A23[0], a2y = A23[1], a2z = A23[2];
            const __m256 c12x = _mm256_fmsub_ps(a1y, a2z, _mm256_mul_ps(a1z, a2y));
            const __m256 c12y = _mm256_fmsub_ps(a1z, a2x, _mm256_mul_ps(a1x, a2z));
            const __m256 c12z = _mm256_fmsub_ps(a1x, a2y, _mm256_mul_ps(a1y, a2x));
            const __m256 c20x = _mm256_fmsub_ps(a2y, a0z, _mm256_mul_ps(a2z, a0y));
            const __m256 c20y = _mm256_fmsub_ps(a2z, a0x, _mm256_mul_ps(a2x, a0z));
            const __m256 c20z = _mm256_fmsub_ps(a2x, a0y, _mm256_mul_ps(a2y, a0x));
            const __m256 c01x = _mm256_fmsub_ps(a0y, a1z, _mm256_mul_ps(a0z, a1y));
            const __m256 c01y = _mm256_fmsub_ps(a0z, a1x, _mm256_mul_ps(a0x, a1z));
            const __m256 c01z = _mm256_fmsub_ps(a0x, a1y, _mm256_mul_ps(a0y, a1x));
            const __m256 rx = _mm256_fmadd_ps(nx, c12x, _mm256_fmadd_ps(ny, c20x, _mm256_mul_ps(nz, c01x)));
            const __m256 ry = _mm256_fmadd_ps(nx, c12y, _mm256_fmadd_ps(ny, c20y, _mm256_mul_ps(nz, c01y)));
            const __m256 rz = _mm256_fmadd_ps(nx, c12z, _mm256_fmadd_ps(ny, c20z, _mm256_mul_ps(nz, c01z)));
            __m256 uy, uz;
            const __m256 ux = unit_or_zero8(rx, ry, rz, &uy, &uz);
            store_soa3(a->out_nrm + 3 * v, ux, uy, uz, ng);
        }
    }
}

/* Real (off 0) or dual (off 4) parts of the dual quaternions of the bones idx[0..7] into 4 registers, one a
 * component, lane l = bone idx[l]. */
AVX2_INLINE void load_half(const float *dqs, const uint16_t *idx, int off, __m256 out[4]) {
    __m256 r[4];
    for (int l = 0; l < 4; l++)
        r[l] = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_load_ps(dqs + SKL_DQ_FLOATS * idx[l] + off)),
                                    _mm_load_ps(dqs + SKL_DQ_FLOATS * idx[l + 4] + off), 1);
    __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
    __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
    out[0] = _mm256_shuffle_ps(t0, t2, 0x44);
    out[1] = _mm256_shuffle_ps(t0, t2, 0xEE);
    out[2] = _mm256_shuffle_ps(t1, t3, 0x44);
    out[3] = _mm256_shuffle_ps(t1, t3, 0xEE);
}

AVX2_INLINE void dqs_chunks(const skl_kernel_args *a, size_t c0, size_t c1, const int with_normals) {
    const skl_bind *b = a->bind;
    const __m256 sign = _mm256_set1_ps(-0.0f), zero = _mm256_setzero_ps();
    for (size_t c = c0; c < c1; c++) {
        const size_t k = b->chunk_k[c], v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
        const float *wc = b->weights + b->chunk_base[c];
        const uint16_t *bc = b->bones + b->chunk_base[c];
        const uint16_t *pc = b->pairs ? b->pairs + b->chunk_base[c] : NULL;
        for (size_t g = 0; g < nv; g += 8) {
            const size_t ng = nv - g < 8 ? nv - g : 8;
            const float *w = wc + g * k;
            const uint16_t *bo = bc + g * k;
            __m256 acc[8];
            if (pc) {
                /* Pre-signed per pair: one FMA a slot and lane, like LBS; lanes to registers at the end. */
                const uint16_t *pg = pc + g * k;
                for (size_t l = 0; l < 8; l++) {
                    __m256 s8 = _mm256_setzero_ps();
                    for (size_t j = 0; j < k; j++)
                        s8 = _mm256_fmadd_ps(_mm256_broadcast_ss(w + 8 * j + l),
                                             _mm256_load_ps(a->pair_dqs + SKL_DQ_FLOATS * pg[8 * j + l]), s8);
                    acc[l] = s8;
                }
                transpose8(acc);
            } else {
                /* Slot by slot, real parts then dual parts: 4 lanes' halves paired with the other 4's, transposed
                 * in registers (few live registers: 8 accumulators, 4 components). */
                __m256 q0[4];
                load_half(a->dqs, bo, 0, q0);
                const __m256 ws0 = _mm256_loadu_ps(w);
                for (int e = 0; e < 4; e++) acc[e] = _mm256_mul_ps(ws0, q0[e]);
                {
                    __m256 d[4];
                    load_half(a->dqs, bo, 4, d);
                    for (int e = 0; e < 4; e++) acc[4 + e] = _mm256_mul_ps(ws0, d[e]);
                }
                for (size_t j = 1; j < k; j++) {
                    __m256 d[4];
                    load_half(a->dqs, bo + 8 * j, 0, d);
                    /* sign against the strongest influence, the dot summed (0+2)+(1+3) as the scalar kernel does */
                    const __m256 dot =
                        _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(d[0], q0[0]), _mm256_mul_ps(d[2], q0[2])),
                                      _mm256_add_ps(_mm256_mul_ps(d[1], q0[1]), _mm256_mul_ps(d[3], q0[3])));
                    const __m256 ws = _mm256_xor_ps(_mm256_loadu_ps(w + 8 * j),
                                                    _mm256_and_ps(_mm256_cmp_ps(dot, zero, _CMP_LT_OQ), sign));
                    for (int e = 0; e < 4; e++) acc[e] = _mm256_fmadd_ps(ws, d[e], acc[e]);
                    load_half(a->dqs, bo + 8 * j, 4, d);
                    for (int e = 0; e < 4; e++) acc[4 + e] = _mm256_fmadd_ps(ws, d[e], acc[4 + e]);
                }
            }
            const __m256 inv2 = dq_inv2_8(acc[0], acc[1], acc[2], acc[3]);
            const size_t v = v0 + g;
            __m256 px, py, pz, ox, oy, oz;
            load_soa3(b->rest_pos + 3 * v, &px, &py, &pz);
            dq_point8(acc, inv2, px, py, pz, &ox, &oy, &oz);
            store_soa3(a->out_pos + 3 * v, ox, oy, oz, ng);
            if (with_normals) {
                __m256 nx, ny, nz;
                load_soa3(b->rest_nrm + 3 * v, &nx, &ny, &nz);
                rotate8(acc[0], acc[1], acc[2], acc[3], inv2, &nx, &ny, &nz);
                store_soa3(a->out_nrm + 3 * v, nx, ny, nz, ng);
            }
        }
    }
}

/* ---- LBS and DQS on the shared-bone blocks (blocks.c), 8 lanes at a time: a block of 16 vertices as two halves.
 * As in kernels_avx512.c, an entry (one bone of the block) costs one FMA per matrix value (12 for LBS, 8 for DQS) for
 * 8 vertices, the value broadcast from the per-call table, instead of a bone's matrix loaded per vertex and slot.
 * An entry without weight in a half is not skipped: the test's mispredicted branches cost more than its zeros (5-10%
 * slower, measured with bench_flags). Then the 8 vertices are transformed as structure of arrays. Chunks left in the
 * slot layout take the per-slot code above. */

typedef struct half_ref {
    const skl_block *B;
    const skl_block_entry *E;
    const float *W; /* the block's weights, 16 an entry, already offset to this half */
    size_t v;       /* first vertex */
    size_t n;       /* lanes in use (1..8) */
    unsigned h;     /* 0: lanes 0-7 of the block, 1: lanes 8-15 */
} half_ref;

/* An entry's lanes (bits) in this half, as 8 bits. */
AVX2_INLINE unsigned half_bits(uint16_t mask, unsigned h) { return (unsigned)(mask >> (8u * h)) & 0xFFu; }

/* 8 bits to 8 lanes of all ones or zero. */
AVX2_INLINE __m256 lane_mask(unsigned bits) {
    const __m256i bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    return _mm256_castsi256_ps(_mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32((int)bits), bit), bit));
}

/* The blended 3x4 matrix of each lane: m[0..2] column 0 xyz, m[3..5] column 1, m[6..8] column 2, m[9..11]
 * translation. */
AVX2_INLINE void lbs_blend8(const skl_kernel_args *a, const half_ref *r, __m256 m[12]) {
    _Pragma("GCC unroll 16") for (int e = 0; e < 12; e++) m[e] = _mm256_setzero_ps();
    for (size_t u = 0; u < r->B->n; u++) {
        const float *M = a->mats + SKL_MAT_FLOATS * r->E[u].bone;
        const __m256 w = _mm256_load_ps(r->W + SKL_BLOCK * u);
        _Pragma("GCC unroll 16") for (int col = 0; col < 4; col++)
            _Pragma("GCC unroll 16") for (int row = 0; row < 3; row++)
                m[3 * col + row] = _mm256_fmadd_ps(w, _mm256_broadcast_ss(M + 4 * col + row), m[3 * col + row]);
    }
}

/* The blended dual quaternion of each lane (real w x y z, dual w x y z), each entry signed against the lane's
 * strongest bone: from the pair table where the whole block shares its strongest bone, else per lane, the dot summed
 * (0+2)+(1+3) as the other kernels do. */
AVX2_INLINE void dq_blend8(const skl_kernel_args *a, const half_ref *r, __m256 acc[8], const uint16_t *neg,
                           const __m256i *nb) {
    _Pragma("GCC unroll 16") for (int e = 0; e < 8; e++) acc[e] = _mm256_setzero_ps();
    const skl_block_entry *E = r->E;
    if (nb) { /* Blender's rule: bit u of each lane of *nb negates entry u (block_signs8) */
        const __m256 sign = _mm256_set1_ps(-0.0f);
        __m256i shift = _mm256_set1_epi32(31);
        for (size_t u = 0; u < r->B->n; u++) {
            const float *D = a->dqs + SKL_DQ_FLOATS * E[u].bone;
            const __m256 flip = _mm256_castsi256_ps(_mm256_sllv_epi32(*nb, shift)); /* bit u to the sign bit */
            const __m256 w = _mm256_xor_ps(_mm256_load_ps(r->W + SKL_BLOCK * u), _mm256_and_ps(flip, sign));
            _Pragma("GCC unroll 16") for (int e = 0; e < 8; e++)
                acc[e] = _mm256_fmadd_ps(w, _mm256_broadcast_ss(D + e), acc[e]);
            shift = _mm256_sub_epi32(shift, _mm256_set1_epi32(1));
        }
        return;
    }
    if (neg) { /* Blender's rule: the lanes to negate, per entry (skl_sign_block_masks) */
        const __m256 sign = _mm256_set1_ps(-0.0f);
        for (size_t u = 0; u < r->B->n; u++) {
            const float *D = a->dqs + SKL_DQ_FLOATS * E[u].bone;
            const __m256 w = _mm256_xor_ps(_mm256_load_ps(r->W + SKL_BLOCK * u),
                                           _mm256_and_ps(lane_mask(half_bits(neg[u], r->h)), sign));
            _Pragma("GCC unroll 16") for (int e = 0; e < 8; e++)
                acc[e] = _mm256_fmadd_ps(w, _mm256_broadcast_ss(D + e), acc[e]);
        }
        return;
    }
    if (r->B->uniform) {
        for (size_t u = 0; u < r->B->n; u++) {
            const float *D = a->pair_dqs + SKL_DQ_FLOATS * E[u].pair;
            const __m256 w = _mm256_load_ps(r->W + SKL_BLOCK * u);
            _Pragma("GCC unroll 16") for (int e = 0; e < 8; e++)
                acc[e] = _mm256_fmadd_ps(w, _mm256_broadcast_ss(D + e), acc[e]);
        }
        return;
    }
    __m256 q0[4];
    _Pragma("GCC unroll 16") for (int e = 0; e < 4; e++) q0[e] = _mm256_setzero_ps();
    for (size_t u = 0; u < r->B->n; u++) {
        const unsigned bits = half_bits(E[u].strong, r->h);
        if (!bits) continue;
        const float *D = a->dqs + SKL_DQ_FLOATS * E[u].bone;
        const __m256 mk = lane_mask(bits);
        _Pragma("GCC unroll 16") for (int e = 0; e < 4; e++) q0[e] = _mm256_blendv_ps(q0[e], _mm256_broadcast_ss(D + e), mk);
    }
    const __m256 neg0 = _mm256_set1_ps(-0.0f), zero = _mm256_setzero_ps();
    for (size_t u = 0; u < r->B->n; u++) {
        const float *D = a->dqs + SKL_DQ_FLOATS * E[u].bone;
        __m256 d[8];
        _Pragma("GCC unroll 16") for (int e = 0; e < 8; e++) d[e] = _mm256_broadcast_ss(D + e);
        const __m256 dot = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(d[0], q0[0]), _mm256_mul_ps(d[2], q0[2])),
                                         _mm256_add_ps(_mm256_mul_ps(d[1], q0[1]), _mm256_mul_ps(d[3], q0[3])));
        const __m256 w = _mm256_xor_ps(_mm256_load_ps(r->W + SKL_BLOCK * u),
                                       _mm256_and_ps(_mm256_cmp_ps(dot, zero, _CMP_LT_OQ), neg0));
        _Pragma("GCC unroll 16") for (int e = 0; e < 8; e++) acc[e] = _mm256_fmadd_ps(w, d[e], acc[e]);
    }
}

/* Blender's sign rule on the n lanes of a block (vertices g.. of chunk c) with at most 16 entries and bind->ord_entry,
 * 8 lanes at a time: each lane's running sum as skl_sign_blender keeps it, with the same float operations in the same
 * order (so the same choices), the lane's r-th influence in the caller's order looked up in registers: its weight
 * selected among the lane's slots (bind->order), its real part permuted from the block's entries (ord_entry). Out, a
 * half (8 lanes) each: nb[h] lane l bit u set where entry u is negated for that lane. */
AVX2_INLINE void block_signs8(const skl_kernel_args *a, size_t c, size_t g, size_t n, const skl_block *B,
                              const skl_block_entry *E, __m256i nb[2]) {
    const skl_bind *b = a->bind;
    const size_t k = b->chunk_k[c], m = B->n;
    uint16_t eb[16];
    for (size_t u = 0; u < 16; u++) eb[u] = E[u < m ? u : 0].bone;
    __m256 lo[4], hi[4]; /* the entries' real parts, lane u = entry u (lo) or u + 8 (hi) */
    load_half(a->dqs, eb, 0, lo);
    if (m > 8) load_half(a->dqs, eb + 8, 0, hi);
    else _Pragma("GCC unroll 4") for (int e = 0; e < 4; e++) hi[e] = lo[e];
    const __m256 zero = _mm256_setzero_ps(), sign = _mm256_set1_ps(-0.0f);
    const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7), one = _mm256_set1_epi32(1);
    nb[0] = nb[1] = _mm256_setzero_si256();
    for (size_t h = 0; 8 * h < n; h++) {
        /* the half's 8 lanes are one slot group of the chunk: slot j of lane l at base + 8 j + l */
        const size_t base = b->chunk_base[c] + skl_slot(g + 8 * h, 0, k);
        const float *w = b->weights + base;
        const uint8_t *ord = b->order + base, *oe = b->ord_entry + base;
        const __m256 valid = _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_set1_epi32((int)(n - 8 * h)), iota));
        __m256 S[4];
        __m256i neg = _mm256_setzero_si256();
        for (size_t r = 0; r < k; r++) {
            /* the weight of the lane's r-th influence: its slot jr's */
            const __m256i jr = _mm256_cvtepu8_epi32(_mm_loadl_epi64((const __m128i *)(const void *)(ord + 8 * r)));
            const __m256i er = _mm256_cvtepu8_epi32(_mm_loadl_epi64((const __m128i *)(const void *)(oe + 8 * r)));
            __m256 wt = _mm256_load_ps(w);
            __m256i jv = _mm256_setzero_si256();
            for (size_t j = 1; j < k; j++) {
                jv = _mm256_add_epi32(jv, one);
                wt = _mm256_blendv_ps(wt, _mm256_load_ps(w + 8 * j), _mm256_castsi256_ps(_mm256_cmpeq_epi32(jr, jv)));
            }
            /* its real part: entry er's */
            __m256 D[4];
            _Pragma("GCC unroll 4") for (int e = 0; e < 4; e++) D[e] = _mm256_permutevar8x32_ps(lo[e], er);
            if (m > 8) {
                const __m256 upper = _mm256_castsi256_ps(_mm256_slli_epi32(er, 28)); /* sign bit: entry 8 or more */
                _Pragma("GCC unroll 4") for (int e = 0; e < 4; e++)
                    D[e] = _mm256_blendv_ps(D[e], _mm256_permutevar8x32_ps(hi[e], er), upper);
            }
            if (r == 0) { /* the first influence meets a zero sum: never negated */
                _Pragma("GCC unroll 4") for (int e = 0; e < 4; e++) S[e] = _mm256_mul_ps(wt, D[e]);
                continue;
            }
            /* dot with the running sum: ((D0 s0 + D1 s1) + D2 s2) + D3 s3 */
            const __m256 d01 = _mm256_add_ps(_mm256_mul_ps(D[0], S[0]), _mm256_mul_ps(D[1], S[1]));
            const __m256 d = _mm256_add_ps(_mm256_add_ps(d01, _mm256_mul_ps(D[2], S[2])), _mm256_mul_ps(D[3], S[3]));
            const __m256 live = _mm256_and_ps(_mm256_cmp_ps(wt, zero, _CMP_GT_OQ), valid);
            const __m256 flip = _mm256_and_ps(_mm256_cmp_ps(d, zero, _CMP_LT_OQ), live);
            neg = _mm256_or_si256(neg, _mm256_and_si256(_mm256_castps_si256(flip), _mm256_sllv_epi32(one, er)));
            if (r + 1 == k) break;
            /* a slot without weight adds ws D = +-0, which leaves a sum as it is (a sum that starts at +0 never
             * becomes -0), as the scalar helper's skip does */
            const __m256 ws = _mm256_xor_ps(wt, _mm256_and_ps(flip, sign));
            _Pragma("GCC unroll 4") for (int e = 0; e < 4; e++) S[e] = _mm256_add_ps(S[e], _mm256_mul_ps(ws, D[e]));
        }
        nb[h] = neg;
    }
}

enum { B_LBS, B_DQS };

AVX2_INLINE void one_half(const skl_kernel_args *a, const half_ref *r, const int method,
                          const int with_normals, const uint16_t *neg, const __m256i *nb) {
    const skl_bind *b = a->bind;
    __m256 px, py, pz, ox, oy, oz;
    load_soa3(b->rest_pos + 3 * r->v, &px, &py, &pz);
    if (method == B_LBS) {
        __m256 m[12];
        lbs_blend8(a, r, m);
        ox = _mm256_fmadd_ps(m[0], px, _mm256_fmadd_ps(m[3], py, _mm256_fmadd_ps(m[6], pz, m[9])));
        oy = _mm256_fmadd_ps(m[1], px, _mm256_fmadd_ps(m[4], py, _mm256_fmadd_ps(m[7], pz, m[10])));
        oz = _mm256_fmadd_ps(m[2], px, _mm256_fmadd_ps(m[5], py, _mm256_fmadd_ps(m[8], pz, m[11])));
        store_soa3(a->out_pos + 3 * r->v, ox, oy, oz, r->n);
        if (with_normals) {
            __m256 nx, ny, nz;
            load_soa3(b->rest_nrm + 3 * r->v, &nx, &ny, &nz);
            /* cof(A) n = n.x (a1 x a2) + n.y (a2 x a0) + n.z (a0 x a1), a0 a1 a2 the columns */
            const __m256 *a0 = m, *a1 = m + 3, *a2 = m + 6;
            __m256 c[3];
            _Pragma("GCC unroll 16") for (int i = 0; i < 3; i++) {
                const int j = (i + 1) % 3, k = (i + 2) % 3;
                const __m256 c12 = _mm256_fmsub_ps(a1[j], a2[k], _mm256_mul_ps(a1[k], a2[j]));
                const __m256 c20 = _mm256_fmsub_ps(a2[j], a0[k], _mm256_mul_ps(a2[k], a0[j]));
                const __m256 c01 = _mm256_fmsub_ps(a0[j], a1[k], _mm256_mul_ps(a0[k], a1[j]));
                c[i] = _mm256_fmadd_ps(nx, c12, _mm256_fmadd_ps(ny, c20, _mm256_mul_ps(nz, c01)));
            }
            __m256 uy, uz;
            const __m256 ux = unit_or_zero8(c[0], c[1], c[2], &uy, &uz);
            store_soa3(a->out_nrm + 3 * r->v, ux, uy, uz, r->n);
        }
    } else {
        __m256 q[8];
        dq_blend8(a, r, q, neg, nb);
        const __m256 inv2 = dq_inv2_8(q[0], q[1], q[2], q[3]);
        dq_point8(q, inv2, px, py, pz, &ox, &oy, &oz);
        store_soa3(a->out_pos + 3 * r->v, ox, oy, oz, r->n);
        if (with_normals) {
            __m256 nx, ny, nz;
            load_soa3(b->rest_nrm + 3 * r->v, &nx, &ny, &nz);
            rotate8(q[0], q[1], q[2], q[3], inv2, &nx, &ny, &nz);
            store_soa3(a->out_nrm + 3 * r->v, nx, ny, nz, r->n);
        }
    }
}

AVX2_INLINE void run_blocks8(const skl_kernel_args *a, size_t c0, size_t c1, const int method, const int with_normals) {
    const skl_bind *b = a->bind;
    for (size_t c = c0; c < c1; c++) {
        uint32_t blk = b->chunk_block ? b->chunk_block[c] : SKL_NO_BLOCK;
        /* DQS under Blender's rule (as kernels_avx512.c): where the rules may part, the blocks' lanes are signed by
         * masks, and a chunk without blocks runs the scalar kernel, which follows the rule itself */
        /* A chunk with blocks takes the rule wherever two of its bones are marked (no exact test: the masks cost less,
         * and where the rules agree they give the strongest rule's result, bitwise) */
        const uint8_t *sus = a->sign_suspect;
        const int blender = method == B_DQS && sus &&
                            (a->sign_all || (blk != SKL_NO_BLOCK ? skl_sign_chunk_marked(b, sus, c)
                                                                 : skl_sign_chunk_differs(b, a->dqs, sus, c)));
        if (blender && blk == SKL_NO_BLOCK) {
            skl_kernel_args t = *a;
            t.ordered = 1;
            (with_normals ? skl_dqs_n_scalar : skl_dqs_scalar)(&t, c, c + 1);
            continue;
        }
        if (blk == SKL_NO_BLOCK) {
            if (method == B_LBS) lbs_chunks(a, c, c + 1, with_normals);
            else dqs_chunks(a, c, c + 1, with_normals);
            continue;
        }
        const size_t v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
        for (size_t g = 0; g < nv; g += SKL_BLOCK, blk++) {
            const skl_block *B = b->blocks + blk;
            uint16_t neg_[SKL_BLOCK * SKL_MAX_INFLUENCES];
            __m256i nb_[2];
            const uint16_t *neg = NULL;
            const __m256i *nb = NULL;
            if (blender) {
                const size_t n = nv - g < SKL_BLOCK ? nv - g : SKL_BLOCK;
                if (B->n <= 16 && b->ord_entry) {
                    block_signs8(a, c, g, n, B, b->entries + B->first, nb_);
                    nb = nb_;
                } else {
                    skl_sign_block_masks(b, a->dqs, c, g, n, b->entries + B->first, B->n, neg_);
                    neg = neg_;
                }
            }
            for (unsigned h = 0; h < 2; h++) {
                const size_t first = g + 8u * h;
                if (first >= nv) break;
                const half_ref r = {B, b->entries + B->first, b->entry_w + SKL_BLOCK * (size_t)B->first + 8u * h,
                                    v0 + first, nv - first < 8 ? nv - first : 8, h};
                one_half(a, &r, method, with_normals, neg, nb ? nb + h : NULL);
            }
        }
    }
}

AVX2 void skl_lbs_avx2(const skl_kernel_args *a, size_t c0, size_t c1) { run_blocks8(a, c0, c1, B_LBS, 0); }
AVX2 void skl_lbs_n_avx2(const skl_kernel_args *a, size_t c0, size_t c1) { run_blocks8(a, c0, c1, B_LBS, 1); }
AVX2 void skl_dqs_avx2(const skl_kernel_args *a, size_t c0, size_t c1) { run_blocks8(a, c0, c1, B_DQS, 0); }
AVX2 void skl_dqs_n_avx2(const skl_kernel_args *a, size_t c0, size_t c1) { run_blocks8(a, c0, c1, B_DQS, 1); }

/* Signed real and dual parts of slot j for the 8 lanes: from the pair table when the bind has one, else signed
 * here against the strongest influence (q0, the lanes' slot-0 real parts), with the scalar kernels' dot order. */
AVX2_INLINE __m256 signed_slot(const skl_kernel_args *a, const uint16_t *bo, const uint16_t *pg, const float *w,
                               size_t j, const __m256 q0[4], __m256 real[4], __m256 dual[4]) {
    const __m256 ws = _mm256_loadu_ps(w + 8 * j);
    if (pg) {
        load_half(a->pair_dqs, pg + 8 * j, 0, real);
        load_half(a->pair_dqs, pg + 8 * j, 4, dual);
        return ws;
    }
    load_half(a->dqs, bo + 8 * j, 0, real);
    load_half(a->dqs, bo + 8 * j, 4, dual);
    const __m256 dot = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(real[0], q0[0]), _mm256_mul_ps(real[2], q0[2])),
                                     _mm256_add_ps(_mm256_mul_ps(real[1], q0[1]), _mm256_mul_ps(real[3], q0[3])));
    const __m256 neg = _mm256_cmp_ps(dot, _mm256_setzero_ps(), _CMP_LT_OQ);
    const __m256 flip = _mm256_and_ps(neg, _mm256_set1_ps(-0.0f));
    for (int e = 0; e < 4; e++) {
        real[e] = _mm256_xor_ps(real[e], flip);
        dual[e] = _mm256_xor_ps(dual[e], flip);
    }
    return ws;
}

/* DQS with Blender's scale split (see the scalar kernel): each bone's scale matrix SC moves the vertex, and the
 * move d = SC p - p goes into that bone's dual part, dual += 0.5 q (0, d); normals get the cofactor of the blended
 * SC, then the blended rotation. 8 vertices a lane; the SC columns are transposed in registers. */
AVX2_INLINE void dqs_scaled_chunks(const skl_kernel_args *a, size_t c0, size_t c1, const int with_normals) {
    const skl_bind *b = a->bind;
    const __m256 half = _mm256_set1_ps(0.5f);
    for (size_t c = c0; c < c1; c++) {
        const size_t k = b->chunk_k[c], v0 = c * SKL_CHUNK, nv = skl_chunk_vertices(b, c);
        const float *wc = b->weights + b->chunk_base[c];
        const uint16_t *bc = b->bones + b->chunk_base[c];
        const uint16_t *pc = b->pairs ? b->pairs + b->chunk_base[c] : NULL;
        for (size_t g = 0; g < nv; g += 8) {
            const size_t ng = nv - g < 8 ? nv - g : 8;
            const float *w = wc + g * k;
            const uint16_t *bo = bc + g * k;
            const uint16_t *pg = pc ? pc + g * k : NULL;
            const size_t v = v0 + g;
            __m256 px, py, pz;
            load_soa3(b->rest_pos + 3 * v, &px, &py, &pz);
            __m256 acc[8], S[9];
            if (pg) {
                /* Pair table: per lane, blend the signed real part, the dual part's affine map G and the unsigned
                 * SC (4 FMAs a slot, as LBS), transpose once, then dual = G [p; 1]. */
                __m256 R0[8], R1[8], R2[8], R3[8];
                for (size_t l = 0; l < 8; l++) {
                    __m256 s0 = _mm256_setzero_ps(), s1 = s0, s2 = s0, s3 = s0;
                    for (size_t j = 0; j < k; j++) {
                        const float *T = a->pair_dqs + SKL_PAIR_SCALED_FLOATS * pg[8 * j + l];
                        const __m256 wj = _mm256_broadcast_ss(w + 8 * j + l);
                        s0 = _mm256_fmadd_ps(wj, _mm256_load_ps(T), s0);
                        s1 = _mm256_fmadd_ps(wj, _mm256_load_ps(T + 8), s1);
                        s2 = _mm256_fmadd_ps(wj, _mm256_load_ps(T + 16), s2);
                        if (with_normals) s3 = _mm256_fmadd_ps(wj, _mm256_load_ps(T + 24), s3);
                    }
                    R0[l] = s0, R1[l] = s1, R2[l] = s2, R3[l] = s3;
                }
                transpose8(R0); /* w x y z | G0 (w x y z) */
                transpose8(R1); /* G1 | G2 */
                transpose8(R2); /* G3 | S0 (x y z -) */
                for (int e = 0; e < 4; e++) {
                    acc[e] = R0[e];
                    acc[4 + e] = _mm256_fmadd_ps(R0[4 + e], px,
                                                 _mm256_fmadd_ps(R1[e], py, _mm256_fmadd_ps(R1[4 + e], pz, R2[e])));
                }
                if (with_normals) {
                    transpose8(R3); /* S1 (x y z -) | S2 (x y z -) */
                    for (int e = 0; e < 3; e++) {
                        S[e] = R2[4 + e];
                        S[3 + e] = R3[e];
                        S[6 + e] = R3[4 + e];
                    }
                }
            } else {
                __m256 q0[4];
                load_half(a->dqs, bo, 0, q0);
                for (int e = 0; e < 8; e++) acc[e] = _mm256_setzero_ps();
                for (int e = 0; e < 9; e++) S[e] = _mm256_setzero_ps();
                for (size_t j = 0; j < k; j++) {
                    __m256 q[4], d[4], C01[8], C23[8];
                    const __m256 ws = signed_slot(a, bo, pg, w, j, q0, q, d);
                    for (int l = 0; l < 8; l++) {
                        const float *C = a->scales + SKL_MAT_FLOATS * bo[8 * j + (size_t)l];
                        C01[l] = _mm256_load_ps(C);
                        C23[l] = _mm256_load_ps(C + 8);
                    }
                    transpose8(C01); /* c0x c0y c0z - c1x c1y c1z - */
                    transpose8(C23); /* c2x c2y c2z - c3x c3y c3z - */
                    /* m = SC p - p */
                    const __m256 mx = _mm256_fmadd_ps(
                        C01[0], px,
                        _mm256_fmadd_ps(C01[4], py, _mm256_fmadd_ps(C23[0], pz, _mm256_sub_ps(C23[4], px))));
                    const __m256 my = _mm256_fmadd_ps(
                        C01[1], px,
                        _mm256_fmadd_ps(C01[5], py, _mm256_fmadd_ps(C23[1], pz, _mm256_sub_ps(C23[5], py))));
                    const __m256 mz = _mm256_fmadd_ps(
                        C01[2], px,
                        _mm256_fmadd_ps(C01[6], py, _mm256_fmadd_ps(C23[2], pz, _mm256_sub_ps(C23[6], pz))));
                    /* dual + 0.5 q (0, m): w part -(qv . m), vector part qw m + qv x m */
                    const __m256 hw = _mm256_fmadd_ps(q[1], mx, _mm256_fmadd_ps(q[2], my, _mm256_mul_ps(q[3], mz)));
                    const __m256 hx = _mm256_fmadd_ps(q[0], mx, _mm256_fmsub_ps(q[2], mz, _mm256_mul_ps(q[3], my)));
                    const __m256 hy = _mm256_fmadd_ps(q[0], my, _mm256_fmsub_ps(q[3], mx, _mm256_mul_ps(q[1], mz)));
                    const __m256 hz = _mm256_fmadd_ps(q[0], mz, _mm256_fmsub_ps(q[1], my, _mm256_mul_ps(q[2], mx)));
                    d[0] = _mm256_fnmadd_ps(half, hw, d[0]);
                    d[1] = _mm256_fmadd_ps(half, hx, d[1]);
                    d[2] = _mm256_fmadd_ps(half, hy, d[2]);
                    d[3] = _mm256_fmadd_ps(half, hz, d[3]);
                    for (int e = 0; e < 4; e++) {
                        acc[e] = _mm256_fmadd_ps(ws, q[e], acc[e]);
                        acc[4 + e] = _mm256_fmadd_ps(ws, d[e], acc[4 + e]);
                    }
                    if (with_normals) { /* blended scale matrix, weights unsigned */
                        S[0] = _mm256_fmadd_ps(ws, C01[0], S[0]);
                        S[1] = _mm256_fmadd_ps(ws, C01[1], S[1]);
                        S[2] = _mm256_fmadd_ps(ws, C01[2], S[2]);
                        S[3] = _mm256_fmadd_ps(ws, C01[4], S[3]);
                        S[4] = _mm256_fmadd_ps(ws, C01[5], S[4]);
                        S[5] = _mm256_fmadd_ps(ws, C01[6], S[5]);
                        S[6] = _mm256_fmadd_ps(ws, C23[0], S[6]);
                        S[7] = _mm256_fmadd_ps(ws, C23[1], S[7]);
                        S[8] = _mm256_fmadd_ps(ws, C23[2], S[8]);
                    }
                }
            }
            const __m256 inv2 = dq_inv2_8(acc[0], acc[1], acc[2], acc[3]);
            __m256 ox, oy, oz;
            dq_point8(acc, inv2, px, py, pz, &ox, &oy, &oz);
            store_soa3(a->out_pos + 3 * v, ox, oy, oz, ng);
            if (with_normals) {
                __m256 nx, ny, nz;
                load_soa3(b->rest_nrm + 3 * v, &nx, &ny, &nz);
                /* cof(S) n with S's columns (S0 S1 S2), (S3 S4 S5), (S6 S7 S8) */
                const __m256 c12x = _mm256_fmsub_ps(S[4], S[8], _mm256_mul_ps(S[5], S[7]));
                const __m256 c12y = _mm256_fmsub_ps(S[5], S[6], _mm256_mul_ps(S[3], S[8]));
                const __m256 c12z = _mm256_fmsub_ps(S[3], S[7], _mm256_mul_ps(S[4], S[6]));
                const __m256 c20x = _mm256_fmsub_ps(S[7], S[2], _mm256_mul_ps(S[8], S[1]));
                const __m256 c20y = _mm256_fmsub_ps(S[8], S[0], _mm256_mul_ps(S[6], S[2]));
                const __m256 c20z = _mm256_fmsub_ps(S[6], S[1], _mm256_mul_ps(S[7], S[0]));
                const __m256 c01x = _mm256_fmsub_ps(S[1], S[5], _mm256_mul_ps(S[2], S[4]));
                const __m256 c01y = _mm256_fmsub_ps(S[2], S[3], _mm256_mul_ps(S[0], S[5]));
                const __m256 c01z = _mm256_fmsub_ps(S[0], S[4], _mm256_mul_ps(S[1], S[3]));
                const __m256 cx = _mm256_fmadd_ps(nx, c12x, _mm256_fmadd_ps(ny, c20x, _mm256_mul_ps(nz, c01x)));
                const __m256 cy = _mm256_fmadd_ps(nx, c12y, _mm256_fmadd_ps(ny, c20y, _mm256_mul_ps(nz, c01y)));
                const __m256 cz = _mm256_fmadd_ps(nx, c12z, _mm256_fmadd_ps(ny, c20z, _mm256_mul_ps(nz, c01z)));
                /* rotate: c + inv2 v x (v x c + w c) */
                __m256 rx = cx, ry = cy, rz = cz;
                rotate8(acc[0], acc[1], acc[2], acc[3], inv2, &rx, &ry, &rz);
                __m256 uny, unz;
                const __m256 unx = unit_or_zero8(rx, ry, rz, &uny, &unz);
                store_soa3(a->out_nrm + 3 * v, unx, uny, unz, ng);
            }
        }
    }
}

AVX2 void skl_dqs_scaled_avx2(const skl_kernel_args *a, size_t c0, size_t c1) { dqs_scaled_chunks(a, c0, c1, 0); }
AVX2 void skl_dqs_scaled_n_avx2(const skl_kernel_args *a, size_t c0, size_t c1) { dqs_scaled_chunks(a, c0, c1, 1); }

#else
typedef int skl_iso_c_wants_a_declaration; /* in every file, even one with nothing for this CPU */
#endif
