/* test_shapes.c - shape keys (skl_shapes_*) and skinning other positions than the rest (skl_deform_positions),
 * through the public ABI only. One behaviour a test; hostile inputs leave sentinel-filled outputs untouched. */
#define TEST_SEED 424242u
#include "check.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define SENTINEL 12345.0f

static float *fill(size_t n, float v)
{
    float *p = malloc((n ? n : 1) * sizeof(float));
    for (size_t i = 0; i < n; i++) p[i] = v;
    return p;
}

static int all_equal(const float *p, size_t n, float v)
{
    for (size_t i = 0; i < n; i++)
        if (p[i] != v) return 0;
    return 1;
}

static float *random_positions(size_t n)
{
    float *p = malloc(3 * n * sizeof(float));
    for (size_t i = 0; i < 3 * n; i++) p[i] = rndf(-2.0f, 2.0f);
    return p;
}

/* A key: a copy of base with about `share` of the vertices moved. */
static float *random_key(const float *base, size_t n, float share)
{
    float *k = malloc(3 * n * sizeof(float));
    memcpy(k, base, 3 * n * sizeof(float));
    for (size_t v = 0; v < n; v++)
        if (rndf(0.0f, 1.0f) < share)
            for (int c = 0; c < 3; c++) k[3 * v + (size_t)c] += rndf(-0.3f, 0.3f);
    return k;
}

static skl_shapes *new_shapes(size_t n, const float *basis, size_t n_keys)
{
    skl_shapes *s = NULL;
    CHECK_RC(skl_shapes_create(n, basis, n_keys, &s), SKL_OK);
    return s;
}

/* Blender's mix written out (key.cc, key_evaluate_relative), dense, in the same float operations. */
static void reference_mix(float *out, const float *basis, size_t n, size_t n_keys, float *const *keys,
                          float *const *refs, float *const *weights, const float *values)
{
    memcpy(out, basis, 3 * n * sizeof(float));
    for (size_t k = 0; k < n_keys; k++) {
        if (values[k] == 0.0f) continue;
        for (size_t v = 0; v < n; v++) {
            const float f = weights[k] ? weights[k][v] * values[k] : values[k];
            for (int c = 0; c < 3; c++) {
                const size_t i = 3 * v + (size_t)c;
                out[i] -= f * (refs[k][i] - keys[k][i]);
            }
        }
    }
}

/* ------------------------------------------------------------------------------------------------ the mix */

static void test_mix_is_blenders_to_the_bit(void)
{
    /* Keys relative to the basis and to another key, with and without vertex groups, values below 0, above 1
     * and 0; more than 32 chunks, so that two threads share the work. */
    const size_t n = 5000, n_keys = 6;
    float *basis = random_positions(n);
    float *keys[6], *refs[6], *weights[6] = {0};
    for (size_t k = 0; k < n_keys; k++) keys[k] = random_key(basis, n, k == 3 ? 0.5f : 0.05f);
    for (size_t k = 0; k < n_keys; k++) refs[k] = k == 4 ? keys[1] : basis; /* key 4 is relative to key 1 */
    weights[2] = malloc(n * sizeof(float));
    weights[5] = malloc(n * sizeof(float));
    for (size_t v = 0; v < n; v++) {
        weights[2][v] = (v % 3) ? rndf(0.0f, 1.0f) : 0.0f;
        weights[5][v] = 1.0f;
    }
    const float values[6] = {0.75f, -0.4f, 1.0f, 0.0f, 2.5f, 0.3f};
    skl_shapes *s = new_shapes(n, basis, n_keys);
    for (size_t k = 0; k < n_keys; k++) CHECK_RC(skl_shapes_set_key(s, k, keys[k], refs[k], weights[k], n), SKL_OK);
    CHECK(skl_shapes_vertex_count(s) == n && skl_shapes_key_count(s) == n_keys);
    CHECK(skl_shapes_key_vertices(s, 0) > n / 40 && skl_shapes_key_vertices(s, 0) < n / 10);
    CHECK(skl_shapes_key_vertices(s, 3) > n / 3);
    CHECK(skl_shapes_key_vertices(s, 2) < skl_shapes_key_vertices(s, 0)); /* weight 0 drops a third */
    CHECK(skl_shapes_key_vertices(s, n_keys) == 0);
    float *want = malloc(3 * n * sizeof(float)), *got1 = fill(3 * n, SENTINEL), *got2 = fill(3 * n, SENTINEL);
    reference_mix(want, basis, n, n_keys, keys, refs, weights, values);
    skl_context *c1 = new_ctx(1, 0), *c2 = new_ctx(2, 0);
    CHECK_RC(skl_shapes_mix(c1, s, values, n_keys, got1, n), SKL_OK);
    CHECK_RC(skl_shapes_mix(c2, s, values, n_keys, got2, n), SKL_OK);
    CHECK(memcmp(got1, want, 3 * n * sizeof(float)) == 0);
    CHECK(memcmp(got2, want, 3 * n * sizeof(float)) == 0);
    skl_context_destroy(c1);
    skl_context_destroy(c2);
    skl_shapes_destroy(s);
    for (size_t k = 0; k < n_keys; k++) {
        free(keys[k]);
        free(weights[k]);
    }
    free(basis);
    free(want);
    free(got1);
    free(got2);
}

static void test_mix_without_keys_or_values_is_the_basis(void)
{
    const size_t n = 300;
    float *basis = random_positions(n), *key = random_key(basis, n, 0.2f), *out = fill(3 * n, SENTINEL);
    skl_context *c = new_ctx(2, 0);
    skl_shapes *none = new_shapes(n, basis, 0);
    CHECK_RC(skl_shapes_mix(c, none, NULL, 0, out, n), SKL_OK);
    CHECK(memcmp(out, basis, 3 * n * sizeof(float)) == 0);
    skl_shapes *s = new_shapes(n, basis, 2);
    CHECK_RC(skl_shapes_mix(c, s, (const float[]){1.0f, 1.0f}, 2, out, n), SKL_OK); /* keys never set: empty */
    CHECK(memcmp(out, basis, 3 * n * sizeof(float)) == 0);
    CHECK_RC(skl_shapes_set_key(s, 1, key, basis, NULL, n), SKL_OK);
    CHECK_RC(skl_shapes_mix(c, s, (const float[]){1.0f, 0.0f}, 2, out, n), SKL_OK); /* the set key at 0 */
    CHECK(memcmp(out, basis, 3 * n * sizeof(float)) == 0);
    CHECK_RC(skl_shapes_mix(c, s, (const float[]){0.0f, 1.0f}, 2, out, n), SKL_OK);
    int near = 1; /* (a max reduction here makes aarch64-linux-gnu-gcc 12's vectoriser crash) */
    for (size_t i = 0; i < 3 * n; i++) near &= fabs((double)out[i] - key[i]) < 1e-6;
    CHECK(near);
    skl_shapes_destroy(none);
    skl_shapes_destroy(s);
    skl_context_destroy(c);
    free(basis);
    free(key);
    free(out);
}

static void test_set_key_replaces_the_key(void)
{
    const size_t n = 200;
    float *basis = random_positions(n), *a = random_key(basis, n, 0.5f), *b = random_key(basis, n, 0.05f);
    float *out = fill(3 * n, 0.0f), *want = fill(3 * n, 0.0f);
    skl_context *c = new_ctx(1, 0);
    skl_shapes *s = new_shapes(n, basis, 1);
    CHECK_RC(skl_shapes_set_key(s, 0, a, basis, NULL, n), SKL_OK);
    const size_t na = skl_shapes_key_vertices(s, 0);
    CHECK_RC(skl_shapes_set_key(s, 0, b, basis, NULL, n), SKL_OK);
    CHECK(skl_shapes_key_vertices(s, 0) < na);
    const float one = 1.0f;
    CHECK_RC(skl_shapes_mix(c, s, &one, 1, out, n), SKL_OK);
    float *keys[1] = {b}, *refs[1] = {basis}, *weights[1] = {NULL};
    reference_mix(want, basis, n, 1, keys, refs, weights, &one);
    CHECK(memcmp(out, want, 3 * n * sizeof(float)) == 0);
    CHECK_RC(skl_shapes_set_key(s, 0, basis, basis, NULL, n), SKL_OK); /* no difference: moves nothing */
    CHECK(skl_shapes_key_vertices(s, 0) == 0);
    skl_shapes_destroy(s);
    skl_context_destroy(c);
    free(basis);
    free(a);
    free(b);
    free(out);
    free(want);
}

static void test_shapes_hostile_inputs(void)
{
    const size_t n = 100;
    float *basis = random_positions(n), *key = random_key(basis, n, 0.3f), *w = fill(n, 0.5f);
    skl_shapes *s = NULL;
    CHECK_RC(skl_shapes_create(n, basis, 2, NULL), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_shapes_create(n, NULL, 2, &s), SKL_ERR_NULL_ARGUMENT);
    CHECK(s == NULL);
    CHECK_RC(skl_shapes_create(0, basis, 2, &s), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_shapes_create(n, basis, (size_t)SKL_MAX_SHAPE_KEYS + 1, &s), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_shapes_create((size_t)1 << 40, basis, 2, &s), SKL_ERR_INVALID_SIZE);
    float saved = basis[7];
    basis[7] = NAN;
    CHECK_RC(skl_shapes_create(n, basis, 2, &s), SKL_ERR_NOT_FINITE);
    basis[7] = 1e30f;
    CHECK_RC(skl_shapes_create(n, basis, 2, &s), SKL_ERR_OUT_OF_RANGE);
    basis[7] = saved;
    CHECK(s == NULL);
    s = new_shapes(n, basis, 2);
    CHECK_RC(skl_shapes_set_key(s, 0, key, basis, w, n), SKL_OK);
    const size_t kept = skl_shapes_key_vertices(s, 0);
    CHECK(kept > 0);
    /* every bad call leaves key 0 as it was */
    CHECK_RC(skl_shapes_set_key(NULL, 0, key, basis, NULL, n), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_shapes_set_key(s, 0, NULL, basis, NULL, n), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_shapes_set_key(s, 0, key, NULL, NULL, n), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_shapes_set_key(s, 2, key, basis, NULL, n), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_shapes_set_key(s, 0, key, basis, NULL, n - 1), SKL_ERR_INVALID_SIZE);
    key[5] = INFINITY;
    CHECK_RC(skl_shapes_set_key(s, 0, key, basis, NULL, n), SKL_ERR_NOT_FINITE);
    key[5] = -2e15f;
    CHECK_RC(skl_shapes_set_key(s, 0, key, basis, NULL, n), SKL_ERR_OUT_OF_RANGE);
    key[5] = 0.0f;
    w[3] = -0.1f;
    CHECK_RC(skl_shapes_set_key(s, 0, key, basis, w, n), SKL_ERR_OUT_OF_RANGE);
    w[3] = 1.5f;
    CHECK_RC(skl_shapes_set_key(s, 0, key, basis, w, n), SKL_ERR_OUT_OF_RANGE);
    w[3] = NAN;
    CHECK_RC(skl_shapes_set_key(s, 0, key, basis, w, n), SKL_ERR_NOT_FINITE);
    CHECK(skl_shapes_key_vertices(s, 0) == kept);
    /* the mix: nothing written on error */
    skl_context *c = new_ctx(1, 0);
    float *out = fill(3 * n, SENTINEL);
    skl_shapes *s2_unused = NULL;
    float values[2] = {0.5f, NAN};
    CHECK_RC(skl_shapes_mix(c, s, values, 2, out, n), SKL_ERR_NOT_FINITE);
    values[1] = 1e16f;
    CHECK_RC(skl_shapes_mix(c, s, values, 2, out, n), SKL_ERR_OUT_OF_RANGE);
    values[1] = 0.0f;
    CHECK_RC(skl_shapes_mix(c, s, values, 1, out, n), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_shapes_mix(c, s, values, 2, out, n + 1), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_shapes_mix(c, s, NULL, 2, out, n), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_shapes_mix(c, NULL, values, 2, out, n), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_shapes_mix(NULL, s, values, 2, out, n), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_shapes_mix(c, s, values, 2, NULL, n), SKL_ERR_NULL_ARGUMENT);
    CHECK(all_equal(out, 3 * n, SENTINEL));
    /* misaligned arrays (a float one byte off) */
    char *raw = malloc(3 * n * sizeof(float) + 8);
    float *off = (float *)(void *)(raw + 1);
    CHECK_RC(skl_shapes_set_key(s, 0, off, basis, NULL, n), SKL_ERR_ALIGNMENT);
    CHECK_RC(skl_shapes_mix(c, s, values, 2, off, n), SKL_ERR_ALIGNMENT);
    CHECK_RC(skl_shapes_create(n, off, 2, &s2_unused), SKL_ERR_ALIGNMENT);
    free(raw);
    CHECK(skl_shapes_key_vertices(s, 0) == kept);
    CHECK(all_equal(out, 3 * n, SENTINEL));
    CHECK(skl_shapes_vertex_count(NULL) == 0 && skl_shapes_key_count(NULL) == 0 &&
          skl_shapes_key_vertices(NULL, 0) == 0);
    skl_shapes_destroy(NULL);
    skl_shapes_destroy(s);
    skl_context_destroy(c);
    free(basis);
    free(key);
    free(w);
    free(out);
}

/* ---------------------------------------------------------------------------------- skl_deform_positions */

typedef struct skin {
    size_t n, n_bones;
    float *pos;
    uint32_t *off, *bone;
    float *w;
} skin;

static skin random_skin(size_t n, size_t n_bones)
{
    skin s = {n, n_bones, random_positions(n), malloc((n + 1) * sizeof(uint32_t)), malloc(4 * n * sizeof(uint32_t)),
              malloc(4 * n * sizeof(float))};
    size_t k = 0;
    for (size_t v = 0; v < n; v++) {
        s.off[v] = (uint32_t)k;
        const int cnt = 1 + (int)(rnd() % 4u);
        for (int j = 0; j < cnt; j++) {
            s.bone[k] = rnd() % (uint32_t)n_bones;
            s.w[k++] = rndf(0.05f, 1.0f);
        }
    }
    s.off[n] = (uint32_t)k;
    return s;
}

static void skin_free(skin *s)
{
    free(s->pos);
    free(s->off);
    free(s->bone);
    free(s->w);
}

static skl_bind *bind_at(const skin *s, const float *rest, const skl_bind_options *opt)
{
    skl_bind *b = NULL;
    CHECK_RC(skl_bind_create(s->n, rest, NULL, s->off, s->bone, s->w, s->n_bones, opt, &b), SKL_OK);
    return b;
}

/* Rotations about random axes through random points, translated: rigid, so DQS takes its plain path; scale
 * stretches bone 0 for DQS's scale split. */
static void random_pose(float *m, size_t n_bones, float scale)
{
    for (size_t i = 0; i < n_bones; i++) {
        float ax[3] = {rndf(0.1f, 1), rndf(-1, 1), rndf(-1, 1)};
        const double l = sqrt((double)ax[0] * ax[0] + (double)ax[1] * ax[1] + (double)ax[2] * ax[2]);
        const double a = rndf(-2.5f, 2.5f), co = cos(a), si = sin(a), ic = 1.0 - co;
        const double x = ax[0] / l, y = ax[1] / l, z = ax[2] / l;
        const double R[9] = {co + x * x * ic,     x * y * ic - z * si, x * z * ic + y * si,
                             y * x * ic + z * si, co + y * y * ic,     y * z * ic - x * si,
                             z * x * ic - y * si, z * y * ic + x * si, co + z * z * ic};
        for (int r = 0; r < 3; r++) {
            for (int k = 0; k < 3; k++) m[12 * i + 4 * (size_t)r + (size_t)k] = (float)R[3 * r + k];
            m[12 * i + 4 * (size_t)r + 3] = rndf(-1.0f, 1.0f);
        }
        if (i == 0 && scale != 1.0f)
            for (int r = 0; r < 3; r++) m[4 * (size_t)r + 1] *= scale;
    }
}

static void test_deform_positions_equals_a_bind_at_those_positions(void)
{
    /* skl_deform_positions(bind at rest, X) must be skl_deform(bind at X) to the bit, for LBS, DQS (plain and
     * scaled) and BLEND, on 1 and 2 threads; X = the rest gives skl_deform of the bind itself, COR included. */
    const size_t n = 3000, n_bones = 12;
    skin s = random_skin(n, n_bones);
    float *x = random_positions(n);
    float mats[12 * 12];
    skl_bind_options opt;
    memset(&opt, 0, sizeof opt);
    opt.layout = SKL_BIND_OPTIONS_LAYOUT_2;
    opt.blend_factor = 0.4f;
    skl_bind *at_rest = bind_at(&s, s.pos, &opt), *at_x = bind_at(&s, x, &opt);
    float *want = fill(3 * n, 0.0f), *got = fill(3 * n, SENTINEL);
    skl_context *ctx[2] = {new_ctx(1, 0), new_ctx(2, 0)};
    const int32_t methods[3] = {SKL_METHOD_LBS, SKL_METHOD_DQS, SKL_METHOD_BLEND};
    for (int scaled = 0; scaled < 2; scaled++) {
        random_pose(mats, n_bones, scaled ? 1.3f : 1.0f);
        for (int t = 0; t < 2; t++)
            for (int m = 0; m < 3; m++) {
                CHECK_RC(skl_deform(ctx[t], at_x, methods[m], mats, n_bones, want, NULL, n), SKL_OK);
                CHECK_RC(skl_deform_positions(ctx[t], at_rest, methods[m], mats, n_bones, x, got, n), SKL_OK);
                CHECK(memcmp(got, want, 3 * n * sizeof(float)) == 0);
            }
    }
    /* COR: the centres come from the bind's rest, so compare at the rest */
    uint32_t tris[3 * 200];
    for (size_t t = 0; t < 200; t++)
        for (size_t c = 0; c < 3; c++) tris[3 * t + c] = (uint32_t)(3 * t + c);
    CHECK_RC(skl_bind_compute_cor(ctx[1], at_rest, 200, tris, 0.0f, 0.0f), SKL_OK);
    CHECK_RC(skl_deform(ctx[1], at_rest, SKL_METHOD_COR, mats, n_bones, want, NULL, n), SKL_OK);
    CHECK_RC(skl_deform_positions(ctx[1], at_rest, SKL_METHOD_COR, mats, n_bones, s.pos, got, n), SKL_OK);
    CHECK(memcmp(got, want, 3 * n * sizeof(float)) == 0);
    /* in place: the output may be the input */
    memcpy(got, x, 3 * n * sizeof(float));
    CHECK_RC(skl_deform(ctx[0], at_x, SKL_METHOD_DQS, mats, n_bones, want, NULL, n), SKL_OK);
    CHECK_RC(skl_deform_positions(ctx[0], at_rest, SKL_METHOD_DQS, mats, n_bones, got, got, n), SKL_OK);
    CHECK(memcmp(got, want, 3 * n * sizeof(float)) == 0);
    skl_context_destroy(ctx[0]);
    skl_context_destroy(ctx[1]);
    skl_bind_destroy(at_rest);
    skl_bind_destroy(at_x);
    skin_free(&s);
    free(x);
    free(want);
    free(got);
}

static void test_mix_then_deform(void)
{
    /* The pipeline the add-on runs for a mesh with shape keys: mix, then skin the mix. Different mesh sizes, so
     * the padded tail of the context's scratch is exercised growing and shrinking. */
    const size_t sizes[3] = {7, 1000, 61};
    skl_context *c = new_ctx(2, 0);
    for (int i = 0; i < 3; i++) {
        const size_t n = sizes[i], n_bones = 5;
        skin s = random_skin(n, n_bones);
        float *key = random_key(s.pos, n, 0.5f), *mixed = fill(3 * n, 0.0f), *got = fill(3 * n, 0.0f);
        float *want = fill(3 * n, 0.0f), mats[12 * 5];
        random_pose(mats, n_bones, 1.0f);
        skl_shapes *sh = new_shapes(n, s.pos, 1);
        CHECK_RC(skl_shapes_set_key(sh, 0, key, s.pos, NULL, n), SKL_OK);
        const float v = 0.6f;
        CHECK_RC(skl_shapes_mix(c, sh, &v, 1, mixed, n), SKL_OK);
        skl_bind *rest = bind_at(&s, s.pos, NULL), *at_mix = bind_at(&s, mixed, NULL);
        CHECK_RC(skl_deform_positions(c, rest, SKL_METHOD_DQS, mats, n_bones, mixed, got, n), SKL_OK);
        CHECK_RC(skl_deform(c, at_mix, SKL_METHOD_DQS, mats, n_bones, want, NULL, n), SKL_OK);
        CHECK(memcmp(got, want, 3 * n * sizeof(float)) == 0);
        memset(got, 0, 3 * n * sizeof(float));
        CHECK_RC(skl_deform_shapes(c, rest, SKL_METHOD_DQS, mats, n_bones, sh, &v, 1, got, n), SKL_OK); /* fused */
        CHECK(memcmp(got, want, 3 * n * sizeof(float)) == 0);
        skl_bind_destroy(rest);
        skl_bind_destroy(at_mix);
        skl_shapes_destroy(sh);
        skin_free(&s);
        free(key);
        free(mixed);
        free(got);
        free(want);
    }
    skl_context_destroy(c);
}

static void test_deform_shapes_equals_mix_then_deform(void)
{
    /* Keys of every kind (regions, scattered vertices with gaps a run bridges, vertex groups, 0 values), 1 and 2
     * threads, LBS, DQS and BLEND: the fused call is the two calls, to the bit. */
    const size_t n = 4000, n_bones = 9, n_keys = 5;
    skin s = random_skin(n, n_bones);
    skl_shapes *sh = new_shapes(n, s.pos, n_keys);
    float *w = fill(n, 0.0f);
    for (size_t v = 0; v < n; v++) w[v] = (v % 5) ? rndf(0.0f, 1.0f) : 0.0f;
    for (size_t k = 0; k < n_keys; k++) {
        float *key = random_key(s.pos, n, k == 0 ? 0.02f : k == 1 ? 0.6f : 0.2f);
        if (k == 2) /* a region: vertices 1000..1199 only */
            for (size_t v = 0; v < n; v++)
                if (v < 1000 || v >= 1200) memcpy(key + 3 * v, s.pos + 3 * v, 3 * sizeof(float));
        CHECK_RC(skl_shapes_set_key(sh, k, key, s.pos, (k & 1) ? w : NULL, n), SKL_OK);
        free(key);
    }
    const float values[5] = {0.9f, -0.3f, 1.0f, 0.0f, 0.45f};
    skl_bind_options opt;
    memset(&opt, 0, sizeof opt);
    opt.layout = SKL_BIND_OPTIONS_LAYOUT_2;
    opt.blend_factor = 0.5f;
    skl_bind *b = bind_at(&s, s.pos, &opt);
    float mats[12 * 9], *mixed = fill(3 * n, 0.0f), *want = fill(3 * n, 0.0f), *got = fill(3 * n, 0.0f);
    random_pose(mats, n_bones, 1.0f);
    skl_context *ctx[2] = {new_ctx(1, 0), new_ctx(2, 0)};
    const int32_t methods[3] = {SKL_METHOD_LBS, SKL_METHOD_DQS, SKL_METHOD_BLEND};
    for (int t = 0; t < 2; t++)
        for (int m = 0; m < 3; m++) {
            CHECK_RC(skl_shapes_mix(ctx[t], sh, values, n_keys, mixed, n), SKL_OK);
            CHECK_RC(skl_deform_positions(ctx[t], b, methods[m], mats, n_bones, mixed, want, n), SKL_OK);
            CHECK_RC(skl_deform_shapes(ctx[t], b, methods[m], mats, n_bones, sh, values, n_keys, got, n), SKL_OK);
            CHECK(memcmp(got, want, 3 * n * sizeof(float)) == 0);
        }
    /* extreme values: a mix past SKL_MAX_ABS_VALUE is refused, nothing written; skl_shapes_mix gives it (finite)
     * and skl_deform_positions refuses it the same way */
    float *far = fill(3 * n, 0.0f), *out = fill(3 * n, SENTINEL);
    memcpy(far, s.pos, 3 * n * sizeof(float));
    far[3 * 77 + 1] += 5.0f;
    skl_shapes *one = new_shapes(n, s.pos, 1);
    CHECK_RC(skl_shapes_set_key(one, 0, far, s.pos, NULL, n), SKL_OK);
    const float huge = 1e15f;
    CHECK_RC(skl_deform_shapes(ctx[1], b, SKL_METHOD_LBS, mats, n_bones, one, &huge, 1, out, n),
             SKL_ERR_OUT_OF_RANGE);
    CHECK_RC(skl_shapes_mix(ctx[1], one, &huge, 1, mixed, n), SKL_OK);
    CHECK(isfinite(mixed[3 * 77 + 1]) && fabsf(mixed[3 * 77 + 1]) > SKL_MAX_ABS_VALUE);
    CHECK_RC(skl_deform_positions(ctx[1], b, SKL_METHOD_LBS, mats, n_bones, mixed, out, n), SKL_ERR_OUT_OF_RANGE);
    const float fine = 0.5f;
    CHECK_RC(skl_deform_shapes(ctx[1], b, SKL_METHOD_LBS, mats, n_bones, one, &fine, 1, want, n), SKL_OK);
    skl_shapes_destroy(one);
    free(far);
    const float bad[5] = {0.5f, NAN, 0.0f, 0.0f, 0.0f};
    CHECK_RC(skl_deform_shapes(ctx[1], b, SKL_METHOD_LBS, mats, n_bones, sh, bad, n_keys, out, n),
             SKL_ERR_NOT_FINITE);
    CHECK_RC(skl_deform_shapes(ctx[1], b, SKL_METHOD_LBS, mats, n_bones, sh, values, n_keys - 1, out, n),
             SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_deform_shapes(ctx[1], b, SKL_METHOD_LBS, mats, n_bones, NULL, values, n_keys, out, n),
             SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_deform_shapes(ctx[1], b, SKL_METHOD_LBS, mats, n_bones, sh, NULL, n_keys, out, n),
             SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_deform_shapes(ctx[1], b, SKL_METHOD_LBS, NULL, n_bones, sh, values, n_keys, out, n),
             SKL_ERR_NULL_ARGUMENT);
    CHECK(all_equal(out, 3 * n, SENTINEL));
    skl_shapes *other = new_shapes(n - 1, s.pos, n_keys); /* a set of another size */
    CHECK_RC(skl_deform_shapes(ctx[1], b, SKL_METHOD_LBS, mats, n_bones, other, values, n_keys, out, n),
             SKL_ERR_INVALID_SIZE);
    CHECK(all_equal(out, 3 * n, SENTINEL));
    skl_shapes_destroy(other);
    skl_context_destroy(ctx[0]);
    skl_context_destroy(ctx[1]);
    skl_bind_destroy(b);
    skl_shapes_destroy(sh);
    skin_free(&s);
    free(w);
    free(mixed);
    free(want);
    free(got);
    free(out);
}

static void test_deform_shapes_follows_changing_values(void)
{
    /* The set keeps its mix between calls and redoes only what changes: every call must still equal a fresh mix
     * of its own values, whatever the values before (keys going to 0, coming back, changing), and a key set
     * again while applied. */
    const size_t n = 3000, n_bones = 6, n_keys = 4;
    skin s = random_skin(n, n_bones);
    skl_shapes *sh = new_shapes(n, s.pos, n_keys);
    float *w = fill(n, 0.5f);
    for (size_t k = 0; k < n_keys; k++) {
        float *key = random_key(s.pos, n, 0.1f + 0.2f * (float)k);
        CHECK_RC(skl_shapes_set_key(sh, k, key, s.pos, k == 2 ? w : NULL, n), SKL_OK);
        free(key);
    }
    const float seq[6][4] = {{1, 0, 0, 0}, {0, 0.5f, 0, 0}, {0.3f, 0.5f, -1, 0},
                             {0, 0, 0, 0}, {0, 0, 0, 2}, {1, 1, 1, 1}};
    skl_bind *b = bind_at(&s, s.pos, NULL);
    float mats[12 * 6], *mixed = fill(3 * n, 0.0f), *want = fill(3 * n, 0.0f), *got = fill(3 * n, 0.0f);
    random_pose(mats, n_bones, 1.0f);
    skl_context *c = new_ctx(2, 0);
    for (int step = 0; step < 8; step++) {
        const float *v = seq[step % 6];
        if (step == 6) { /* key 1, applied at 1, replaced by another key */
            float *key = random_key(s.pos, n, 0.4f);
            CHECK_RC(skl_shapes_set_key(sh, 1, key, s.pos, NULL, n), SKL_OK);
            free(key);
        }
        CHECK_RC(skl_shapes_mix(c, sh, v, n_keys, mixed, n), SKL_OK);
        CHECK_RC(skl_deform_positions(c, b, SKL_METHOD_DQS, mats, n_bones, mixed, want, n), SKL_OK);
        CHECK_RC(skl_deform_shapes(c, b, SKL_METHOD_DQS, mats, n_bones, sh, v, n_keys, got, n), SKL_OK);
        CHECK(memcmp(got, want, 3 * n * sizeof(float)) == 0);
    }
    skl_context_destroy(c);
    skl_bind_destroy(b);
    skl_shapes_destroy(sh);
    skin_free(&s);
    free(w);
    free(mixed);
    free(want);
    free(got);
}

static void test_deform_positions_hostile_inputs(void)
{
    const size_t n = 150, n_bones = 3;
    skin s = random_skin(n, n_bones);
    skl_bind *b = bind_at(&s, s.pos, NULL);
    skl_context *c = new_ctx(2, 0);
    float mats[36], *x = random_positions(n), *out = fill(3 * n, SENTINEL);
    random_pose(mats, n_bones, 1.0f);
    CHECK_RC(skl_deform_positions(NULL, b, SKL_METHOD_LBS, mats, n_bones, x, out, n), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_deform_positions(c, NULL, SKL_METHOD_LBS, mats, n_bones, x, out, n), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_deform_positions(c, b, SKL_METHOD_LBS, NULL, n_bones, x, out, n), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_deform_positions(c, b, SKL_METHOD_LBS, mats, n_bones, NULL, out, n), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_deform_positions(c, b, SKL_METHOD_LBS, mats, n_bones, x, NULL, n), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_deform_positions(c, b, SKL_METHOD_LBS, mats, n_bones, x, out, n - 1), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_deform_positions(c, b, SKL_METHOD_LBS, mats, n_bones + 1, x, out, n), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_deform_positions(c, b, 9, mats, n_bones, x, out, n), SKL_ERR_METHOD);
    CHECK_RC(skl_deform_positions(c, b, SKL_METHOD_COR, mats, n_bones, x, out, n), SKL_ERR_NO_CENTERS);
    x[100] = NAN;
    CHECK_RC(skl_deform_positions(c, b, SKL_METHOD_DQS, mats, n_bones, x, out, n), SKL_ERR_NOT_FINITE);
    x[100] = 1e30f; /* a coordinate of 1e30 */
    CHECK_RC(skl_deform_positions(c, b, SKL_METHOD_DQS, mats, n_bones, x, out, n), SKL_ERR_OUT_OF_RANGE);
    x[100] = 0.0f;
    mats[5] = INFINITY;
    CHECK_RC(skl_deform_positions(c, b, SKL_METHOD_LBS, mats, n_bones, x, out, n), SKL_ERR_NOT_FINITE);
    CHECK(all_equal(out, 3 * n, SENTINEL));
    mats[5] = 0.0f;
    char *raw = malloc(3 * n * sizeof(float) + 8);
    CHECK_RC(skl_deform_positions(c, b, SKL_METHOD_LBS, mats, n_bones, (const float *)(void *)(raw + 2), out, n),
             SKL_ERR_ALIGNMENT);
    free(raw);
    CHECK(all_equal(out, 3 * n, SENTINEL));
    CHECK_RC(skl_deform_positions(c, b, SKL_METHOD_LBS, mats, n_bones, x, out, n), SKL_OK);
    CHECK(!all_equal(out, 3 * n, SENTINEL));
    skl_context_destroy(c);
    skl_bind_destroy(b);
    skin_free(&s);
    free(x);
    free(out);
}

int main(void)
{
    RUN(test_mix_is_blenders_to_the_bit);
    RUN(test_mix_without_keys_or_values_is_the_basis);
    RUN(test_set_key_replaces_the_key);
    RUN(test_shapes_hostile_inputs);
    RUN(test_deform_positions_equals_a_bind_at_those_positions);
    RUN(test_mix_then_deform);
    RUN(test_deform_shapes_equals_mix_then_deform);
    RUN(test_deform_shapes_follows_changing_values);
    RUN(test_deform_positions_hostile_inputs);
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed ? 1 : 0;
}
