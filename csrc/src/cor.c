/* cor.c - Optimized Centers of Rotation (Le and Hodgins, SIGGRAPH 2016): each vertex's centre
 *   c_i = sum_t s(w_i, w_t) a_t c_t / sum_t s(w_i, w_t) a_t
 * over the mesh's triangles t (area a_t, centroid c_t, mean weights w_t), with the paper's similarity
 *   s(w_p, w_v) = sum_{j<k} w_pj w_pk w_vj w_vk exp(-(w_pj w_vk - w_pk w_vj)^2 / sigma^2).
 * Not the paper's every-vertex-by-every-triangle loop: s is a sum over bone pairs (j, k) that both weight vectors
 * hold, so each triangle piece is filed under each of its pairs, and the pieces of a pair whose two weights
 * quantise alike are merged into one entry (summed area, area-weighted centroid and weights). A vertex then visits,
 * for each of its pairs, that pair's entries only; vertices with equal weights share one centre. Triangles whose
 * weights change by more than the subdivision threshold along an edge are cut into n^2 similar pieces first.
 * Entries are built in triangle order and visited in key order, each centre by one thread: the result does not
 * depend on the thread count. */
#include "internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Steps a merged pair weight is quantised to. Merged entries keep their area-weighted mean weights, so merging
 * within a cell of 1/32 (against sigma = 0.1) moves s little; coarse enough that a pair has a few hundred entries
 * (the cost of every vertex visit), not one a piece. */
#define COR_Q 32.0
/* Most pieces per edge (subdivide >= 0.05 and weights in [0, 1] need at most 21). */
#define COR_MAX_CUTS 32
#define COR_MAX_BONES 8

typedef struct sparse {
    uint32_t *off;  /* n_vertices + 1 */
    uint16_t *bone; /* bone ascending */
    double *w;
} sparse;

/* One merged entry of a pair: sums over its pieces. */
typedef struct cor_acc {
    double a, ax, ay, az, aj, ak;
} cor_acc;

typedef struct cor_map {
    uint64_t *keys; /* bone j << 48 | bone k << 32 | qj << 16 | qk; UINT64_MAX = empty */
    uint32_t *slot; /* index into acc */
    size_t cap, n;
    uint64_t *ekeys; /* n entries, in insertion order */
    cor_acc *acc;
    size_t ecap;
} cor_map;

static uint64_t mix64(uint64_t x)
{
    x ^= x >> 33;
    x *= 0xff51afd7ed558ccdull;
    x ^= x >> 33;
    x *= 0xc4ceb9fe1a85ec53ull;
    x ^= x >> 33;
    return x;
}

static int map_grow(cor_map *m)
{
    size_t cap = m->cap ? 2 * m->cap : 1024;
    uint64_t *keys = malloc(cap * sizeof *keys);
    uint32_t *slot = malloc(cap * sizeof *slot);
    if (!keys || !slot) {
        free(keys);
        free(slot);
        return 0;
    }
    memset(keys, 0xFF, cap * sizeof *keys);
    for (size_t i = 0; i < m->cap; i++) {
        if (m->keys[i] == UINT64_MAX) continue;
        size_t h = (size_t)mix64(m->keys[i]) & (cap - 1);
        while (keys[h] != UINT64_MAX) h = (h + 1) & (cap - 1);
        keys[h] = m->keys[i];
        slot[h] = m->slot[i];
    }
    free(m->keys);
    free(m->slot);
    m->keys = keys;
    m->slot = slot;
    m->cap = cap;
    return 1;
}

static int map_add(cor_map *m, uint64_t key, double a, const double c[3], double wj, double wk)
{
    if (2 * (m->n + 1) > m->cap && !map_grow(m)) return 0;
    size_t h = (size_t)mix64(key) & (m->cap - 1);
    while (m->keys[h] != key && m->keys[h] != UINT64_MAX) h = (h + 1) & (m->cap - 1);
    if (m->keys[h] == UINT64_MAX) {
        if (m->n == m->ecap) {
            size_t ecap = m->ecap ? 2 * m->ecap : 1024;
            uint64_t *ek = realloc(m->ekeys, ecap * sizeof *ek);
            if (!ek) return 0;
            m->ekeys = ek;
            cor_acc *acc = realloc(m->acc, ecap * sizeof *acc);
            if (!acc) return 0;
            m->acc = acc;
            m->ecap = ecap;
        }
        m->keys[h] = key;
        m->slot[h] = (uint32_t)m->n;
        m->ekeys[m->n] = key;
        memset(&m->acc[m->n], 0, sizeof(cor_acc));
        m->n++;
    }
    cor_acc *e = &m->acc[m->slot[h]];
    e->a += a;
    e->ax += a * c[0];
    e->ay += a * c[1];
    e->az += a * c[2];
    e->aj += a * wj;
    e->ak += a * wk;
    return 1;
}

static void map_free(cor_map *m)
{
    free(m->keys);
    free(m->slot);
    free(m->ekeys);
    free(m->acc);
}

/* Each vertex's COR_MAX_BONES strongest influences, bone ascending (the layout holds them weight descending); rest
 * vertices none. The cap bounds the work a triangle makes (pieces x pairs of its bones) on skins with dozens of
 * influences a vertex; the weakest influences add little to s, which weighs each pair by its weights' product. */
static int32_t gather_sparse(const skl_bind *b, sparse *s)
{
    s->off = malloc((b->n_vertices + 1) * sizeof *s->off);
    s->bone = malloc((b->n_influences ? b->n_influences : 1) * sizeof *s->bone);
    s->w = malloc((b->n_influences ? b->n_influences : 1) * sizeof *s->w);
    if (!s->off || !s->bone || !s->w) return SKL_ERR_OUT_OF_MEMORY;
    size_t n = 0;
    for (size_t c = 0; c < b->n_chunks; c++) {
        const size_t k = b->chunk_k[c], base = b->chunk_base[c], nv = skl_chunk_vertices(b, c);
        for (size_t i = 0; i < nv; i++) {
            const size_t v = c * SKL_CHUNK + i, first = n;
            s->off[v] = (uint32_t)n;
            for (size_t j = 0; j < k && n - first < COR_MAX_BONES; j++) {
                const size_t sl = base + skl_slot(i, j, k);
                const float w = b->weights[sl];
                const uint16_t bo = b->bones[sl];
                if (w == 0.0f || bo >= b->n_bones || n >= b->n_influences) continue;
                /* insertion by bone */
                size_t p = n++;
                while (p > first && s->bone[p - 1] > bo) {
                    s->bone[p] = s->bone[p - 1];
                    s->w[p] = s->w[p - 1];
                    p--;
                }
                s->bone[p] = bo;
                s->w[p] = w;
            }
        }
    }
    s->off[b->n_vertices] = (uint32_t)n;
    return SKL_OK;
}

static uint64_t quant(double w)
{
    double q = floor(w * COR_Q + 0.5);
    return q < 0.0 ? 0u : q > COR_Q ? (uint64_t)COR_Q : (uint64_t)q;
}

/* Files the pieces of one triangle under their bone pairs. 0 on out of memory. */
static int add_triangle(cor_map *m, const skl_bind *b, const sparse *s, const uint32_t t[3], double eps,
                        uint16_t *ub, double *uw)
{
    const float *P = b->rest_pos;
    double p[3][3];
    for (int r = 0; r < 3; r++)
        for (int e = 0; e < 3; e++) p[r][e] = P[3 * (size_t)t[r] + (size_t)e];
    const double e1[3] = {p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]};
    const double e2[3] = {p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]};
    const double cx = e1[1] * e2[2] - e1[2] * e2[1], cy = e1[2] * e2[0] - e1[0] * e2[2],
                 cz = e1[0] * e2[1] - e1[1] * e2[0];
    const double area = 0.5 * sqrt(cx * cx + cy * cy + cz * cz);
    if (!(area > 0.0)) return 1;
    /* union of the three bone lists (each ascending), with each corner's weight: ub[m], uw[3m + corner] */
    size_t pos[3] = {s->off[t[0]], s->off[t[1]], s->off[t[2]]};
    const size_t end[3] = {s->off[t[0] + 1], s->off[t[1] + 1], s->off[t[2] + 1]};
    size_t nu = 0;
    double d = 0.0;
    for (;;) {
        uint32_t lo = UINT32_MAX;
        for (int r = 0; r < 3; r++)
            if (pos[r] < end[r] && s->bone[pos[r]] < lo) lo = s->bone[pos[r]];
        if (lo == UINT32_MAX) break;
        ub[nu] = (uint16_t)lo;
        for (int r = 0; r < 3; r++) {
            uw[3 * nu + (size_t)r] = 0.0;
            if (pos[r] < end[r] && s->bone[pos[r]] == lo) uw[3 * nu + (size_t)r] = s->w[pos[r]++];
        }
        const double *w = uw + 3 * nu;
        d = fmax(d, fmax(fabs(w[0] - w[1]), fmax(fabs(w[1] - w[2]), fabs(w[2] - w[0]))));
        nu++;
    }
    if (nu < 2) return 1; /* one bone: no pair, s = 0 for every vertex */
    /* n pieces an edge so each piece's weight difference d / n is below eps */
    int n = (int)floor(d / eps) + 1;
    if (n > COR_MAX_CUTS) n = COR_MAX_CUTS;
    const double pa = area / ((double)n * (double)n), inv_n = 1.0 / (double)n;
    for (int i = 0; i < n; i++) {
        for (int j = 0; i + j < n; j++) {
            for (int flip = 0; flip < 2; flip++) {
                if (flip && i + j + 1 >= n) break;
                /* barycentric centroid of the piece: upright (i, j) or the inverted one beside it */
                const double u = ((double)i + (flip ? 2.0 : 1.0) / 3.0) * inv_n;
                const double v = ((double)j + (flip ? 2.0 : 1.0) / 3.0) * inv_n;
                const double w0 = 1.0 - u - v;
                const double c[3] = {w0 * p[0][0] + u * p[1][0] + v * p[2][0], w0 * p[0][1] + u * p[1][1] + v * p[2][1],
                                     w0 * p[0][2] + u * p[1][2] + v * p[2][2]};
                for (size_t x = 0; x < nu; x++) {
                    const double wx = w0 * uw[3 * x] + u * uw[3 * x + 1] + v * uw[3 * x + 2];
                    if (!(wx > 0.0)) continue;
                    for (size_t y = x + 1; y < nu; y++) {
                        const double wy = w0 * uw[3 * y] + u * uw[3 * y + 1] + v * uw[3 * y + 2];
                        if (!(wy > 0.0)) continue;
                        const uint64_t key =
                            (uint64_t)ub[x] << 48 | (uint64_t)ub[y] << 32 | quant(wx) << 16 | quant(wy);
                        if (!map_add(m, key, pa, c, wx, wy)) return 0;
                    }
                }
            }
        }
    }
    return 1;
}

/* The merged entries, ready to visit, by key; one array a quantity (4-wide loads). */
typedef struct cor_entries {
    double *tj, *tk, *tjk, *a, *ax, *ay, *az;
} cor_entries;

typedef struct cor_job {
    skl_kernel_args base; /* first: the pool hands this pointer to the worker function */
    const sparse *s;
    const uint64_t *keys; /* sorted */
    cor_entries ent;
    size_t n_ent;
    const uint32_t *uniq; /* a vertex of each distinct weight vector */
    size_t n_uniq;
    double *out;          /* 3 per distinct vector */
    double inv_s2;
} cor_job;

#define COR_UNIQ_PER_TASK 16u

/* First entry whose key is >= key. */
static size_t lower_bound(const uint64_t *k, size_t n, uint64_t key)
{
    size_t lo = 0, hi = n;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (k[mid] < key) lo = mid + 1;
        else hi = mid;
    }
    return lo;
}

/* exp(-x) for x >= 0, 4 at a time, no libm call (the inner loop's cost): x = n ln2 + r, |r| <= ln2/2, exp(-r) by a
 * degree-7 Taylor polynomial (relative error below 1e-8), 2^-n by the exponent bits. x is capped at 700 (the
 * result is then ~1e-304, far below any term that counts). GCC vector extensions: SSE2 or better, same results on
 * every thread. */
typedef double v4d __attribute__((vector_size(32)));
typedef int64_t v4l __attribute__((vector_size(32)));

static inline __attribute__((always_inline)) void exp_neg4(v4d *xio)
{
    v4d x = *xio;
    const v4d cap = {700.0, 700.0, 700.0, 700.0};
    const v4l over = x > cap;
    x = (v4d)(((v4l)x & ~over) | ((v4l)cap & over));
    const double magic = 6755399441055744.0; /* 1.5 * 2^52: adding it rounds to an integer in the low bits */
    const v4d m4 = {magic, magic, magic, magic};
    const v4d t = x * 1.4426950408889634 + m4;
    const v4d n = t - m4;
    const v4l ni = (v4l)t - (v4l)m4;
    const v4d r = -((x - n * 0.6931471803691238) - n * 1.9082149292705877e-10); /* -r, as a Cody-Waite split */
    v4d p = r * (1.0 / 5040.0) + (1.0 / 720.0);
    p = p * r + (1.0 / 120.0);
    p = p * r + (1.0 / 24.0);
    p = p * r + (1.0 / 6.0);
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    const v4l bits = (1023 - ni) << 52;
    *xio = p * (v4d)bits;
}

#define LOAD4(v, p) memcpy(&(v), (p), sizeof(v4d))

static inline __attribute__((always_inline)) void centre_body(const skl_kernel_args *a, size_t t0, size_t t1)
{
    const cor_job *J = (const cor_job *)(const void *)a;
    const cor_entries *E = &J->ent;
    size_t u1 = t1 * COR_UNIQ_PER_TASK;
    if (u1 > J->n_uniq) u1 = J->n_uniq;
    for (size_t u = t0 * COR_UNIQ_PER_TASK; u < u1; u++) {
        const uint32_t v = J->uniq[u];
        const size_t o0 = J->s->off[v], o1 = J->s->off[v + 1];
        v4d nx = {0}, ny = {0}, nz = {0}, dn = {0};
        for (size_t x = o0; x < o1; x++) {
            for (size_t y = x + 1; y < o1; y++) {
                const double wj = J->s->w[x], wk = J->s->w[y], wjk = wj * wk;
                const uint64_t pair = (uint64_t)J->s->bone[x] << 48 | (uint64_t)J->s->bone[y] << 32;
                const size_t e0 = lower_bound(J->keys, J->n_ent, pair);
                const size_t e1 = e0 + lower_bound(J->keys + e0, J->n_ent - e0, pair + (1ull << 32));
                const v4d vj = {wj, wj, wj, wj}, vk = {wk, wk, wk, wk}, s2 = {J->inv_s2, J->inv_s2, J->inv_s2, J->inv_s2};
                const v4d vjk = {wjk, wjk, wjk, wjk};
                for (size_t e = e0; e < e1; e += 4) {
                    v4d tj, tk, tjk, ea, ex, ey, ez;
                    if (e + 4 <= e1) {
                        LOAD4(tj, E->tj + e), LOAD4(tk, E->tk + e), LOAD4(tjk, E->tjk + e);
                        LOAD4(ea, E->a + e), LOAD4(ex, E->ax + e), LOAD4(ey, E->ay + e), LOAD4(ez, E->az + e);
                    } else { /* the range's tail: missing lanes weigh 0 */
                        tj = tk = tjk = ea = ex = ey = ez = (v4d){0};
                        for (size_t l = 0; e + l < e1; l++) {
                            tj[l] = E->tj[e + l], tk[l] = E->tk[e + l], tjk[l] = E->tjk[e + l];
                            ea[l] = E->a[e + l], ex[l] = E->ax[e + l], ey[l] = E->ay[e + l], ez[l] = E->az[e + l];
                        }
                    }
                    const v4d diff = vj * tk - vk * tj;
                    v4d g = diff * diff * s2;
                    exp_neg4(&g);
                    const v4d sim = vjk * tjk * g;
                    nx += sim * ex;
                    ny += sim * ey;
                    nz += sim * ez;
                    dn += sim * ea;
                }
            }
        }
        const double num[3] = {(nx[0] + nx[1]) + (nx[2] + nx[3]), (ny[0] + ny[1]) + (ny[2] + ny[3]),
                               (nz[0] + nz[1]) + (nz[2] + nz[3])};
        const double den = (dn[0] + dn[1]) + (dn[2] + dn[3]);
        double *o = J->out + 3 * u;
        if (den > 0.0) {
            /* a convex combination of centroids: finite, inside the mesh's bounds */
            o[0] = num[0] / den;
            o[1] = num[1] / den;
            o[2] = num[2] / den;
        } else {
            o[0] = o[1] = o[2] = NAN; /* nothing similar: each vertex of this vector keeps its own rest position */
        }
    }
}

/* The same code twice: plain (SSE2), and compiled for AVX2 where the context uses it (one register a v4d). No
 * contraction into FMA in ISO C mode, so both give the same bits. */
static void centre_tasks(const skl_kernel_args *a, size_t t0, size_t t1) { centre_body(a, t0, t1); }
#if SKL_X86_64
__attribute__((target("avx2"))) static void centre_tasks_avx2(const skl_kernel_args *a, size_t t0, size_t t1)
{
    centre_body(a, t0, t1);
}
#else
#define centre_tasks_avx2 centre_tasks /* no AVX2 on this CPU: the context's level is never AVX2 here */
#endif

/* Same weight vector (bones and weight bits)? */
static int same_weights(const sparse *s, uint32_t a, uint32_t b)
{
    const size_t na = s->off[a + 1] - s->off[a], nb = s->off[b + 1] - s->off[b];
    if (na != nb) return 0;
    for (size_t i = 0; i < na; i++)
        if (s->bone[s->off[a] + i] != s->bone[s->off[b] + i] || s->w[s->off[a] + i] != s->w[s->off[b] + i]) return 0;
    return 1;
}

static uint64_t weights_hash(const sparse *s, uint32_t v)
{
    uint64_t h = 0x9E3779B97F4A7C15ull;
    for (size_t i = s->off[v]; i < s->off[v + 1]; i++) {
        uint64_t bits;
        memcpy(&bits, &s->w[i], sizeof bits);
        h = mix64(h ^ bits ^ ((uint64_t)s->bone[i] << 52));
    }
    return h;
}

static int by_key(const void *x, const void *y)
{
    const uint64_t a = *(const uint64_t *)x, b = *(const uint64_t *)y;
    return a < b ? -1 : a > b;
}

static int32_t compute(skl_context *ctx, skl_bind *b, size_t n_tri, const uint32_t *tri, double sigma, double eps,
                       float **out_centers)
{
    const size_t n = b->n_vertices;
    int32_t rc = SKL_OK;
    sparse s = {0};
    cor_map m = {0};
    uint64_t *sorted = NULL, *ukeys = NULL;
    double *ent = NULL;
    uint32_t *uniq = NULL, *vid = NULL, *utab = NULL;
    double *ucen = NULL;
    uint16_t *ub = NULL;
    double *uw = NULL;
    float *cen = NULL;

    rc = gather_sparse(b, &s);
    if (rc != SKL_OK) goto done;
    ub = malloc(3 * COR_MAX_BONES * sizeof *ub);
    uw = malloc(9 * COR_MAX_BONES * sizeof *uw);
    if (!ub || !uw) goto oom;
    for (size_t t = 0; t < n_tri; t++)
        if (!add_triangle(&m, b, &s, tri + 3 * t, eps, ub, uw)) goto oom;

    /* entries by key: each pair's entries contiguous, in an order that does not depend on anything but the mesh */
    const size_t ne = m.n;
    sorted = malloc((ne ? ne : 1) * 2 * sizeof *sorted);
    ukeys = malloc((ne ? ne : 1) * sizeof *ukeys);
    ent = malloc((ne ? ne : 1) * 7 * sizeof *ent);
    if (!sorted || !ukeys || !ent) goto oom;
    const cor_entries E = {ent, ent + ne, ent + 2 * ne, ent + 3 * ne, ent + 4 * ne, ent + 5 * ne, ent + 6 * ne};
    for (size_t i = 0; i < ne; i++) {
        sorted[2 * i] = m.ekeys[i];
        sorted[2 * i + 1] = i;
    }
    qsort(sorted, ne, 2 * sizeof *sorted, by_key); /* keys are distinct: the order is total */
    for (size_t i = 0; i < ne; i++) {
        const cor_acc *A = &m.acc[sorted[2 * i + 1]];
        ukeys[i] = sorted[2 * i];
        E.tj[i] = A->aj / A->a;
        E.tk[i] = A->ak / A->a;
        E.tjk[i] = E.tj[i] * E.tk[i];
        E.a[i] = A->a;
        E.ax[i] = A->ax;
        E.ay[i] = A->ay;
        E.az[i] = A->az;
    }

    /* distinct weight vectors of the vertices with two bones or more, in vertex order */
    size_t cap = 16;
    while (cap < 2 * n) cap <<= 1;
    utab = malloc(cap * sizeof *utab);
    vid = malloc(n * sizeof *vid);
    uniq = malloc(n * sizeof *uniq);
    if (!utab || !vid || !uniq) goto oom;
    memset(utab, 0xFF, cap * sizeof *utab);
    size_t nu = 0;
    for (size_t v = 0; v < n; v++) {
        vid[v] = UINT32_MAX;
        if (s.off[v + 1] - s.off[v] < 2) continue;
        size_t h = (size_t)weights_hash(&s, (uint32_t)v) & (cap - 1);
        while (utab[h] != UINT32_MAX && !same_weights(&s, uniq[utab[h]], (uint32_t)v)) h = (h + 1) & (cap - 1);
        if (utab[h] == UINT32_MAX) {
            utab[h] = (uint32_t)nu;
            uniq[nu++] = (uint32_t)v;
        }
        vid[v] = utab[h];
    }
    ucen = malloc((nu ? nu : 1) * 3 * sizeof *ucen);
    const size_t n_vec = 3 * skl_round8(n) + 4;
    cen = skl_aligned_alloc((n_vec * sizeof(float) + 63u) & ~(size_t)63u);
    if (!ucen || !cen) goto oom;

    cor_job job = {{b, NULL, NULL, NULL, NULL, NULL, NULL, NULL, 0, NULL, 0}, &s, ukeys, E, ne, uniq, nu, ucen, 1.0 / (sigma * sigma)};
    skl_pool_run(&ctx->pool, ctx->simd >= SKL_SIMD_AVX2 ? centre_tasks_avx2 : centre_tasks, &job.base, (nu + COR_UNIQ_PER_TASK - 1) / COR_UNIQ_PER_TASK);

    for (size_t v = 0; v < n; v++) {
        for (int e = 0; e < 3; e++)
            cen[3 * v + (size_t)e] = vid[v] == UINT32_MAX || isnan(ucen[3 * (size_t)vid[v]])
                                         ? b->rest_pos[3 * v + (size_t)e]
                                         : (float)ucen[3 * (size_t)vid[v] + (size_t)e];
    }
    memset(cen + 3 * n, 0, (n_vec - 3 * n) * sizeof(float));
    *out_centers = cen;
    cen = NULL;
    goto done;
oom:
    rc = SKL_ERR_OUT_OF_MEMORY;
done:
    free(s.off);
    free(s.bone);
    free(s.w);
    map_free(&m);
    free(sorted);
    free(ukeys);
    free(ent);
    free(uniq);
    free(vid);
    free(utab);
    free(ucen);
    free(ub);
    free(uw);
    skl_aligned_free(cen);
    return rc;
}

SKL_API int32_t skl_bind_compute_cor(skl_context *ctx, skl_bind *bind, size_t n_triangles, const uint32_t *triangles,
                                     float sigma, float subdivide)
{
    if (!ctx || !bind) return SKL_ERR_NULL_ARGUMENT;
    if (n_triangles > 0 && !triangles) return SKL_ERR_NULL_ARGUMENT;
    if (((uintptr_t)triangles & (sizeof(uint32_t) - 1)) != 0) return SKL_ERR_ALIGNMENT;
    if (n_triangles > (size_t)INT32_MAX) return SKL_ERR_INVALID_SIZE;
    if (!isfinite(sigma) || !isfinite(subdivide)) return SKL_ERR_OPTIONS;
    if (sigma == 0.0f) sigma = SKL_COR_SIGMA;
    if (subdivide == 0.0f) subdivide = SKL_COR_SUBDIVIDE;
    if (!(sigma >= 1e-3f && sigma <= 10.0f) || !(subdivide >= 0.05f && subdivide <= 1.0f)) return SKL_ERR_OPTIONS;
    for (size_t t = 0; t < n_triangles; t++) {
        const uint32_t a = triangles[3 * t], b = triangles[3 * t + 1], c = triangles[3 * t + 2];
        if (a >= bind->n_vertices || b >= bind->n_vertices || c >= bind->n_vertices) return SKL_ERR_TRIANGLES;
        if (a == b || b == c || a == c) return SKL_ERR_TRIANGLES;
    }
    if (!skl_mutex_trylock(&ctx->call_lock)) return SKL_ERR_BUSY;
    float *cen = NULL;
    int32_t rc = compute(ctx, bind, n_triangles, triangles, sigma, subdivide, &cen);
    skl_mutex_unlock(&ctx->call_lock);
    if (rc != SKL_OK) return rc;
    skl_aligned_free(bind->cor_centers);
    bind->cor_centers = cen;
    return SKL_OK;
}

SKL_API uint32_t skl_bind_has_centers(const skl_bind *bind) { return bind && bind->cor_centers ? 1u : 0u; }

SKL_API int32_t skl_bind_get_centers(const skl_bind *bind, float *out_centers, size_t n_vertices)
{
    if (!bind || !out_centers) return SKL_ERR_NULL_ARGUMENT;
    if (((uintptr_t)out_centers & (sizeof(float) - 1)) != 0) return SKL_ERR_ALIGNMENT;
    if (n_vertices != bind->n_vertices) return SKL_ERR_INVALID_SIZE;
    if (!bind->cor_centers) return SKL_ERR_NO_CENTERS;
    memcpy(out_centers, bind->cor_centers, 3 * n_vertices * sizeof(float));
    return SKL_OK;
}
