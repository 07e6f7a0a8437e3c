/* test_stack.c - the Armature modifier around the skinning (csrc/src/stack.c), through the public ABI only:
 * skinning given input positions, per-vertex affine maps, the mask and Multi Modifier mixes, envelope weights, and
 * hostile inputs that must leave every output untouched. */
#define TEST_SEED 4242u
#include "check.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---------------------------------------------------------------- helpers */

typedef struct skin {
    size_t n, n_bones;
    float *pos;
    uint32_t *off, *bone;
    float *w;
} skin;

static void skin_free(skin *s)
{
    free(s->pos);
    free(s->off);
    free(s->bone);
    free(s->w);
    memset(s, 0, sizeof *s);
}

/* n random vertices in [-2, 2]^3 (offset by `far` along x), 1..max_k influences over n_bones bones; every 17th
 * vertex has no influence (it stays at rest). */
static void make_skin(skin *s, size_t n, size_t n_bones, int max_k, float far)
{
    s->n = n;
    s->n_bones = n_bones;
    s->pos = malloc(3 * n * sizeof(float));
    s->off = malloc((n + 1) * sizeof(uint32_t));
    s->bone = malloc(n * (size_t)max_k * sizeof(uint32_t));
    s->w = malloc(n * (size_t)max_k * sizeof(float));
    size_t k = 0;
    for (size_t v = 0; v < n; v++) {
        for (size_t c = 0; c < 3; c++) s->pos[3 * v + c] = rndf(-2.0f, 2.0f) + (c == 0 ? far : 0.0f);
        s->off[v] = (uint32_t)k;
        int cnt = v % 17 == 5 ? 0 : 1 + (int)(rnd() % (uint32_t)max_k);
        for (int j = 0; j < cnt; j++) {
            s->bone[k] = rnd() % (uint32_t)n_bones;
            s->w[k++] = rndf(0.05f, 1.0f);
        }
    }
    s->off[n] = (uint32_t)k;
}

static void rotation(float *m, const float axis[3], float angle, const float c[3], const float t[3])
{
    double x = axis[0], y = axis[1], z = axis[2], l = sqrt(x * x + y * y + z * z) + 1e-12;
    x /= l, y /= l, z /= l;
    double co = cos(angle), si = sin(angle), ic = 1.0 - co;
    double R[9] = {co + x * x * ic,     x * y * ic - z * si, x * z * ic + y * si, y * x * ic + z * si, co + y * y * ic,
                   y * z * ic - x * si, z * x * ic - y * si, z * y * ic + x * si, co + z * z * ic};
    for (size_t r = 0; r < 3; r++) {
        double tr = c[r] + t[r];
        for (size_t k = 0; k < 3; k++) {
            m[4 * r + k] = (float)R[3 * r + k];
            tr -= R[3 * r + k] * c[k];
        }
        m[4 * r + 3] = (float)tr;
    }
}

/* A random pose: rotations up to max_angle about random centres; with `scale`, bone 1 also stretched 1.3 x 0.8 x 1
 * (so DQS takes Blender's scale split). */
static void random_pose(float *m, size_t n_bones, float max_angle, int scale)
{
    for (size_t b = 0; b < n_bones; b++) {
        float ax[3] = {rndf(-1, 1), rndf(-1, 1), rndf(-1, 1) + 0.01f};
        float c[3] = {rndf(-1, 1), rndf(-1, 1), rndf(-1, 1)}, t[3] = {rndf(-0.4f, 0.4f), rndf(-0.4f, 0.4f), 0.1f};
        rotation(m + 12 * b, ax, rndf(-max_angle, max_angle), c, t);
    }
    if (scale && n_bones > 1) {
        const float sc[3] = {1.3f, 0.8f, 1.0f};
        for (size_t r = 0; r < 3; r++)
            for (size_t k = 0; k < 3; k++) m[12 + 4 * r + k] *= sc[k];
    }
}

static skl_bind *bind_skin(const skin *s, const float *bone_rest, const float *blend)
{
    skl_bind_options o;
    memset(&o, 0, sizeof o);
    o.bone_rest = bone_rest;
    o.layout = SKL_BIND_OPTIONS_LAYOUT_2;
    o.blend_weights = blend;
    skl_bind *b = NULL;
    int32_t rc = skl_bind_create(s->n, s->pos, NULL, s->off, s->bone, s->w, s->n_bones, &o, &b);
    if (rc != SKL_OK) {
        fprintf(stderr, "  bind failed: %s\n", skl_result_string(rc));
        g_current_failed = 1;
    }
    return b;
}

static double max_dist(const float *a, const float *b, size_t n)
{
    double worst = 0.0;
    for (size_t v = 0; v < n; v++) {
        double d = 0.0;
        for (size_t c = 0; c < 3; c++) d += ((double)a[3 * v + c] - b[3 * v + c]) * ((double)a[3 * v + c] - b[3 * v + c]);
        if (!(d <= worst)) worst = d; /* NaN counts as the worst */
    }
    return sqrt(worst);
}

/* out = the affine maps (4 columns, 3n each) applied to p */
static void apply_maps(float *out, float *const c[4], const float *p, size_t n)
{
    for (size_t v = 0; v < n; v++)
        for (size_t k = 0; k < 3; k++)
            out[3 * v + k] = (float)((double)c[0][3 * v + k] * p[3 * v] + (double)c[1][3 * v + k] * p[3 * v + 1] +
                                     (double)c[2][3 * v + k] * p[3 * v + 2] + c[3][3 * v + k]);
}

static float *vec3(size_t n) { return malloc(3 * n * sizeof(float) + 16); }

#define SENTINEL 0x5A
static void sentinel(void *p, size_t bytes) { memset(p, SENTINEL, bytes); }
static int untouched(const void *p, size_t bytes)
{
    const unsigned char *c = p;
    for (size_t i = 0; i < bytes; i++)
        if (c[i] != SENTINEL) return 0;
    return 1;
}

static const int32_t METHODS[] = {SKL_METHOD_LBS, SKL_METHOD_DQS, SKL_METHOD_BLEND, SKL_METHOD_COR};

/* ---------------------------------------------------------------- skinning given positions */

/* The bind's own rest as the input gives skl_deform's result bitwise (the same kernels); other positions give what
 * a bind made at those positions gives (the weights and layout are the same, so bitwise too for LBS and DQS). */
static void test_input_positions_are_skinned(void)
{
    skin s;
    make_skin(&s, 300, 7, 4, 0.0f);
    skl_context *ctx = new_ctx(2, 0);
    skl_bind *b = bind_skin(&s, NULL, NULL);
    float m[12 * 7], *x = vec3(s.n), *o1 = vec3(s.n), *o2 = vec3(s.n);
    random_pose(m, s.n_bones, 1.2f, 0);
    for (size_t i = 0; i < 3 * s.n; i++) x[i] = s.pos[i] + rndf(-0.3f, 0.3f);
    skin moved = s;
    moved.pos = x;
    skl_bind *bx = bind_skin(&moved, NULL, NULL);
    for (int32_t method = SKL_METHOD_LBS; method <= SKL_METHOD_DQS && ctx && b && bx; method++) {
        skl_stack st;
        memset(&st, 0, sizeof st);
        CHECK_RC(skl_deform(ctx, b, method, m, s.n_bones, o1, NULL, s.n), SKL_OK);
        CHECK_RC(skl_deform_stack(ctx, b, method, m, s.n_bones, &st, o2, s.n), SKL_OK);
        CHECK(memcmp(o1, o2, 3 * s.n * sizeof(float)) == 0);
        st.input = x;
        CHECK_RC(skl_deform_stack(ctx, b, method, m, s.n_bones, &st, o2, s.n), SKL_OK);
        CHECK_RC(skl_deform(ctx, bx, method, m, s.n_bones, o1, NULL, s.n), SKL_OK);
        CHECK(memcmp(o1, o2, 3 * s.n * sizeof(float)) == 0);
    }
    skl_bind_destroy(bx);
    skl_bind_destroy(b);
    skl_context_destroy(ctx);
    free(x), free(o1), free(o2);
    skin_free(&s);
}

/* ---------------------------------------------------------------- affine maps */

/* Every method's map, applied to the rest, gives skl_deform's result, and applied to moved positions gives
 * skl_deform_stack's: for rigid and scaled poses, a mesh far from the origin, and a bind in another space. */
static void check_maps(float far, int scale, int with_space)
{
    skin s;
    make_skin(&s, 200, 6, 4, far);
    skl_context *ctx = new_ctx(3, 0);
    float bone_rest[12 * 6], m[12 * 6], space[12] = {0};
    for (size_t bone = 0; bone < s.n_bones; bone++) {
        float ax[3] = {rndf(-1, 1), rndf(-1, 1), 1.0f}, c[3] = {0, 0, 0}, t[3] = {rndf(-1, 1), rndf(-1, 1), far};
        rotation(bone_rest + 12 * bone, ax, rndf(-2, 2), c, t);
    }
    float *blend = malloc(s.n * sizeof(float));
    for (size_t v = 0; v < s.n; v++) blend[v] = rndf(0.0f, 1.0f);
    skl_bind *b = bind_skin(&s, bone_rest, blend);
    if (b && ctx) {
        uint32_t tri[3 * 150];
        for (size_t i = 0; i < 3 * 150; i++) tri[i] = (uint32_t)(i % 3 == 0 ? i / 3 : (i / 3 + i % 3 * 7) % s.n);
        CHECK_RC(skl_bind_compute_cor(ctx, b, 150, tri, 0.0f, 0.0f), SKL_OK);
    }
    random_pose(m, s.n_bones, 1.0f, scale);
    /* space: a rotation, a non-uniform scale and a shift (the bind's space to the mesh's) */
    {
        float ax[3] = {0.3f, 1.0f, 0.2f}, c[3] = {0, 0, 0}, t[3] = {0.5f, -1.0f, 2.0f};
        rotation(space, ax, 0.7f, c, t);
        for (size_t r = 0; r < 3; r++) space[4 * r] *= 1.7f;
    }
    float *c[4], *x = vec3(s.n), *want = vec3(s.n), *got = vec3(s.n), *rest_mesh = vec3(s.n);
    for (int i = 0; i < 4; i++) c[i] = vec3(s.n);
    for (size_t v = 0; v < s.n; v++)
        for (size_t k = 0; k < 3; k++) {
            const float *p = s.pos + 3 * v;
            rest_mesh[3 * v + k] = with_space ? space[4 * k] * p[0] + space[4 * k + 1] * p[1] + space[4 * k + 2] * p[2] +
                                                    space[4 * k + 3]
                                              : p[k];
        }
    for (size_t i = 0; i < 3 * s.n; i++) x[i] = rest_mesh[i] + rndf(-0.5f, 0.5f);
    double scale_ref = 1.0;
    for (size_t i = 0; i < 3 * s.n; i++) scale_ref = fmax(scale_ref, fabs(rest_mesh[i]));
    for (size_t mi = 0; mi < 4 && b && ctx; mi++) {
        const int32_t method = METHODS[mi];
        skl_stack st;
        memset(&st, 0, sizeof st);
        st.to_mesh = with_space ? space : NULL;
        CHECK_RC(skl_deform_affine(ctx, b, method, m, s.n_bones, &st, c[0], c[1], c[2], c[3], s.n), SKL_OK);
        CHECK_RC(skl_deform_stack(ctx, b, method, m, s.n_bones, &st, want, s.n), SKL_OK);
        apply_maps(got, c, rest_mesh, s.n);
        double e1 = max_dist(got, want, s.n) / scale_ref;
        st.input = x;
        CHECK_RC(skl_deform_stack(ctx, b, method, m, s.n_bones, &st, want, s.n), SKL_OK);
        apply_maps(got, c, x, s.n);
        double e2 = max_dist(got, want, s.n) / scale_ref;
        if (getenv("SKINLAB_TEST_VERBOSE") || !(e1 < 2e-6 && e2 < 2e-6))
            fprintf(stderr, "  method %d far %g scale %d space %d: rest %.3g, moved %.3g\n", (int)method, (double)far,
                    scale, with_space, e1, e2);
        CHECK(e1 < 2e-6);
        CHECK(e2 < 2e-6);
    }
    for (int i = 0; i < 4; i++) free(c[i]);
    free(x), free(want), free(got), free(rest_mesh), free(blend);
    skl_bind_destroy(b);
    skl_context_destroy(ctx);
    skin_free(&s);
}

static void test_affine_maps_match_the_skinning(void) { check_maps(0.0f, 0, 0); }
static void test_affine_maps_scaled_pose(void) { check_maps(0.0f, 1, 0); }
static void test_affine_maps_far_from_origin(void) { check_maps(300.0f, 0, 0); }
static void test_affine_maps_in_another_space(void) { check_maps(0.0f, 1, 1); }

/* A vertex with no influence maps to itself exactly (the identity), whatever the pose. */
static void test_affine_rest_vertices_are_identity(void)
{
    skin s;
    make_skin(&s, 64, 3, 2, 0.0f);
    skl_context *ctx = new_ctx(1, 0);
    skl_bind *b = bind_skin(&s, NULL, NULL);
    float m[36], *c[4];
    for (int i = 0; i < 4; i++) c[i] = vec3(s.n);
    random_pose(m, 3, 1.0f, 0);
    skl_stack st;
    memset(&st, 0, sizeof st);
    if (ctx && b) {
        CHECK_RC(skl_deform_affine(ctx, b, SKL_METHOD_DQS, m, 3, &st, c[0], c[1], c[2], c[3], s.n), SKL_OK);
        for (size_t v = 5; v < s.n; v += 17)
            for (size_t k = 0; k < 3; k++) {
                CHECK(fabsf(c[0][3 * v + k] - (k == 0)) < 1e-6f && fabsf(c[1][3 * v + k] - (k == 1)) < 1e-6f &&
                      fabsf(c[2][3 * v + k] - (k == 2)) < 1e-6f && fabsf(c[3][3 * v + k]) < 1e-6f);
            }
    }
    for (int i = 0; i < 4; i++) free(c[i]);
    skl_bind_destroy(b);
    skl_context_destroy(ctx);
    skin_free(&s);
}

/* Bitwise the same maps on 1 and 3 threads, and on the scalar kernels within float rounding. */
static void test_affine_thread_count_independent(void)
{
    skin s;
    make_skin(&s, 5000, 9, 4, 0.0f);
    skl_context *c1 = new_ctx(1, 0), *c3 = new_ctx(3, 0), *cs = new_ctx(1, SKL_CONTEXT_FORCE_SCALAR);
    skl_bind *b = bind_skin(&s, NULL, NULL);
    float m[12 * 9], *a[4], *z[4];
    for (int i = 0; i < 4; i++) a[i] = vec3(s.n), z[i] = vec3(s.n);
    random_pose(m, 9, 1.0f, 0);
    skl_stack st;
    memset(&st, 0, sizeof st);
    for (int32_t method = SKL_METHOD_LBS; method <= SKL_METHOD_DQS && b && c1 && c3 && cs; method++) {
        CHECK_RC(skl_deform_affine(c1, b, method, m, 9, &st, a[0], a[1], a[2], a[3], s.n), SKL_OK);
        CHECK_RC(skl_deform_affine(c3, b, method, m, 9, &st, z[0], z[1], z[2], z[3], s.n), SKL_OK);
        for (int i = 0; i < 4; i++) CHECK(memcmp(a[i], z[i], 3 * s.n * sizeof(float)) == 0);
        CHECK_RC(skl_deform_affine(cs, b, method, m, 9, &st, z[0], z[1], z[2], z[3], s.n), SKL_OK);
        for (int i = 0; i < 4; i++) CHECK(max_dist(a[i], z[i], s.n) < 2e-5);
    }
    for (int i = 0; i < 4; i++) free(a[i]), free(z[i]);
    skl_bind_destroy(b);
    skl_context_destroy(c1);
    skl_context_destroy(c3);
    skl_context_destroy(cs);
    skin_free(&s);
}

/* ---------------------------------------------------------------- the mask and Multi Modifier mixes */

static void test_mask_mix(void)
{
    skin s;
    make_skin(&s, 256, 5, 3, 0.0f);
    skl_context *ctx = new_ctx(2, 0);
    skl_bind *b = bind_skin(&s, NULL, NULL);
    float m[60], *mask = malloc(s.n * sizeof(float)), *x = vec3(s.n), *full = vec3(s.n), *got = vec3(s.n),
                 *want = vec3(s.n), *c[4];
    for (int i = 0; i < 4; i++) c[i] = vec3(s.n);
    random_pose(m, 5, 1.0f, 0);
    for (size_t v = 0; v < s.n; v++) mask[v] = v % 4 == 0 ? 0.0f : v % 4 == 1 ? 1.0f : rndf(0.0f, 1.0f);
    for (size_t i = 0; i < 3 * s.n; i++) x[i] = s.pos[i] + rndf(-0.2f, 0.2f);
    for (int32_t method = SKL_METHOD_LBS; method <= SKL_METHOD_DQS && ctx && b; method++) {
        skl_stack st;
        memset(&st, 0, sizeof st);
        st.input = x;
        CHECK_RC(skl_deform_stack(ctx, b, method, m, 5, &st, full, s.n), SKL_OK);
        st.mask = mask;
        CHECK_RC(skl_deform_stack(ctx, b, method, m, 5, &st, got, s.n), SKL_OK);
        for (size_t v = 0; v < s.n; v++)
            for (size_t k = 0; k < 3; k++)
                want[3 * v + k] = x[3 * v + k] + mask[v] * (full[3 * v + k] - x[3 * v + k]);
        CHECK(max_dist(got, want, s.n) < 1e-6);
        for (size_t v = 0; v < s.n; v += 4) CHECK(memcmp(got + 3 * v, x + 3 * v, 3 * sizeof(float)) == 0);
        st.input = NULL;
        CHECK_RC(skl_deform_affine(ctx, b, method, m, 5, &st, c[0], c[1], c[2], c[3], s.n), SKL_OK);
        apply_maps(want, c, x, s.n);
        CHECK(max_dist(got, want, s.n) < 5e-6);
    }
    for (int i = 0; i < 4; i++) free(c[i]);
    free(mask), free(x), free(full), free(got), free(want);
    skl_bind_destroy(b);
    skl_context_destroy(ctx);
    skin_free(&s);
}

/* Multi Modifier: out(prev) = a prev + b skin(first): the 4.x rule (a = 1 - m) and 3.4's (a = m); without a mask
 * m = 1; `first` NULL is the bind's rest. */
static void test_multi_modifier_mix(void)
{
    skin s;
    make_skin(&s, 128, 4, 3, 0.0f);
    skl_context *ctx = new_ctx(2, 0);
    skl_bind *b = bind_skin(&s, NULL, NULL);
    float m[48], *mask = malloc(s.n * sizeof(float)), *first = vec3(s.n), *prev = vec3(s.n), *skinned = vec3(s.n),
                 *got = vec3(s.n), *want = vec3(s.n), *c[4];
    for (int i = 0; i < 4; i++) c[i] = vec3(s.n);
    random_pose(m, 4, 1.0f, 0);
    for (size_t v = 0; v < s.n; v++) mask[v] = rndf(0.0f, 1.0f);
    for (size_t i = 0; i < 3 * s.n; i++) first[i] = s.pos[i] + rndf(-0.2f, 0.2f), prev[i] = s.pos[i] + rndf(-1, 1);
    for (uint32_t mix = SKL_MIX_MULTI; mix <= SKL_MIX_MULTI_OLD && ctx && b; mix++)
        for (int with_mask = 0; with_mask < 2; with_mask++)
            for (int with_first = 0; with_first < 2; with_first++) {
                skl_stack st;
                memset(&st, 0, sizeof st);
                st.input = with_first ? first : NULL;
                CHECK_RC(skl_deform_stack(ctx, b, SKL_METHOD_DQS, m, 4, &st, skinned, s.n), SKL_OK);
                st.input = NULL;
                st.first = with_first ? first : NULL;
                st.mask = with_mask ? mask : NULL;
                st.mix = mix;
                CHECK_RC(skl_deform_affine(ctx, b, SKL_METHOD_DQS, m, 4, &st, c[0], c[1], c[2], c[3], s.n), SKL_OK);
                apply_maps(got, c, prev, s.n);
                for (size_t v = 0; v < s.n; v++) {
                    const float w = with_mask ? mask[v] : 1.0f, a = mix == SKL_MIX_MULTI ? 1.0f - w : w;
                    for (size_t k = 0; k < 3; k++)
                        want[3 * v + k] = a * prev[3 * v + k] + (1.0f - a) * skinned[3 * v + k];
                }
                CHECK(max_dist(got, want, s.n) < 1e-5);
                /* the same mix from skl_deform_stack, given the previous result */
                st.input = prev;
                CHECK_RC(skl_deform_stack(ctx, b, SKL_METHOD_DQS, m, 4, &st, got, s.n), SKL_OK);
                CHECK(max_dist(got, want, s.n) < 1e-5);
                st.input = NULL;
                CHECK_RC(skl_deform_stack(ctx, b, SKL_METHOD_DQS, m, 4, &st, got, s.n), SKL_ERR_OPTIONS);
            }
    for (int i = 0; i < 4; i++) free(c[i]);
    free(mask), free(first), free(prev), free(skinned), free(got), free(want);
    skl_bind_destroy(b);
    skl_context_destroy(ctx);
    skin_free(&s);
}

/* ---------------------------------------------------------------- envelopes */

/* Blender's distfactor_to_bone, written out again in double from its definition. */
static double factor_ref(const double p[3], const skl_envelope *e)
{
    double d[3], l = 0.0;
    for (int k = 0; k < 3; k++) d[k] = (double)e->tail[k] - e->head[k], l += d[k] * d[k];
    l = sqrt(l);
    double a = 0.0, h2 = 0.0;
    for (int k = 0; k < 3; k++) {
        double pd = p[k] - e->head[k];
        if (l > 0.0) a += d[k] / l * pd;
        h2 += pd * pd;
    }
    double dist2, rad;
    if (a < 0.0) {
        dist2 = h2, rad = e->head_radius;
    } else if (a > l) {
        dist2 = 0.0;
        for (int k = 0; k < 3; k++) dist2 += (p[k] - e->tail[k]) * (p[k] - e->tail[k]);
        rad = e->tail_radius;
    } else {
        dist2 = h2 - a * a;
        rad = l > 0.0 ? a / l * e->tail_radius + (1.0 - a / l) * e->head_radius : e->head_radius;
    }
    if (dist2 < rad * rad) return 1.0;
    if (e->distance == 0.0f || dist2 >= (rad + e->distance) * (rad + e->distance)) return 0.0;
    double x = sqrt(dist2) - rad;
    return 1.0 - x * x / ((double)e->distance * e->distance);
}

static void test_envelope_weights(void)
{
    enum { N = 400, B = 4 };
    float pos[3 * N], pre[12] = {1, 0, 0, 0.1f, 0, 1, 0, -0.2f, 0, 0, 1, 0.3f};
    uint32_t off[N + 1], bone[2 * N];
    float w[2 * N];
    skl_envelope env[B];
    /* bones along z (one of zero length), listed in an order that is not the bone order */
    const uint32_t order[B] = {2, 0, 3, 1};
    for (size_t i = 0; i < B; i++) {
        skl_envelope *e = env + i;
        memset(e, 0, sizeof *e);
        e->bone = order[i];
        e->head[2] = (float)e->bone;
        e->tail[2] = e->bone == 3 ? (float)e->bone : (float)e->bone + 1.0f;
        e->tail[0] = 0.1f * (float)e->bone;
        e->head_radius = 0.2f + 0.05f * (float)i;
        e->tail_radius = 0.3f;
        e->distance = e->bone == 1 ? 0.0f : 0.6f;
        e->weight = 1.0f - 0.2f * (float)i;
        e->flags = SKL_ENVELOPE_DEFORM | (e->bone == 2 ? SKL_ENVELOPE_MULTIPLY : 0u);
    }
    env[3].flags = SKL_ENVELOPE_MULTIPLY; /* bone 1: multiplies its groups but has no envelope of its own */
    size_t k = 0;
    for (size_t v = 0; v < N; v++) {
        pos[3 * v] = rndf(-1.2f, 1.2f), pos[3 * v + 1] = rndf(-1.2f, 1.2f), pos[3 * v + 2] = rndf(-0.8f, 4.8f);
        off[v] = (uint32_t)k;
        if (v % 3 == 0) { /* groups: bone 2 (multiplies) and bone 0, one of them weight 0 */
            bone[k] = 2, w[k++] = rndf(0.1f, 1.0f);
            bone[k] = 0, w[k++] = v % 2 ? 0.0f : 0.5f;
        } else if (v % 3 == 1) {
            bone[k] = 1, w[k++] = 0.7f;
        }
    }
    off[N] = (uint32_t)k;
    size_t count = 0, count2 = 0;
    CHECK_RC(skl_envelope_weights(N, pos, pre, off, bone, w, B, B, env, 1, NULL, NULL, NULL, 0, &count), SKL_OK);
    uint32_t *oo = malloc((N + 1) * sizeof *oo), *ob = malloc((count + 1) * sizeof *ob);
    float *ow = malloc((count + 1) * sizeof *ow);
    CHECK_RC(skl_envelope_weights(N, pos, pre, off, bone, w, B, B, env, 1, oo, ob, ow, count, &count2), SKL_OK);
    CHECK(count2 == count && oo[N] == count);
    size_t checked_env = 0, checked_mul = 0;
    for (size_t v = 0; v < N; v++) {
        double p[3];
        for (size_t r = 0; r < 3; r++)
            p[r] = pre[4 * r] * pos[3 * v] + pre[4 * r + 1] * pos[3 * v + 1] + pre[4 * r + 2] * pos[3 * v + 2] +
                   pre[4 * r + 3];
        size_t j = oo[v];
        if (off[v + 1] > off[v]) {
            CHECK(oo[v + 1] - oo[v] == off[v + 1] - off[v]);
            for (size_t i = off[v]; i < off[v + 1]; i++, j++) {
                double want = w[i];
                if (bone[i] == 2) want *= factor_ref(p, &env[0]), checked_mul++;
                if (bone[i] == 1) want *= factor_ref(p, &env[3]);
                CHECK(ob[j] == bone[i]);
                CHECK(fabs(ow[j] - want) < 1e-5);
            }
        } else {
            for (size_t i = 0; i < B; i++) {
                if (!(env[i].flags & SKL_ENVELOPE_DEFORM)) continue;
                double f = factor_ref(p, env + i) * env[i].weight;
                if (f <= 1e-6) continue;
                CHECK(j < oo[v + 1] && ob[j] == env[i].bone && fabs(ow[j] - f) < 1e-5);
                j++, checked_env++;
            }
            CHECK(j == oo[v + 1] || (oo[v + 1] - j <= 1)); /* a factor within 1e-6 of 0 may still be listed */
        }
    }
    CHECK(checked_env > 50 && checked_mul > 50);
    /* no vertex groups at all (offsets NULL): every vertex by the envelopes; envelopes off: nothing */
    CHECK_RC(skl_envelope_weights(N, pos, NULL, NULL, NULL, NULL, B, B, env, 1, NULL, NULL, NULL, 0, &count2), SKL_OK);
    CHECK(count2 > checked_env); /* every vertex now, not a third of them */
    CHECK_RC(skl_envelope_weights(N, pos, NULL, NULL, NULL, NULL, B, B, env, 0, NULL, NULL, NULL, 0, &count2), SKL_OK);
    CHECK(count2 == 0);
    free(oo), free(ob), free(ow);
}

/* ---------------------------------------------------------------- hostile inputs */

static void test_hostile_stack_inputs(void)
{
    skin s;
    make_skin(&s, 100, 3, 2, 0.0f);
    skl_context *ctx = new_ctx(2, 0);
    skl_bind *b = bind_skin(&s, NULL, NULL);
    float m[36], *x = vec3(s.n), *mask = malloc(s.n * sizeof(float)), *o = vec3(s.n), *c[4];
    for (int i = 0; i < 4; i++) c[i] = vec3(s.n);
    random_pose(m, 3, 1.0f, 0);
    memcpy(x, s.pos, 3 * s.n * sizeof(float));
    for (size_t v = 0; v < s.n; v++) mask[v] = 0.5f;
    const size_t vb = 3 * s.n * sizeof(float);
    skl_stack st;
#define EXPECT(call, want)                                                                                          \
    do {                                                                                                            \
        sentinel(o, vb);                                                                                            \
        for (int i_ = 0; i_ < 4; i_++) sentinel(c[i_], vb);                                                         \
        CHECK_RC(call, want);                                                                                       \
        CHECK(untouched(o, vb));                                                                                    \
        for (int i_ = 0; i_ < 4; i_++) CHECK(untouched(c[i_], vb));                                                 \
    } while (0)
#define AFFINE() skl_deform_affine(ctx, b, SKL_METHOD_LBS, m, 3, &st, c[0], c[1], c[2], c[3], s.n)
#define STACK() skl_deform_stack(ctx, b, SKL_METHOD_LBS, m, 3, &st, o, s.n)
    if (ctx && b) {
        memset(&st, 0, sizeof st);
        EXPECT(skl_deform_stack(NULL, b, 0, m, 3, &st, o, s.n), SKL_ERR_NULL_ARGUMENT);
        EXPECT(skl_deform_stack(ctx, NULL, 0, m, 3, &st, o, s.n), SKL_ERR_NULL_ARGUMENT);
        EXPECT(skl_deform_stack(ctx, b, 0, m, 3, NULL, o, s.n), SKL_ERR_NULL_ARGUMENT);
        EXPECT(skl_deform_stack(ctx, b, 0, m, 3, &st, NULL, s.n), SKL_ERR_NULL_ARGUMENT);
        EXPECT(skl_deform_affine(ctx, b, 0, m, 3, &st, c[0], NULL, c[2], c[3], s.n), SKL_ERR_NULL_ARGUMENT);
        EXPECT(skl_deform_stack(ctx, b, 7, m, 3, &st, o, s.n), SKL_ERR_METHOD);
        EXPECT(skl_deform_stack(ctx, b, 0, m, 2, &st, o, s.n), SKL_ERR_INVALID_SIZE);
        EXPECT(skl_deform_stack(ctx, b, 0, m, 3, &st, o, s.n - 1), SKL_ERR_INVALID_SIZE);
        EXPECT(skl_deform_stack(ctx, b, SKL_METHOD_COR, m, 3, &st, o, s.n), SKL_ERR_NO_CENTERS);
        st.reserved = 1;
        EXPECT(STACK(), SKL_ERR_OPTIONS);
        st.reserved = 0;
        st.mix = 3;
        EXPECT(AFFINE(), SKL_ERR_OPTIONS);
        st.mix = SKL_MIX_MULTI;
        EXPECT(STACK(), SKL_ERR_OPTIONS); /* the Multi Modifier mixes need the previous result as the input */
        st.mix = SKL_MIX_MASK;
        st.first = x;
        EXPECT(AFFINE(), SKL_ERR_OPTIONS);
        st.first = NULL;
        st.input = x;
        EXPECT(AFFINE(), SKL_ERR_OPTIONS);
        x[17] = NAN;
        EXPECT(STACK(), SKL_ERR_NOT_FINITE);
        x[17] = 2e15f;
        EXPECT(STACK(), SKL_ERR_OUT_OF_RANGE);
        x[17] = s.pos[17];
        st.mask = mask;
        mask[3] = 1.5f;
        EXPECT(STACK(), SKL_ERR_OUT_OF_RANGE);
        mask[3] = -0.0001f;
        EXPECT(STACK(), SKL_ERR_OUT_OF_RANGE);
        mask[3] = NAN;
        EXPECT(STACK(), SKL_ERR_NOT_FINITE);
        mask[3] = 0.5f;
        float singular[12] = {1, 0, 0, 0, 2, 0, 0, 0, 0, 0, 0, 1};
        st.to_mesh = singular;
        EXPECT(STACK(), SKL_ERR_OPTIONS);
        singular[10] = INFINITY;
        EXPECT(STACK(), SKL_ERR_NOT_FINITE);
        st.to_mesh = NULL;
        m[5] = NAN;
        EXPECT(STACK(), SKL_ERR_NOT_FINITE);
        m[5] = 1.0f;
        /* outputs overlapping the inputs or each other */
        EXPECT(skl_deform_stack(ctx, b, 0, m, 3, &st, x, s.n), SKL_ERR_INVALID_SIZE);
        st.input = NULL;
        EXPECT(skl_deform_affine(ctx, b, 0, m, 3, &st, c[0], c[1], c[1] + 3, c[3], s.n), SKL_ERR_INVALID_SIZE);
        EXPECT(skl_deform_affine(ctx, b, 0, m, 3, &st, c[0], c[1], c[2], (float *)mask, s.n), SKL_ERR_INVALID_SIZE);
        /* an array off its element's alignment */
        EXPECT(skl_deform_stack(ctx, b, 0, m, 3, &st, (float *)((char *)o + 1), s.n), SKL_ERR_ALIGNMENT);
        st.mask = (const float *)((const char *)mask + 2);
        EXPECT(AFFINE(), SKL_ERR_ALIGNMENT);
        st.mask = mask;
        /* and after all that, a good call works */
        CHECK_RC(AFFINE(), SKL_OK);
        CHECK_RC(STACK(), SKL_OK);
    }
#undef EXPECT
#undef AFFINE
#undef STACK
    for (int i = 0; i < 4; i++) free(c[i]);
    free(x), free(mask), free(o);
    skl_bind_destroy(b);
    skl_context_destroy(ctx);
    skin_free(&s);
}

static void test_hostile_envelope_inputs(void)
{
    enum { N = 20, B = 3 };
    float pos[3 * N];
    uint32_t off[N + 1], bone[N], oo[N + 1], ob[64];
    float w[N], ow[64];
    skl_envelope env[B];
    for (size_t v = 0; v < N; v++) {
        pos[3 * v] = 0.1f, pos[3 * v + 1] = 0.0f, pos[3 * v + 2] = 0.1f * (float)v;
        off[v] = (uint32_t)(v / 2);
        bone[v] = (uint32_t)(v % B);
        w[v] = 0.5f;
    }
    off[N] = N / 2;
    for (size_t i = 0; i < B; i++) {
        memset(env + i, 0, sizeof env[i]);
        env[i].bone = (uint32_t)i;
        env[i].tail[2] = 1.0f;
        env[i].head_radius = env[i].tail_radius = 0.5f;
        env[i].distance = 0.5f;
        env[i].weight = 1.0f;
        env[i].flags = SKL_ENVELOPE_DEFORM;
    }
    size_t count = 0;
#define EXPECT(call, want)                                                                                          \
    do {                                                                                                            \
        sentinel(oo, sizeof oo), sentinel(ob, sizeof ob), sentinel(ow, sizeof ow);                                  \
        CHECK_RC(call, want);                                                                                       \
        CHECK(untouched(oo, sizeof oo) && untouched(ob, sizeof ob) && untouched(ow, sizeof ow));                    \
    } while (0)
#define CALL() skl_envelope_weights(N, pos, NULL, off, bone, w, B, B, env, 1, oo, ob, ow, 64, &count)
    EXPECT(skl_envelope_weights(N, NULL, NULL, off, bone, w, B, B, env, 1, oo, ob, ow, 64, &count),
           SKL_ERR_NULL_ARGUMENT);
    EXPECT(skl_envelope_weights(N, pos, NULL, off, bone, w, B, B, env, 1, oo, NULL, ow, 64, &count),
           SKL_ERR_NULL_ARGUMENT);
    EXPECT(skl_envelope_weights(0, pos, NULL, off, bone, w, B, B, env, 1, oo, ob, ow, 64, &count),
           SKL_ERR_INVALID_SIZE);
    EXPECT(skl_envelope_weights(N, pos, NULL, off, bone, w, B, B + 1, env, 1, oo, ob, ow, 64, &count),
           SKL_ERR_INVALID_SIZE);
    EXPECT(skl_envelope_weights(N, pos, NULL, off, bone, w, B, B, env, 2, oo, ob, ow, 64, &count), SKL_ERR_OPTIONS);
    EXPECT(skl_envelope_weights(N, pos, NULL, off, bone, w, B, B, env, 1, oo, ob, ow, 3, &count),
           SKL_ERR_INVALID_SIZE); /* too little room */
    pos[4] = NAN;
    EXPECT(CALL(), SKL_ERR_NOT_FINITE);
    pos[4] = 0.0f;
    off[5] = 100;
    EXPECT(CALL(), SKL_ERR_OFFSETS);
    off[5] = 2;
    bone[1] = B;
    EXPECT(CALL(), SKL_ERR_BONE_INDEX);
    bone[1] = 1;
    w[2] = -1.0f;
    EXPECT(CALL(), SKL_ERR_OUT_OF_RANGE);
    w[2] = 0.5f;
    env[1].bone = 0; /* two envelopes for one bone */
    EXPECT(CALL(), SKL_ERR_BONE_INDEX);
    env[1].bone = 1;
    env[2].distance = -0.1f;
    EXPECT(CALL(), SKL_ERR_OUT_OF_RANGE);
    env[2].distance = 0.5f;
    env[0].tail[1] = INFINITY;
    EXPECT(CALL(), SKL_ERR_NOT_FINITE);
    env[0].tail[1] = 0.0f;
    env[0].flags = 8;
    EXPECT(CALL(), SKL_ERR_OPTIONS);
    env[0].flags = SKL_ENVELOPE_DEFORM;
    EXPECT(skl_envelope_weights(N, (const float *)((const char *)pos + 1), NULL, off, bone, w, B, B, env, 1, oo, ob,
                                ow, 64, &count), SKL_ERR_ALIGNMENT);
    CHECK_RC(CALL(), SKL_OK);
    CHECK(oo[N] == count && count > 0 && count <= 64);
#undef EXPECT
#undef CALL
}

int main(void)
{
    RUN(test_input_positions_are_skinned);
    RUN(test_affine_maps_match_the_skinning);
    RUN(test_affine_maps_scaled_pose);
    RUN(test_affine_maps_far_from_origin);
    RUN(test_affine_maps_in_another_space);
    RUN(test_affine_rest_vertices_are_identity);
    RUN(test_affine_thread_count_independent);
    RUN(test_mask_mix);
    RUN(test_multi_modifier_mix);
    RUN(test_envelope_weights);
    RUN(test_hostile_stack_inputs);
    RUN(test_hostile_envelope_inputs);
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed ? 1 : 0;
}
