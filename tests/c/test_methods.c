/* test_methods.c - SKL_METHOD_BLEND and SKL_METHOD_COR through the public ABI only. One behaviour a test. */
#define TEST_SEED 987654321u
#include "check.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* ---------------------------------------------------------------- meshes */

typedef struct mesh {
    size_t n, n_tri, n_bones;
    float *pos, *nrm, *w;
    uint32_t *off, *bone, *tri;
} mesh;

static void mesh_free(mesh *m)
{
    free(m->pos);
    free(m->nrm);
    free(m->w);
    free(m->off);
    free(m->bone);
    free(m->tri);
    memset(m, 0, sizeof *m);
}

static float smooth01(float t)
{
    if (t < 0.0f) return 0.0f;
    if (t > 1.0f) return 1.0f;
    return t * t * (3.0f - 2.0f * t);
}

#define ARM_R 0.25f
#define ARM_BLEND 0.3f
/* Closed tube of radius ARM_R along Y from -1 to 1 (rings x segs, a centre vertex closing each end), joint at the
 * origin: bone 0 below, bone 1 above, weights blend smoothly over |y| < ARM_BLEND. Triangles face outward. */
static void make_arm(mesh *m, int rings, int segs)
{
    const size_t n = (size_t)rings * (size_t)segs + 2;
    m->n = n;
    m->n_bones = 2;
    m->pos = calloc(3 * n, sizeof(float));
    m->nrm = calloc(3 * n, sizeof(float));
    m->off = calloc(n + 1, sizeof(uint32_t));
    m->bone = calloc(2 * n, sizeof(uint32_t));
    m->w = calloc(2 * n, sizeof(float));
    m->n_tri = (size_t)(rings - 1) * (size_t)segs * 2 + 2 * (size_t)segs;
    m->tri = calloc(3 * m->n_tri, sizeof(uint32_t));
    size_t k = 0;
    for (size_t v = 0; v < n; v++) {
        float x, y, z, nx, ny, nz;
        if (v < n - 2) {
            const int i = (int)(v / (size_t)segs), j = (int)(v % (size_t)segs);
            const float a = 6.28318530718f * (float)j / (float)segs;
            y = -1.0f + 2.0f * (float)i / (float)(rings - 1);
            x = ARM_R * cosf(a);
            z = ARM_R * sinf(a);
            nx = cosf(a), ny = 0.0f, nz = sinf(a);
        } else {
            x = z = nx = nz = 0.0f;
            y = v == n - 2 ? -1.0f : 1.0f;
            ny = y;
        }
        m->pos[3 * v] = x, m->pos[3 * v + 1] = y, m->pos[3 * v + 2] = z;
        m->nrm[3 * v] = nx, m->nrm[3 * v + 1] = ny, m->nrm[3 * v + 2] = nz;
        const float w1 = smooth01((y + ARM_BLEND) / (2.0f * ARM_BLEND));
        m->off[v] = (uint32_t)k;
        m->bone[k] = 0;
        m->w[k++] = 1.0f - w1;
        m->bone[k] = 1;
        m->w[k++] = w1;
    }
    m->off[n] = (uint32_t)k;
    size_t t = 0;
    const uint32_t bottom = (uint32_t)(n - 2), top = (uint32_t)(n - 1);
    for (int i = 0; i + 1 < rings; i++)
        for (int j = 0; j < segs; j++) {
            const uint32_t a = (uint32_t)(i * segs + j), b = (uint32_t)(i * segs + (j + 1) % segs);
            const uint32_t c = a + (uint32_t)segs, d = b + (uint32_t)segs;
            /* the ring goes +x towards +z, y up: (a, c, b) faces outward */
            uint32_t q[6] = {a, c, b, b, c, d};
            memcpy(m->tri + 3 * t, q, sizeof q);
            t += 2;
        }
    for (int j = 0; j < segs; j++) {
        const uint32_t a = (uint32_t)j, b = (uint32_t)((j + 1) % segs);
        const uint32_t c = (uint32_t)((rings - 1) * segs + j), d = (uint32_t)((rings - 1) * segs + (j + 1) % segs);
        uint32_t q[6] = {bottom, a, b, top, d, c};
        memcpy(m->tri + 3 * t, q, sizeof q);
        t += 2;
    }
}

/* Random skin with random triangles (distinct corners): the thread-count and hostile-input tests. */
static void make_random(mesh *m, size_t n, size_t n_bones, int max_k, size_t n_tri)
{
    m->n = n;
    m->n_bones = n_bones;
    m->n_tri = n_tri;
    m->pos = calloc(3 * n, sizeof(float));
    m->nrm = calloc(3 * n, sizeof(float));
    m->off = calloc(n + 1, sizeof(uint32_t));
    m->bone = calloc(n * (size_t)max_k, sizeof(uint32_t));
    m->w = calloc(n * (size_t)max_k, sizeof(float));
    m->tri = calloc(3 * n_tri + 3, sizeof(uint32_t));
    size_t k = 0;
    for (size_t v = 0; v < n; v++) {
        for (int c = 0; c < 3; c++) {
            m->pos[3 * v + (size_t)c] = rndf(-2.0f, 2.0f);
            m->nrm[3 * v + (size_t)c] = rndf(-1.0f, 1.0f);
        }
        m->off[v] = (uint32_t)k;
        const int cnt = 1 + (int)(rnd() % (uint32_t)max_k);
        for (int j = 0; j < cnt; j++) {
            m->bone[k] = rnd() % (uint32_t)n_bones;
            m->w[k++] = rndf(0.05f, 1.0f);
        }
    }
    m->off[n] = (uint32_t)k;
    for (size_t t = 0; t < n_tri; t++) {
        uint32_t a = rnd() % (uint32_t)n, b, c;
        do b = rnd() % (uint32_t)n;
        while (b == a);
        do c = rnd() % (uint32_t)n;
        while (c == a || c == b);
        m->tri[3 * t] = a, m->tri[3 * t + 1] = b, m->tri[3 * t + 2] = c;
    }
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

static skl_bind_options blend_options(const float *per_vertex, float global)
{
    skl_bind_options o;
    memset(&o, 0, sizeof o);
    o.layout = SKL_BIND_OPTIONS_LAYOUT_2;
    o.blend_weights = per_vertex;
    o.blend_factor = global;
    return o;
}

static void mat_identity(float *m)
{
    memset(m, 0, 12 * sizeof(float));
    m[0] = m[5] = m[10] = 1.0f;
}

/* Rotation by angle about a unit axis through the point c, then translated by t (may be NULL). */
static void mat_rotation(float *m, const float axis[3], double angle, const float c[3], const float *t)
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

static void random_rigid(float *m, size_t n_bones, float max_angle)
{
    for (size_t i = 0; i < n_bones; i++) {
        /* a unit axis (to float precision), so the matrix is a rotation to float precision too */
        float ax[3] = {rndf(0.1f, 1), rndf(-1, 1), rndf(-1, 1)};
        const double l = sqrt((double)ax[0] * ax[0] + (double)ax[1] * ax[1] + (double)ax[2] * ax[2]);
        for (int k = 0; k < 3; k++) ax[k] = (float)(ax[k] / l);
        float c[3] = {rndf(-1, 1), rndf(-1, 1), rndf(-1, 1)};
        float t[3] = {rndf(-0.5f, 0.5f), rndf(-0.5f, 0.5f), rndf(-0.5f, 0.5f)};
        mat_rotation(m + 12 * i, ax, rndf(-max_angle, max_angle), c, t);
    }
}

static int all_finite(const float *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

static double max_diff(const float *a, const float *b, size_t n)
{
    double d = 0.0;
    for (size_t i = 0; i < n; i++) d = fmax(d, fabs((double)a[i] - (double)b[i]));
    return d;
}

/* Volume enclosed by the (closed, outward) triangles at positions p. */
static double volume(const mesh *m, const float *p)
{
    double v = 0.0;
    for (size_t t = 0; t < m->n_tri; t++) {
        const float *a = p + 3 * m->tri[3 * t], *b = p + 3 * m->tri[3 * t + 1], *c = p + 3 * m->tri[3 * t + 2];
        v += ((double)a[0] * ((double)b[1] * c[2] - (double)b[2] * c[1]) +
              (double)a[1] * ((double)b[2] * c[0] - (double)b[0] * c[2]) +
              (double)a[2] * ((double)b[0] * c[1] - (double)b[1] * c[0])) /
             6.0;
    }
    return v;
}

/* Distance from p to the segment from o along the unit direction d, length len. */
static double seg_dist(const float *p, const double o[3], const double d[3], double len)
{
    double x[3] = {p[0] - o[0], p[1] - o[1], p[2] - o[2]};
    double t = x[0] * d[0] + x[1] * d[1] + x[2] * d[2];
    t = t < 0.0 ? 0.0 : t > len ? len : t;
    double r[3] = {x[0] - t * d[0], x[1] - t * d[1], x[2] - t * d[2]};
    return sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
}

/* Outward displacement at the joint: max over joint vertices (|y| < ARM_BLEND at rest) of the distance from the
 * posed bones' axes (bone 0: y from -1 to 0; bone 1: from the origin along R (0,1,0)) minus that at rest. */
static double joint_bulge(const mesh *m, const float *posed, const float *bone1)
{
    const double o[3] = {0, 0, 0}, down[3] = {0, -1, 0}, up[3] = {0, 1, 0};
    const double d1[3] = {bone1[1], bone1[5], bone1[9]}; /* R (0, 1, 0), R rigid */
    double worst = -1e30;
    for (size_t v = 0; v + 2 < m->n; v++) {
        const float *p = m->pos + 3 * v;
        if (fabsf(p[1]) >= ARM_BLEND) continue;
        const double before = fmin(seg_dist(p, o, down, 1.0), seg_dist(p, o, up, 1.0));
        const double after = fmin(seg_dist(posed + 3 * v, o, down, 1.0), seg_dist(posed + 3 * v, o, d1, 1.0));
        worst = fmax(worst, after - before);
    }
    return worst;
}

/* ---------------------------------------------------------------- BLEND */

static void deform_ok(skl_context *c, const skl_bind *b, int32_t method, const float *mats, size_t n_bones,
                      float *op, float *on, size_t n)
{
    CHECK_RC(skl_deform(c, b, method, mats, n_bones, op, on, n), SKL_OK);
}

static void test_blend_0_is_lbs_and_1_is_dqs(void)
{
    mesh m;
    make_random(&m, 3000, 12, 4, 0);
    skl_context *c = new_ctx(2, 0);
    float *mats = malloc(12 * m.n_bones * sizeof(float));
    random_rigid(mats, m.n_bones, 2.5f);
    const size_t n3 = 3 * m.n;
    float *lp = malloc(n3 * 4), *ln = malloc(n3 * 4), *dp = malloc(n3 * 4), *dn = malloc(n3 * 4);
    float *bp = malloc(n3 * 4), *bn = malloc(n3 * 4);
    skl_bind *plain = bind_mesh(&m, NULL);
    deform_ok(c, plain, SKL_METHOD_LBS, mats, m.n_bones, lp, ln, m.n);
    deform_ok(c, plain, SKL_METHOD_DQS, mats, m.n_bones, dp, dn, m.n);
    /* a zero-initialised (ABI 1) options struct, or none at all: BLEND is LBS */
    deform_ok(c, plain, SKL_METHOD_BLEND, mats, m.n_bones, bp, bn, m.n);
    CHECK(max_diff(bp, lp, n3) <= 1e-6 && max_diff(bn, ln, n3) <= 1e-6);
    for (int f = 0; f <= 1; f++) {
        skl_bind_options o = blend_options(NULL, (float)f);
        skl_bind *b = bind_mesh(&m, &o);
        deform_ok(c, b, SKL_METHOD_BLEND, mats, m.n_bones, bp, bn, m.n);
        CHECK(max_diff(bp, f ? dp : lp, n3) <= 1e-6 && max_diff(bn, f ? dn : ln, n3) <= 1e-6);
        deform_ok(c, b, SKL_METHOD_BLEND, mats, m.n_bones, bp, NULL, m.n); /* positions only */
        CHECK(max_diff(bp, f ? dp : lp, n3) <= 1e-6);
        skl_bind_destroy(b);
    }
    skl_bind_destroy(plain);
    skl_context_destroy(c);
    free(lp), free(ln), free(dp), free(dn), free(bp), free(bn), free(mats);
    mesh_free(&m);
}

static void test_blend_half_lies_between(void)
{
    mesh m;
    make_arm(&m, 41, 24);
    skl_context *c = new_ctx(1, 0);
    float mats[24];
    const float z[3] = {0, 0, 1}, o[3] = {0, 0, 0};
    mat_identity(mats);
    mat_rotation(mats + 12, z, 1.8, o, NULL);
    const size_t n3 = 3 * m.n;
    float *lp = malloc(n3 * 4), *dp = malloc(n3 * 4), *bp = malloc(n3 * 4), *bn = malloc(n3 * 4);
    skl_bind_options opt = blend_options(NULL, 0.5f);
    skl_bind *b = bind_mesh(&m, &opt);
    deform_ok(c, b, SKL_METHOD_LBS, mats, 2, lp, NULL, m.n);
    deform_ok(c, b, SKL_METHOD_DQS, mats, 2, dp, NULL, m.n);
    deform_ok(c, b, SKL_METHOD_BLEND, mats, 2, bp, bn, m.n);
    double apart = 0.0;
    for (size_t v = 0; v < m.n; v++) {
        double dl = 0, dd = 0, ld = 0;
        for (int r = 0; r < 3; r++) {
            const size_t i = 3 * v + (size_t)r;
            dl += (bp[i] - lp[i]) * (double)(bp[i] - lp[i]);
            dd += (bp[i] - dp[i]) * (double)(bp[i] - dp[i]);
            ld += (lp[i] - dp[i]) * (double)(lp[i] - dp[i]);
        }
        /* on the segment from LBS to DQS, in its middle */
        CHECK(fabs(sqrt(dl) - 0.5 * sqrt(ld)) <= 1e-5 && fabs(sqrt(dd) - 0.5 * sqrt(ld)) <= 1e-5);
        const double nl = sqrt(bn[3 * v] * (double)bn[3 * v] + bn[3 * v + 1] * (double)bn[3 * v + 1] +
                               bn[3 * v + 2] * (double)bn[3 * v + 2]);
        CHECK(fabs(nl - 1.0) <= 1e-5);
        apart = fmax(apart, sqrt(ld));
    }
    CHECK(apart > 0.01); /* the pose does separate LBS from DQS at the joint */
    skl_bind_destroy(b);
    skl_context_destroy(c);
    free(lp), free(dp), free(bp), free(bn);
    mesh_free(&m);
}

static void test_blend_per_vertex_factors(void)
{
    mesh m;
    make_random(&m, 2005, 8, 4, 0); /* the last chunk ends in a partial block of 16 */
    float *f = malloc(m.n * sizeof(float));
    for (size_t v = 0; v < m.n; v++) f[v] = (v % 3 == 0) ? 0.0f : (v % 3 == 1) ? 1.0f : 0.25f;
    for (size_t v = 640; v < 704; v++) f[v] = 1.0f;   /* a whole chunk of DQS */
    for (size_t v = 1024; v < 1040; v++) f[v] = 0.0f; /* blocks of 16 of LBS and of DQS inside a mixed chunk */
    for (size_t v = 1056; v < 1072; v++) f[v] = 1.0f;
    skl_context *c = new_ctx(2, 0);
    float *mats = malloc(12 * m.n_bones * sizeof(float));
    random_rigid(mats, m.n_bones, 2.0f);
    const size_t n3 = 3 * m.n;
    float *lp = malloc(n3 * 4), *dp = malloc(n3 * 4), *bp = malloc(n3 * 4);
    skl_bind_options opt = blend_options(f, 0.0f);
    skl_bind *b = bind_mesh(&m, &opt);
    deform_ok(c, b, SKL_METHOD_LBS, mats, m.n_bones, lp, NULL, m.n);
    deform_ok(c, b, SKL_METHOD_DQS, mats, m.n_bones, dp, NULL, m.n);
    deform_ok(c, b, SKL_METHOD_BLEND, mats, m.n_bones, bp, NULL, m.n);
    for (size_t v = 0; v < m.n; v++)
        for (int r = 0; r < 3; r++) {
            const size_t i = 3 * v + (size_t)r;
            const double want = (1.0 - f[v]) * lp[i] + (double)f[v] * dp[i];
            CHECK(fabs(bp[i] - want) <= 1e-5);
        }
    /* with normals too, against the portable kernels */
    skl_context *cs = new_ctx(2, SKL_CONTEXT_FORCE_SCALAR);
    float *bn = malloc(n3 * 4), *sp = malloc(n3 * 4), *sn = malloc(n3 * 4);
    deform_ok(c, b, SKL_METHOD_BLEND, mats, m.n_bones, bp, bn, m.n);
    deform_ok(cs, b, SKL_METHOD_BLEND, mats, m.n_bones, sp, sn, m.n);
    for (size_t i = 0; i < n3; i++) {
        CHECK(fabs(bp[i] - sp[i]) <= 1e-5);
        CHECK(fabs(bn[i] - sn[i]) <= 1e-5);
    }
    skl_context_destroy(cs);
    skl_bind_destroy(b);
    skl_context_destroy(c);
    free(bn), free(sp), free(sn);
    free(lp), free(dp), free(bp), free(mats), free(f);
    mesh_free(&m);
}

static void test_blend_threads_bitwise(void)
{
    mesh m;
    make_random(&m, 9000, 16, 4, 0);
    float *f = malloc(m.n * sizeof(float));
    for (size_t v = 0; v < m.n; v++) f[v] = rndf(0.0f, 1.0f);
    float *mats = malloc(12 * m.n_bones * sizeof(float));
    random_rigid(mats, m.n_bones, 2.5f);
    skl_bind_options opt = blend_options(f, 0.0f);
    skl_bind *b = bind_mesh(&m, &opt);
    const size_t n3 = 3 * m.n;
    float *p1 = malloc(n3 * 4), *n1 = malloc(n3 * 4), *p2 = malloc(n3 * 4), *n2 = malloc(n3 * 4);
    skl_context *c1 = new_ctx(1, 0);
    deform_ok(c1, b, SKL_METHOD_BLEND, mats, m.n_bones, p1, n1, m.n);
    const uint32_t threads[3] = {2, 3, 8};
    for (int t = 0; t < 3; t++) {
        skl_context *c = new_ctx(threads[t], 0);
        deform_ok(c, b, SKL_METHOD_BLEND, mats, m.n_bones, p2, n2, m.n);
        CHECK(memcmp(p1, p2, n3 * 4) == 0 && memcmp(n1, n2, n3 * 4) == 0);
        skl_context_destroy(c);
    }
    skl_context_destroy(c1);
    skl_bind_destroy(b);
    free(p1), free(n1), free(p2), free(n2), free(mats), free(f);
    mesh_free(&m);
}

static void test_blend_option_errors(void)
{
    mesh m;
    make_random(&m, 10, 2, 2, 0);
    float f[10] = {0};
    skl_bind *b = (skl_bind *)&b;
    skl_bind_options o = blend_options(f, 0.0f);
    f[3] = NAN;
    CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, 2, &o, &b), SKL_ERR_NOT_FINITE);
    CHECK(b == NULL);
    f[3] = 1.5f;
    CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, 2, &o, &b), SKL_ERR_OUT_OF_RANGE);
    f[3] = -0.1f;
    CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, 2, &o, &b), SKL_ERR_OUT_OF_RANGE);
    f[3] = 1.0f;
    CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, 2, &o, &b), SKL_OK);
    skl_bind_destroy(b);
    o = blend_options(NULL, INFINITY);
    CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, 2, &o, &b), SKL_ERR_NOT_FINITE);
    o = blend_options(NULL, 1.0001f);
    CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, 2, &o, &b), SKL_ERR_OUT_OF_RANGE);
    o = blend_options(NULL, 0.5f);
    o.dq_sign = 3; /* no rule (2 is SKL_DQ_SIGN_BLENDER_LAZY) */
    CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, 2, &o, &b), SKL_ERR_OPTIONS);
    o = blend_options(NULL, 0.5f);
    o.layout = 3;
    CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, 2, &o, &b), SKL_ERR_OPTIONS);
    /* layout 0: the fields after bone_rest are not read, whatever they hold */
    o = blend_options((const float *)(uintptr_t)1, NAN);
    o.layout = 0;
    o.dq_sign = 7;
    CHECK_RC(skl_bind_create(m.n, m.pos, m.nrm, m.off, m.bone, m.w, 2, &o, &b), SKL_OK);
    skl_bind_destroy(b);
    CHECK_RC(skl_deform(NULL, NULL, SKL_METHOD_COR + 1, NULL, 0, NULL, NULL, 0), SKL_ERR_NULL_ARGUMENT);
    mesh_free(&m);
}

/* Each bone scaled (non-uniformly) as well as rotated: DQS takes its scale-split kernels, BLEND mixes them. */
static void scale_bones(float *mats, size_t n_bones)
{
    for (size_t i = 0; i < n_bones; i++)
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) mats[12 * i + 4 * (size_t)r + (size_t)c] *= 1.0f + 0.2f * (float)c + 0.05f * (float)(i % 3);
}

/* Checks BLEND's ends (0 = LBS, 1 = DQS) and its middle on one bind, for a pose given. */
static void blend_ends_and_middle(const mesh *m, const float *mats, skl_context *c)
{
    const size_t n3 = 3 * m->n;
    float *lp = malloc(n3 * 4), *dp = malloc(n3 * 4), *bp = malloc(n3 * 4), *ln = malloc(n3 * 4), *dn = malloc(n3 * 4);
    float *bn = malloc(n3 * 4);
    const float factors[3] = {0.0f, 1.0f, 0.5f};
    for (int i = 0; i < 3; i++) {
        skl_bind_options o = blend_options(NULL, factors[i]);
        skl_bind *b = bind_mesh(m, &o);
        if (i == 0) {
            deform_ok(c, b, SKL_METHOD_LBS, mats, m->n_bones, lp, ln, m->n);
            deform_ok(c, b, SKL_METHOD_DQS, mats, m->n_bones, dp, dn, m->n);
        }
        deform_ok(c, b, SKL_METHOD_BLEND, mats, m->n_bones, bp, bn, m->n);
        if (i < 2) {
            CHECK(max_diff(bp, i ? dp : lp, n3) <= 1e-6 && max_diff(bn, i ? dn : ln, n3) <= 1e-6);
        } else {
            double worst = 0.0;
            for (size_t k = 0; k < n3; k++) worst = fmax(worst, fabs(bp[k] - 0.5 * ((double)lp[k] + dp[k])));
            CHECK(worst <= 1e-5);
        }
        skl_bind_destroy(b);
    }
    free(lp), free(dp), free(bp), free(ln), free(dn), free(bn);
}

static void test_blend_scaled_pose(void)
{
    mesh m;
    make_random(&m, 3000, 12, 4, 0);
    float *mats = malloc(12 * m.n_bones * sizeof(float));
    random_rigid(mats, m.n_bones, 2.0f);
    scale_bones(mats, m.n_bones);
    skl_context *c = new_ctx(2, 0);
    blend_ends_and_middle(&m, mats, c);
    skl_context_destroy(c);
    free(mats);
    mesh_free(&m);
}

/* More (strongest bone, bone) pairs than the sign table holds: BLEND and COR take their fallbacks. */
static void test_methods_without_pair_table(void)
{
    mesh m;
    make_random(&m, 60000, 2000, 5, 0);
    float *mats = malloc(12 * m.n_bones * sizeof(float));
    random_rigid(mats, m.n_bones, 2.0f);
    skl_context *c = new_ctx(2, 0);
    blend_ends_and_middle(&m, mats, c);
    /* COR with every centre at rest (no triangles): R(q) (p - p) + LBS(p) = LBS */
    skl_bind *b = bind_mesh(&m, NULL);
    CHECK_RC(skl_bind_compute_cor(c, b, 0, NULL, 0, 0), SKL_OK);
    float *cp = malloc(3 * m.n * 4), *lp = malloc(3 * m.n * 4);
    deform_ok(c, b, SKL_METHOD_COR, mats, m.n_bones, cp, NULL, m.n);
    deform_ok(c, b, SKL_METHOD_LBS, mats, m.n_bones, lp, NULL, m.n);
    CHECK(max_diff(cp, lp, 3 * m.n) <= 1e-5);
    skl_bind_destroy(b);
    skl_context_destroy(c);
    free(mats), free(cp), free(lp);
    mesh_free(&m);
}

/* ---------------------------------------------------------------- COR */

static skl_bind *with_centers(const mesh *m, skl_context *c)
{
    skl_bind *b = bind_mesh(m, NULL);
    CHECK_RC(skl_bind_compute_cor(c, b, m->n_tri, m->tri, 0.0f, 0.0f), SKL_OK);
    return b;
}

/* Volume and bulge of CoR against DQS for bone 1 rotated by angle about axis through the joint. */
static void arm_pose_check(const float axis[3], double angle, int twist)
{
    mesh m;
    make_arm(&m, 61, 32);
    skl_context *c = new_ctx(2, 0);
    skl_bind *b = with_centers(&m, c);
    float mats[24];
    const float o[3] = {0, 0, 0};
    mat_identity(mats);
    mat_rotation(mats + 12, axis, angle, o, NULL);
    float *cp = malloc(3 * m.n * 4), *dp = malloc(3 * m.n * 4), *lp = malloc(3 * m.n * 4);
    deform_ok(c, b, SKL_METHOD_COR, mats, 2, cp, NULL, m.n);
    deform_ok(c, b, SKL_METHOD_DQS, mats, 2, dp, NULL, m.n);
    deform_ok(c, b, SKL_METHOD_LBS, mats, 2, lp, NULL, m.n);
    const double v0 = volume(&m, m.pos), vc = volume(&m, cp), vd = volume(&m, dp), vl = volume(&m, lp);
    const double bc = joint_bulge(&m, cp, mats + 12), bd = joint_bulge(&m, dp, mats + 12);
    printf("     %s %.0f deg: volume rest %.5f CoR %.5f (%+.2f%%) DQS %+.2f%% LBS %+.2f%%; bulge CoR %.4f DQS %.4f\n",
           twist ? "twist" : "bend", angle * 57.29577951308232, v0, vc, 100.0 * (vc / v0 - 1.0),
           100.0 * (vd / v0 - 1.0), 100.0 * (vl / v0 - 1.0), bc, bd);
    CHECK(fabs(vc / v0 - 1.0) <= 0.01);
    if (twist) {
        CHECK(vl / v0 < 0.9); /* the pose is a real test: LBS collapses */
        CHECK(bc <= bd + 1e-3);
    } else {
        CHECK(bc < bd);
    }
    skl_bind_destroy(b);
    skl_context_destroy(c);
    free(cp), free(dp), free(lp);
    mesh_free(&m);
}

static void test_cor_twist_180_keeps_volume(void)
{
    const float y[3] = {0, 1, 0};
    arm_pose_check(y, 3.14159265358979, 1);
}

static void test_cor_bend_90_keeps_volume_bulges_less(void)
{
    const float z[3] = {0, 0, 1};
    arm_pose_check(z, 1.5707963267949, 0);
}

static void test_cor_bend_120_keeps_volume_bulges_less(void)
{
    const float z[3] = {0, 0, 1};
    arm_pose_check(z, 2.0943951023932, 0);
}

static void test_cor_rigid_pose_exact(void)
{
    mesh m;
    make_random(&m, 1500, 10, 4, 200);
    skl_context *c = new_ctx(2, 0);
    skl_bind *b = with_centers(&m, c);
    float *mats = malloc(12 * m.n_bones * sizeof(float));
    random_rigid(mats, 1, 3.0f);
    for (size_t i = 1; i < m.n_bones; i++) memcpy(mats + 12 * i, mats, 12 * sizeof(float));
    float *p = malloc(3 * m.n * 4), *nn = malloc(3 * m.n * 4);
    deform_ok(c, b, SKL_METHOD_COR, mats, m.n_bones, p, nn, m.n);
    double err = 0.0, nerr = 0.0;
    for (size_t v = 0; v < m.n; v++) {
        const float *q = m.pos + 3 * v, *n = m.nrm + 3 * v;
        const double nl = sqrt((double)n[0] * n[0] + (double)n[1] * n[1] + (double)n[2] * n[2]);
        for (int r = 0; r < 3; r++) {
            const float *M = mats + 4 * r;
            const double want = (double)M[0] * q[0] + (double)M[1] * q[1] + (double)M[2] * q[2] + M[3];
            const double nwant = ((double)M[0] * n[0] + (double)M[1] * n[1] + (double)M[2] * n[2]) / nl;
            err = fmax(err, fabs(p[3 * v + (size_t)r] - want));
            nerr = fmax(nerr, fabs(nn[3 * v + (size_t)r] - nwant));
        }
    }
    CHECK(err <= 1e-5 && nerr <= 1e-5);
    if (err > 1e-5 || nerr > 1e-5) fprintf(stderr, "  position error %g, normal error %g\n", err, nerr);
    skl_bind_destroy(b);
    skl_context_destroy(c);
    free(p), free(nn), free(mats);
    mesh_free(&m);
}

static void test_cor_centers_one_bone_at_rest(void)
{
    mesh m;
    make_arm(&m, 41, 16);
    skl_context *c = new_ctx(1, 0);
    skl_bind *b = with_centers(&m, c);
    float *cen = malloc(3 * m.n * 4);
    CHECK_RC(skl_bind_get_centers(b, cen, m.n), SKL_OK);
    size_t inner = 0;
    for (size_t v = 0; v < m.n; v++) {
        const float *p = m.pos + 3 * v, *q = cen + 3 * v;
        if (m.w[m.off[v]] == 0.0f || m.w[m.off[v] + 1] == 0.0f) {
            CHECK(memcmp(p, q, 3 * sizeof(float)) == 0); /* one bone: the rest position itself */
        } else {
            /* blended: the centre moves onto the tube's axis, near the joint */
            const double r = sqrt((double)q[0] * q[0] + (double)q[2] * q[2]);
            CHECK(r < 0.02 && fabsf(q[1]) < ARM_BLEND + 0.05f);
            inner++;
        }
    }
    CHECK(inner > 0);
    skl_bind_destroy(b);
    skl_context_destroy(c);
    free(cen);
    mesh_free(&m);
}

static void test_cor_threads_bitwise(void)
{
    mesh m;
    make_random(&m, 2500, 24, 3, 200);
    float *mats = malloc(12 * m.n_bones * sizeof(float));
    random_rigid(mats, m.n_bones, 2.5f);
    const size_t n3 = 3 * m.n;
    float *c1 = malloc(n3 * 4), *c2 = malloc(n3 * 4), *p1 = malloc(n3 * 4), *n1 = malloc(n3 * 4);
    float *p2 = malloc(n3 * 4), *n2 = malloc(n3 * 4);
    skl_context *x1 = new_ctx(1, 0);
    skl_bind *b1 = with_centers(&m, x1);
    CHECK_RC(skl_bind_get_centers(b1, c1, m.n), SKL_OK);
    deform_ok(x1, b1, SKL_METHOD_COR, mats, m.n_bones, p1, n1, m.n);
    const uint32_t threads[2] = {2, 5};
    for (int t = 0; t < 2; t++) {
        skl_context *x = new_ctx(threads[t], 0);
        skl_bind *b = with_centers(&m, x);
        CHECK_RC(skl_bind_get_centers(b, c2, m.n), SKL_OK);
        CHECK(memcmp(c1, c2, n3 * 4) == 0);
        deform_ok(x, b, SKL_METHOD_COR, mats, m.n_bones, p2, n2, m.n);
        CHECK(memcmp(p1, p2, n3 * 4) == 0 && memcmp(n1, n2, n3 * 4) == 0);
        skl_bind_destroy(b);
        skl_context_destroy(x);
    }
    CHECK(all_finite(p1, n3) && all_finite(n1, n3));
    skl_bind_destroy(b1);
    skl_context_destroy(x1);
    free(c1), free(c2), free(p1), free(n1), free(p2), free(n2), free(mats);
    mesh_free(&m);
}

static void test_cor_scalar_matches_simd(void)
{
    mesh m;
    make_random(&m, 1500, 12, 4, 200);
    float *mats = malloc(12 * m.n_bones * sizeof(float));
    random_rigid(mats, m.n_bones, 2.5f);
    skl_context *xs = new_ctx(1, SKL_CONTEXT_FORCE_SCALAR), *xa = new_ctx(1, 0);
    skl_bind *b = with_centers(&m, xs);
    const size_t n3 = 3 * m.n;
    float *p1 = malloc(n3 * 4), *n1 = malloc(n3 * 4), *p2 = malloc(n3 * 4), *n2 = malloc(n3 * 4);
    deform_ok(xs, b, SKL_METHOD_COR, mats, m.n_bones, p1, n1, m.n);
    deform_ok(xa, b, SKL_METHOD_COR, mats, m.n_bones, p2, n2, m.n);
    CHECK(max_diff(p1, p2, n3) <= 2e-5 && max_diff(n1, n2, n3) <= 2e-5);
    skl_bind_destroy(b);
    skl_context_destroy(xs);
    skl_context_destroy(xa);
    free(p1), free(n1), free(p2), free(n2), free(mats);
    mesh_free(&m);
}

/* The precompute's AVX2 build is the same code without FMA contraction: the same centres as the portable one. */
static void test_cor_centers_same_scalar_and_simd(void)
{
    mesh m;
    make_random(&m, 1500, 12, 4, 300);
    skl_context *xs = new_ctx(2, SKL_CONTEXT_FORCE_SCALAR), *xa = new_ctx(2, 0);
    skl_bind *bs = with_centers(&m, xs), *ba = with_centers(&m, xa);
    float *c1 = malloc(3 * m.n * 4), *c2 = malloc(3 * m.n * 4);
    CHECK_RC(skl_bind_get_centers(bs, c1, m.n), SKL_OK);
    CHECK_RC(skl_bind_get_centers(ba, c2, m.n), SKL_OK);
    CHECK(memcmp(c1, c2, 3 * m.n * 4) == 0);
    skl_bind_destroy(bs);
    skl_bind_destroy(ba);
    skl_context_destroy(xs);
    skl_context_destroy(xa);
    free(c1), free(c2);
    mesh_free(&m);
}

static void test_cor_errors(void)
{
    mesh m;
    make_arm(&m, 5, 6);
    skl_context *c = new_ctx(1, 0);
    skl_bind *b = bind_mesh(&m, NULL);
    float mats[24];
    mat_identity(mats);
    mat_identity(mats + 12);
    float *p = malloc(3 * m.n * 4), *cen = malloc(3 * m.n * 4);
    memset(p, 0x5A, 3 * m.n * 4);
    memset(cen, 0x5A, 3 * m.n * 4);
    CHECK(skl_bind_has_centers(b) == 0 && skl_bind_has_centers(NULL) == 0);
    CHECK_RC(skl_deform(c, b, SKL_METHOD_COR, mats, 2, p, NULL, m.n), SKL_ERR_NO_CENTERS);
    CHECK_RC(skl_bind_get_centers(b, cen, m.n), SKL_ERR_NO_CENTERS);
    for (size_t i = 0; i < 3 * m.n * 4; i++) CHECK(((unsigned char *)p)[i] == 0x5A && ((unsigned char *)cen)[i] == 0x5A);
    CHECK_RC(skl_bind_compute_cor(NULL, b, m.n_tri, m.tri, 0, 0), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_bind_compute_cor(c, NULL, m.n_tri, m.tri, 0, 0), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_bind_compute_cor(c, b, m.n_tri, NULL, 0, 0), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_bind_compute_cor(c, b, (size_t)1 << 40, m.tri, 0, 0), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_bind_compute_cor(c, b, m.n_tri, m.tri, NAN, 0), SKL_ERR_OPTIONS);
    CHECK_RC(skl_bind_compute_cor(c, b, m.n_tri, m.tri, -0.1f, 0), SKL_ERR_OPTIONS);
    CHECK_RC(skl_bind_compute_cor(c, b, m.n_tri, m.tri, 100.0f, 0), SKL_ERR_OPTIONS);
    CHECK_RC(skl_bind_compute_cor(c, b, m.n_tri, m.tri, 0, INFINITY), SKL_ERR_OPTIONS);
    CHECK_RC(skl_bind_compute_cor(c, b, m.n_tri, m.tri, 0, 0.01f), SKL_ERR_OPTIONS);
    CHECK_RC(skl_bind_compute_cor(c, b, m.n_tri, m.tri, 0, 1.5f), SKL_ERR_OPTIONS);
    CHECK(skl_bind_has_centers(b) == 0);
    CHECK_RC(skl_bind_compute_cor(c, b, m.n_tri, m.tri, 0.2f, 0.2f), SKL_OK);
    CHECK(skl_bind_has_centers(b) == 1);
    CHECK_RC(skl_bind_get_centers(b, NULL, m.n), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_bind_get_centers(b, cen, m.n + 1), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_bind_get_centers(NULL, cen, m.n), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_deform(c, b, SKL_METHOD_COR, mats, 2, p, NULL, m.n), SKL_OK);
    CHECK(max_diff(p, m.pos, 3 * m.n) <= 1e-6); /* identity pose: rest */
    /* no triangles: every centre is the rest position */
    CHECK_RC(skl_bind_compute_cor(c, b, 0, NULL, 0, 0), SKL_OK);
    CHECK_RC(skl_bind_get_centers(b, cen, m.n), SKL_OK);
    CHECK(memcmp(cen, m.pos, 3 * m.n * 4) == 0);
    CHECK(strstr(skl_result_string(SKL_ERR_NO_CENTERS), "skl_bind_compute_cor") != NULL);
    CHECK(strstr(skl_result_string(SKL_ERR_TRIANGLES), "triangle") != NULL);
    skl_bind_destroy(b);
    skl_context_destroy(c);
    free(p), free(cen);
    mesh_free(&m);
}

static void test_cor_hostile_triangles(void)
{
    mesh m;
    make_arm(&m, 9, 8);
    skl_context *c = new_ctx(2, 0);
    skl_bind *b = bind_mesh(&m, NULL);
    CHECK_RC(skl_bind_compute_cor(c, b, m.n_tri, m.tri, 0, 0), SKL_OK);
    float *good = malloc(3 * m.n * 4), *cen = malloc(3 * m.n * 4);
    CHECK_RC(skl_bind_get_centers(b, good, m.n), SKL_OK);
    uint32_t *t = malloc(3 * m.n_tri * sizeof(uint32_t));
    const uint32_t bad[4] = {(uint32_t)m.n, (uint32_t)m.n + 1, UINT32_MAX, 0x80000000u};
    for (int k = 0; k < 4; k++) {
        for (size_t at = 0; at < 3 * m.n_tri; at += 7) {
            memcpy(t, m.tri, 3 * m.n_tri * sizeof(uint32_t));
            t[at] = bad[k];
            CHECK_RC(skl_bind_compute_cor(c, b, m.n_tri, t, 0, 0), SKL_ERR_TRIANGLES);
        }
    }
    /* a corner named twice */
    memcpy(t, m.tri, 3 * m.n_tri * sizeof(uint32_t));
    t[3 * 5 + 2] = t[3 * 5];
    CHECK_RC(skl_bind_compute_cor(c, b, m.n_tri, t, 0, 0), SKL_ERR_TRIANGLES);
    /* the centres from before the failed calls are kept */
    CHECK_RC(skl_bind_get_centers(b, cen, m.n), SKL_OK);
    CHECK(memcmp(cen, good, 3 * m.n * 4) == 0);
    /* random triples of distinct vertices, and zero-area triangles (collinear corners on one tube line): valid */
    for (int round = 0; round < 20; round++) {
        for (size_t i = 0; i < m.n_tri; i++) {
            uint32_t a = rnd() % (uint32_t)m.n, bb, cc;
            do bb = rnd() % (uint32_t)m.n;
            while (bb == a);
            do cc = rnd() % (uint32_t)m.n;
            while (cc == a || cc == bb);
            if (round & 1) a = 0, bb = 8, cc = 16; /* three rings apart at angle 0: collinear */
            t[3 * i] = a, t[3 * i + 1] = bb, t[3 * i + 2] = cc;
        }
        CHECK_RC(skl_bind_compute_cor(c, b, m.n_tri, t, 0, 0), SKL_OK);
        CHECK_RC(skl_bind_get_centers(b, cen, m.n), SKL_OK);
        CHECK(all_finite(cen, 3 * m.n));
        if (round & 1) CHECK(memcmp(cen, m.pos, 3 * m.n * 4) == 0); /* zero area: nothing similar, rest */
    }
    skl_bind_destroy(b);
    /* a bind from huge coordinates: areas near 1e30 stay finite */
    for (size_t i = 0; i < 3 * m.n; i++) m.pos[i] *= 1e14f;
    b = bind_mesh(&m, NULL);
    CHECK_RC(skl_bind_compute_cor(c, b, m.n_tri, m.tri, 0, 0), SKL_OK);
    CHECK_RC(skl_bind_get_centers(b, cen, m.n), SKL_OK);
    CHECK(all_finite(cen, 3 * m.n));
    skl_bind_destroy(b);
    skl_context_destroy(c);
    free(t), free(good), free(cen);
    mesh_free(&m);
}

int main(void)
{
    RUN(test_blend_0_is_lbs_and_1_is_dqs);
    RUN(test_blend_half_lies_between);
    RUN(test_blend_per_vertex_factors);
    RUN(test_blend_threads_bitwise);
    RUN(test_blend_option_errors);
    RUN(test_blend_scaled_pose);
    RUN(test_methods_without_pair_table);
    RUN(test_cor_twist_180_keeps_volume);
    RUN(test_cor_bend_90_keeps_volume_bulges_less);
    RUN(test_cor_bend_120_keeps_volume_bulges_less);
    RUN(test_cor_rigid_pose_exact);
    RUN(test_cor_centers_one_bone_at_rest);
    RUN(test_cor_threads_bitwise);
    RUN(test_cor_scalar_matches_simd);
    RUN(test_cor_centers_same_scalar_and_simd);
    RUN(test_cor_errors);
    RUN(test_cor_hostile_triangles);
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed ? 1 : 0;
}
