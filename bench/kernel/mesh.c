/* mesh.c - the benchmark's meshes and poses: a synthetic tree tube and a tiled real character. */
#define _POSIX_C_SOURCE 200809L
#include "bench.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define PI 3.14159265358979323846

double bench_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

double bench_thread_cpu(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void *bench_alloc(size_t bytes)
{
    size_t rounded = (bytes + 63u) / 64u * 64u;
    void *p = aligned_alloc(64, rounded ? rounded : 64u);
    if (!p) {
        fprintf(stderr, "bench: out of memory (%zu bytes)\n", bytes);
        exit(1);
    }
    memset(p, 0, rounded ? rounded : 64u); /* touch every page now, not inside a timed run */
    return p;
}

uint64_t bench_rand_u64(uint64_t *state)
{
    uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

double bench_rand01(uint64_t *state)
{
    return (double)(bench_rand_u64(state) >> 11) * (1.0 / 9007199254740992.0);
}

void bench_shuffle(int *v, int n, uint64_t *state)
{
    for (int i = n - 1; i > 0; i--) {
        const int j = (int)(bench_rand_u64(state) % (uint64_t)(i + 1));
        const int x = v[i];
        v[i] = v[j];
        v[j] = x;
    }
}

static void normalize3(double v[3])
{
    double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    v[0] /= len;
    v[1] /= len;
    v[2] /= len;
}

static void cross3(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

typedef struct tree_bone {
    double head[3], dir[3], u[3], v[3]; /* dir along the bone; u, v span its cross-section */
    double length, radius;
} tree_bone;

/* Squared distance from p to the segment head..head+dir*length. */
static double segment_dist2(const tree_bone *b, const double p[3])
{
    double d[3] = {p[0] - b->head[0], p[1] - b->head[1], p[2] - b->head[2]};
    double t = dot3(d, b->dir);
    if (t < 0.0)
        t = 0.0;
    if (t > b->length)
        t = b->length;
    double e[3] = {d[0] - t * b->dir[0], d[1] - t * b->dir[1], d[2] - t * b->dir[2]};
    return dot3(e, e);
}

static int mesh_alloc(bench_mesh *m, size_t n_vertices, size_t n_bones, size_t n_influences)
{
    memset(m, 0, sizeof *m);
    m->n_vertices = n_vertices;
    m->n_bones = n_bones;
    m->positions = bench_alloc(3 * n_vertices * sizeof(float));
    m->normals = bench_alloc(3 * n_vertices * sizeof(float));
    m->offsets = bench_alloc((n_vertices + 1) * sizeof(uint32_t));
    m->bones = bench_alloc(n_influences * sizeof(uint32_t));
    m->weights = bench_alloc(n_influences * sizeof(float));
    return 0;
}

void bench_mesh_free(bench_mesh *m)
{
    free(m->positions);
    free(m->normals);
    free(m->offsets);
    free(m->bones);
    free(m->weights);
    memset(m, 0, sizeof *m);
}

static void compute_extent(bench_mesh *m)
{
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (size_t i = 0; i < m->n_vertices; i++)
        for (int k = 0; k < 3; k++) {
            double x = (double)m->positions[3 * i + (size_t)k];
            lo[k] = x < lo[k] ? x : lo[k];
            hi[k] = x > hi[k] ? x : hi[k];
        }
    m->extent = 0.0;
    for (int k = 0; k < 3; k++)
        m->extent = hi[k] - lo[k] > m->extent ? hi[k] - lo[k] : m->extent;
}

/* The bones form a binary tree (bone i's parent is (i-1)/2): each child leaves its parent's tail 35 degrees off its
 * parent's direction, alternating the bending plane per level, 0.8 times as long. Each bone carries an equal share of
 * the vertices as a tube (rings x segments around). A vertex takes its 4 nearest bones by jittered distance, so
 * vertices near joints mix parent, children and siblings, and the sets change along the tree as on a real skin. */
int bench_mesh_tree(size_t n_vertices, size_t n_bones, uint64_t seed, bench_mesh *m)
{
    enum { K = 4 };
    if (n_bones < K || n_vertices < n_bones)
        return 1;
    tree_bone *tb = calloc(n_bones, sizeof *tb);
    if (!tb)
        return 1;
    const double angle = 35.0 * PI / 180.0;
    tb[0] = (tree_bone){{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {0, 1, 0}, 1.0, 0.0};
    for (size_t i = 1; i < n_bones; i++) {
        const tree_bone *p = &tb[(i - 1) / 2];
        tree_bone *b = &tb[i];
        size_t depth = 0;
        for (size_t j = i + 1; j > 1; j >>= 1)
            depth++;
        double side = (i & 1u) ? 1.0 : -1.0;
        const double *bend = (depth & 1u) ? p->u : p->v;
        for (int k = 0; k < 3; k++) {
            b->head[k] = p->head[k] + p->length * p->dir[k];
            b->dir[k] = cos(angle) * p->dir[k] + side * sin(angle) * bend[k];
        }
        normalize3(b->dir);
        double du = dot3(p->u, b->dir); /* Gram-Schmidt the parent's u against the new direction */
        for (int k = 0; k < 3; k++)
            b->u[k] = p->u[k] - du * b->dir[k];
        normalize3(b->u);
        cross3(b->dir, b->u, b->v);
        b->length = 0.8 * p->length;
    }
    for (size_t i = 0; i < n_bones; i++)
        tb[i].radius = 0.15 * tb[i].length;

    mesh_alloc(m, n_vertices, n_bones, K * n_vertices);
    snprintf(m->name, sizeof m->name, "tree");
    snprintf(m->description, sizeof m->description,
             "synthetic tube along a branching %zu-bone tree, 4 nearest bones a vertex (jittered)", n_bones);
    uint64_t rng = seed;
    double *d2 = malloc(n_bones * sizeof *d2);
    if (!d2) {
        free(tb);
        return 1;
    }
    for (size_t b = 0, v0 = 0; b < n_bones; b++) {
        size_t count = n_vertices / n_bones + (b < n_vertices % n_bones ? 1u : 0u);
        size_t around = (size_t)ceil(sqrt((double)count));
        size_t rings = (count + around - 1) / around;
        const tree_bone *bone = &tb[b];
        for (size_t j = 0; j < count; j++) {
            size_t i = v0 + j;
            double theta = 2.0 * PI * (double)(j % around) / (double)around;
            double t = ((double)(j / around) + 0.5) / (double)rings;
            double radial[3], p[3];
            for (int k = 0; k < 3; k++) {
                radial[k] = cos(theta) * bone->u[k] + sin(theta) * bone->v[k];
                p[k] = bone->head[k] + t * bone->length * bone->dir[k] + bone->radius * radial[k];
                m->positions[3 * i + (size_t)k] = (float)p[k];
                m->normals[3 * i + (size_t)k] = (float)radial[k];
            }
            for (size_t c = 0; c < n_bones; c++)
                d2[c] = segment_dist2(&tb[c], p) * (1.0 + 0.3 * bench_rand01(&rng));
            size_t best[K];
            for (int k = 0; k < K; k++) { /* partial selection: the K smallest jittered distances */
                size_t arg = 0;
                for (size_t c = 1; c < n_bones; c++)
                    if (d2[c] < d2[arg])
                        arg = c;
                best[k] = arg;
                m->weights[K * i + (size_t)k] = (float)(1.0 / (d2[arg] + 0.01 * bone->radius * bone->radius));
                d2[arg] = 1e300;
            }
            double sum = 0.0;
            for (int k = 0; k < K; k++)
                sum += (double)m->weights[K * i + (size_t)k];
            for (int k = 0; k < K; k++) {
                m->bones[K * i + (size_t)k] = (uint32_t)best[k];
                m->weights[K * i + (size_t)k] = (float)((double)m->weights[K * i + (size_t)k] / sum);
            }
            m->offsets[i + 1] = (uint32_t)(K * (i + 1));
        }
        v0 += count;
    }
    free(d2);
    free(tb);
    compute_extent(m);
    return 0;
}

static int read_exact(FILE *f, void *dst, size_t bytes)
{
    return fread(dst, 1, bytes, f) == bytes ? 0 : 1;
}

/* Copies on a square grid in the XY plane, 1.25 times the character's footprint apart; the copies share the
 * character's bones, so bone count and per-vertex influences stay as the character's. */
int bench_mesh_tiled(const char *path, size_t n_vertices, bench_mesh *m)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "bench: cannot open %s (run bench/kernel/extract_glb.py)\n", path);
        return 1;
    }
    char magic[8];
    uint32_t hdr[4];
    if (read_exact(f, magic, 8) || memcmp(magic, "SKLBENCH", 8) || read_exact(f, hdr, sizeof hdr) || hdr[0] != 1 ||
        hdr[1] == 0 || hdr[2] == 0 || hdr[3] != 4) {
        fprintf(stderr, "bench: %s is not a version-1 SKLBENCH file\n", path);
        fclose(f);
        return 1;
    }
    size_t n = hdr[1], nb = hdr[2], k = hdr[3];
    float *pos = malloc(3 * n * sizeof *pos), *nrm = malloc(3 * n * sizeof *nrm), *wgt = malloc(k * n * sizeof *wgt);
    uint32_t *jnt = malloc(k * n * sizeof *jnt);
    int bad = !pos || !nrm || !wgt || !jnt || read_exact(f, pos, 3 * n * sizeof *pos) ||
              read_exact(f, nrm, 3 * n * sizeof *nrm) || read_exact(f, jnt, k * n * sizeof *jnt) ||
              read_exact(f, wgt, k * n * sizeof *wgt);
    fclose(f);
    for (size_t i = 0; !bad && i < k * n; i++)
        bad = jnt[i] >= nb;
    if (bad) {
        fprintf(stderr, "bench: %s is truncated or names a bone out of range\n", path);
        free(pos), free(nrm), free(wgt), free(jnt);
        return 1;
    }
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (size_t i = 0; i < n; i++)
        for (int c = 0; c < 3; c++) {
            double x = (double)pos[3 * i + (size_t)c];
            lo[c] = x < lo[c] ? x : lo[c];
            hi[c] = x > hi[c] ? x : hi[c];
        }
    size_t copies = (n_vertices + n - 1) / n;
    size_t cols = (size_t)ceil(sqrt((double)copies));
    mesh_alloc(m, copies * n, nb, copies * n * k);
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    snprintf(m->name, sizeof m->name, "%.*s", (int)strcspn(base, "."), base);
    snprintf(m->description, sizeof m->description, "%s: %zu vertices x %zu copies, its own %zu bones shared", base,
             n, copies, nb);
    for (size_t c = 0; c < copies; c++) {
        double off[3] = {1.25 * (hi[0] - lo[0]) * (double)(c % cols), 1.25 * (hi[1] - lo[1]) * (double)(c / cols), 0};
        for (size_t i = 0; i < n; i++) {
            size_t o = c * n + i;
            for (int a = 0; a < 3; a++) {
                m->positions[3 * o + (size_t)a] = (float)((double)pos[3 * i + (size_t)a] + off[a]);
                m->normals[3 * o + (size_t)a] = nrm[3 * i + (size_t)a];
            }
            for (size_t j = 0; j < k; j++) {
                m->bones[k * o + j] = jnt[k * i + j];
                m->weights[k * o + j] = wgt[k * i + j];
            }
            m->offsets[o + 1] = (uint32_t)(k * (o + 1));
        }
    }
    free(pos), free(nrm), free(wgt), free(jnt);
    compute_extent(m);
    return 0;
}

float *bench_poses(size_t n_bones, size_t n_poses, double extent, uint64_t seed)
{
    float *out = bench_alloc(n_poses * n_bones * 12 * sizeof(float));
    uint64_t rng = seed;
    for (size_t i = 0; i < n_poses * n_bones; i++) {
        double axis[3];
        do { /* uniform direction by rejection from the cube */
            for (int k = 0; k < 3; k++)
                axis[k] = 2.0 * bench_rand01(&rng) - 1.0;
        } while (dot3(axis, axis) > 1.0 || dot3(axis, axis) < 1e-6);
        normalize3(axis);
        double a = (bench_rand01(&rng) - 0.5) * PI; /* -90..90 degrees */
        double c = cos(a), s = sin(a), x = axis[0], y = axis[1], z = axis[2];
        double r[9] = {c + x * x * (1 - c),     x * y * (1 - c) - z * s, x * z * (1 - c) + y * s,
                       y * x * (1 - c) + z * s, c + y * y * (1 - c),     y * z * (1 - c) - x * s,
                       z * x * (1 - c) - y * s, z * y * (1 - c) + x * s, c + z * z * (1 - c)};
        float *mtx = out + 12 * i;
        for (int row = 0; row < 3; row++) {
            for (int col = 0; col < 3; col++)
                mtx[4 * row + col] = (float)r[3 * row + col];
            mtx[4 * row + 3] = (float)((bench_rand01(&rng) - 0.5) * 0.2 * extent);
        }
    }
    return out;
}

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return (x > y) - (x < y);
}

/* A vertex's set of bones with nonzero weight, sorted, packed 16 bits a bone (sets of up to 4 bones < 65536;
 * larger sets keep their 4 smallest bones, enough for counting). */
static uint64_t set_key(const bench_mesh *m, size_t i, uint32_t *bones, size_t *count)
{
    size_t n = 0;
    for (uint32_t j = m->offsets[i]; j < m->offsets[i + 1] && n < 64; j++) {
        if (m->weights[j] <= 0.0f)
            continue;
        size_t k = n++;
        for (; k > 0 && bones[k - 1] > m->bones[j]; k--) /* insertion sort, dropping duplicates below */
            bones[k] = bones[k - 1];
        bones[k] = m->bones[j];
    }
    size_t u = 0;
    for (size_t k = 0; k < n; k++)
        if (u == 0 || bones[u - 1] != bones[k])
            bones[u++] = bones[k];
    *count = u;
    uint64_t key = 0;
    for (size_t k = 0; k < u && k < 4; k++)
        key = key << 16 | (bones[k] & 0xFFFFu);
    return key << 3 | (u < 7 ? u : 7); /* the count keeps {0} apart from {} */
}

bench_set_stats bench_mesh_set_stats(const bench_mesh *m)
{
    bench_set_stats st = {0, 0.0, 0.0, 0.0};
    uint64_t *keys = malloc(m->n_vertices * sizeof *keys);
    if (!keys)
        return st;
    uint32_t prev[64], cur[64];
    size_t n_prev = 0, n_cur = 0, same = 0, shared = 0, total = 0;
    for (size_t i = 0; i < m->n_vertices; i++) {
        keys[i] = set_key(m, i, cur, &n_cur);
        total += n_cur;
        if (i > 0) {
            same += keys[i] == keys[i - 1];
            for (size_t a = 0, b = 0; a < n_cur && b < n_prev;) { /* both sorted: count the common bones */
                if (cur[a] == prev[b])
                    shared++, a++, b++;
                else if (cur[a] < prev[b])
                    a++;
                else
                    b++;
            }
        }
        memcpy(prev, cur, n_cur * sizeof *cur);
        n_prev = n_cur;
    }
    qsort(keys, m->n_vertices, sizeof *keys, cmp_u64);
    for (size_t i = 0; i < m->n_vertices; i++)
        st.distinct_sets += i == 0 || keys[i] != keys[i - 1];
    free(keys);
    st.same_as_previous = m->n_vertices > 1 ? (double)same / (double)(m->n_vertices - 1) : 0.0;
    st.shared_bones = m->n_vertices > 1 ? (double)shared / (double)(m->n_vertices - 1) : 0.0;
    st.mean_influences = (double)total / (double)m->n_vertices;
    return st;
}
