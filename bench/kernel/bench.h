/* bench.h - shared pieces of the kernel benchmark (bench/kernel/): meshes, poses, the streaming reference, checks. */
#ifndef SKL_BENCH_H
#define SKL_BENCH_H

#include <stddef.h>
#include <stdint.h>

/* A skin in the shape skl_bind_create() takes, plus what the benchmark reports about it. */
typedef struct bench_mesh {
    char name[32];         /* short id used in the JSON ("tree", "cesiumman") */
    char description[160]; /* one line for the tables */
    size_t n_vertices;
    size_t n_bones;
    float *positions; /* 3 n */
    float *normals;   /* 3 n, unit */
    uint32_t *offsets; /* n + 1 */
    uint32_t *bones;   /* offsets[n] */
    float *weights;    /* offsets[n] */
    double extent;     /* largest bounding-box side, for tolerances and pose translations */
} bench_mesh;

/* Synthetic: a tube swept along a branching 64-bone tree; each vertex weighted to its 4 nearest bones (jittered). */
int bench_mesh_tree(size_t n_vertices, size_t n_bones, uint64_t seed, bench_mesh *out);
/* A character read from extract_glb.py's file, tiled (copies offset in space, same bones) up to >= n_vertices. */
int bench_mesh_tiled(const char *path, size_t n_vertices, bench_mesh *out);
void bench_mesh_free(bench_mesh *mesh);

/* How the influence sets vary (nonzero weights only): a real skin has many distinct sets that change gradually. */
typedef struct bench_set_stats {
    size_t distinct_sets;     /* distinct bone sets over all vertices */
    double same_as_previous;  /* fraction of vertices whose set equals the previous vertex's */
    double shared_bones;      /* mean number of bones a vertex shares with the previous vertex */
    double mean_influences;   /* nonzero weights a vertex */
} bench_set_stats;
bench_set_stats bench_mesh_set_stats(const bench_mesh *mesh);

/* n_poses x n_bones x 12 floats of rigid bone matrices: random rotations (up to 90 degrees about a random axis) and
 * translations (up to 10% of the extent), from a fixed seed. Caller frees. */
float *bench_poses(size_t n_bones, size_t n_poses, double extent, uint64_t seed);

/* Streaming reference: a pool of n_threads threads that together read `read_bytes` and write `write_bytes` in one
 * pass (each thread its slice of both, the reads spread between the writes), so one call moves what one deform must
 * move. nontemporal: the stores bypass the cache (where the CPU has AVX2; else plain stores). */
typedef struct bench_stream bench_stream;
bench_stream *bench_stream_create(unsigned n_threads, size_t read_bytes, size_t write_bytes);
int bench_stream_has_nontemporal(const bench_stream *s);
void bench_stream_run(bench_stream *s, int nontemporal);
void bench_stream_destroy(bench_stream *s);

/* Reference results in double for a sample of vertices; largest errors against the kernel's output. */
typedef struct bench_check {
    size_t checked;         /* vertices compared */
    double max_pos_error;   /* absolute, mesh units */
    double max_normal_error; /* absolute, on unit vectors; 0 when normals were not compared */
} bench_check;
/* method: SKL_METHOD_LBS or SKL_METHOD_DQS; normals may be NULL. DQS skips vertices whose bone quaternions do not
 * lie clearly in one hemisphere (where the sign choice, and so the answer, depends on the convention). */
bench_check bench_check_deform(const bench_mesh *mesh, int method, const float *matrices, const float *positions,
                               const float *normals, size_t n_samples);

/* The CPU's model name and its SIMD flags that matter to the kernels, as /proc/cpuinfo lists them ("unknown" and
 * "" elsewhere). */
void bench_cpu_model(char *out, size_t size);
void bench_cpu_flags(char *out, size_t size);

double bench_now(void); /* seconds, monotonic */
/* CPU seconds of the calling thread: where the timed work runs on that thread alone (1-thread contexts, the 1-thread
 * stream), time the machine gave to other processes is not counted. */
double bench_thread_cpu(void);
void *bench_alloc(size_t bytes); /* 64-byte aligned, zeroed (pages touched); exits on failure */

/* splitmix64: small, fixed-seed, reproducible everywhere. */
uint64_t bench_rand_u64(uint64_t *state);
double bench_rand01(uint64_t *state); /* [0, 1) */
/* Fisher-Yates: a new order of v[0..n) from the generator (the benchmark shuffles its cases every round, so no case
 * always follows the same neighbour). */
void bench_shuffle(int *v, int n, uint64_t *state);

/* util.c. The median of v[0..n) (v is sorted in place); *min gets the smallest when min is not NULL. */
double bench_median_min(double *v, int n, double *min);
void bench_sort(double *v, int n); /* ascending, in place */
/* A --threads list such as "1,2" into threads[0..max): returns how many; exits 2 (naming prog) on a bad list. */
int bench_parse_threads(const char *prog, const char *s, unsigned *threads, int max);
/* A library call that failed: its message and code on stderr, then exit 1. */
void bench_die_skl(const char *prog, const char *what, int32_t rc);

#endif
