/* fuzz_skinlab.c - libFuzzer target: decodes the input bytes into a skin, options, a pose and a method, then
 * binds and deforms. Aborts if an SKL_OK result holds a non-finite value, or if a failed call wrote output. */
#include "skinlab.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct reader {
    const uint8_t *p;
    size_t n;
} reader;

static uint8_t u8(reader *r)
{
    if (r->n == 0) return 0;
    r->n--;
    return *r->p++;
}

/* A float: raw bits (NaN, inf, huge, denormal all reachable) or a small "nice" value, as the mode byte says. */
static float f32(reader *r, uint8_t mode)
{
    if (mode & 1) {
        uint32_t bits = 0;
        for (int i = 0; i < 4; i++) bits = bits << 8 | u8(r);
        float f;
        memcpy(&f, &bits, sizeof f);
        return f;
    }
    int8_t b = (int8_t)u8(r);
    return (float)b / 32.0f;
}

static skl_context *g_ctx[2];

/* SKINLAB_FUZZ_STATS=1: print at exit how often each result came back, to see the fuzzer reaches deform. */
static unsigned long g_bind_rc[SKL_RESULT_COUNT_ + 1], g_deform_rc[SKL_RESULT_COUNT_ + 1];
static void print_stats(void)
{
    fprintf(stderr, "result  bind  deform\n");
    for (int i = 0; i <= SKL_RESULT_COUNT_; i++)
        if (g_bind_rc[i] || g_deform_rc[i])
            fprintf(stderr, "%6d %6lu %6lu  %s\n", i, g_bind_rc[i], g_deform_rc[i], skl_result_string(i));
}
static void count(unsigned long *t, int32_t rc)
{
    t[rc >= 0 && rc < SKL_RESULT_COUNT_ ? rc : SKL_RESULT_COUNT_]++;
}

/* The Armature modifier's stack around a bind (stack.c): a fuzzed mask, mix, first input and space; a result must be
 * finite, an error must leave every output as it was. */
static void stack_calls(reader *r, const skl_bind *b, int method, const float *mats, size_t n_bones,
                        const float *pos, const float *space, size_t n, int ctx_i)
{
    const uint8_t how = u8(r), mode = u8(r);
    float *mask = malloc(n * sizeof(float)), *out[4];
    for (int i = 0; i < 4; i++) out[i] = malloc(3 * n * sizeof(float));
    if (!mask || !out[0] || !out[1] || !out[2] || !out[3]) abort();
    for (size_t v = 0; v < n; v++) mask[v] = (mode & 1) ? f32(r, mode) : (float)u8(r) / 255.0f;
    skl_stack st;
    memset(&st, 0, sizeof st);
    st.mask = (how & 1) ? mask : NULL;
    st.to_mesh = (how & 2) ? space : NULL;
    st.mix = (how >> 2) % 4u; /* 3 is no mix */
    st.first = (how & 0x10) ? pos : NULL;
    st.reserved = (how & 0x80) && (mode & 0x80);
    for (int pass = 0; pass < 2; pass++) {
        for (int i = 0; i < 4; i++) memset(out[i], 0x5A, 3 * n * sizeof(float));
        int32_t rc;
        if (pass == 0) {
            rc = skl_deform_affine(g_ctx[ctx_i], b, method, mats, n_bones, &st, out[0], out[1], out[2], out[3], n);
        } else {
            st.input = (how & 0x20) ? pos : NULL;
            rc = skl_deform_stack(g_ctx[ctx_i], b, method, mats, n_bones, &st, out[0], n);
        }
        const int outs = pass == 0 ? 4 : 1;
        for (int i = 0; i < outs; i++)
            for (size_t k = 0; k < 3 * n; k++) {
                if (rc == SKL_OK && !isfinite(out[i][k])) abort();
                uint32_t bits;
                memcpy(&bits, out[i] + k, sizeof bits);
                if (rc != SKL_OK && bits != 0x5A5A5A5Au) abort();
            }
    }
    free(mask);
    for (int i = 0; i < 4; i++) free(out[i]);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!g_ctx[0]) {
        if (skl_context_create(1, SKL_CONTEXT_FORCE_SCALAR, &g_ctx[0]) != SKL_OK) abort();
        if (skl_context_create(3, 0, &g_ctx[1]) != SKL_OK) abort();
        if (getenv("SKINLAB_FUZZ_STATS")) atexit(print_stats);
    }
    reader r = {data, size};
    const size_t n = 1 + u8(&r) % 200u, n_bones = 1 + u8(&r) % 9u;
    const uint8_t flags = u8(&r), mode = u8(&r);
    /* flags bit 5: BLEND (bit 0: per-vertex factors), bit 6: COR (centres from fuzzed triangles) */
    const int method = (flags & 0x40)   ? SKL_METHOD_COR
                       : (flags & 0x20) ? SKL_METHOD_BLEND
                       : (flags & 2)    ? SKL_METHOD_DQS
                                        : SKL_METHOD_LBS;
    const int with_normals = (flags & 4) != 0, with_rest = (flags & 8) != 0, ctx_i = (flags >> 4) & 1;

    float *pos = malloc(3 * n * sizeof(float)), *nrm = malloc(3 * n * sizeof(float));
    uint32_t *off = malloc((n + 1) * sizeof(uint32_t));
    uint32_t *bone = malloc(8 * n * sizeof(uint32_t));
    float *w = malloc(8 * n * sizeof(float)), *rest = malloc(12 * n_bones * sizeof(float));
    float *mats = malloc(12 * n_bones * sizeof(float));
    float *op = malloc(3 * n * sizeof(float)), *on = malloc(3 * n * sizeof(float));
    float *blend = malloc(n * sizeof(float));
    uint32_t *tri = malloc(3 * 64 * sizeof(uint32_t));
    if (!pos || !nrm || !off || !bone || !w || !rest || !mats || !op || !on || !blend || !tri) abort();

    for (size_t i = 0; i < 3 * n; i++) pos[i] = f32(&r, (uint8_t)(mode >> 1));
    for (size_t i = 0; i < 3 * n; i++) nrm[i] = f32(&r, (uint8_t)(mode >> 2));
    uint32_t k = 0;
    off[0] = 0;
    for (size_t v = 0; v < n; v++) {
        uint8_t c = u8(&r);
        uint32_t cnt = c % 9u;
        for (uint32_t j = 0; j < cnt; j++) {
            uint8_t bi = u8(&r);
            bone[k] = (mode & 0x80) ? bi : bi % (uint32_t)n_bones; /* out-of-range indices now and then */
            w[k] = f32(&r, (uint8_t)(mode >> 3));
            if (!(mode & 0x40) && !(w[k] >= 0.0f)) w[k] = -w[k]; /* mostly valid weights */
            k++;
        }
        off[v + 1] = (c & 0x80 && (mode & 0x20)) ? k - (k > 0) : k; /* now and then a decreasing offset */
    }
    for (size_t i = 0; i < 12 * n_bones; i++) rest[i] = f32(&r, (uint8_t)(mode >> 4));
    for (size_t i = 0; i < 12 * n_bones; i++) mats[i] = f32(&r, (uint8_t)(mode >> 5));
    if (!(mode & 0x10))
        for (size_t i = 0; i < n_bones; i++) { /* keep rest matrices invertible most of the time */
            rest[12 * i] += 2.0f;
            rest[12 * i + 5] += 2.0f;
            rest[12 * i + 10] += 2.0f;
        }

    skl_bind_options opt;
    memset(&opt, 0, sizeof opt);
    opt.max_influences = u8(&r) % 6u;
    opt.bone_rest = with_rest ? rest : NULL;
    if (flags & 2) { /* either DQS sign rule (layout 0 and NULL options take Blender's) */
        opt.layout = SKL_BIND_OPTIONS_LAYOUT_2;
        opt.dq_sign = (flags >> 2) & 1u;
    }
    if (method == SKL_METHOD_BLEND) {
        opt.layout = SKL_BIND_OPTIONS_LAYOUT_2;
        for (size_t v = 0; v < n; v++) blend[v] = (mode & 1) ? f32(&r, mode) : (float)u8(&r) / 255.0f;
        opt.blend_weights = (flags & 1) ? blend : NULL;
        opt.blend_factor = (float)u8(&r) / 255.0f;
    }
    skl_bind *b = NULL;
    int32_t rc = skl_bind_create(n, pos, nrm, off, bone, w, n_bones, &opt, &b);
    if ((rc == SKL_OK) != (b != NULL)) abort();
    count(g_bind_rc, rc);
    if (rc == SKL_OK) {
        memset(op, 0x5A, 3 * n * sizeof(float));
        memset(on, 0x5A, 3 * n * sizeof(float));
        if (method == SKL_METHOD_COR && (flags & 1) == 0) {
            /* indices up to n + 1: out of range now and then; repeated corners too */
            const size_t n_tri = u8(&r) % 64u;
            for (size_t i = 0; i < 3 * n_tri; i++) tri[i] = u8(&r) % (uint32_t)(n + 2);
            const int32_t crc = skl_bind_compute_cor(g_ctx[ctx_i], b, n_tri, tri, 0.0f, 0.0f);
            if ((crc == SKL_OK) != (skl_bind_has_centers(b) == 1)) abort();
            if (crc == SKL_OK) {
                if (skl_bind_get_centers(b, op, n) != SKL_OK) abort();
                for (size_t i = 0; i < 3 * n; i++)
                    if (!isfinite(op[i])) abort();
                memset(op, 0x5A, 3 * n * sizeof(float));
            }
        }
        rc = skl_deform(g_ctx[ctx_i], b, method, mats, n_bones, op, with_normals ? on : NULL, n);
        count(g_deform_rc, rc);
        if (rc == SKL_OK) {
            for (size_t i = 0; i < 3 * n; i++) {
                if (!isfinite(op[i])) abort();
                if (with_normals && !isfinite(on[i])) abort();
                if (with_normals && fabsf(on[i]) > 1.0001f) abort();
            }
        } else {
            const uint8_t *c = (const uint8_t *)op;
            for (size_t i = 0; i < 3 * n * sizeof(float); i++)
                if (c[i] != 0x5A) abort();
        }
        stack_calls(&r, b, method, mats, n_bones, pos, rest, n, ctx_i);
        skl_bind_destroy(b);
    }
    free(pos);
    free(nrm);
    free(off);
    free(bone);
    free(w);
    free(rest);
    free(mats);
    free(op);
    free(on);
    free(blend);
    free(tri);
    return 0;
}
