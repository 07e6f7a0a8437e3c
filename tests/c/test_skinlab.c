/* test_skinlab.c - unit tests of libskinlab through its public ABI only. One behaviour a test. */
#define TEST_SEED 12345u
#include "check.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* ---------------------------------------------------------------- helpers */


/* A skin in CSR form, as the binding hands it over. */
typedef struct mesh {
    size_t n;
    float *pos, *nrm;
    uint32_t *off, *bone;
    float *w;
    size_t n_bones;
} mesh;

static void mesh_free(mesh *m)
{
    free(m->pos);
    free(m->nrm);
    free(m->off);
    free(m->bone);
    free(m->w);
    memset(m, 0, sizeof *m);
}

static void mesh_alloc(mesh *m, size_t n, size_t n_infl_total, size_t n_bones)
{
    m->n = n;
    m->n_bones = n_bones;
    m->pos = calloc(3 * n, sizeof(float));
    m->nrm = calloc(3 * n, sizeof(float));
    m->off = calloc(n + 1, sizeof(uint32_t));
    m->bone = calloc(n_infl_total ? n_infl_total : 1, sizeof(uint32_t));
    m->w = calloc(n_infl_total ? n_infl_total : 1, sizeof(float));
}

static float smooth01(float t)
{
    if (t < 0.0f) return 0.0f;
    if (t > 1.0f) return 1.0f;
    return t * t * (3.0f - 2.0f * t);
}

/* Cylinder of radius r along Y from -1 to 1, joint at the origin: bone 0 below, bone 1 above, a smooth blend
 * over |y| < blend. Normals point radially. */
static void make_cylinder(mesh *m, int rings, int segs, float r, float blend)
{
    size_t n = (size_t)rings * (size_t)segs;
    mesh_alloc(m, n, 2 * n, 2);
    size_t k = 0;
    for (int i = 0; i < rings; i++) {
        float y = -1.0f + 2.0f * (float)i / (float)(rings - 1);
        float w1 = smooth01((y + blend) / (2.0f * blend));
        for (int j = 0; j < segs; j++) {
            float a = 6.28318530718f * (float)j / (float)segs;
            size_t v = (size_t)i * (size_t)segs + (size_t)j;
            m->pos[3 * v] = r * cosf(a);
            m->pos[3 * v + 1] = y;
            m->pos[3 * v + 2] = r * sinf(a);
            m->nrm[3 * v] = cosf(a);
            m->nrm[3 * v + 1] = 0.0f;
            m->nrm[3 * v + 2] = sinf(a);
            m->off[v] = (uint32_t)k;
            m->bone[k] = 0;
            m->w[k++] = 1.0f - w1;
            m->bone[k] = 1;
            m->w[k++] = w1;
        }
    }
    m->off[n] = (uint32_t)k;
}

/* Random skin: n vertices, up to max_k influences each over n_bones bones, random positions and normals. */
static void make_random(mesh *m, size_t n, size_t n_bones, int max_k)
{
    mesh_alloc(m, n, n * (size_t)max_k, n_bones);
    size_t k = 0;
    for (size_t v = 0; v < n; v++) {
        for (int c = 0; c < 3; c++) {
            m->pos[3 * v + (size_t)c] = rndf(-2.0f, 2.0f);
            m->nrm[3 * v + (size_t)c] = rndf(-1.0f, 1.0f);
        }
        m->off[v] = (uint32_t)k;
        int cnt = 1 + (int)(rnd() % (uint32_t)max_k);
        for (int j = 0; j < cnt; j++) {
            m->bone[k] = rnd() % (uint32_t)n_bones;
            m->w[k++] = rndf(0.05f, 1.0f);
        }
    }
    m->off[n] = (uint32_t)k;
}

static skl_bind *bind_mesh(const mesh *m, const skl_bind_options *opt)
{
    skl_bind *b = NULL;
    int32_t rc = skl_bind_create(m->n, m->pos, m->nrm, m->off, m->bone, m->w, m->n_bones, opt, &b);
    if (rc != SKL_OK) {
        fprintf(stderr, "  bind failed: %s\n", skl_result_string(rc));
        g_current_failed = 1;
    }
    return b;
}

/* Options with the order-independent strongest-influence sign rule. */
static skl_bind_options strongest_options(void)
{
    skl_bind_options o;
    memset(&o, 0, sizeof o);
    o.layout = SKL_BIND_OPTIONS_LAYOUT_2;
    o.dq_sign = SKL_DQ_SIGN_STRONGEST;
    return o;
}

static void mat_identity(float *m)
{
    memset(m, 0, 12 * sizeof(float));
    m[0] = m[5] = m[10] = 1.0f;
}

/* Rotation by angle about a unit axis, about the point c, then translated by t. */
static void mat_rotation(float *m, const float axis[3], float angle, const float c[3], const float t[3])
{
    double x = axis[0], y = axis[1], z = axis[2], co = cos(angle), si = sin(angle), ic = 1.0 - co;
    double R[9] = {co + x * x * ic,     x * y * ic - z * si, x * z * ic + y * si, y * x * ic + z * si, co + y * y * ic,
                   y * z * ic - x * si, z * x * ic - y * si, z * y * ic + x * si, co + z * z * ic};
    for (int r = 0; r < 3; r++) {
        double tr = c[r] + (t ? t[r] : 0.0);
        for (int k = 0; k < 3; k++) {
            m[4 * r + k] = (float)R[3 * r + k];
            tr -= R[3 * r + k] * c[k];
        }
        m[4 * r + 3] = (float)tr;
    }
}

static void apply_mat(double o[3], const float *m, const float *p)
{
    for (int r = 0; r < 3; r++)
        o[r] = (double)m[4 * r] * p[0] + (double)m[4 * r + 1] * p[1] + (double)m[4 * r + 2] * p[2] + m[4 * r + 3];
}

/* normalize(inverse transpose of m's 3x3 times n), in double. */
static void inv_transpose_normal(double o[3], const float *m, const float *n)
{
    double a[3][3];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) a[r][c] = m[4 * r + c];
    double cof[3][3];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            int r1 = (r + 1) % 3, r2 = (r + 2) % 3, c1 = (c + 1) % 3, c2 = (c + 2) % 3;
            cof[r][c] = a[r1][c1] * a[r2][c2] - a[r1][c2] * a[r2][c1];
        }
    double l = 0;
    for (int r = 0; r < 3; r++) {
        o[r] = cof[r][0] * n[0] + cof[r][1] * n[1] + cof[r][2] * n[2];
        l += o[r] * o[r];
    }
    l = sqrt(l);
    for (int r = 0; r < 3; r++) o[r] /= l;
}

static int all_finite(const float *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

static float *alloc_out(size_t n) { return malloc(3 * n * sizeof(float) + 16); }

#define SENTINEL 0x5A
static void fill_sentinel(float *p, size_t n) { memset(p, SENTINEL, 3 * n * sizeof(float)); }
static int is_sentinel(const float *p, size_t n)
{
    const unsigned char *c = (const unsigned char *)p;
    for (size_t i = 0; i < 3 * n * sizeof(float); i++)
        if (c[i] != SENTINEL) return 0;
    return 1;
}

/* Random rigid matrix per bone, and the identity for bone 0 if asked. */
static void random_rigid(float *m, size_t n_bones, float max_angle)
{
    for (size_t i = 0; i < n_bones; i++) {
        float ax[3] = {rndf(-1, 1), rndf(-1, 1), rndf(-1, 1)};
        float l = sqrtf(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]) + 1e-6f;
        for (int k = 0; k < 3; k++) ax[k] /= l;
        float c[3] = {rndf(-1, 1), rndf(-1, 1), rndf(-1, 1)};
        float t[3] = {rndf(-0.5f, 0.5f), rndf(-0.5f, 0.5f), rndf(-0.5f, 0.5f)};
        mat_rotation(m + 12 * i, ax, rndf(-max_angle, max_angle), c, t);
    }
}

static void scaled_pose(float *M, size_t n);

/* ---------------------------------------------------------------- tests */

static void test_abi_and_strings(void)
{
    CHECK(skl_abi_version() == SKL_ABI_VERSION);
    for (int32_t c = 0; c < SKL_RESULT_COUNT_; c++) {
        const char *s = skl_result_string(c);
        CHECK(s != NULL && s[0] != '\0');
        for (int32_t d = 0; d < c; d++) CHECK(strcmp(s, skl_result_string(d)) != 0);
    }
    const char *u = skl_result_string(SKL_RESULT_COUNT_);
    CHECK(u != NULL && u[0] != '\0');
    CHECK(skl_result_string(-1) != NULL && skl_result_string(1000000) != NULL);
    CHECK(strcmp(u, skl_result_string(SKL_OK)) != 0);
}

static void test_identity_pose_gives_rest(void)
{
    mesh m;
    make_random(&m, 1000, 5, 4);
    skl_bind *b = bind_mesh(&m, NULL);
    skl_context *ctx = new_ctx(2, 0);
    float mats[5 * 12];
    for (int i = 0; i < 5; i++) mat_identity(mats + 12 * i);
    float *op = alloc_out(m.n), *on = alloc_out(m.n);
    for (int method = 0; method < 2; method++) {
        CHECK_RC(skl_deform(ctx, b, method, mats, 5, op, on, m.n), SKL_OK);
        double ep = 0, en = 0;
        for (size_t v = 0; v < m.n; v++) {
            double l = sqrt((double)m.nrm[3 * v] * m.nrm[3 * v] + (double)m.nrm[3 * v + 1] * m.nrm[3 * v + 1] +
                            (double)m.nrm[3 * v + 2] * m.nrm[3 * v + 2]);
            for (int c = 0; c < 3; c++) {
                ep = fmax(ep, fabs(op[3 * v + (size_t)c] - m.pos[3 * v + (size_t)c]));
                en = fmax(en, fabs(on[3 * v + (size_t)c] - m.nrm[3 * v + (size_t)c] / l));
            }
        }
        CHECK(ep < 1e-6);
        CHECK(en < 1e-6);
    }
    free(op);
    free(on);
    skl_context_destroy(ctx);
    skl_bind_destroy(b);
    mesh_free(&m);
}

static void test_rigid_bone_exact(void)
{
    mesh m;
    make_random(&m, 500, 1, 1);
    skl_bind *b = bind_mesh(&m, NULL);
    skl_context *ctx = new_ctx(1, 0);
    float M[12], ax[3] = {0.267261f, 0.534522f, 0.801784f}, c[3] = {0.3f, -0.2f, 0.5f}, t[3] = {1.5f, -2.0f, 0.25f};
    mat_rotation(M, ax, 2.1f, c, t);
    float *op = alloc_out(m.n), *on = alloc_out(m.n);
    for (int method = 0; method < 2; method++) {
        CHECK_RC(skl_deform(ctx, b, method, M, 1, op, on, m.n), SKL_OK);
        double ep = 0, en = 0;
        for (size_t v = 0; v < m.n; v++) {
            double ref[3], rn[3];
            apply_mat(ref, M, m.pos + 3 * v);
            inv_transpose_normal(rn, M, m.nrm + 3 * v);
            for (int k = 0; k < 3; k++) {
                ep = fmax(ep, fabs(op[3 * v + (size_t)k] - ref[k]));
                en = fmax(en, fabs(on[3 * v + (size_t)k] - rn[k]));
            }
        }
        CHECK(ep < 1e-5);
        CHECK(en < 1e-5);
    }
    free(op);
    free(on);
    skl_context_destroy(ctx);
    skl_bind_destroy(b);
    mesh_free(&m);
}

/* Both bones rotate about the joint (the origin): DQS keeps every vertex's distance to it, LBS pulls the blended
 * ones in. */
static void test_bend_90_keeps_distance(void)
{
    mesh m;
    make_cylinder(&m, 41, 24, 0.25f, 0.4f);
    skl_bind *b = bind_mesh(&m, NULL);
    skl_context *ctx = new_ctx(2, 0);
    float mats[24], z[3] = {0, 0, 1}, o[3] = {0, 0, 0};
    mat_identity(mats);
    mat_rotation(mats + 12, z, 1.5707963f, o, NULL);
    float *dq = alloc_out(m.n), *lb = alloc_out(m.n);
    CHECK_RC(skl_deform(ctx, b, SKL_METHOD_DQS, mats, 2, dq, NULL, m.n), SKL_OK);
    CHECK_RC(skl_deform(ctx, b, SKL_METHOD_LBS, mats, 2, lb, NULL, m.n), SKL_OK);
    double dq_err = 0, lbs_min_ratio = 1;
    for (size_t v = 0; v < m.n; v++) {
        double r0 = sqrt((double)m.pos[3 * v] * m.pos[3 * v] + (double)m.pos[3 * v + 1] * m.pos[3 * v + 1] +
                         (double)m.pos[3 * v + 2] * m.pos[3 * v + 2]);
        double rd = sqrt((double)dq[3 * v] * dq[3 * v] + (double)dq[3 * v + 1] * dq[3 * v + 1] +
                         (double)dq[3 * v + 2] * dq[3 * v + 2]);
        double rl = sqrt((double)lb[3 * v] * lb[3 * v] + (double)lb[3 * v + 1] * lb[3 * v + 1] +
                         (double)lb[3 * v + 2] * lb[3 * v + 2]);
        dq_err = fmax(dq_err, fabs(rd - r0));
        lbs_min_ratio = fmin(lbs_min_ratio, rl / r0);
    }
    CHECK(dq_err < 1e-5);
    CHECK(lbs_min_ratio < 0.9);
    free(dq);
    free(lb);
    skl_context_destroy(ctx);
    skl_bind_destroy(b);
    mesh_free(&m);
}

/* Upper bone twisted 180 degrees about the cylinder's axis: LBS collapses the middle ring, DQS keeps its radius. */
static void test_twist_180_candy_wrapper(void)
{
    mesh m;
    make_cylinder(&m, 41, 24, 0.25f, 0.4f);
    skl_bind *b = bind_mesh(&m, NULL);
    skl_context *ctx = new_ctx(2, 0);
    float mats[24], y[3] = {0, 1, 0}, o[3] = {0, 0, 0};
    mat_identity(mats);
    mat_rotation(mats + 12, y, 3.14159265f, o, NULL);
    float *dq = alloc_out(m.n), *lb = alloc_out(m.n);
    CHECK_RC(skl_deform(ctx, b, SKL_METHOD_DQS, mats, 2, dq, NULL, m.n), SKL_OK);
    CHECK_RC(skl_deform(ctx, b, SKL_METHOD_LBS, mats, 2, lb, NULL, m.n), SKL_OK);
    /* ring 20 is y = 0, weights 0.5 / 0.5 */
    double lbs_max = 0, dqs_err = 0;
    for (size_t j = 0; j < 24; j++) {
        size_t v = 20 * 24 + j;
        double rl = hypot(lb[3 * v], lb[3 * v + 2]), rd = hypot(dq[3 * v], dq[3 * v + 2]);
        lbs_max = fmax(lbs_max, rl);
        dqs_err = fmax(dqs_err, fabs(rd - 0.25));
    }
    CHECK(lbs_max < 0.25 * 0.05);
    CHECK(dqs_err < 1e-5);
    free(dq);
    free(lb);
    skl_context_destroy(ctx);
    skl_bind_destroy(b);
    mesh_free(&m);
}

/* With the strongest-influence sign rule, the same influences in another order, with one split into duplicates,
 * give bitwise the same result (Blender's rule takes the order as an input: test_dq_sign_rules). */
static void test_influence_order_independent(void)
{
    mesh a;
    make_random(&a, 3000, 12, 6);
    mesh c;
    mesh_alloc(&c, a.n, 2 * a.off[a.n], a.n_bones);
    memcpy(c.pos, a.pos, 3 * a.n * sizeof(float));
    memcpy(c.nrm, a.nrm, 3 * a.n * sizeof(float));
    size_t k = 0;
    for (size_t v = 0; v < a.n; v++) {
        c.off[v] = (uint32_t)k;
        uint32_t n = a.off[v + 1] - a.off[v];
        for (uint32_t j = 0; j < n; j++) { /* reversed order */
            uint32_t s = a.off[v] + n - 1 - j;
            c.bone[k] = a.bone[s];
            c.w[k++] = a.w[s];
        }
    }
    c.off[a.n] = (uint32_t)k;
    const skl_bind_options so = strongest_options();
    skl_bind *ba = bind_mesh(&a, &so), *bc = bind_mesh(&c, &so);
    CHECK(skl_bind_influence_count(ba) == skl_bind_influence_count(bc));
    skl_context *ctx = new_ctx(2, 0);
    float mats[12 * 12];
    random_rigid(mats, 12, 2.5f);
    float *p1 = alloc_out(a.n), *n1 = alloc_out(a.n), *p2 = alloc_out(a.n), *n2 = alloc_out(a.n);
    for (int method = 0; method < 2; method++) {
        CHECK_RC(skl_deform(ctx, ba, method, mats, 12, p1, n1, a.n), SKL_OK);
        CHECK_RC(skl_deform(ctx, bc, method, mats, 12, p2, n2, a.n), SKL_OK);
        CHECK(memcmp(p1, p2, 3 * a.n * sizeof(float)) == 0);
        CHECK(memcmp(n1, n2, 3 * a.n * sizeof(float)) == 0);
    }
    free(p1);
    free(n1);
    free(p2);
    free(n2);
    skl_context_destroy(ctx);
    skl_bind_destroy(ba);
    skl_bind_destroy(bc);
    mesh_free(&a);
    mesh_free(&c);
}

/* Duplicate bones of one vertex are summed: (b, 0.25) + (b, 0.25) equals (b, 0.5). */
static void test_duplicates_merged(void)
{
    float pos[3] = {1, 2, 3}, nrm[3] = {0, 0, 1};
    uint32_t off1[2] = {0, 3}, bone1[3] = {0, 1, 0}, off2[2] = {0, 2}, bone2[2] = {0, 1};
    float w1[3] = {0.25f, 0.5f, 0.25f}, w2[2] = {0.5f, 0.5f};
    skl_bind *b1 = NULL, *b2 = NULL;
    CHECK_RC(skl_bind_create(1, pos, nrm, off1, bone1, w1, 2, NULL, &b1), SKL_OK);
    CHECK_RC(skl_bind_create(1, pos, nrm, off2, bone2, w2, 2, NULL, &b2), SKL_OK);
    CHECK(skl_bind_influence_count(b1) == 2);
    skl_context *ctx = new_ctx(1, 0);
    float mats[24];
    random_rigid(mats, 2, 2.0f);
    float o1[4], o2[4];
    for (int method = 0; method < 2; method++) {
        CHECK_RC(skl_deform(ctx, b1, method, mats, 2, o1, NULL, 1), SKL_OK);
        CHECK_RC(skl_deform(ctx, b2, method, mats, 2, o2, NULL, 1), SKL_OK);
        CHECK(memcmp(o1, o2, 3 * sizeof(float)) == 0);
    }
    skl_context_destroy(ctx);
    skl_bind_destroy(b1);
    skl_bind_destroy(b2);
}

static void test_thread_count_independent(void)
{
    mesh m;
    make_random(&m, 20000, 30, 5);
    skl_bind *b = bind_mesh(&m, NULL);
    float mats[30 * 12];
    float *rp = alloc_out(m.n), *rn = alloc_out(m.n), *p = alloc_out(m.n), *n = alloc_out(m.n);
    const uint32_t threads[4] = {1, 2, 3, 7};
    for (int method = 0; method < 3; method++) { /* LBS, DQS, DQS with scaled bones */
        if (method == 2) scaled_pose(mats, 30);
        else random_rigid(mats, 30, 3.0f);
        for (int t = 0; t < 4; t++) {
            skl_context *ctx = new_ctx(threads[t], 0);
            CHECK(skl_context_threads(ctx) == threads[t]);
            float *dp = t == 0 ? rp : p, *dn = t == 0 ? rn : n;
            CHECK_RC(skl_deform(ctx, b, method == 2 ? SKL_METHOD_DQS : method, mats, 30, dp, dn, m.n), SKL_OK);
            if (t > 0) {
                CHECK(memcmp(rp, p, 3 * m.n * sizeof(float)) == 0);
                CHECK(memcmp(rn, n, 3 * m.n * sizeof(float)) == 0);
            }
            skl_context_destroy(ctx);
        }
    }
    free(rp);
    free(rn);
    free(p);
    free(n);
    skl_bind_destroy(b);
    mesh_free(&m);
}

static void test_default_threads_and_simd_report(void)
{
    skl_context *ctx = new_ctx(0, 0);
    CHECK(skl_context_threads(ctx) >= 1);
    uint32_t s = skl_context_simd(ctx);
#if defined(__aarch64__)
    CHECK(s == SKL_SIMD_NEON || s == SKL_SIMD_SCALAR); /* every arm64 CPU has NEON; scalar by SKINLAB_SIMD */
#else
    CHECK(s == SKL_SIMD_SCALAR || s == SKL_SIMD_AVX2 || s == SKL_SIMD_AVX512);
#endif
    skl_context_destroy(ctx);
    ctx = new_ctx(1, SKL_CONTEXT_FORCE_SCALAR);
    CHECK(skl_context_simd(ctx) == SKL_SIMD_SCALAR);
    skl_context_destroy(ctx);
    /* forcing AVX2 never reports more than AVX2, and never less than the default offers (on arm64: NEON) */
    ctx = new_ctx(1, SKL_CONTEXT_FORCE_AVX2);
#if defined(__aarch64__)
    CHECK(skl_context_simd(ctx) == s);
#else
    CHECK(skl_context_simd(ctx) == (s == SKL_SIMD_SCALAR ? SKL_SIMD_SCALAR : SKL_SIMD_AVX2));
#endif
    skl_context_destroy(ctx);
    skl_context *bad = NULL;
    CHECK_RC(skl_context_create(1, 4u, &bad), SKL_ERR_OPTIONS);
    CHECK(bad == NULL);
    /* the environment forces the fallback too (read when a context is made) */
    const char *old = getenv("SKINLAB_SIMD");
    char *saved = old ? strdup(old) : NULL;
    setenv("SKINLAB_SIMD", "scalar", 1);
    ctx = new_ctx(1, 0);
    CHECK(skl_context_simd(ctx) == SKL_SIMD_SCALAR);
    skl_context_destroy(ctx);
    if (saved) setenv("SKINLAB_SIMD", saved, 1);
    else unsetenv("SKINLAB_SIMD");
    free(saved);
    CHECK(skl_context_threads(NULL) == 0);
}

/* Weights scaled per vertex give the same deformation as normalised ones. */
static void test_weights_normalised(void)
{
    mesh a;
    make_random(&a, 2000, 8, 4);
    mesh c = a;
    c.w = malloc(a.off[a.n] * sizeof(float));
    for (size_t v = 0; v < a.n; v++) {
        float sum = 0, f = rndf(0.01f, 50.0f);
        for (uint32_t j = a.off[v]; j < a.off[v + 1]; j++) sum += a.w[j];
        for (uint32_t j = a.off[v]; j < a.off[v + 1]; j++) {
            a.w[j] /= sum;
            c.w[j] = a.w[j] * f;
        }
    }
    skl_bind *ba = bind_mesh(&a, NULL), *bc = bind_mesh(&c, NULL);
    skl_context *ctx = new_ctx(2, 0);
    float mats[8 * 12];
    random_rigid(mats, 8, 2.0f);
    float *p1 = alloc_out(a.n), *p2 = alloc_out(a.n);
    for (int method = 0; method < 2; method++) {
        CHECK_RC(skl_deform(ctx, ba, method, mats, 8, p1, NULL, a.n), SKL_OK);
        CHECK_RC(skl_deform(ctx, bc, method, mats, 8, p2, NULL, a.n), SKL_OK);
        double e = 0;
        for (size_t i = 0; i < 3 * a.n; i++) e = fmax(e, fabs(p1[i] - p2[i]));
        CHECK(e < 1e-5);
    }
    free(p1);
    free(p2);
    free(c.w);
    skl_context_destroy(ctx);
    skl_bind_destroy(ba);
    skl_bind_destroy(bc);
    mesh_free(&a);
}

/* Weight sum <= 1e-4 (or no influences, or only zeros): exactly at rest, whatever the pose. */
static void test_low_weight_stays_at_rest(void)
{
    float pos[12] = {1.5f, -2.25f, 3.0f, 0.5f, 0.5f, 0.5f, -1.0f, 4.0f, 2.0f, 7.0f, 8.0f, 9.0f};
    float nrm[12] = {0, 1, 0, 1, 0, 0, 0, 0, 1, 0.6f, 0.8f, 0};
    uint32_t off[5] = {0, 2, 3, 3, 5}, bone[5] = {0, 1, 1, 0, 1};
    float w[5] = {0.00005f, 0.00005f, 0.0002f, 0.0f, 0.0f};
    skl_bind *b = NULL;
    CHECK_RC(skl_bind_create(4, pos, nrm, off, bone, w, 2, NULL, &b), SKL_OK);
    CHECK(skl_bind_influence_count(b) == 1); /* only vertex 1 keeps one */
    skl_context *ctx = new_ctx(1, 0);
    float mats[24], ax[3] = {1, 0, 0}, o[3] = {0.1f, 0.2f, 0.3f}, t[3] = {3, 2, 1};
    mat_rotation(mats, ax, 1.0f, o, t);
    mat_rotation(mats + 12, ax, -2.0f, o, t);
    float op[12], on[12];
    for (int method = 0; method < 2; method++) {
        CHECK_RC(skl_deform(ctx, b, method, mats, 2, op, on, 4), SKL_OK);
        for (int v = 0; v < 4; v++) {
            if (v == 1) continue;
            for (int k = 0; k < 3; k++) {
                CHECK(op[3 * v + k] == pos[3 * v + k]);
                CHECK(on[3 * v + k] == nrm[3 * v + k]);
            }
        }
        double ref[3];
        apply_mat(ref, mats + 12, pos + 3);
        for (int k = 0; k < 3; k++) CHECK(fabs(op[3 + k] - ref[k]) < 1e-5);
    }
    skl_context_destroy(ctx);
    skl_bind_destroy(b);
}

/* max_influences keeps the largest, renormalised: same as binding only those. */
static void test_max_influences_truncates(void)
{
    float pos[3] = {0.3f, 0.7f, -0.2f}, nrm[3] = {0, 0, 1};
    uint32_t off[2] = {0, 5}, bone[5] = {4, 0, 2, 1, 3};
    float w[5] = {0.1f, 0.3f, 0.05f, 0.4f, 0.15f};
    uint32_t off2[2] = {0, 2}, bone2[2] = {1, 0};
    float w2[2] = {0.4f / 0.7f, 0.3f / 0.7f};
    skl_bind_options opt;
    memset(&opt, 0, sizeof opt);
    opt.max_influences = 2;
    skl_bind *b = NULL, *b2 = NULL;
    CHECK_RC(skl_bind_create(1, pos, nrm, off, bone, w, 5, &opt, &b), SKL_OK);
    CHECK_RC(skl_bind_create(1, pos, nrm, off2, bone2, w2, 5, NULL, &b2), SKL_OK);
    CHECK(skl_bind_influence_count(b) == 2);
    skl_context *ctx = new_ctx(1, 0);
    float mats[60];
    random_rigid(mats, 5, 2.0f);
    float o1[4], o2[4], n1[4], n2[4];
    for (int method = 0; method < 2; method++) {
        CHECK_RC(skl_deform(ctx, b, method, mats, 5, o1, n1, 1), SKL_OK);
        CHECK_RC(skl_deform(ctx, b2, method, mats, 5, o2, n2, 1), SKL_OK);
        for (int k = 0; k < 3; k++) {
            CHECK(fabsf(o1[k] - o2[k]) < 1e-6f);
            CHECK(fabsf(n1[k] - n2[k]) < 1e-6f);
        }
    }
    skl_context_destroy(ctx);
    skl_bind_destroy(b);
    skl_bind_destroy(b2);
}

static void test_scalar_and_simd_agree(void)
{
    mesh m;
    make_random(&m, 10007, 40, 8);
    skl_bind *b = bind_mesh(&m, NULL);
    skl_context *cs = new_ctx(2, SKL_CONTEXT_FORCE_SCALAR), *cv = new_ctx(2, 0);
    const uint32_t lv = skl_context_simd(cv);
    printf("     (default context SIMD level: %s)\n",
           lv == SKL_SIMD_AVX512 ? "AVX-512" : lv == SKL_SIMD_AVX2 ? "AVX2" : lv == SKL_SIMD_NEON ? "NEON" : "scalar");
    float mats[40 * 12];
    random_rigid(mats, 40, 3.0f);
    /* some non-rigid ones for LBS */
    for (int i = 0; i < 10; i++) mats[12 * i] *= 1.7f, mats[12 * i + 5] *= 0.6f, mats[12 * i + 1] += 0.3f;
    float *p1 = alloc_out(m.n), *n1 = alloc_out(m.n), *p2 = alloc_out(m.n), *n2 = alloc_out(m.n);
    for (int method = 0; method < 2; method++) {
        for (int with_n = 0; with_n < 2; with_n++) {
            CHECK_RC(skl_deform(cs, b, method, mats, 40, p1, with_n ? n1 : NULL, m.n), SKL_OK);
            CHECK_RC(skl_deform(cv, b, method, mats, 40, p2, with_n ? n2 : NULL, m.n), SKL_OK);
            double ep = 0, en = 0;
            for (size_t i = 0; i < 3 * m.n; i++) {
                ep = fmax(ep, fabs(p1[i] - p2[i]));
                if (with_n) en = fmax(en, fabs(n1[i] - n2[i]));
            }
            CHECK(ep < 1e-5);
            CHECK(en < 1e-5);
        }
    }
    /* and with the rigid-only pose, where DQS takes its plain kernels */
    random_rigid(mats, 40, 3.0f);
    CHECK_RC(skl_deform(cs, b, SKL_METHOD_DQS, mats, 40, p1, n1, m.n), SKL_OK);
    CHECK_RC(skl_deform(cv, b, SKL_METHOD_DQS, mats, 40, p2, n2, m.n), SKL_OK);
    double e = 0;
    for (size_t i = 0; i < 3 * m.n; i++) e = fmax(e, fmax(fabs(p1[i] - p2[i]), fabs(n1[i] - n2[i])));
    CHECK(e < 1e-5);
    free(p1);
    free(n1);
    free(p2);
    free(n2);
    skl_context_destroy(cs);
    skl_context_destroy(cv);
    skl_bind_destroy(b);
    mesh_free(&m);
}

/* A skin whose chunks (64 vertices) differ in kind, so that every layout the kernels read is used: the AVX-512
 * kernels take coherent chunks as shared-bone blocks, with one strongest bone a block (uniform) or several, and
 * leave chunks whose vertices share few bones in the slot layout for the AVX2 kernels. The last block is partial. */
static void make_patchy(mesh *m)
{
    const size_t n = 64 * 40 + 37, n_bones = 200;
    mesh_alloc(m, n, 8 * n, n_bones);
    size_t k = 0;
    uint32_t set[8];
    for (size_t v = 0; v < n; v++) {
        const size_t c = v / 64, kind = c % 4;
        for (int e = 0; e < 3; e++) {
            m->pos[3 * v + (size_t)e] = rndf(-2.0f, 2.0f);
            m->nrm[3 * v + (size_t)e] = rndf(-1.0f, 1.0f);
        }
        m->off[v] = (uint32_t)k;
        if (v % 64 == 0)
            for (int j = 0; j < 8; j++) set[j] = (uint32_t)((c * 7 + (size_t)j * 3) % 30u);
        if (kind == 0) { /* random bones: few shared */
            for (int j = 0; j < 8; j++) {
                m->bone[k] = rnd() % (uint32_t)n_bones;
                m->w[k++] = rndf(0.05f, 1.0f);
            }
        } else if (kind == 1) { /* one set, one weight order: one strongest bone */
            for (int j = 0; j < 4; j++) {
                m->bone[k] = set[j];
                m->w[k++] = 0.4f / (float)(j + 1) + rndf(0.0f, 0.01f);
            }
        } else if (kind == 2) { /* one set, jittered weights: the strongest differs between lanes */
            for (int j = 0; j < 4; j++) {
                m->bone[k] = set[j];
                m->w[k++] = rndf(0.05f, 1.0f);
            }
        } else { /* neighbouring sets, 1 to 5 influences, some vertices at rest */
            const int cnt = (int)(v % 6);
            for (int j = 0; j < cnt; j++) {
                m->bone[k] = set[(v / 8 + (size_t)j) % 8];
                m->w[k++] = rndf(0.05f, 1.0f);
            }
        }
    }
    m->off[n] = (uint32_t)k;
}

/* Every SIMD level (the default, forced AVX2, scalar) gives the same result within float rounding, on every layout
 * and for every method, and each is bitwise the same on 1 and 2 threads. */
static void test_simd_levels_agree(void)
{
    mesh m;
    make_patchy(&m);
    /* BLEND factors: whole blocks of 0 and of 1, and mixed ones; COR centres from triangles of consecutive vertices */
    float *factor = malloc(m.n * sizeof(float));
    for (size_t v = 0; v < m.n; v++) factor[v] = (v / 16) % 3 == 0 ? 0.0f : (v / 16) % 3 == 1 ? 1.0f : (float)(v % 5) / 4;
    skl_bind_options opt;
    memset(&opt, 0, sizeof opt);
    opt.layout = SKL_BIND_OPTIONS_LAYOUT_2;
    opt.blend_weights = factor;
    skl_bind *b = bind_mesh(&m, &opt);
    const size_t n_tri = m.n / 3;
    uint32_t *tri = malloc(3 * n_tri * sizeof(uint32_t));
    for (size_t i = 0; i < 3 * n_tri; i++) tri[i] = (uint32_t)i;
    skl_context *cc = new_ctx(1, 0);
    CHECK_RC(skl_bind_compute_cor(cc, b, n_tri, tri, 0.0f, 0.0f), SKL_OK);
    skl_context_destroy(cc);
    free(tri);
    const uint32_t flags[3] = {0u, SKL_CONTEXT_FORCE_AVX2, SKL_CONTEXT_FORCE_SCALAR};
    skl_context *ctx[3][2];
    for (int l = 0; l < 3; l++)
        for (int t = 0; t < 2; t++) ctx[l][t] = new_ctx((uint32_t)t + 1u, flags[l]);
    float mats[200 * 12];
    float *p[3][2], *nr[3][2];
    for (int l = 0; l < 3; l++)
        for (int t = 0; t < 2; t++) p[l][t] = alloc_out(m.n), nr[l][t] = alloc_out(m.n);
    for (int kind = 0; kind < 5; kind++) { /* LBS, DQS, BLEND, COR, then DQS with scaled bones */
        const int32_t method = kind == 4 ? SKL_METHOD_DQS : kind;
        random_rigid(mats, 200, 3.0f);
        if (method == SKL_METHOD_LBS) /* LBS takes any affine matrix */
            for (int i = 0; i < 10; i++) mats[12 * i] *= 1.7f, mats[12 * i + 5] *= 0.6f, mats[12 * i + 1] += 0.3f;
        if (kind == 4) scaled_pose(mats, 200);
        for (int with_n = 0; with_n < 2; with_n++) {
            for (int l = 0; l < 3; l++)
                for (int t = 0; t < 2; t++) {
                    fill_sentinel(p[l][t], m.n);
                    CHECK_RC(skl_deform(ctx[l][t], b, method, mats, 200, p[l][t], with_n ? nr[l][t] : NULL, m.n),
                             SKL_OK);
                    CHECK(all_finite(p[l][t], 3 * m.n));
                }
            for (int l = 0; l < 3; l++) {
                CHECK(memcmp(p[l][0], p[l][1], 3 * m.n * sizeof(float)) == 0);
                if (with_n) CHECK(memcmp(nr[l][0], nr[l][1], 3 * m.n * sizeof(float)) == 0);
            }
            double ep = 0, en = 0;
            for (int l = 0; l < 2; l++)
                for (size_t i = 0; i < 3 * m.n; i++) {
                    ep = fmax(ep, fabs(p[l][0][i] - p[2][0][i]));
                    if (with_n) en = fmax(en, fabs(nr[l][0][i] - nr[2][0][i]));
                }
            CHECK(ep < 1e-5);
            CHECK(en < (kind == 4 ? 1e-4 : 1e-5)); /* scaled: a cofactor normal, see test_many_bone_pairs_agree */
        }
    }
    /* vertices at rest (kind 3 with no influence) come back exactly (p holds COR's result: centre = position) */
    for (size_t v = 0; v < m.n; v++)
        if (m.off[v] == m.off[v + 1])
            for (int e = 0; e < 3; e++) CHECK(p[0][0][3 * v + (size_t)e] == m.pos[3 * v + (size_t)e]);
    free(factor);
    for (int l = 0; l < 3; l++)
        for (int t = 0; t < 2; t++) {
            free(p[l][t]);
            free(nr[l][t]);
            skl_context_destroy(ctx[l][t]);
        }
    skl_bind_destroy(b);
    mesh_free(&m);
}

/* A skin with more distinct (strongest bone, bone) pairs than the DQS sign table holds still agrees. */
static void test_many_bone_pairs_agree(void)
{
    mesh m;
    make_random(&m, 60000, 2000, 5); /* about 120k pairs: over SKL_MAX_PAIRS */
    skl_bind *b = bind_mesh(&m, NULL);
    skl_context *cs = new_ctx(2, SKL_CONTEXT_FORCE_SCALAR), *cv = new_ctx(2, 0);
    float *mats = malloc(2000 * 12 * sizeof(float));
    float *p1 = alloc_out(m.n), *n1 = alloc_out(m.n), *p2 = alloc_out(m.n), *n2 = alloc_out(m.n);
    for (int method = 0; method < 3; method++) { /* LBS, DQS, DQS with scaled bones */
        if (method == 2) scaled_pose(mats, 2000);
        else random_rigid(mats, 2000, 3.0f);
        const int32_t mm = method == 2 ? SKL_METHOD_DQS : method;
        CHECK_RC(skl_deform(cs, b, mm, mats, 2000, p1, n1, m.n), SKL_OK);
        CHECK_RC(skl_deform(cv, b, mm, mats, 2000, p2, n2, m.n), SKL_OK);
        /* Normals from a cofactor (LBS; scaled DQS's blended scale) get 1e-4: 5 random bones turned up to 3
         * radians, some mirrored, can blend to a nearly singular matrix, whose cofactor normal is ill-conditioned
         * (2.8e-5 and 3.0e-5 apart on two seeds); positions and rigid DQS normals get 1e-5 */
        double ep = 0, en = 0;
        for (size_t i = 0; i < 3 * m.n; i++) {
            ep = fmax(ep, fabs(p1[i] - p2[i]));
            en = fmax(en, fabs(n1[i] - n2[i]));
        }
        CHECK(ep < 1e-5);
        CHECK(en < (method == 1 ? 1e-5 : 1e-4));
    }
    free(mats);
    free(p1);
    free(n1);
    free(p2);
    free(n2);
    skl_context_destroy(cs);
    skl_context_destroy(cv);
    skl_bind_destroy(b);
    mesh_free(&m);
}

/* LBS normals under non-uniform scale follow the inverse transpose, blended ones the blended matrix's. */
static void test_lbs_nonuniform_scale_normals(void)
{
    mesh m;
    make_random(&m, 400, 2, 2);
    skl_bind *b = bind_mesh(&m, NULL);
    skl_context *ctx = new_ctx(1, 0);
    float mats[24], ax[3] = {0, 0.6f, 0.8f}, c[3] = {0, 0, 0};
    mat_rotation(mats, ax, 0.7f, c, NULL);
    for (int r = 0; r < 3; r++) mats[4 * r] *= 2.5f, mats[4 * r + 1] *= 0.4f; /* scale x 2.5, y 0.4 */
    memcpy(mats + 12, mats, 12 * sizeof(float));                         /* both bones the same: M exactly */
    float *op = alloc_out(m.n), *on = alloc_out(m.n);
    CHECK_RC(skl_deform(ctx, b, SKL_METHOD_LBS, mats, 2, op, on, m.n), SKL_OK);
    double e = 0, naive = 0;
    for (size_t v = 0; v < m.n; v++) {
        double rn[3], nv[3], l = 0;
        inv_transpose_normal(rn, mats, m.nrm + 3 * v);
        apply_mat(nv, mats, m.nrm + 3 * v); /* the wrong answer: M n */
        for (int k = 0; k < 3; k++) nv[k] -= mats[4 * k + 3], l += nv[k] * nv[k];
        for (int k = 0; k < 3; k++) {
            e = fmax(e, fabs(on[3 * v + (size_t)k] - rn[k]));
            naive = fmax(naive, fabs(nv[k] / sqrt(l) - rn[k]));
        }
    }
    CHECK(e < 1e-5);
    CHECK(naive > 0.1); /* the case really tells the two apart */
    free(op);
    free(on);
    skl_context_destroy(ctx);
    skl_bind_destroy(b);
    mesh_free(&m);
}

/* ---- scaled DQS reference, written from Blender's formulas (mat4_to_dquat, add_weighted_dq_dq_pivot,
 * normalize_dq, mul_v3m3_dq) in double, with the quaternion sign chosen against the strongest influence. */

static void qmul(double o[4], const double a[4], const double b[4])
{
    double r[4] = {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                   a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                   a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                   a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
    memcpy(o, r, sizeof r);
}

/* 4x4 affine in double, row-major m[r][c]. */
typedef struct m4 {
    double m[4][4];
} m4;

static m4 m4_from(const float *a)
{
    m4 r;
    memset(&r, 0, sizeof r);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 4; j++) r.m[i][j] = a[4 * i + j];
    r.m[3][3] = 1;
    return r;
}

static m4 m4_mul(m4 a, m4 b)
{
    m4 r;
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            r.m[i][j] = 0;
            for (int k = 0; k < 4; k++) r.m[i][j] += a.m[i][k] * b.m[k][j];
        }
    return r;
}

/* Inverse of a rigid-or-not affine matrix by cofactors of the 3x3. */
static m4 m4_inv(m4 a)
{
    double (*m)[4] = a.m;
    double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                 m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    m4 r;
    memset(&r, 0, sizeof r);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            int i1 = (j + 1) % 3, i2 = (j + 2) % 3, j1 = (i + 1) % 3, j2 = (i + 2) % 3;
            r.m[i][j] = (m[i1][j1] * m[i2][j2] - m[i1][j2] * m[i2][j1]) / det;
        }
    for (int i = 0; i < 3; i++) r.m[i][3] = -(r.m[i][0] * m[0][3] + r.m[i][1] * m[1][3] + r.m[i][2] * m[2][3]);
    r.m[3][3] = 1;
    return r;
}

/* Unit quaternion of a rotation matrix: via the largest of w, x, y, z. */
static void quat_of(double q[4], m4 a)
{
    double (*m)[4] = a.m;
    double c[4] = {1 + m[0][0] + m[1][1] + m[2][2], 1 + m[0][0] - m[1][1] - m[2][2], 1 - m[0][0] + m[1][1] - m[2][2],
                   1 - m[0][0] - m[1][1] + m[2][2]};
    int k = 0;
    for (int i = 1; i < 4; i++)
        if (c[i] > c[k]) k = i;
    double s = 0.5 / sqrt(c[k]);
    double w = (m[2][1] - m[1][2]) * s, x = (m[0][1] + m[1][0]) * s, y = (m[0][2] + m[2][0]) * s,
           z = (m[1][2] + m[2][1]) * s;
    if (k == 0) q[0] = 0.5 * sqrt(c[0]), q[1] = w, q[2] = (m[0][2] - m[2][0]) * s, q[3] = (m[1][0] - m[0][1]) * s;
    else if (k == 1) q[0] = w, q[1] = 0.5 * sqrt(c[1]), q[2] = x, q[3] = y;
    else if (k == 2) q[0] = (m[0][2] - m[2][0]) * s, q[1] = x, q[2] = 0.5 * sqrt(c[2]), q[3] = z;
    else q[0] = (m[1][0] - m[0][1]) * s, q[1] = y, q[2] = z, q[3] = 0.5 * sqrt(c[3]);
}

static m4 rot_of(const double q[4])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    m4 r;
    memset(&r, 0, sizeof r);
    r.m[0][0] = 1 - 2 * (y * y + z * z), r.m[0][1] = 2 * (x * y - w * z), r.m[0][2] = 2 * (x * z + w * y);
    r.m[1][0] = 2 * (x * y + w * z), r.m[1][1] = 1 - 2 * (x * x + z * z), r.m[1][2] = 2 * (y * z - w * x);
    r.m[2][0] = 2 * (x * z - w * y), r.m[2][1] = 2 * (y * z + w * x), r.m[2][2] = 1 - 2 * (x * x + y * y);
    r.m[3][3] = 1;
    return r;
}

typedef struct ref_bone {
    double q[4], dual[4];
    m4 sc;
    int scaled;
} ref_bone;

static void ref_bone_of(ref_bone *o, const float *M, const float *B)
{
    m4 mm = m4_from(M), bb = m4_from(B), P = m4_mul(mm, bb);
    double scale_err = 0, dots = 0, det;
    for (int c = 0; c < 3; c++) {
        double l = sqrt(P.m[0][c] * P.m[0][c] + P.m[1][c] * P.m[1][c] + P.m[2][c] * P.m[2][c]);
        scale_err += (l - 1) * (l - 1);
        for (int d = 0; d <= c; d++) {
            double dd = mm.m[0][c] * mm.m[0][d] + mm.m[1][c] * mm.m[1][d] + mm.m[2][c] * mm.m[2][d];
            dots = fmax(dots, fabs(dd - (c == d ? 1 : 0)));
        }
    }
    double(*a)[4] = mm.m;
    det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
          a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    m4 R;
    o->scaled = dots > 1e-5 || det < 0 || scale_err > 1e-8;
    if (o->scaled) {
        /* orthogonalise P around its Y axis */
        double y[3] = {P.m[0][1], P.m[1][1], P.m[2][1]}, x0[3] = {P.m[0][0], P.m[1][0], P.m[2][0]}, z[3], x[3];
        double ly = sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]);
        for (int k = 0; k < 3; k++) y[k] /= ly;
        z[0] = x0[1] * y[2] - x0[2] * y[1], z[1] = x0[2] * y[0] - x0[0] * y[2], z[2] = x0[0] * y[1] - x0[1] * y[0];
        double lz = sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2]);
        for (int k = 0; k < 3; k++) z[k] /= lz;
        x[0] = y[1] * z[2] - y[2] * z[1], x[1] = y[2] * z[0] - y[0] * z[2], x[2] = y[0] * z[1] - y[1] * z[0];
        m4 O;
        memset(&O, 0, sizeof O);
        for (int k = 0; k < 3; k++) O.m[k][0] = x[k], O.m[k][1] = y[k], O.m[k][2] = z[k];
        O.m[3][3] = 1;
        double qb[4];
        quat_of(qb, O);
        m4 baseR = rot_of(qb);
        for (int k = 0; k < 3; k++) baseR.m[k][3] = P.m[k][3];
        R = m4_mul(baseR, m4_inv(bb));
        m4 S = m4_mul(m4_inv(baseR), P);
        o->sc = m4_mul(m4_mul(bb, S), m4_inv(bb));
    } else {
        R = mm;
        memset(&o->sc, 0, sizeof o->sc);
        for (int k = 0; k < 4; k++) o->sc.m[k][k] = 1;
    }
    quat_of(o->q, R);
    double t[4] = {0, R.m[0][3], R.m[1][3], R.m[2][3]};
    qmul(o->dual, t, o->q);
    for (int k = 0; k < 4; k++) o->dual[k] *= 0.5;
}

/* The sign rules of the reference: Blender's (add_weighted_dq_dq: each influence, in the order given, against the
 * running sum; negated where the dot is < 0) and the strongest influence's. */
enum { REF_BLENDER, REF_STRONGEST };

/* One vertex: influences (bone, weight) in the caller's order, duplicates merged. *margin (if not NULL): the
 * smallest |dot| / |sum| of Blender's decisions, where a float implementation may decide otherwise near 0. */
static void ref_dqs_vertex_rule(double out[3], const ref_bone *bones, const uint32_t *bi, const float *w, int n,
                                const float *p, int rule, double *margin)
{
    int s = 0;
    for (int j = 1; j < n; j++)
        if (w[j] > w[s] || (w[j] == w[s] && bi[j] < bi[s])) s = j;
    double sum = 0;
    for (int j = 0; j < n; j++) sum += w[j];
    double b0[4] = {0}, be[4] = {0};
    if (margin) *margin = INFINITY;
    for (int j = 0; j < n; j++) {
        const ref_bone *bo = bones + bi[j];
        double d[4] = {0, 0, 0, 0}, ext[4];
        for (int r = 0; r < 3; r++)
            d[r + 1] = bo->sc.m[r][0] * p[0] + bo->sc.m[r][1] * p[1] + bo->sc.m[r][2] * p[2] + bo->sc.m[r][3] - p[r];
        qmul(ext, bo->q, d);
        const double *q0 = rule == REF_STRONGEST ? bones[bi[s]].q : b0;
        double dot = bo->q[0] * q0[0] + bo->q[1] * q0[1] + bo->q[2] * q0[2] + bo->q[3] * q0[3];
        if (rule == REF_BLENDER && j > 0 && margin) {
            const double l = sqrt(b0[0] * b0[0] + b0[1] * b0[1] + b0[2] * b0[2] + b0[3] * b0[3]);
            const double mg = fabs(dot) / l;
            if (mg < *margin) *margin = mg;
        }
        double ww = (dot < 0 ? -1 : 1) * w[j] / sum;
        for (int k = 0; k < 4; k++) b0[k] += ww * bo->q[k], be[k] += ww * (bo->dual[k] + 0.5 * ext[k]);
    }
    double l = sqrt(b0[0] * b0[0] + b0[1] * b0[1] + b0[2] * b0[2] + b0[3] * b0[3]);
    for (int k = 0; k < 4; k++) b0[k] /= l, be[k] /= l;
    m4 R = rot_of(b0);
    double conj[4] = {b0[0], -b0[1], -b0[2], -b0[3]}, t[4];
    qmul(t, be, conj);
    for (int r = 0; r < 3; r++) out[r] = R.m[r][0] * p[0] + R.m[r][1] * p[1] + R.m[r][2] * p[2] + 2 * t[r + 1];
}

/* Vertex v's influences in the caller's order with duplicates merged at their first entry, as the library keeps
 * them; returns how many. */
static int merged_influences(const mesh *m, size_t v, uint32_t bi[16], float w[16])
{
    int cnt = 0;
    for (uint32_t j = m->off[v]; j < m->off[v + 1]; j++) {
        int f = -1;
        for (int q = 0; q < cnt; q++)
            if (bi[q] == m->bone[j]) f = q;
        if (f >= 0) w[f] += m->w[j];
        else bi[cnt] = m->bone[j], w[cnt++] = m->w[j];
    }
    return cnt;
}

static void rigid_rest(float *B, size_t n)
{
    random_rigid(B, n, 3.0f);
    for (size_t i = 0; i < n; i++)
        for (int r = 0; r < 3; r++) B[12 * i + 4 * (size_t)r + 3] *= 2.0f;
}

/* Pose with some scaled / sheared / mirrored bones. */
static void scaled_pose(float *M, size_t n)
{
    random_rigid(M, n, 2.5f);
    for (size_t i = 0; i < n; i += 2) {
        float sx = rndf(0.5f, 2.0f), sy = rndf(0.5f, 2.0f), sz = rndf(0.5f, 2.0f);
        if (i % 6 == 4) sx = -sx; /* a reflection */
        for (int r = 0; r < 3; r++) {
            M[12 * i + 4 * (size_t)r] *= sx;
            M[12 * i + 4 * (size_t)r + 1] *= sy;
            M[12 * i + 4 * (size_t)r + 2] *= sz;
        }
        M[12 * i + 1] += 0.2f; /* shear */
    }
}

static void test_dqs_scaled_matches_reference(void)
{
    mesh m;
    make_random(&m, 3000, 9, 4);
    float B[9 * 12], M[9 * 12];
    rigid_rest(B, 9);
    scaled_pose(M, 9);
    skl_bind_options opt;
    memset(&opt, 0, sizeof opt);
    opt.bone_rest = B;
    skl_bind *b = bind_mesh(&m, &opt);
    skl_context *ctx = new_ctx(2, 0);
    ref_bone rb[9];
    int n_scaled = 0;
    for (int i = 0; i < 9; i++) {
        ref_bone_of(rb + i, M + 12 * i, B + 12 * i);
        n_scaled += rb[i].scaled;
    }
    CHECK(n_scaled == 5);
    float *op = alloc_out(m.n), *on = alloc_out(m.n);
    CHECK_RC(skl_deform(ctx, b, SKL_METHOD_DQS, M, 9, op, on, m.n), SKL_OK);
    double e = 0, scale_ref = 0;
    size_t skipped = 0;
    for (size_t v = 0; v < m.n; v++) {
        double ref[3], margin;
        uint32_t bi[16];
        float w[16];
        int cnt = merged_influences(&m, v, bi, w);
        ref_dqs_vertex_rule(ref, rb, bi, w, cnt, m.pos + 3 * v, REF_BLENDER, &margin);
        if (margin < 1e-4) { /* a decision within float rounding of 0: either sign is Blender's, in float */
            skipped++;
            continue;
        }
        for (int k = 0; k < 3; k++) {
            e = fmax(e, fabs(op[3 * v + (size_t)k] - ref[k]));
            scale_ref = fmax(scale_ref, fabs(ref[k]));
        }
    }
    CHECK(skipped < m.n / 100);
    CHECK(e < 2e-5 * fmax(1.0, scale_ref));
    CHECK(all_finite(on, 3 * m.n));
    free(op);
    free(on);
    skl_context_destroy(ctx);
    skl_bind_destroy(b);
    mesh_free(&m);
}

/* Rotation about z by a (radians) about the origin, then translated by t. */
static void z_rotation(float *M, float a, float tx, float ty)
{
    const float axis[3] = {0, 0, 1}, c[3] = {0, 0, 0}, t[3] = {tx, ty, 0.1f};
    mat_rotation(M, axis, a, c, t);
}

/* Blender's sign rule (the default) against the double-precision reference of add_weighted_dq_dq, and the
 * strongest-influence rule against its own. Bones 0, 1, 2 turn 0, 120 and 240 degrees about z (quaternion dots 0.5,
 * -0.5, 0.5: no hemisphere holds all three). A vertex weighted (0.3 on bone 2, 0.2 on bone 0, 0.5 on bone 1), in
 * that order, is where the rules part: Blender negates bone 0 (against 0.3 q2), the strongest rule (bone 1) negates
 * none. Every third chunk holds such vertices in random orders and weights; the others use bones 3..5, which turn
 * little (the rules agree). At every SIMD level and on 1 and 2 threads; BLEND at factor 1 follows the same rule. */
static void test_dq_sign_rules(void)
{
    const size_t n = 3000, nb = 6;
    mesh m;
    mesh_alloc(&m, n, 3 * n, nb);
    size_t k = 0, parting = 0;
    for (size_t v = 0; v < n; v++) {
        m.off[v] = (uint32_t)k;
        for (int e = 0; e < 3; e++) m.pos[3 * v + (size_t)e] = rndf(-1, 1), m.nrm[3 * v + (size_t)e] = rndf(-1, 1);
        const int wide = (v / 64) % 3 == 0;
        uint32_t bo[3] = {0, 1, 2};
        float w[3] = {rndf(0.05f, 1), rndf(0.05f, 1), rndf(0.05f, 1)};
        if (v % 5 == 0) { /* the case of the comment, exactly */
            bo[0] = 2, bo[1] = 0, bo[2] = 1, w[0] = 0.3f, w[1] = 0.2f, w[2] = 0.5f;
        } else {
            for (int e = 2; e > 0; e--) { /* a random order */
                const int f = (int)(rnd() % (uint32_t)(e + 1));
                const uint32_t x = bo[e];
                bo[e] = bo[f], bo[f] = x;
            }
        }
        for (int e = 0; e < 3; e++) {
            m.bone[k] = wide ? bo[e] : bo[e] + 3;
            m.w[k++] = w[e];
        }
    }
    m.off[n] = (uint32_t)k;
    float M[6 * 12];
    z_rotation(M, 0.0f, 0.1f, 0.0f);
    z_rotation(M + 12, 2.0943951f, 0.0f, 0.2f);
    z_rotation(M + 24, 4.1887902f, -0.1f, 0.0f);
    z_rotation(M + 36, 0.2f, 0.0f, 0.0f);
    z_rotation(M + 48, -0.3f, 0.1f, 0.1f);
    z_rotation(M + 60, 0.4f, 0.0f, -0.1f);
    ref_bone rb[6];
    float ident[12];
    mat_identity(ident);
    for (size_t i = 0; i < nb; i++) ref_bone_of(rb + i, M + 12 * i, ident);
    double *ref[2];
    for (int r = 0; r < 2; r++) ref[r] = malloc(3 * n * sizeof(double));
    size_t skipped = 0;
    for (size_t v = 0; v < n; v++) {
        uint32_t bi[16];
        float w[16];
        double margin;
        const int cnt = merged_influences(&m, v, bi, w);
        ref_dqs_vertex_rule(ref[REF_BLENDER] + 3 * v, rb, bi, w, cnt, m.pos + 3 * v, REF_BLENDER, &margin);
        ref_dqs_vertex_rule(ref[REF_STRONGEST] + 3 * v, rb, bi, w, cnt, m.pos + 3 * v, REF_STRONGEST, NULL);
        if (margin < 1e-3) skipped++;
        const double *r0 = ref[0] + 3 * v, *r1 = ref[1] + 3 * v;
        const double dx = fabs(r0[0] - r1[0]), dy = fabs(r0[1] - r1[1]), dz = fabs(r0[2] - r1[2]);
        if (dx > 0.05 || dy > 0.05 || dz > 0.05) parting++;
    }
    CHECK(parting > n / 20); /* the rules really part here */
    CHECK(skipped < n / 50);
    const skl_bind_options so = strongest_options();
    skl_bind *bb = bind_mesh(&m, NULL), *bs = bind_mesh(&m, &so);
    skl_bind_options blend1;
    memset(&blend1, 0, sizeof blend1);
    blend1.layout = SKL_BIND_OPTIONS_LAYOUT_2;
    blend1.blend_factor = 1.0f;
    skl_bind *bf = bind_mesh(&m, &blend1);
    const uint32_t flags[3] = {0, SKL_CONTEXT_FORCE_AVX2, SKL_CONTEXT_FORCE_SCALAR};
    float *p1 = alloc_out(n), *n1 = alloc_out(n), *p2 = alloc_out(n), *n2 = alloc_out(n), *lv0 = alloc_out(n);
    for (int lv = 0; lv < 3; lv++) {
        skl_context *c1 = new_ctx(1, flags[lv]), *c2 = new_ctx(2, flags[lv]);
        for (int r = 0; r < 2; r++) {
            skl_bind *b = r == REF_BLENDER ? bb : bs;
            CHECK_RC(skl_deform(c1, b, SKL_METHOD_DQS, M, nb, p1, n1, n), SKL_OK);
            CHECK_RC(skl_deform(c2, b, SKL_METHOD_DQS, M, nb, p2, n2, n), SKL_OK);
            CHECK(memcmp(p1, p2, 3 * n * sizeof(float)) == 0 && memcmp(n1, n2, 3 * n * sizeof(float)) == 0);
            double e = 0;
            for (size_t v = 0; v < n; v++) {
                uint32_t bi[16];
                float w[16];
                double margin = 1;
                const int cnt = merged_influences(&m, v, bi, w);
                double tmp[3];
                ref_dqs_vertex_rule(tmp, rb, bi, w, cnt, m.pos + 3 * v, REF_BLENDER, &margin);
                if (r == REF_BLENDER && margin < 1e-3) continue;
                for (int q = 0; q < 3; q++) {
                    const double dq = fabs((double)p1[3 * v + (size_t)q] - ref[r][3 * v + (size_t)q]);
                    if (dq > e) e = dq;
                }
            }
            if (e >= 1e-5) fprintf(stderr, "  level %d rule %d: %.3g from the reference\n", lv, r, e);
            CHECK(e < 1e-5);
            if (r == REF_BLENDER) {
                if (lv == 0) memcpy(lv0, p1, 3 * n * sizeof(float));
                /* BLEND at factor 1 is DQS, by the same rule */
                CHECK_RC(skl_deform(c2, bf, SKL_METHOD_BLEND, M, nb, p2, n2, n), SKL_OK);
                double d = 0;
                for (size_t i = 0; i < 3 * n; i++) {
                    const double di = fabs((double)p1[i] - (double)p2[i]);
                    if (di > d) d = di;
                }
                CHECK(d < 1e-5);
            }
        }
        skl_context_destroy(c1);
        skl_context_destroy(c2);
    }
    /* Where the rules agree (a pose turning every bone by less than 90 degrees), Blender's rule is bitwise the
     * strongest rule's result, at every level. */
    for (size_t i = 0; i < nb; i++) z_rotation(M + 12 * i, rndf(-1.5f, 1.5f), rndf(-0.2f, 0.2f), 0.0f);
    for (int lv = 0; lv < 3; lv++) {
        skl_context *c2 = new_ctx(2, flags[lv]);
        CHECK_RC(skl_deform(c2, bb, SKL_METHOD_DQS, M, nb, p1, n1, n), SKL_OK);
        CHECK_RC(skl_deform(c2, bs, SKL_METHOD_DQS, M, nb, p2, n2, n), SKL_OK);
        CHECK(memcmp(p1, p2, 3 * n * sizeof(float)) == 0 && memcmp(n1, n2, 3 * n * sizeof(float)) == 0);
        skl_context_destroy(c2);
    }
    free(p1), free(n1), free(p2), free(n2), free(lv0), free(ref[0]), free(ref[1]);
    skl_bind_destroy(bb);
    skl_bind_destroy(bs);
    skl_bind_destroy(bf);
    mesh_free(&m);
}

/* Blender's sign rule on the shared-bone blocks, whose SIMD kernels follow each lane's own caller order with
 * in-register lookups (up to 16 entries a block) or the scalar helper (more): chunks whose 16-vertex blocks draw on
 * 4, 12 or 24 bones (so blocks of at most 8, of 9-16 and of over 16 entries), 1 to 8 influences a vertex in random
 * orders with an occasional duplicate, wide rotations (so the rules part on many vertices). At every level, on 1 and
 * 2 threads: bitwise the same on both, within 1e-5 of the double-precision reference of Blender's rule, and, on every
 * vertex whose bones all lie clearly on one side of each other (where the rules must agree), bitwise the strongest
 * rule's result (on NEON, whose blocks know only the strongest rule, within 1e-5 of it). */
static double max_abs_diff3(const float *a, const float *b)
{
    double d = 0;
    for (int q = 0; q < 3; q++) d = fmax(d, fabs((double)a[q] - b[q]));
    return d;
}

static void test_dq_sign_rule_blocks(void)
{
    const size_t n_chunks = 24, n = 64 * n_chunks - 10, nb = 40; /* the last block: 6 vertices */
    mesh m;
    mesh_alloc(&m, n, 9 * n, nb);
    size_t k = 0;
    uint32_t pool[24];
    for (size_t v = 0; v < n; v++) {
        const size_t type = (v / 64) % 3, pool_n = type == 0 ? 4 : type == 1 ? 12 : 24;
        if (v % 16 == 0) /* a new block: its bones */
            for (size_t i = 0; i < pool_n; i++) {
                uint32_t bo;
                int again;
                do {
                    bo = rnd() % (uint32_t)nb;
                    again = 0;
                    for (size_t q = 0; q < i; q++) again |= pool[q] == bo;
                } while (again);
                pool[i] = bo;
            }
        for (int e = 0; e < 3; e++) m.pos[3 * v + (size_t)e] = rndf(-1, 1), m.nrm[3 * v + (size_t)e] = rndf(-1, 1);
        m.off[v] = (uint32_t)k;
        const size_t max_k = type == 0 ? 3 : type == 1 ? 5 : 8;
        const size_t cnt = 1 + rnd() % (uint32_t)max_k;
        uint32_t pick[8];
        for (size_t i = 0; i < cnt; i++) { /* distinct bones of the pool, in a random order */
            int again;
            do {
                pick[i] = pool[rnd() % (uint32_t)pool_n];
                again = 0;
                for (size_t q = 0; q < i; q++) again |= pick[q] == pick[i];
            } while (again);
            m.bone[k] = pick[i];
            m.w[k++] = rndf(0.05f, 1);
        }
        if (v % 7 == 3) { /* a duplicate: summed into its first entry */
            m.bone[k] = pick[rnd() % (uint32_t)cnt];
            m.w[k++] = rndf(0.05f, 0.5f);
        }
    }
    m.off[n] = (uint32_t)k;
    float M[40 * 12];
    random_rigid(M, nb, 3.1f);
    ref_bone rb[40];
    float ident[12];
    mat_identity(ident);
    for (size_t i = 0; i < nb; i++) ref_bone_of(rb + i, M + 12 * i, ident);
    /* per vertex: Blender's rule's reference, and whether its bones are pairwise clearly on one side (then both rules
     * sign them alike, up to one sign for the vertex) */
    double *ref = malloc(3 * n * sizeof(double));
    uint8_t *agree = malloc(n);
    size_t parting = 0, agreeing = 0;
    for (size_t v = 0; v < n; v++) {
        uint32_t bi[16];
        float w[16];
        double margin, strongest[3];
        const int cnt = merged_influences(&m, v, bi, w);
        ref_dqs_vertex_rule(ref + 3 * v, rb, bi, w, cnt, m.pos + 3 * v, REF_BLENDER, &margin);
        ref_dqs_vertex_rule(strongest, rb, bi, w, cnt, m.pos + 3 * v, REF_STRONGEST, NULL);
        if (margin < 1e-3) ref[3 * v] = NAN; /* a decision near 0: either sign may be Blender's, in float */
        int ok = 1, t[16] = {1};
        const double *q0 = rb[bi[0]].q;
        for (int i = 1; i < cnt; i++) {
            const double *qi = rb[bi[i]].q, d = qi[0] * q0[0] + qi[1] * q0[1] + qi[2] * q0[2] + qi[3] * q0[3];
            if (fabs(d) < 1e-2) ok = 0;
            t[i] = d < 0 ? -1 : 1;
        }
        for (int i = 1; i < cnt; i++)
            for (int j = 0; j < i; j++) {
                const double *qi = rb[bi[i]].q, *qj = rb[bi[j]].q;
                if (!(t[i] * t[j] * (qi[0] * qj[0] + qi[1] * qj[1] + qi[2] * qj[2] + qi[3] * qj[3]) > 1e-2)) ok = 0;
            }
        agree[v] = (uint8_t)ok;
        agreeing += (size_t)ok;
        for (int q = 0; q < 3; q++)
            if (fabs(ref[3 * v + (size_t)q] - strongest[q]) > 0.05) {
                parting++;
                break;
            }
    }
    CHECK(parting > n / 10); /* the rules really part here */
    CHECK(agreeing > n / 4);
    const skl_bind_options so = strongest_options();
    skl_bind *bb = bind_mesh(&m, NULL), *bs = bind_mesh(&m, &so);
    /* a lazy bind (SKL_DQ_SIGN_BLENDER_LAZY) from each vertex's influences in bone order, as a bulk read of the
     * vertex groups gives them, then given every vertex's own order: the block kernels' copy of the order must follow
     * (Blender's rule within 1e-5 as above) */
    mesh ml = m;
    ml.bone = malloc(m.off[n] * sizeof(uint32_t));
    ml.w = malloc(m.off[n] * sizeof(float));
    memcpy(ml.bone, m.bone, m.off[n] * sizeof(uint32_t));
    memcpy(ml.w, m.w, m.off[n] * sizeof(float));
    for (size_t v = 0; v < n; v++)
        for (uint32_t e = m.off[v] + 1; e < m.off[v + 1]; e++)
            for (uint32_t f = e; f > m.off[v] && ml.bone[f - 1] > ml.bone[f]; f--) {
                const uint32_t tb = ml.bone[f];
                const float tw = ml.w[f];
                ml.bone[f] = ml.bone[f - 1], ml.w[f] = ml.w[f - 1];
                ml.bone[f - 1] = tb, ml.w[f - 1] = tw;
            }
    skl_bind_options lo;
    memset(&lo, 0, sizeof lo);
    lo.layout = SKL_BIND_OPTIONS_LAYOUT_2;
    lo.dq_sign = SKL_DQ_SIGN_BLENDER_LAZY;
    skl_bind *bl = bind_mesh(&ml, &lo);
    uint32_t *all = malloc(n * sizeof(uint32_t));
    for (size_t v = 0; v < n; v++) all[v] = (uint32_t)v;
    CHECK_RC(skl_bind_set_order(bl, n, all, m.off, m.bone), SKL_OK);
    free(all);
    const uint32_t flags[3] = {0, SKL_CONTEXT_FORCE_AVX2, SKL_CONTEXT_FORCE_SCALAR};
    float *p1 = alloc_out(n), *n1 = alloc_out(n), *p2 = alloc_out(n), *n2 = alloc_out(n), *ps = alloc_out(n),
          *ns = alloc_out(n);
    for (int lv = 0; lv < 3; lv++) {
        skl_context *c1 = new_ctx(1, flags[lv]), *c2 = new_ctx(2, flags[lv]);
        /* NEON's block kernels sign by the strongest rule only: a chunk where the rules may part runs the scalar
         * kernel, which sums in another order, so there "the strongest rule's result" holds within rounding */
        const int bitwise = skl_context_simd(c1) != SKL_SIMD_NEON;
        for (int with_normals = 0; with_normals < 2; with_normals++) {
            float *o1 = with_normals ? n1 : NULL, *o2 = with_normals ? n2 : NULL, *os = with_normals ? ns : NULL;
            CHECK_RC(skl_deform(c1, bb, SKL_METHOD_DQS, M, nb, p1, o1, n), SKL_OK);
            CHECK_RC(skl_deform(c2, bb, SKL_METHOD_DQS, M, nb, p2, o2, n), SKL_OK);
            CHECK_RC(skl_deform(c2, bs, SKL_METHOD_DQS, M, nb, ps, os, n), SKL_OK);
            CHECK(memcmp(p1, p2, 3 * n * sizeof(float)) == 0);
            CHECK(!with_normals || memcmp(n1, n2, 3 * n * sizeof(float)) == 0);
            double e = 0;
            size_t unequal = 0;
            for (size_t v = 0; v < n; v++) {
                for (size_t q = 0; q < 3 && !isnan(ref[3 * v]); q++)
                    e = fmax(e, fabs((double)p1[3 * v + q] - ref[3 * v + q]));
                if (!agree[v]) continue;
                if (bitwise ? memcmp(p1 + 3 * v, ps + 3 * v, 3 * sizeof(float)) != 0 ||
                                  (with_normals && memcmp(n1 + 3 * v, ns + 3 * v, 3 * sizeof(float)) != 0)
                            : max_abs_diff3(p1 + 3 * v, ps + 3 * v) > 1e-5 ||
                                  (with_normals && max_abs_diff3(n1 + 3 * v, ns + 3 * v) > 1e-5))
                    unequal++;
            }
            if (e >= 1e-5 || unequal) fprintf(stderr, "  level %d: %.3g from the reference, %zu agreeing vertices "
                                                      "not the strongest rule's (%s)\n", lv, e, unequal,
                                                      bitwise ? "bitwise" : "within 1e-5");
            CHECK(e < 1e-5);
            CHECK(unequal == 0);
            CHECK_RC(skl_deform(c2, bl, SKL_METHOD_DQS, M, nb, p2, NULL, n), SKL_OK);
            double el = 0;
            for (size_t v = 0; v < n; v++)
                for (size_t q = 0; q < 3 && !isnan(ref[3 * v]); q++)
                    el = fmax(el, fabs((double)p2[3 * v + q] - ref[3 * v + q]));
            if (el >= 1e-5) fprintf(stderr, "  level %d, lazy bind given every order: %.3g from the reference\n", lv, el);
            CHECK(el < 1e-5);
        }
        skl_context_destroy(c1);
        skl_context_destroy(c2);
    }
    free(p1), free(n1), free(p2), free(n2), free(ps), free(ns), free(ref), free(agree);
    skl_bind_destroy(bb);
    skl_bind_destroy(bs);
    skl_bind_destroy(bl);
    free(ml.bone);
    free(ml.w);
    mesh_free(&m);
}

/* A single scaled bone with weight 1: DQS must reproduce M exactly (R SC = M), normals by M's inverse transpose. */
static void test_dqs_single_scaled_bone_is_exact(void)
{
    mesh m;
    make_random(&m, 300, 1, 1);
    float B[12], M[12];
    rigid_rest(B, 1);
    scaled_pose(M, 1);
    skl_bind_options opt;
    memset(&opt, 0, sizeof opt);
    opt.bone_rest = B;
    for (int with_rest = 0; with_rest < 2; with_rest++) {
        skl_bind *b = bind_mesh(&m, with_rest ? &opt : NULL);
        skl_context *ctx = new_ctx(1, 0);
        float *op = alloc_out(m.n), *on = alloc_out(m.n);
        CHECK_RC(skl_deform(ctx, b, SKL_METHOD_DQS, M, 1, op, on, m.n), SKL_OK);
        double ep = 0, en = 0, scale_ref = 0;
        for (size_t v = 0; v < m.n; v++) {
            double ref[3], rn[3];
            apply_mat(ref, M, m.pos + 3 * v);
            inv_transpose_normal(rn, M, m.nrm + 3 * v);
            for (int k = 0; k < 3; k++) {
                ep = fmax(ep, fabs(op[3 * v + (size_t)k] - ref[k]));
                en = fmax(en, fabs(on[3 * v + (size_t)k] - rn[k]));
                scale_ref = fmax(scale_ref, fabs(ref[k]));
            }
        }
        /* float rounding grows with the result's size (one random pose put it at 2.5e-5 for positions up to 4) */
        CHECK(ep < 2e-5 * fmax(1.0, scale_ref));
        CHECK(en < 2e-5);
        free(op);
        free(on);
        skl_context_destroy(ctx);
        skl_bind_destroy(b);
    }
    mesh_free(&m);
}

/* Every result code that can be provoked, one bad argument at a time. */
static void test_result_codes(void)
{
    float pos[6] = {0, 0, 0, 1, 1, 1}, nrm[6] = {0, 0, 1, 0, 1, 0};
    uint32_t off[3] = {0, 1, 2}, bone[2] = {0, 1};
    float w[2] = {1, 1};
    skl_bind *b = (skl_bind *)&b; /* must be reset to NULL on error */
    CHECK_RC(skl_bind_create(2, NULL, nrm, off, bone, w, 2, NULL, &b), SKL_ERR_NULL_ARGUMENT);
    CHECK(b == NULL);
    CHECK_RC(skl_bind_create(2, pos, nrm, NULL, bone, w, 2, NULL, &b), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_bind_create(2, pos, nrm, off, NULL, w, 2, NULL, &b), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_bind_create(2, pos, nrm, off, bone, NULL, 2, NULL, &b), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_bind_create(2, pos, nrm, off, bone, w, 2, NULL, NULL), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_bind_create(0, pos, nrm, off, bone, w, 2, NULL, &b), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_bind_create(2, pos, nrm, off, bone, w, 0, NULL, &b), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_bind_create(2, pos, nrm, off, bone, w, 1, NULL, &b), SKL_ERR_BONE_INDEX);
    uint32_t bad_off[3] = {1, 1, 2};
    CHECK_RC(skl_bind_create(2, pos, nrm, bad_off, bone, w, 2, NULL, &b), SKL_ERR_OFFSETS);
    float nan_w[2] = {1, NAN};
    CHECK_RC(skl_bind_create(2, pos, nrm, off, bone, nan_w, 2, NULL, &b), SKL_ERR_NOT_FINITE);
    float neg_w[2] = {1, -0.5f};
    CHECK_RC(skl_bind_create(2, pos, nrm, off, bone, neg_w, 2, NULL, &b), SKL_ERR_OUT_OF_RANGE);
    skl_bind_options opt;
    memset(&opt, 0, sizeof opt);
    opt.reserved0 = 1;
    CHECK_RC(skl_bind_create(2, pos, nrm, off, bone, w, 2, &opt, &b), SKL_ERR_OPTIONS);
    opt.reserved0 = 0;
    opt.max_influences = SKL_MAX_INFLUENCES + 1;
    CHECK_RC(skl_bind_create(2, pos, nrm, off, bone, w, 2, &opt, &b), SKL_ERR_OPTIONS);
    opt.max_influences = 0;
    float singular[24] = {0};
    opt.bone_rest = singular;
    CHECK_RC(skl_bind_create(2, pos, nrm, off, bone, w, 2, &opt, &b), SKL_ERR_OPTIONS);
    /* 65 distinct bones on one vertex */
    {
        float p1[3] = {0, 0, 0};
        uint32_t o1[2] = {0, 65}, b1[65];
        float w1[65];
        for (uint32_t i = 0; i < 65; i++) b1[i] = i, w1[i] = 1.0f;
        CHECK_RC(skl_bind_create(1, p1, NULL, o1, b1, w1, 65, NULL, &b), SKL_ERR_TOO_MANY_INFLUENCES);
        opt.bone_rest = NULL;
        opt.max_influences = 64;
        CHECK_RC(skl_bind_create(1, p1, NULL, o1, b1, w1, 65, &opt, &b), SKL_OK);
        CHECK(skl_bind_influence_count(b) == 64);
        skl_bind_destroy(b);
    }
    /* context */
    skl_context *ctx = (skl_context *)&ctx;
    CHECK_RC(skl_context_create(1, 0, NULL), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_context_create(1, 0x100, &ctx), SKL_ERR_OPTIONS);
    CHECK(ctx == NULL);
    ctx = new_ctx(1, 0);
    skl_bind *nb = NULL; /* bind without normals */
    CHECK_RC(skl_bind_create(2, pos, NULL, off, bone, w, 2, NULL, &nb), SKL_OK);
    CHECK(skl_bind_has_normals(nb) == 0);
    CHECK_RC(skl_bind_create(2, pos, nrm, off, bone, w, 2, NULL, &b), SKL_OK);
    CHECK(skl_bind_has_normals(b) == 1);
    CHECK(skl_bind_vertex_count(b) == 2 && skl_bind_bone_count(b) == 2 && skl_bind_influence_count(b) == 2);
    CHECK(skl_bind_memory_bytes(b) > 0);
    CHECK(skl_bind_vertex_count(NULL) == 0 && skl_bind_bone_count(NULL) == 0 && skl_bind_memory_bytes(NULL) == 0);
    CHECK(skl_bind_influence_count(NULL) == 0 && skl_bind_has_normals(NULL) == 0);
    float mats[24];
    mat_identity(mats);
    mat_identity(mats + 12);
    float op[6], on[6];
    CHECK_RC(skl_deform(NULL, b, 0, mats, 2, op, on, 2), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_deform(ctx, NULL, 0, mats, 2, op, on, 2), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_deform(ctx, b, 0, NULL, 2, op, on, 2), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_deform(ctx, b, 0, mats, 2, NULL, on, 2), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_deform(ctx, b, 4, mats, 2, op, on, 2), SKL_ERR_METHOD);
    CHECK_RC(skl_deform(ctx, b, -1, mats, 2, op, on, 2), SKL_ERR_METHOD);
    CHECK_RC(skl_deform(ctx, b, 0, mats, 1, op, on, 2), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_deform(ctx, b, 0, mats, 2, op, on, 3), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_deform(ctx, nb, 0, mats, 2, op, on, 2), SKL_ERR_NO_NORMALS);
    CHECK_RC(skl_deform(ctx, nb, 0, mats, 2, op, NULL, 2), SKL_OK);
    CHECK_RC(skl_deform(ctx, b, 0, mats, 2, op, op, 2), SKL_ERR_INVALID_SIZE); /* outputs overlap */
    mats[13] = INFINITY;
    CHECK_RC(skl_deform(ctx, b, 1, mats, 2, op, on, 2), SKL_ERR_NOT_FINITE);
    mats[13] = 2e15f;
    CHECK_RC(skl_deform(ctx, b, 1, mats, 2, op, on, 2), SKL_ERR_OUT_OF_RANGE);
    skl_bind_destroy(b);
    skl_bind_destroy(nb);
    skl_context_destroy(ctx);
    skl_bind_destroy(NULL);
    skl_context_destroy(NULL);
    /* Every array aligned to its element type: one offset by a byte is SKL_ERR_ALIGNMENT, nothing read or written
     * (UBSan calls a float load from it undefined behaviour). */
    {
        _Alignas(16) unsigned char raw[128 + 1];
        float *mis = (float *)(void *)(raw + 1);
        uint32_t *mis_u = (uint32_t *)(void *)(raw + 1);
        b = (skl_bind *)&b;
        CHECK_RC(skl_bind_create(2, mis, nrm, off, bone, w, 2, NULL, &b), SKL_ERR_ALIGNMENT);
        CHECK(b == NULL);
        CHECK_RC(skl_bind_create(2, pos, mis, off, bone, w, 2, NULL, &b), SKL_ERR_ALIGNMENT);
        CHECK_RC(skl_bind_create(2, pos, nrm, mis_u, bone, w, 2, NULL, &b), SKL_ERR_ALIGNMENT);
        CHECK_RC(skl_bind_create(2, pos, nrm, off, mis_u, w, 2, NULL, &b), SKL_ERR_ALIGNMENT);
        CHECK_RC(skl_bind_create(2, pos, nrm, off, bone, mis, 2, NULL, &b), SKL_ERR_ALIGNMENT);
        skl_bind_options ao;
        memset(&ao, 0, sizeof ao);
        ao.bone_rest = mis;
        CHECK_RC(skl_bind_create(2, pos, nrm, off, bone, w, 2, &ao, &b), SKL_ERR_ALIGNMENT);
        CHECK_RC(skl_bind_create(2, pos, nrm, off, bone, w, 2, (const skl_bind_options *)(const void *)(raw + 1), &b),
                 SKL_ERR_ALIGNMENT);
        CHECK_RC(skl_bind_create(2, pos, nrm, off, bone, w, 2, NULL, &b), SKL_OK);
        skl_context *ac = new_ctx(1, 0);
        float am[24], out[6], onr[6];
        mat_identity(am);
        mat_identity(am + 12);
        memset(raw, 0x5A, sizeof raw);
        CHECK_RC(skl_deform(ac, b, SKL_METHOD_DQS, am, 2, mis, onr, 2), SKL_ERR_ALIGNMENT);
        CHECK_RC(skl_deform(ac, b, SKL_METHOD_DQS, am, 2, out, mis, 2), SKL_ERR_ALIGNMENT);
        for (size_t i = 0; i < sizeof raw; i++) CHECK(raw[i] == 0x5A);
        memcpy(raw + 1, am, sizeof am);
        CHECK_RC(skl_deform(ac, b, SKL_METHOD_LBS, mis, 2, out, onr, 2), SKL_ERR_ALIGNMENT);
        CHECK_RC(skl_deform(ac, b, SKL_METHOD_LBS, am, 2, out, onr, 2), SKL_OK);
        CHECK_RC(skl_bind_get_centers(b, mis, 2), SKL_ERR_ALIGNMENT);
        CHECK_RC(skl_bind_compute_cor(ac, b, 1, mis_u, 0.0f, 0.0f), SKL_ERR_ALIGNMENT);
        skl_context_destroy(ac);
        skl_bind_destroy(b);
        b = NULL;
    }
}

/* Truncated and hostile inputs: every one is refused, no bind is made, no output is written. */
static void test_hostile_bind_inputs(void)
{
    mesh m;
    make_random(&m, 50, 6, 4);
    skl_bind *b = NULL;
    uint32_t *off = malloc((m.n + 1) * sizeof(uint32_t));
    /* truncated offsets: a buffer cut after t entries, the rest zero (what a short read leaves) */
    for (size_t t = 1; t <= m.n; t++) {
        memcpy(off, m.off, (m.n + 1) * sizeof(uint32_t));
        int any_drop = 0;
        for (size_t i = t; i <= m.n; i++) {
            if (off[i] != 0 && off[i] < off[t - 1] + 1) any_drop = 1;
            off[i] = 0;
        }
        (void)any_drop;
        int32_t rc = skl_bind_create(m.n, m.pos, m.nrm, off, m.bone, m.w, m.n_bones, NULL, &b);
        CHECK(rc == SKL_ERR_OFFSETS || (rc == SKL_OK && m.off[t - 1] == 0));
        if (rc != SKL_OK) CHECK(b == NULL);
        skl_bind_destroy(b);
        b = NULL;
    }
    /* an offset overrunning the final one, anywhere */
    for (size_t t = 1; t < m.n; t++) {
        memcpy(off, m.off, (m.n + 1) * sizeof(uint32_t));
        off[t] = m.off[m.n] + 1;
        CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, off, m.bone, m.w, m.n_bones, NULL, &b), SKL_ERR_OFFSETS);
        CHECK(b == NULL);
    }
    /* huge counts */
    CHECK_RC(skl_bind_create(SIZE_MAX, m.pos, m.nrm, m.off, m.bone, m.w, m.n_bones, NULL, &b), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_bind_create((size_t)1 << 31, m.pos, m.nrm, m.off, m.bone, m.w, m.n_bones, NULL, &b),
             SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, SKL_MAX_BONES + 1, NULL, &b),
             SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, SIZE_MAX, NULL, &b), SKL_ERR_INVALID_SIZE);
    /* indices at n_bones, each position */
    for (uint32_t j = 0; j < m.off[m.n]; j++) {
        uint32_t keep = m.bone[j];
        m.bone[j] = (uint32_t)m.n_bones;
        CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, m.n_bones, NULL, &b), SKL_ERR_BONE_INDEX);
        m.bone[j] = UINT32_MAX;
        CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, m.n_bones, NULL, &b), SKL_ERR_BONE_INDEX);
        m.bone[j] = keep;
    }
    /* NaN, infinities and too-large values in each float input */
    const float bad[5] = {NAN, INFINITY, -INFINITY, 1.5e15f, -3e38f};
    const int32_t want[5] = {SKL_ERR_NOT_FINITE, SKL_ERR_NOT_FINITE, SKL_ERR_NOT_FINITE, SKL_ERR_OUT_OF_RANGE,
                             SKL_ERR_OUT_OF_RANGE};
    float rest[6 * 12];
    rigid_rest(rest, 6);
    skl_bind_options opt;
    memset(&opt, 0, sizeof opt);
    opt.bone_rest = rest;
    for (int k = 0; k < 5; k++) {
        for (size_t i = 0; i < 3 * m.n; i += 7) {
            float keep = m.pos[i];
            m.pos[i] = bad[k];
            CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, m.n_bones, NULL, &b), want[k]);
            m.pos[i] = keep;
            keep = m.nrm[i];
            m.nrm[i] = bad[k];
            CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, m.n_bones, NULL, &b), want[k]);
            m.nrm[i] = keep;
        }
        for (uint32_t j = 0; j < m.off[m.n]; j += 3) {
            float keep = m.w[j];
            m.w[j] = bad[k];
            CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, m.n_bones, NULL, &b), want[k]);
            m.w[j] = keep;
        }
        for (size_t i = 0; i < 6 * 12; i++) {
            float keep = rest[i];
            rest[i] = bad[k];
            CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, m.n_bones, &opt, &b), want[k]);
            rest[i] = keep;
        }
    }
    CHECK(b == NULL);
    CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, m.n_bones, &opt, &b), SKL_OK);
    skl_bind_destroy(b);
    free(off);
    mesh_free(&m);
}

/* A truncated skin (the first t vertices of the same arrays) is valid, and deforms those vertices exactly as the
 * full skin does. With the strongest rule: under Blender's, a chunk whose vertices the rules part on runs another
 * kernel (dq_sign.c), and the prefix's last chunk holds fewer vertices than the full skin's. */
static void test_truncated_prefix_binds(void)
{
    mesh m;
    make_random(&m, 150, 7, 5);
    const skl_bind_options so = strongest_options();
    skl_bind *full = bind_mesh(&m, &so);
    skl_context *ctx = new_ctx(1, 0);
    float mats[7 * 12];
    random_rigid(mats, 7, 2.5f);
    float *fp = alloc_out(m.n), *fn = alloc_out(m.n), *op = alloc_out(m.n), *on = alloc_out(m.n);
    for (int method = 0; method < 2; method++) {
        CHECK_RC(skl_deform(ctx, full, method, mats, 7, fp, fn, m.n), SKL_OK);
        for (size_t t = 1; t <= m.n; t++) {
            skl_bind *b = NULL;
            CHECK_RC(skl_bind_create(t, m.pos, m.nrm, m.off, m.bone, m.w, m.n_bones, &so, &b), SKL_OK);
            fill_sentinel(op, m.n);
            CHECK_RC(skl_deform(ctx, b, method, mats, 7, op, on, t), SKL_OK);
            int same = 1;
            for (size_t i = 0; i < 3 * t; i++) same &= op[i] == fp[i] && on[i] == fn[i];
            CHECK(same);
            CHECK(t == m.n || is_sentinel(op + 3 * t, m.n - t)); /* nothing past the bind's vertices */
            skl_bind_destroy(b);
        }
    }
    free(fp);
    free(fn);
    free(op);
    free(on);
    skl_context_destroy(ctx);
    skl_bind_destroy(full);
    mesh_free(&m);
}

static void test_hostile_deform_inputs(void)
{
    mesh m;
    make_random(&m, 300, 4, 3);
    skl_bind *b = bind_mesh(&m, NULL);
    skl_context *ctx = new_ctx(3, 0);
    float mats[48];
    random_rigid(mats, 4, 2.0f);
    float *op = alloc_out(m.n), *on = alloc_out(m.n);
    const float bad[4] = {NAN, INFINITY, -INFINITY, -1.01e15f};
    const int32_t want[4] = {SKL_ERR_NOT_FINITE, SKL_ERR_NOT_FINITE, SKL_ERR_NOT_FINITE, SKL_ERR_OUT_OF_RANGE};
    for (int method = 0; method < 2; method++) {
        for (int k = 0; k < 4; k++) {
            for (int i = 0; i < 48; i++) {
                fill_sentinel(op, m.n);
                fill_sentinel(on, m.n);
                float keep = mats[i];
                mats[i] = bad[k];
                CHECK_RC(skl_deform(ctx, b, method, mats, 4, op, on, m.n), want[k]);
                mats[i] = keep;
                CHECK(is_sentinel(op, m.n) && is_sentinel(on, m.n));
            }
        }
        fill_sentinel(op, m.n);
        CHECK_RC(skl_deform(ctx, b, method, mats, 5, op, NULL, m.n), SKL_ERR_INVALID_SIZE);
        CHECK_RC(skl_deform(ctx, b, method, mats, SIZE_MAX, op, NULL, m.n), SKL_ERR_INVALID_SIZE);
        CHECK_RC(skl_deform(ctx, b, method, mats, 4, op, NULL, m.n - 1), SKL_ERR_INVALID_SIZE);
        CHECK_RC(skl_deform(ctx, b, method, mats, 4, op, NULL, SIZE_MAX), SKL_ERR_INVALID_SIZE);
        CHECK_RC(skl_deform(ctx, b, method + 7, mats, 4, op, NULL, m.n), SKL_ERR_METHOD);
        CHECK(is_sentinel(op, m.n));
    }
    /* the last float of the outputs is exactly the end: nothing is written past it (ASan/valgrind watch) */
    float *tight = malloc(3 * m.n * sizeof(float)), *tightn = malloc(3 * m.n * sizeof(float));
    for (int method = 0; method < 2; method++)
        CHECK_RC(skl_deform(ctx, b, method, mats, 4, tight, tightn, m.n), SKL_OK);
    CHECK(all_finite(tight, 3 * m.n) && all_finite(tightn, 3 * m.n));
    free(tight);
    free(tightn);
    free(op);
    free(on);
    skl_context_destroy(ctx);
    skl_bind_destroy(b);
    mesh_free(&m);
}

/* Finite input at the limits of the range never gives NaN or infinity. */
static void test_extreme_finite_values(void)
{
    mesh m;
    make_random(&m, 200, 3, 3);
    for (size_t i = 0; i < 3 * m.n; i++) {
        m.pos[i] *= 0.5e15f;
        m.nrm[i] *= (i % 2) ? 1e15f : 1e-30f;
    }
    for (uint32_t j = 0; j < m.off[m.n]; j++) m.w[j] = (j % 3 == 0) ? 1e15f : m.w[j] * 1e-20f;
    skl_bind *b = bind_mesh(&m, NULL);
    skl_context *ctx = new_ctx(2, 0), *cs = new_ctx(1, SKL_CONTEXT_FORCE_SCALAR);
    float mats[36], *op = alloc_out(m.n), *on = alloc_out(m.n);
    for (int trial = 0; trial < 40; trial++) {
        for (int i = 0; i < 36; i++) {
            int kind = (int)(rnd() % 4);
            mats[i] = kind == 0 ? 0.0f : kind == 1 ? rndf(-1e15f, 1e15f) : kind == 2 ? rndf(-1e-20f, 1e-20f)
                                                                                    : rndf(-2, 2);
        }
        if (trial % 5 == 0) random_rigid(mats, 3, 3.0f);
        for (int method = 0; method < 2; method++) {
            for (int s = 0; s < 2; s++) {
                int32_t rc = skl_deform(s ? cs : ctx, b, method, mats, 3, op, on, m.n);
                /* scaled DQS may refuse a pose whose scale split leaves the range; it must never give NaN */
                CHECK(rc == SKL_OK || (method == SKL_METHOD_DQS && rc == SKL_ERR_OUT_OF_RANGE));
                if (rc == SKL_OK) CHECK(all_finite(op, 3 * m.n) && all_finite(on, 3 * m.n));
            }
        }
    }
    free(op);
    free(on);
    skl_context_destroy(ctx);
    skl_context_destroy(cs);
    skl_bind_destroy(b);
    mesh_free(&m);
}

/* ---- SKL_ERR_BUSY: a second thread calls while the first is inside skl_deform. */
typedef struct busy_arg {
    skl_context *ctx;
    skl_bind *b;
    const float *mats;
    float *op;
    size_t n;
    volatile int stop;
    int errors, ok;
} busy_arg;

static void *busy_worker(void *p)
{
    busy_arg *a = p;
    while (!a->stop) {
        int32_t rc = skl_deform(a->ctx, a->b, SKL_METHOD_DQS, a->mats, 2, a->op, NULL, a->n);
        if (rc == SKL_OK) a->ok++;
        else if (rc != SKL_ERR_BUSY) a->errors++;
    }
    return NULL;
}

static void test_busy_on_concurrent_call(void)
{
    /* valgrind runs one thread at a time and its time slices are long, so two calls rarely overlap there: the
     * plain, scalar and sanitizer runs test this; the valgrind run checks the rest for memory errors. */
    if (getenv("SKINLAB_UNDER_VALGRIND")) {
        printf("     (not run under valgrind: it serialises threads; run.sh's plain and ASan runs cover it)\n");
        return;
    }
    mesh m;
    make_cylinder(&m, 200, 100, 0.25f, 0.4f);
    skl_bind *b = bind_mesh(&m, NULL);
    /* 3 threads: the caller then also waits for its workers while it holds the context, a point where any
     * scheduler (valgrind's serialising one too) lets the other thread in */
    skl_context *ctx = new_ctx(3, 0);
    float mats[24], z[3] = {0, 0, 1}, o[3] = {0, 0, 0};
    mat_identity(mats);
    mat_rotation(mats + 12, z, 1.0f, o, NULL);
    busy_arg a = {ctx, b, mats, alloc_out(m.n), m.n, 0, 0, 0};
    float *mine = alloc_out(m.n), *ref = alloc_out(m.n);
    pthread_t th;
    CHECK(pthread_create(&th, NULL, busy_worker, &a) == 0);
    int busy = 0, ok = 0;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (;;) {
        int32_t rc = skl_deform(ctx, b, SKL_METHOD_DQS, mats, 2, mine, NULL, m.n);
        if (rc == SKL_ERR_BUSY) busy++;
        else if (rc == SKL_OK) ok++;
        else g_current_failed = 1;
        clock_gettime(CLOCK_MONOTONIC, &t1);
        double dt = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
        if ((busy > 0 && dt > 0.05) || dt > 60.0) break;
    }
    a.stop = 1;
    pthread_join(th, NULL);
    CHECK(busy > 0);
    CHECK(a.errors == 0);
    /* whatever ran, the context still works and gives the right answer */
    skl_context *c2 = new_ctx(1, 0);
    CHECK_RC(skl_deform(c2, b, SKL_METHOD_DQS, mats, 2, ref, NULL, m.n), SKL_OK);
    CHECK_RC(skl_deform(ctx, b, SKL_METHOD_DQS, mats, 2, mine, NULL, m.n), SKL_OK);
    CHECK(memcmp(ref, mine, 3 * m.n * sizeof(float)) == 0);
    if (a.ok > 0) CHECK(memcmp(ref, a.op, 3 * m.n * sizeof(float)) == 0);
    printf("     (main thread: %d busy, %d ok calls; other thread: %d ok)\n", busy, ok, a.ok);
    free(a.op);
    free(mine);
    free(ref);
    skl_context_destroy(c2);
    skl_context_destroy(ctx);
    skl_bind_destroy(b);
    mesh_free(&m);
}

/* A bind can serve several contexts at once (it is immutable). */
static void test_bind_shared_by_contexts(void)
{
    mesh m;
    make_random(&m, 5000, 6, 4);
    skl_bind *b = bind_mesh(&m, NULL);
    skl_context *c1 = new_ctx(2, 0), *c2 = new_ctx(1, SKL_CONTEXT_FORCE_SCALAR);
    float mats[72];
    random_rigid(mats, 6, 2.0f);
    float *p1 = alloc_out(m.n), *p2 = alloc_out(m.n);
    CHECK_RC(skl_deform(c1, b, SKL_METHOD_LBS, mats, 6, p1, NULL, m.n), SKL_OK);
    CHECK_RC(skl_deform(c2, b, SKL_METHOD_LBS, mats, 6, p2, NULL, m.n), SKL_OK);
    double e = 0;
    for (size_t i = 0; i < 3 * m.n; i++) e = fmax(e, fabs(p1[i] - p2[i]));
    CHECK(e < 1e-5);
    free(p1);
    free(p2);
    skl_context_destroy(c1);
    skl_context_destroy(c2);
    skl_bind_destroy(b);
    mesh_free(&m);
}

int main(int argc, char **argv)
{
    (void)argc;
    (void)argv;
    RUN(test_abi_and_strings);
    RUN(test_identity_pose_gives_rest);
    RUN(test_rigid_bone_exact);
    RUN(test_bend_90_keeps_distance);
    RUN(test_twist_180_candy_wrapper);
    RUN(test_influence_order_independent);
    RUN(test_duplicates_merged);
    RUN(test_thread_count_independent);
    RUN(test_default_threads_and_simd_report);
    RUN(test_weights_normalised);
    RUN(test_low_weight_stays_at_rest);
    RUN(test_max_influences_truncates);
    RUN(test_scalar_and_simd_agree);
    RUN(test_simd_levels_agree);
    RUN(test_many_bone_pairs_agree);
    RUN(test_lbs_nonuniform_scale_normals);
    RUN(test_dqs_scaled_matches_reference);
    RUN(test_dqs_single_scaled_bone_is_exact);
    RUN(test_dq_sign_rules);
    RUN(test_dq_sign_rule_blocks);
    RUN(test_result_codes);
    RUN(test_hostile_bind_inputs);
    RUN(test_truncated_prefix_binds);
    RUN(test_hostile_deform_inputs);
    RUN(test_extreme_finite_values);
    RUN(test_busy_on_concurrent_call);
    RUN(test_bind_shared_by_contexts);
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed ? 1 : 0;
}
