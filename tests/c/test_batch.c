/* test_batch.c - skl_deform_batch, skl_sparsify_weights, skl_influences_differ and the influence order on demand
 * (SKL_DQ_SIGN_BLENDER_LAZY, skl_bind_order_needed, skl_bind_set_order), through the public ABI only. One behaviour
 * a test. */
#define TEST_SEED 4242u
#include "check.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define N_SKINS 6

typedef struct skin {
    size_t n, n_bones;
    float *pos;
    uint32_t *off, *bone;
    float *w;
    skl_bind *bind;
    float *m;            /* 12 x n_bones */
    float *out, *ref;    /* 3 x n + slack */
} skin;

static size_t g_sizes[N_SKINS] = {1, 63, 64, 700, 5000, 9000};

/* Random skin of n vertices, 1-4 influences over n_bones bones, and a random rigid pose. */
static void skin_make(skin *s, size_t n, size_t n_bones, const skl_bind_options *opt)
{
    memset(s, 0, sizeof *s);
    s->n = n;
    s->n_bones = n_bones;
    s->pos = malloc(3 * n * sizeof(float));
    s->off = malloc((n + 1) * sizeof(uint32_t));
    s->bone = malloc(4 * n * sizeof(uint32_t));
    s->w = malloc(4 * n * sizeof(float));
    size_t k = 0;
    for (size_t v = 0; v < n; v++) {
        for (int c = 0; c < 3; c++) s->pos[3 * v + (size_t)c] = rndf(-2.0f, 2.0f);
        s->off[v] = (uint32_t)k;
        int cnt = 1 + (int)(rnd() % 4u);
        for (int j = 0; j < cnt; j++) {
            s->bone[k] = rnd() % (uint32_t)n_bones;
            s->w[k++] = rndf(0.05f, 1.0f);
        }
    }
    s->off[n] = (uint32_t)k;
    CHECK_RC(skl_bind_create(n, s->pos, NULL, s->off, s->bone, s->w, n_bones, opt, &s->bind), SKL_OK);
    s->m = malloc(12 * n_bones * sizeof(float));
    for (size_t b = 0; b < n_bones; b++) {
        /* a rotation about a random axis by up to 100 degrees, and a translation */
        float ax[3] = {rndf(-1, 1), rndf(-1, 1), rndf(-1, 1)};
        float l = sqrtf(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]) + 1e-6f;
        for (int c = 0; c < 3; c++) ax[c] /= l;
        float a = rndf(-1.75f, 1.75f), cs = cosf(a), sn = sinf(a), t = 1.0f - cs;
        float *m = s->m + 12 * b;
        const float x = ax[0], y = ax[1], z = ax[2];
        float r[9] = {t * x * x + cs, t * x * y - sn * z, t * x * z + sn * y, t * x * y + sn * z, t * y * y + cs,
                      t * y * z - sn * x, t * x * z - sn * y, t * y * z + sn * x, t * z * z + cs};
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++) m[4 * i + j] = r[3 * i + j];
            m[4 * i + 3] = rndf(-0.5f, 0.5f);
        }
    }
    s->out = malloc(3 * n * sizeof(float) + 64);
    s->ref = malloc(3 * n * sizeof(float) + 64);
}

static void skin_free(skin *s)
{
    skl_bind_destroy(s->bind);
    free(s->pos);
    free(s->off);
    free(s->bone);
    free(s->w);
    free(s->m);
    free(s->out);
    free(s->ref);
    memset(s, 0, sizeof *s);
}

static skl_batch_item item_of(skin *s, int32_t method)
{
    skl_batch_item it;
    memset(&it, 0, sizeof it);
    it.bind = s->bind;
    it.bone_matrices = s->m;
    it.out_positions = s->out;
    it.n_bones = s->n_bones;
    it.n_vertices = s->n;
    it.method = method;
    it.result = -1;
    return it;
}

#define SENTINEL 0x5A
static void sentinel(float *p, size_t floats) { memset(p, SENTINEL, floats * sizeof(float)); }
static int is_sentinel(const float *p, size_t floats)
{
    const unsigned char *c = (const unsigned char *)p;
    for (size_t i = 0; i < floats * sizeof(float); i++)
        if (c[i] != SENTINEL) return 0;
    return 1;
}

/* Every method, several sizes in one batch: each item bitwise equal to skl_deform, on 1 and 2 threads. */
static void test_batch_bitwise_equals_single(void)
{
    const uint32_t threads[2] = {1, 2};
    for (int ti = 0; ti < 2; ti++) {
        skl_context *ctx = new_ctx(threads[ti], 0);
        if (!ctx) return;
        skin s[N_SKINS];
        skl_bind_options opt;
        memset(&opt, 0, sizeof opt);
        opt.layout = SKL_BIND_OPTIONS_LAYOUT_2;
        opt.blend_factor = 0.35f;
        for (int i = 0; i < N_SKINS; i++) skin_make(&s[i], g_sizes[i], 3 + (size_t)i * 7, &opt);
        for (int i = 0; i < N_SKINS; i++) {
            /* triangles from consecutive vertices, so COR has centres */
            size_t nt = s[i].n / 3 < 40 ? s[i].n / 3 : 40; /* COR needs centres; a few triangles keep it quick */
            uint32_t *tri = malloc((3 * nt + 3) * sizeof(uint32_t));
            for (size_t t = 0; t < 3 * nt; t++) tri[t] = (uint32_t)t;
            CHECK_RC(skl_bind_compute_cor(ctx, s[i].bind, nt, tri, 0.0f, 0.0f), SKL_OK);
            free(tri);
        }
        const int32_t methods[4] = {SKL_METHOD_LBS, SKL_METHOD_DQS, SKL_METHOD_BLEND, SKL_METHOD_COR};
        for (int scaled = 0; scaled < 2; scaled++) {
            if (scaled) /* stretch one bone of each skin: DQS, BLEND and COR take the scale split */
                for (int i = 0; i < N_SKINS; i++)
                    for (int r = 0; r < 3; r++) s[i].m[4 * r + 1] *= 1.3f;
            for (int mi = 0; mi < 4; mi++) {
                skl_batch_item items[N_SKINS];
                for (int i = 0; i < N_SKINS; i++) {
                    /* mixed methods in one batch: item i runs methods[(mi + i) % 4] */
                    const int32_t method = methods[(mi + i) % 4];
                    CHECK_RC(skl_deform(ctx, s[i].bind, method, s[i].m, s[i].n_bones, s[i].ref, NULL, s[i].n),
                             SKL_OK);
                    sentinel(s[i].out, 3 * s[i].n);
                    items[i] = item_of(&s[i], method);
                }
                CHECK_RC(skl_deform_batch(ctx, items, N_SKINS), SKL_OK);
                for (int i = 0; i < N_SKINS; i++) {
                    CHECK(items[i].result == SKL_OK);
                    CHECK(memcmp(s[i].out, s[i].ref, 3 * s[i].n * sizeof(float)) == 0);
                }
            }
        }
        for (int i = 0; i < N_SKINS; i++) skin_free(&s[i]);
        skl_context_destroy(ctx);
    }
}

/* One bad item (NaN pose, bad sizes, NULLs, unknown method, COR without centres, normals without rest normals)
 * fails alone: its output untouched, every other item deformed exactly. */
static void test_bad_items_fail_alone(void)
{
    skl_context *ctx = new_ctx(2, 0);
    if (!ctx) return;
    skin s[N_SKINS];
    for (int i = 0; i < N_SKINS; i++) skin_make(&s[i], g_sizes[i], 4 + (size_t)i, NULL);
    float *normals = malloc(3 * s[3].n * sizeof(float));
    for (int bad = 0; bad < 9; bad++) {
        skl_batch_item items[N_SKINS];
        for (int i = 0; i < N_SKINS; i++) {
            CHECK_RC(skl_deform(ctx, s[i].bind, SKL_METHOD_DQS, s[i].m, s[i].n_bones, s[i].ref, NULL, s[i].n), SKL_OK);
            sentinel(s[i].out, 3 * s[i].n);
            items[i] = item_of(&s[i], SKL_METHOD_DQS);
        }
        const int victim = 3;
        float saved = s[victim].m[5];
        int32_t want = 0;
        skl_batch_item *v = &items[victim];
        switch (bad) {
        case 0: s[victim].m[5] = NAN; want = SKL_ERR_NOT_FINITE; break;
        case 1: s[victim].m[5] = 1e30f; want = SKL_ERR_OUT_OF_RANGE; break;
        case 2: v->n_bones++; want = SKL_ERR_INVALID_SIZE; break;
        case 3: v->n_vertices--; want = SKL_ERR_INVALID_SIZE; break;
        case 4: v->bind = NULL; want = SKL_ERR_NULL_ARGUMENT; break;
        case 5: v->method = 99; want = SKL_ERR_METHOD; break;
        case 6: v->method = SKL_METHOD_COR; want = SKL_ERR_NO_CENTERS; break;
        case 7: v->out_normals = normals; want = SKL_ERR_NO_NORMALS; break;
        case 8: v->bone_matrices = NULL; want = SKL_ERR_NULL_ARGUMENT; break; /* and no pose source */
        }
        CHECK_RC(skl_deform_batch(ctx, items, N_SKINS), SKL_ERR_BATCH);
        CHECK_RC(items[victim].result, want);
        CHECK(is_sentinel(s[victim].out, 3 * s[victim].n));
        for (int i = 0; i < N_SKINS; i++) {
            if (i == victim) continue;
            CHECK(items[i].result == SKL_OK);
            CHECK(memcmp(s[i].out, s[i].ref, 3 * s[i].n * sizeof(float)) == 0);
        }
        s[victim].m[5] = saved;
    }
    free(normals);
    for (int i = 0; i < N_SKINS; i++) skin_free(&s[i]);
    skl_context_destroy(ctx);
}

/* Outputs shared between items, or overlapping an item's own matrices: those items fail, the others run. */
static void test_overlapping_outputs_refused(void)
{
    skl_context *ctx = new_ctx(2, 0);
    if (!ctx) return;
    skin s[3];
    for (int i = 0; i < 3; i++) skin_make(&s[i], 500, 5, NULL);
    skl_batch_item items[3];
    for (int i = 0; i < 3; i++) {
        CHECK_RC(skl_deform(ctx, s[i].bind, SKL_METHOD_LBS, s[i].m, 5, s[i].ref, NULL, 500), SKL_OK);
        sentinel(s[i].out, 1500);
        items[i] = item_of(&s[i], SKL_METHOD_LBS);
    }
    items[1].out_positions = s[0].out + 10; /* overlaps item 0's output */
    CHECK_RC(skl_deform_batch(ctx, items, 3), SKL_ERR_BATCH);
    CHECK(items[0].result == SKL_ERR_INVALID_SIZE && items[1].result == SKL_ERR_INVALID_SIZE);
    CHECK(items[2].result == SKL_OK && memcmp(s[2].out, s[2].ref, 1500 * sizeof(float)) == 0);
    CHECK(is_sentinel(s[0].out, 1500) && is_sentinel(s[1].out, 1500));
    /* an output over the item's own matrices */
    items[1] = item_of(&s[1], SKL_METHOD_LBS);
    items[0] = item_of(&s[0], SKL_METHOD_LBS);
    items[0].out_matrices = s[0].out; /* over its positions */
    CHECK_RC(skl_deform_batch(ctx, items, 3), SKL_ERR_BATCH);
    CHECK(items[0].result == SKL_ERR_INVALID_SIZE && items[1].result == SKL_OK && items[2].result == SKL_OK);
    for (int i = 0; i < 3; i++) skin_free(&s[i]);
    skl_context_destroy(ctx);
}

static void test_call_level_errors(void)
{
    skl_context *ctx = new_ctx(1, 0);
    if (!ctx) return;
    skl_batch_item it;
    memset(&it, 0, sizeof it);
    CHECK_RC(skl_deform_batch(NULL, &it, 1), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_deform_batch(ctx, NULL, 1), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_deform_batch(ctx, NULL, 0), SKL_OK);
    CHECK_RC(skl_deform_batch(ctx, &it, (size_t)1 << 30), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_deform_batch(ctx, (skl_batch_item *)((char *)&it + 1), 1), SKL_ERR_ALIGNMENT);
    CHECK_RC(skl_deform_batch(ctx, &it, 1), SKL_ERR_BATCH);
    CHECK_RC(it.result, SKL_ERR_NULL_ARGUMENT);
    CHECK(strcmp(skl_result_string(SKL_ERR_BATCH), "unknown result code") != 0);
    skl_context_destroy(ctx);
}

/* Row-major 4x4 helpers in double for the composition checks. */
static void mul4d(double *o, const double *a, const double *b)
{
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            double d = 0.0;
            for (int k = 0; k < 4; k++) d += a[4 * i + k] * b[4 * k + j];
            o[4 * i + j] = d;
        }
}

static void random_affine(float *m) /* row-major, last row 0 0 0 1 */
{
    for (int i = 0; i < 12; i++) m[i] = rndf(-1.5f, 1.5f);
    m[12] = m[13] = m[14] = 0.0f;
    m[15] = 1.0f;
}

/* Matrices composed from a shared pose: equal (1e-5) to the double-precision product, and the batch's output
 * bitwise equal to skl_deform with the matrices it reports in out_matrices. */
static void test_pose_source_composes(void)
{
    skl_context *ctx = new_ctx(2, 0);
    if (!ctx) return;
    skin s;
    skin_make(&s, 3000, 6, NULL);
    const size_t n_pose = 9;
    float pose[9 * 16], rest_inv[6 * 16], A[16], B[16], used[6 * 12];
    uint32_t map[6] = {8, 0, 3, 3, 5, 1};
    for (size_t p = 0; p < n_pose; p++) {
        float r[16];
        random_affine(r);
        for (int i = 0; i < 4; i++)
            for (int j = 0; j < 4; j++) pose[16 * p + (size_t)(4 * j + i)] = r[4 * i + j]; /* column-major */
    }
    for (int b = 0; b < 6; b++) random_affine(rest_inv + 16 * b);
    random_affine(A);
    random_affine(B);
    skl_pose_source src = {pose, n_pose, map, rest_inv, A, B};
    skl_batch_item it = item_of(&s, SKL_METHOD_LBS);
    it.bone_matrices = NULL;
    it.pose = &src;
    it.out_matrices = used;
    CHECK_RC(skl_deform_batch(ctx, &it, 1), SKL_OK);
    double Ad[16], Bd[16], err = 0.0;
    for (int i = 0; i < 16; i++) Ad[i] = A[i], Bd[i] = B[i];
    for (int b = 0; b < 6; b++) {
        double P[16], R[16], t1[16], t2[16], D[16];
        for (int i = 0; i < 4; i++)
            for (int j = 0; j < 4; j++) P[4 * i + j] = pose[16 * (size_t)map[b] + (size_t)(4 * j + i)];
        for (int i = 0; i < 16; i++) R[i] = rest_inv[16 * b + i];
        mul4d(t1, Ad, P);
        mul4d(t2, t1, R);
        mul4d(D, t2, Bd);
        for (int i = 0; i < 12; i++) {
            const double e = fabs(D[i] - (double)used[12 * b + i]) / (1.0 + fabs(D[i]));
            err = e > err ? e : err;
        }
    }
    CHECK(err < 1e-5);
    CHECK_RC(skl_deform(ctx, s.bind, SKL_METHOD_LBS, used, 6, s.ref, NULL, 3000), SKL_OK);
    CHECK(memcmp(s.out, s.ref, 9000 * sizeof(float)) == 0);
    /* exact small case: integer matrices give exact products */
    for (int i = 0; i < 16; i++) A[i] = B[i] = (i % 5 == 0) ? 1.0f : 0.0f; /* identities */
    for (size_t p = 0; p < n_pose; p++)
        for (int i = 0; i < 16; i++) pose[16 * p + (size_t)i] = (float)((p + (size_t)i) % 3);
    for (int b = 0; b < 6; b++)
        for (int i = 0; i < 16; i++) rest_inv[16 * b + i] = (i % 5 == 0) ? 2.0f : 0.0f;
    CHECK_RC(skl_deform_batch(ctx, &it, 1), SKL_OK);
    int exact = 1;
    for (int b = 0; b < 6; b++)
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 4; j++) /* P row i col j is pose[4j + i]; times 2 (R = 2I, last column times 2 too) */
                exact &= used[12 * b + 4 * i + j] == 2.0f * pose[16 * (size_t)map[b] + (size_t)(4 * j + i)];
    CHECK(exact);
    skin_free(&s);
    skl_context_destroy(ctx);
}

/* Hostile pose sources: NULL arrays, a bone_map past n_pose, NaN or huge values anywhere. */
static void test_hostile_pose_source(void)
{
    skl_context *ctx = new_ctx(1, 0);
    if (!ctx) return;
    skin s;
    skin_make(&s, 200, 3, NULL);
    float pose[4 * 16], rest_inv[3 * 16], A[16], B[16];
    uint32_t map[3] = {0, 1, 3};
    for (int p = 0; p < 4; p++) random_affine(pose + 16 * p);
    for (int b = 0; b < 3; b++) random_affine(rest_inv + 16 * b);
    random_affine(A);
    random_affine(B);
    for (int bad = 0; bad < 10; bad++) {
        skl_pose_source src = {pose, 4, map, rest_inv, A, B};
        int32_t want = 0;
        float keep = 0.0f;
        switch (bad) {
        case 0: src.pose = NULL; want = SKL_ERR_NULL_ARGUMENT; break;
        case 1: src.bone_map = NULL; want = SKL_ERR_NULL_ARGUMENT; break;
        case 2: src.to_armature = NULL; want = SKL_ERR_NULL_ARGUMENT; break;
        case 3: src.n_pose = 3; want = SKL_ERR_BONE_INDEX; break; /* map[2] == 3 */
        case 4: keep = pose[16 * 3 + 2]; pose[16 * 3 + 2] = NAN; want = SKL_ERR_NOT_FINITE; break;
        case 5: keep = rest_inv[5]; rest_inv[5] = INFINITY; want = SKL_ERR_NOT_FINITE; break;
        case 6: keep = A[3]; A[3] = NAN; want = SKL_ERR_NOT_FINITE; break;
        case 7: keep = pose[1]; pose[1] = 3e38f; want = SKL_ERR_NOT_FINITE; break; /* overflows to inf */
        case 8: src.n_pose = 0; want = SKL_ERR_INVALID_SIZE; break;
        case 9: src.rest_inv = (const float *)((const char *)rest_inv + 2); want = SKL_ERR_ALIGNMENT; break;
        }
        skl_batch_item it = item_of(&s, SKL_METHOD_DQS);
        it.bone_matrices = NULL;
        it.pose = &src;
        sentinel(s.out, 600);
        CHECK_RC(skl_deform_batch(ctx, &it, 1), SKL_ERR_BATCH);
        if (bad == 7) CHECK(it.result == SKL_ERR_NOT_FINITE || it.result == SKL_ERR_OUT_OF_RANGE);
        else CHECK_RC(it.result, want);
        CHECK(is_sentinel(s.out, 600));
        if (bad == 4) pose[16 * 3 + 2] = keep;
        if (bad == 5) rest_inv[5] = keep;
        if (bad == 6) A[3] = keep;
        if (bad == 7) pose[1] = keep;
    }
    skin_free(&s);
    skl_context_destroy(ctx);
}

/* Dense weights to CSR: the kept influences in group order, unused groups skipped; binding the result equals
 * binding the same influences given directly. */
static void test_sparsify_weights(void)
{
    const size_t n = 1000, g = 5, nb = 4;
    float *dense = calloc(n * g, sizeof(float));
    uint32_t gb[5] = {2, SKL_NO_BONE, 0, 3, 1};
    for (size_t v = 0; v < n; v++)
        for (size_t k = 0; k < g; k++)
            if (rnd() % 3 == 0) dense[k * n + v] = rndf(0.01f, 1.0f);
    const float *grp[5];
    for (size_t k = 0; k < g; k++) grp[k] = dense + k * n;
    uint32_t *off = malloc((n + 1) * sizeof(uint32_t));
    size_t count = 0;
    CHECK_RC(skl_sparsify_weights(n, g, grp, gb, nb, off, NULL, NULL, 0, &count), SKL_OK);
    size_t want = 0;
    for (size_t v = 0; v < n; v++)
        for (size_t k = 0; k < g; k++) want += gb[k] != SKL_NO_BONE && dense[k * n + v] > 0.0f;
    CHECK(count == want && off[n] == count);
    uint32_t *bones = malloc((count + 1) * sizeof(uint32_t));
    float *w = malloc((count + 1) * sizeof(float));
    /* too small a capacity: an error, nothing written */
    uint32_t *off2 = malloc((n + 1) * sizeof(uint32_t));
    memset(off2, SENTINEL, (n + 1) * sizeof(uint32_t));
    size_t c2 = 77;
    CHECK_RC(skl_sparsify_weights(n, g, grp, gb, nb, off2, bones, w, count - 1, &c2), SKL_ERR_INVALID_SIZE);
    CHECK(c2 == count && is_sentinel((float *)off2, n + 1)); /* the count a second call needs */
    CHECK_RC(skl_sparsify_weights(n, g, grp, gb, nb, off, bones, w, count, &count), SKL_OK);
    int ok = off[0] == 0;
    size_t at = 0;
    for (size_t v = 0; v < n; v++) {
        ok &= off[v] == at;
        for (size_t k = 0; k < g; k++)
            if (gb[k] != SKL_NO_BONE && dense[k * n + v] > 0.0f) {
                ok &= bones[at] == gb[k] && w[at] == dense[k * n + v];
                at++;
            }
    }
    CHECK(ok && off[n] == at);
    /* hostile weights and maps */
    dense[3 * n + 17] = NAN;
    CHECK_RC(skl_sparsify_weights(n, g, grp, gb, nb, off2, bones, w, count, &c2), SKL_ERR_NOT_FINITE);
    dense[3 * n + 17] = -0.5f;
    CHECK_RC(skl_sparsify_weights(n, g, grp, gb, nb, off2, bones, w, count, &c2), SKL_ERR_OUT_OF_RANGE);
    dense[3 * n + 17] = 0.0f;
    dense[1 * n + 17] = NAN; /* in the skipped group: ignored, as Blender ignores a group naming no bone */
    CHECK_RC(skl_sparsify_weights(n, g, grp, gb, nb, off2, bones, w, count, &c2), SKL_OK);
    gb[4] = 4; /* >= n_bones */
    CHECK_RC(skl_sparsify_weights(n, g, grp, gb, nb, off2, bones, w, count, &c2), SKL_ERR_BONE_INDEX);
    gb[4] = 1;
    CHECK_RC(skl_sparsify_weights(0, g, grp, gb, nb, off2, NULL, NULL, 0, &c2), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_sparsify_weights(n, 0, grp, gb, nb, off2, NULL, NULL, 0, &c2), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_sparsify_weights(n, g, NULL, gb, nb, off2, NULL, NULL, 0, &c2), SKL_ERR_NULL_ARGUMENT);
    grp[2] = NULL; /* a used group without its array */
    CHECK_RC(skl_sparsify_weights(n, g, grp, gb, nb, off2, NULL, NULL, 0, &c2), SKL_ERR_NULL_ARGUMENT);
    grp[1] = NULL; /* the skipped group's array may be NULL */
    grp[2] = dense + 2 * n;
    CHECK_RC(skl_sparsify_weights(n, g, grp, gb, nb, off2, NULL, NULL, 0, &c2), SKL_OK);
    CHECK_RC(skl_sparsify_weights(n, g, grp, gb, nb, off2, bones, NULL, count, &c2), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_sparsify_weights(n, g, grp, gb, 0, off2, NULL, NULL, 0, &c2), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_sparsify_weights(n, g, grp, gb, nb, (uint32_t *)((char *)off2 + 1), NULL, NULL, 0, &c2),
             SKL_ERR_ALIGNMENT);
    CHECK_RC(skl_sparsify_weights((size_t)1 << 40, g, grp, gb, nb, off2, NULL, NULL, 0, &c2), SKL_ERR_INVALID_SIZE);
    free(dense);
    free(off);
    free(off2);
    free(bones);
    free(w);
}

/* Many vertices (several scatter tiles, a partial last one) and a capacity guessed too large: the same CSR as the
 * influences counted one by one. */
static void test_sparsify_tiles(void)
{
    const size_t n = 5000 + 123, g = 7, nb = 9;
    float *dense = calloc(n * g, sizeof(float));
    uint32_t gb[7] = {8, 0, SKL_NO_BONE, 3, 5, 1, 2};
    for (size_t v = 0; v < n; v++)
        for (size_t k = 0; k < g; k++)
            if (rnd() % 4 == 0) dense[k * n + v] = rndf(0.001f, 2.0f);
    const float *grp[7];
    for (size_t k = 0; k < g; k++) grp[k] = dense + k * n;
    const size_t cap = n * g;
    uint32_t *off = malloc((n + 1) * sizeof(uint32_t)), *bones = malloc(cap * sizeof(uint32_t));
    float *w = malloc(cap * sizeof(float));
    size_t count = 0;
    CHECK_RC(skl_sparsify_weights(n, g, grp, gb, nb, off, bones, w, cap, &count), SKL_OK);
    int ok = off[0] == 0;
    size_t at = 0;
    for (size_t v = 0; v < n; v++) {
        ok &= off[v] == at;
        for (size_t k = 0; k < g; k++)
            if (gb[k] != SKL_NO_BONE && dense[k * n + v] > 0.0f) {
                ok &= bones[at] == gb[k] && w[at] == dense[k * n + v];
                at++;
            }
    }
    CHECK(ok && off[n] == at && count == at);
    free(dense);
    free(off);
    free(bones);
    free(w);
}

/* A skin for the order tests: each vertex's influences in a random own order (ord_*) and the same ones in bone
 * order (grp_*: what a bulk read of vertex groups gives), and wide poses (bones up to 180 degrees apart, so
 * Blender's sign rule depends on the order at many vertices). */
typedef struct order_skin {
    size_t n, nb;
    float *pos;
    uint32_t *off, *ord_bone, *grp_bone;
    float *ord_w, *grp_w;
    float *m;
} order_skin;

/* local: each vertex's bones among 6 that its neighbours share (so the bind lays it out in shared-bone blocks,
 * whose SIMD kernels keep their own copy of each vertex's order); else any of the nb bones. */
static void order_skin_make(order_skin *s, size_t n, size_t nb, int local)
{
    s->n = n;
    s->nb = nb;
    s->pos = malloc(3 * n * sizeof(float));
    s->off = malloc((n + 1) * sizeof(uint32_t));
    s->ord_bone = malloc(4 * n * sizeof(uint32_t));
    s->grp_bone = malloc(4 * n * sizeof(uint32_t));
    s->ord_w = malloc(4 * n * sizeof(float));
    s->grp_w = malloc(4 * n * sizeof(float));
    size_t k = 0;
    for (size_t v = 0; v < n; v++) {
        for (int c = 0; c < 3; c++) s->pos[3 * v + (size_t)c] = rndf(-2.0f, 2.0f);
        s->off[v] = (uint32_t)k;
        const size_t cnt = 1 + rnd() % 4u, first = k;
        for (size_t j = 0; j < cnt; j++) {
            uint32_t b;
            int again;
            do { /* distinct bones a vertex (a group is a bone) */
                b = local ? (uint32_t)((v / 16 + rnd() % 6u) % nb) : rnd() % (uint32_t)nb;
                again = 0;
                for (size_t x = first; x < k; x++) again |= s->ord_bone[x] == b;
            } while (again);
            s->ord_bone[k] = b;
            s->ord_w[k++] = rndf(0.05f, 1.0f);
        }
        /* the same influences by ascending bone */
        for (size_t j = first; j < k; j++) {
            s->grp_bone[j] = s->ord_bone[j];
            s->grp_w[j] = s->ord_w[j];
        }
        for (size_t j = first + 1; j < k; j++)
            for (size_t x = j; x > first && s->grp_bone[x - 1] > s->grp_bone[x]; x--) {
                uint32_t tb = s->grp_bone[x];
                float tw = s->grp_w[x];
                s->grp_bone[x] = s->grp_bone[x - 1];
                s->grp_w[x] = s->grp_w[x - 1];
                s->grp_bone[x - 1] = tb;
                s->grp_w[x - 1] = tw;
            }
    }
    s->off[n] = (uint32_t)k;
    s->m = malloc(12 * nb * sizeof(float));
}

/* A rigid pose: each bone turned about a random axis by up to `spread` radians. */
static void order_pose(order_skin *s, float spread)
{
    for (size_t b = 0; b < s->nb; b++) {
        float ax[3] = {rndf(-1, 1), rndf(-1, 1), rndf(-1, 1)};
        float l = sqrtf(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]) + 1e-6f;
        for (int c = 0; c < 3; c++) ax[c] /= l;
        float a = rndf(-spread, spread), cs = cosf(a), sn = sinf(a), t = 1.0f - cs;
        float *m = s->m + 12 * b;
        const float x = ax[0], y = ax[1], z = ax[2];
        float r[9] = {t * x * x + cs, t * x * y - sn * z, t * x * z + sn * y, t * x * y + sn * z, t * y * y + cs,
                      t * y * z - sn * x, t * x * z - sn * y, t * y * z + sn * x, t * z * z + cs};
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++) m[4 * i + j] = r[3 * i + j];
            m[4 * i + 3] = rndf(-0.5f, 0.5f);
        }
    }
}

static void order_skin_free(order_skin *s)
{
    free(s->pos);
    free(s->off);
    free(s->ord_bone);
    free(s->grp_bone);
    free(s->ord_w);
    free(s->grp_w);
    free(s->m);
}

static skl_bind *order_bind(const order_skin *s, int lazy, float blend)
{
    skl_bind_options o;
    memset(&o, 0, sizeof o);
    o.layout = SKL_BIND_OPTIONS_LAYOUT_2;
    o.dq_sign = lazy ? SKL_DQ_SIGN_BLENDER_LAZY : SKL_DQ_SIGN_BLENDER;
    o.blend_factor = blend;
    skl_bind *b = NULL;
    CHECK_RC(skl_bind_create(s->n, s->pos, NULL, s->off, lazy ? s->grp_bone : s->ord_bone, lazy ? s->grp_w : s->ord_w,
                             s->nb, &o, &b), SKL_OK);
    return b;
}

/* Gives the lazy bind the own order of the vertices listed (their ord_* influences). */
static int32_t give_order(skl_bind *b, const order_skin *s, const uint32_t *vs, size_t nv)
{
    uint32_t *off = malloc((nv + 1) * sizeof(uint32_t)), *bones = malloc((4 * nv + 1) * sizeof(uint32_t));
    size_t k = 0;
    off[0] = 0;
    for (size_t j = 0; j < nv; j++) {
        for (uint32_t e = s->off[vs[j]]; e < s->off[vs[j] + 1]; e++) bones[k++] = s->ord_bone[e];
        off[j + 1] = (uint32_t)k;
    }
    int32_t rc = skl_bind_set_order(b, nv, vs, off, bones);
    free(off);
    free(bones);
    return rc;
}

/* A lazy bind from the influences in bone order: where the pose leaves the order no say, every method's deform is
 * bitwise the one of a bind given each vertex's own order; where it has one, the deform refuses (nothing written),
 * skl_bind_order_needed names the vertices, and once they got their order the deform is again bitwise the same. */
static void lazy_order_bitwise(int local)
{
    skl_context *ctx = new_ctx(2, 0);
    if (!ctx) return;
    order_skin s;
    order_skin_make(&s, 3000, 24, local);
    skl_bind *want = order_bind(&s, 0, 0.4f), *lazy = order_bind(&s, 1, 0.4f);
    uint32_t *tri = malloc(3 * 900 * sizeof(uint32_t));
    for (size_t t = 0; t < 3 * 900; t++) tri[t] = (uint32_t)t;
    CHECK_RC(skl_bind_compute_cor(ctx, want, 900, tri, 0.0f, 0.0f), SKL_OK);
    CHECK_RC(skl_bind_compute_cor(ctx, lazy, 900, tri, 0.0f, 0.0f), SKL_OK);
    free(tri);
    float *a = malloc(3 * s.n * sizeof(float)), *b = malloc(3 * s.n * sizeof(float));
    uint32_t *need = malloc(s.n * sizeof(uint32_t));
    size_t count = 0;
    int refused = 0, resolved = 0;
    /* narrow poses first (no order needed), then wide ones */
    const float spreads[6] = {0.3f, 0.6f, 3.1f, 3.1f, 3.1f, 3.1f};
    for (int p = 0; p < 6; p++) {
        order_pose(&s, spreads[p]);
        for (int32_t method = SKL_METHOD_LBS; method <= SKL_METHOD_COR; method++) {
            CHECK_RC(skl_deform(ctx, want, method, s.m, s.nb, a, NULL, s.n), SKL_OK);
            sentinel(b, 3 * s.n);
            int32_t rc = skl_deform(ctx, lazy, method, s.m, s.nb, b, NULL, s.n);
            CHECK_RC(skl_bind_order_needed(ctx, lazy, method, s.m, s.nb, need, s.n, &count), SKL_OK);
            if (rc == SKL_ERR_ORDER_NEEDED) {
                refused++;
                CHECK(is_sentinel(b, 3 * s.n));
                CHECK(count > 0 && count < s.n / 2); /* the vertices where bones meet about 180 degrees apart */
                CHECK(method != SKL_METHOD_LBS && p >= 2);
                for (size_t j = 1; j < count; j++) CHECK(need[j - 1] < need[j]);
                CHECK_RC(give_order(lazy, &s, need, count), SKL_OK);
                CHECK_RC(skl_bind_order_needed(ctx, lazy, method, s.m, s.nb, need, s.n, &count), SKL_OK);
                CHECK(count == 0);
                resolved++;
                rc = skl_deform(ctx, lazy, method, s.m, s.nb, b, NULL, s.n);
            }
            CHECK_RC(rc, SKL_OK);
            CHECK(count == 0);
            CHECK(memcmp(a, b, 3 * s.n * sizeof(float)) == 0);
        }
    }
    CHECK(refused > 0 && resolved == refused);
    /* the same pose again needs nothing more */
    CHECK_RC(skl_deform(ctx, lazy, SKL_METHOD_DQS, s.m, s.nb, b, NULL, s.n), SKL_OK);
    skl_bind_destroy(want);
    skl_bind_destroy(lazy);
    free(a);
    free(b);
    free(need);
    order_skin_free(&s);
    skl_context_destroy(ctx);
}

static void test_lazy_order_bitwise(void) { lazy_order_bitwise(0); }
static void test_lazy_order_bitwise_blocks(void) { lazy_order_bitwise(1); }

/* A batch item of a lazy bind that needs an order fails alone with SKL_ERR_ORDER_NEEDED; bad calls of the order
 * functions are refused and change nothing. */
static void test_lazy_order_errors(void)
{
    skl_context *ctx = new_ctx(2, 0);
    if (!ctx) return;
    order_skin s;
    order_skin_make(&s, 700, 12, 0);
    skl_bind *lazy = order_bind(&s, 1, 0.0f), *plain = order_bind(&s, 0, 0.0f);
    order_pose(&s, 3.1f);
    uint32_t *need = malloc(s.n * sizeof(uint32_t));
    size_t count = 0, c2 = 0;
    CHECK_RC(skl_bind_order_needed(ctx, lazy, SKL_METHOD_DQS, s.m, s.nb, need, s.n, &count), SKL_OK);
    CHECK(count > 1);
    /* too small a capacity: the count, nothing else */
    memset(need, 0xFF, s.n * sizeof(uint32_t));
    CHECK_RC(skl_bind_order_needed(ctx, lazy, SKL_METHOD_DQS, s.m, s.nb, need, count - 1, &c2), SKL_ERR_INVALID_SIZE);
    CHECK(c2 == count && need[0] == 0xFFFFFFFFu);
    CHECK_RC(skl_bind_order_needed(ctx, lazy, SKL_METHOD_LBS, s.m, s.nb, NULL, 0, &c2), SKL_OK);
    CHECK(c2 == 0);
    CHECK_RC(skl_bind_order_needed(ctx, plain, SKL_METHOD_DQS, s.m, s.nb, NULL, 0, &c2), SKL_OK);
    CHECK(c2 == 0); /* a bind given every order needs none */
    CHECK_RC(skl_bind_order_needed(ctx, lazy, 7, s.m, s.nb, NULL, 0, &c2), SKL_ERR_METHOD);
    CHECK_RC(skl_bind_order_needed(ctx, lazy, SKL_METHOD_DQS, s.m, s.nb - 1, NULL, 0, &c2), SKL_ERR_INVALID_SIZE);
    const float keep = s.m[5];
    s.m[5] = NAN;
    CHECK_RC(skl_bind_order_needed(ctx, lazy, SKL_METHOD_DQS, s.m, s.nb, NULL, 0, &c2), SKL_ERR_NOT_FINITE);
    s.m[5] = keep;
    CHECK_RC(skl_bind_order_needed(ctx, lazy, SKL_METHOD_DQS, s.m, s.nb, NULL, 0, &c2), SKL_OK);
    CHECK(c2 == count);

    /* batch: the lazy item fails alone, the plain one is deformed */
    float *o1 = malloc(3 * s.n * sizeof(float)), *o2 = malloc(3 * s.n * sizeof(float));
    skl_batch_item it[2];
    memset(it, 0, sizeof it);
    for (int i = 0; i < 2; i++) {
        it[i].bind = i ? plain : lazy;
        it[i].bone_matrices = s.m;
        it[i].out_positions = i ? o2 : o1;
        it[i].n_bones = s.nb;
        it[i].n_vertices = s.n;
        it[i].method = SKL_METHOD_DQS;
    }
    sentinel(o1, 3 * s.n);
    float *mo = malloc(12 * s.nb * sizeof(float));
    sentinel(mo, 12 * s.nb);
    it[0].out_matrices = mo;
    CHECK_RC(skl_deform_batch(ctx, it, 2), SKL_ERR_BATCH);
    CHECK(it[0].result == SKL_ERR_ORDER_NEEDED && it[1].result == SKL_OK && is_sentinel(o1, 3 * s.n));
    CHECK(memcmp(mo, s.m, 12 * s.nb * sizeof(float)) == 0); /* the pose to ask skl_bind_order_needed */
    free(mo);

    /* set_order: each bad argument refused, nothing changed */
    CHECK_RC(skl_bind_order_needed(ctx, lazy, SKL_METHOD_DQS, s.m, s.nb, need, s.n, &count), SKL_OK);
    uint32_t v0 = need[0], offs[2] = {0, 0}, bones[8];
    for (uint32_t e = s.off[v0]; e < s.off[v0 + 1]; e++) bones[offs[1]++] = s.ord_bone[e];
    uint32_t off_short[2] = {0, offs[1] - 1}; /* a kept bone missing */
    CHECK_RC(skl_bind_set_order(lazy, 1, &v0, off_short, bones), SKL_ERR_INVALID_SIZE);
    uint32_t bad_v = (uint32_t)s.n;
    CHECK_RC(skl_bind_set_order(lazy, 1, &bad_v, offs, bones), SKL_ERR_INVALID_SIZE);
    uint32_t off_bad[2] = {1, 2};
    CHECK_RC(skl_bind_set_order(lazy, 1, &v0, off_bad, bones), SKL_ERR_OFFSETS);
    const uint32_t save = bones[0];
    bones[0] = (uint32_t)s.nb;
    CHECK_RC(skl_bind_set_order(lazy, 1, &v0, offs, bones), SKL_ERR_BONE_INDEX);
    bones[0] = save;
    CHECK_RC(skl_bind_set_order(NULL, 1, &v0, offs, bones), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_bind_set_order(lazy, 1, NULL, offs, bones), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_bind_order_needed(ctx, lazy, SKL_METHOD_DQS, s.m, s.nb, NULL, 0, &c2), SKL_OK);
    CHECK(c2 == count); /* nothing changed */
    /* a repeated bone and extra bones the bind did not keep are skipped */
    uint32_t ext[12], off_ext[2] = {0, 0};
    ext[off_ext[1]++] = (bones[0] + 1) % (uint32_t)s.nb == bones[1] ? (bones[0] + 2) % (uint32_t)s.nb
                                                                   : (bones[0] + 1) % (uint32_t)s.nb;
    for (uint32_t e = 0; e < offs[1]; e++) {
        ext[off_ext[1]++] = bones[e];
        ext[off_ext[1]++] = bones[e];
    }
    int extra_kept = 0;
    for (uint32_t e = 0; e < offs[1]; e++) extra_kept |= bones[e] == ext[0];
    if (!extra_kept) {
        CHECK_RC(skl_bind_set_order(lazy, 1, &v0, off_ext, ext), SKL_OK);
        CHECK_RC(skl_bind_order_needed(ctx, lazy, SKL_METHOD_DQS, s.m, s.nb, NULL, 0, &c2), SKL_OK);
        CHECK(c2 == count - 1);
    }
    /* the strongest-influence rule keeps no order */
    skl_bind_options o;
    memset(&o, 0, sizeof o);
    o.layout = SKL_BIND_OPTIONS_LAYOUT_2;
    o.dq_sign = SKL_DQ_SIGN_STRONGEST;
    skl_bind *strong = NULL;
    CHECK_RC(skl_bind_create(s.n, s.pos, NULL, s.off, s.ord_bone, s.ord_w, s.nb, &o, &strong), SKL_OK);
    CHECK_RC(skl_bind_set_order(strong, 1, &v0, offs, bones), SKL_ERR_OPTIONS);
    o.dq_sign = 3;
    skl_bind *none = NULL;
    CHECK_RC(skl_bind_create(s.n, s.pos, NULL, s.off, s.ord_bone, s.ord_w, s.nb, &o, &none), SKL_ERR_OPTIONS);
    skl_bind_destroy(strong);
    skl_bind_destroy(lazy);
    skl_bind_destroy(plain);
    free(need);
    free(o1);
    free(o2);
    order_skin_free(&s);
    skl_context_destroy(ctx);
}

/* skl_influences_differ: a vertex's influences read vertex by vertex (own order, zero weights kept) against the same
 * in the bulk read's form (group order, zeros dropped) are equal as sets and differ in order; a weight, a bone or
 * an influence more is found at its vertex; hostile input is refused with nothing written. */
static void test_influences_differ(void)
{
    /* v0: (2, .5) (0, .25) | v1: (1, 0) (3, 1) | v2: nothing | v3: (1, .5) (1, .5) */
    uint32_t ao[5] = {0, 2, 4, 4, 6}, ab[6] = {2, 0, 1, 3, 1, 1};
    float aw[6] = {0.5f, 0.25f, 0.0f, 1.0f, 0.5f, 0.5f};
    uint32_t bo[5] = {0, 2, 3, 3, 5}, bb[5] = {0, 2, 3, 1, 1};
    float bw[5] = {0.25f, 0.5f, 1.0f, 0.5f, 0.5f};
    size_t at = 99;
    CHECK_RC(skl_influences_differ(4, ao, ab, aw, bo, bb, bw, 4, 0, &at), SKL_OK);
    CHECK(at == 4);
    CHECK_RC(skl_influences_differ(4, ao, ab, aw, bo, bb, bw, 4, SKL_COMPARE_ORDER, &at), SKL_OK);
    CHECK(at == 0); /* v0's two bones come in the other order */
    CHECK_RC(skl_influences_differ(4, ao, ab, aw, ao, ab, aw, 4, SKL_COMPARE_ORDER, &at), SKL_OK);
    CHECK(at == 4);
    bw[2] = 0.75f; /* v1's weight */
    CHECK_RC(skl_influences_differ(4, ao, ab, aw, bo, bb, bw, 4, 0, &at), SKL_OK);
    CHECK(at == 1);
    bw[2] = 1.0f;
    bb[4] = 2; /* v3: a bone twice against two bones */
    CHECK_RC(skl_influences_differ(4, ao, ab, aw, bo, bb, bw, 4, 0, &at), SKL_OK);
    CHECK(at == 3);
    bb[4] = 1;
    aw[2] = 0.125f; /* v1 gains an influence */
    CHECK_RC(skl_influences_differ(4, ao, ab, aw, bo, bb, bw, 4, 0, &at), SKL_OK);
    CHECK(at == 1);
    aw[2] = 0.0f;

    /* many vertices: b = a with each vertex's entries reversed and its zero weights dropped */
    const size_t n = 5000, nb = 40;
    uint32_t *o1 = malloc((n + 1) * 4), *o2 = malloc((n + 1) * 4), *b1 = malloc(8 * n * 4), *b2 = malloc(8 * n * 4);
    float *w1 = malloc(8 * n * 4), *w2 = malloc(8 * n * 4);
    size_t e1 = 0, e2 = 0;
    o1[0] = o2[0] = 0;
    for (size_t v = 0; v < n; v++) {
        const size_t k = rnd() % 9;
        for (size_t j = 0; j < k; j++) {
            b1[e1 + j] = (uint32_t)((v + 5 * j) % nb);
            w1[e1 + j] = rnd() % 4 == 0 ? 0.0f : rndf(0.01f, 1.0f);
        }
        for (size_t j = k; j-- > 0;)
            if (w1[e1 + j] > 0.0f) {
                b2[e2] = b1[e1 + j];
                w2[e2++] = w1[e1 + j];
            }
        e1 += k;
        o1[v + 1] = (uint32_t)e1;
        o2[v + 1] = (uint32_t)e2;
    }
    CHECK_RC(skl_influences_differ(n, o1, b1, w1, o2, b2, w2, nb, 0, &at), SKL_OK);
    CHECK(at == n);
    size_t v = 3 * n / 4;
    while (o2[v + 1] - o2[v] < 2) v++; /* a vertex of two or more influences: their order differs */
    CHECK_RC(skl_influences_differ(n, o1, b1, w1, o2, b2, w2, nb, SKL_COMPARE_ORDER, &at), SKL_OK);
    CHECK(at <= v);
    w2[o2[v]] = nextafterf(w2[o2[v]], 2.0f); /* one ulp at vertex v */
    CHECK_RC(skl_influences_differ(n, o1, b1, w1, o2, b2, w2, nb, 0, &at), SKL_OK);
    CHECK(at == v);

    /* hostile input: an error, *out_vertex untouched */
    at = 77;
    CHECK_RC(skl_influences_differ(4, NULL, ab, aw, bo, bb, bw, 4, 0, &at), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_influences_differ(4, ao, NULL, aw, bo, bb, bw, 4, 0, &at), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_influences_differ(4, ao, ab, aw, bo, bb, bw, 4, 0, NULL), SKL_ERR_NULL_ARGUMENT);
    CHECK_RC(skl_influences_differ(4, ao, ab, aw, bo, bb, bw, 4, 2, &at), SKL_ERR_OPTIONS);
    CHECK_RC(skl_influences_differ(0, ao, ab, aw, bo, bb, bw, 4, 0, &at), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_influences_differ(4, ao, ab, aw, bo, bb, bw, 0, 0, &at), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_influences_differ((size_t)1 << 40, ao, ab, aw, bo, bb, bw, 4, 0, &at), SKL_ERR_INVALID_SIZE);
    CHECK_RC(skl_influences_differ(4, ao, ab, aw, bo, bb, bw, 3, 0, &at), SKL_ERR_BONE_INDEX);
    CHECK_RC(skl_influences_differ(4, ao, ab, (float *)((char *)aw + 2), bo, bb, bw, 4, 0, &at), SKL_ERR_ALIGNMENT);
    ao[2] = 1; /* decreasing */
    CHECK_RC(skl_influences_differ(4, ao, ab, aw, bo, bb, bw, 4, 0, &at), SKL_ERR_OFFSETS);
    ao[2] = 4;
    bo[0] = 1;
    CHECK_RC(skl_influences_differ(4, ao, ab, aw, bo, bb, bw, 4, 0, &at), SKL_ERR_OFFSETS);
    bo[0] = 0;
    bw[1] = NAN;
    CHECK_RC(skl_influences_differ(4, ao, ab, aw, bo, bb, bw, 4, 0, &at), SKL_ERR_NOT_FINITE);
    bw[1] = -0.5f;
    CHECK_RC(skl_influences_differ(4, ao, ab, aw, bo, bb, bw, 4, 0, &at), SKL_ERR_OUT_OF_RANGE);
    bw[1] = 0.5f;
    CHECK(at == 77);
    CHECK_RC(skl_influences_differ(4, ao, ab, aw, bo, bb, bw, 4, 0, &at), SKL_OK);
    CHECK(at == 4);
    free(o1);
    free(o2);
    free(b1);
    free(b2);
    free(w1);
    free(w2);
}

int main(int argc, char **argv)
{
    (void)argc;
    (void)argv;
    RUN(test_batch_bitwise_equals_single);
    RUN(test_bad_items_fail_alone);
    RUN(test_overlapping_outputs_refused);
    RUN(test_call_level_errors);
    RUN(test_pose_source_composes);
    RUN(test_hostile_pose_source);
    RUN(test_sparsify_weights);
    RUN(test_sparsify_tiles);
    RUN(test_lazy_order_bitwise);
    RUN(test_lazy_order_bitwise_blocks);
    RUN(test_lazy_order_errors);
    RUN(test_influences_differ);
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed ? 1 : 0;
}
