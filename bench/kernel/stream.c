/* stream.c - the streaming reference: the fastest plain loop that moves the bytes one deform must move.
 *
 * A deform reads its bind and the matrices and writes the outputs, in one pass; no kernel can beat memory doing just
 * that. So the reference is one pass too: each thread takes an equal slice of the input and of the output and walks
 * both together, reading each input line once (summed into registers, so the loads stay) and writing each output line
 * once (the running sums, so the stores depend on the loads), the reads spread evenly between the writes as a
 * kernel's are. Two variants: plain stores, and non-temporal stores (which skip reading the output lines into the
 * cache first); the benchmark times both and takes the faster as the limit. The loops use 32-byte AVX2 loads and
 * stores where the CPU has them, 8-byte words elsewhere. The pool is persistent (like the library's) so thread
 * start-up is not timed. */
#define _POSIX_C_SOURCE 200809L
#include "bench.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define STREAM_X86 1
#endif

#define LINE 64u

struct bench_stream {
    unsigned n_threads;
    unsigned char *src; /* read_bytes, rounded up to whole lines */
    unsigned char *dst; /* write_bytes, rounded up to whole lines */
    size_t read_lines, write_lines;
    int nontemporal; /* the variant of the current run */
    int avx2;
    pthread_t *threads;
    pthread_barrier_t start, done;
    int quit;
    uint64_t sink[64]; /* one slot a thread, 8 apart */
};

typedef struct worker_arg {
    bench_stream *s;
    unsigned index;
} worker_arg;

static worker_arg g_args[256];

/* Line range [*l0, *l1) of thread i of n over `lines`. */
static void slice(size_t lines, unsigned n, unsigned i, size_t *l0, size_t *l1)
{
    *l0 = lines * i / n;
    *l1 = lines * (i + 1) / n;
}

#ifdef STREAM_X86
/* One pass over in[0..n_in) lines and out[0..n_out) lines: before each output line, the input lines due by then
 * (Bresenham: n_in / n_out each, one more where the remainder says). */
__attribute__((target("avx2"))) static uint64_t pass_avx2(const unsigned char *in, size_t n_in, unsigned char *out,
                                                          size_t n_out, int nt)
{
    __m256i a0 = _mm256_setzero_si256(), a1 = a0;
    const size_t q = n_in / n_out, rem = n_in % n_out;
    size_t err = 0, r = 0;
    for (size_t w = 0; w < n_out; w++) {
        size_t take = q;
        err += rem;
        if (err >= n_out) err -= n_out, take++;
        for (size_t e = 0; e < take; e++, r++) {
            const __m256i *p = (const __m256i *)(const void *)(in + LINE * r);
            a0 = _mm256_add_epi64(a0, _mm256_load_si256(p));
            a1 = _mm256_xor_si256(a1, _mm256_load_si256(p + 1));
        }
        __m256i *o = (__m256i *)(void *)(out + LINE * w);
        if (nt) {
            _mm256_stream_si256(o, a0);
            _mm256_stream_si256(o + 1, a1);
        } else {
            _mm256_store_si256(o, a0);
            _mm256_store_si256(o + 1, a1);
        }
    }
    if (nt) _mm_sfence();
    a0 = _mm256_add_epi64(a0, a1);
    return (uint64_t)_mm256_extract_epi64(a0, 0) + (uint64_t)_mm256_extract_epi64(a0, 3);
}
#endif

/* The same with 8-byte words (no non-temporal variant: plain C has no such store). */
static uint64_t pass_plain(const unsigned char *in, size_t n_in, unsigned char *out, size_t n_out)
{
    uint64_t a[8] = {0};
    const size_t q = n_in / n_out, rem = n_in % n_out;
    size_t err = 0, r = 0;
    for (size_t w = 0; w < n_out; w++) {
        size_t take = q;
        err += rem;
        if (err >= n_out) err -= n_out, take++;
        for (size_t e = 0; e < take; e++, r++) {
            uint64_t v[8];
            memcpy(v, in + LINE * r, sizeof v);
            for (int k = 0; k < 8; k++) a[k] += v[k];
        }
        memcpy(out + LINE * w, a, sizeof a);
    }
    return a[0] + a[7];
}

static void stream_slice(bench_stream *s, unsigned i)
{
    size_t i0, i1, o0, o1;
    slice(s->read_lines, s->n_threads, i, &i0, &i1);
    slice(s->write_lines, s->n_threads, i, &o0, &o1);
    if (o1 == o0) return;
    const unsigned char *in = s->src + LINE * i0;
    unsigned char *out = s->dst + LINE * o0;
    uint64_t sum;
#ifdef STREAM_X86
    if (s->avx2) sum = pass_avx2(in, i1 - i0, out, o1 - o0, s->nontemporal);
    else
#endif
        sum = pass_plain(in, i1 - i0, out, o1 - o0);
    s->sink[(i * 8u) % 64u] += sum;
}

static void *worker(void *arg)
{
    worker_arg *a = arg;
    for (;;) {
        pthread_barrier_wait(&a->s->start);
        if (a->s->quit)
            return NULL;
        stream_slice(a->s, a->index);
        pthread_barrier_wait(&a->s->done);
    }
}

bench_stream *bench_stream_create(unsigned n_threads, size_t read_bytes, size_t write_bytes)
{
    if (n_threads < 1 || n_threads > 256 || write_bytes == 0)
        return NULL;
    bench_stream *s = calloc(1, sizeof *s);
    if (!s)
        return NULL;
    s->n_threads = n_threads;
    s->read_lines = (read_bytes + LINE - 1) / LINE;
    s->write_lines = (write_bytes + LINE - 1) / LINE;
    s->src = bench_alloc(LINE * s->read_lines);
    s->dst = bench_alloc(LINE * s->write_lines);
    for (size_t i = 0; i < LINE * s->read_lines; i += 4096)
        s->src[i] = (unsigned char)(i >> 12);
#ifdef STREAM_X86
    __builtin_cpu_init();
    s->avx2 = __builtin_cpu_supports("avx2");
#endif
    s->threads = calloc(n_threads, sizeof *s->threads);
    pthread_barrier_init(&s->start, NULL, n_threads);
    pthread_barrier_init(&s->done, NULL, n_threads);
    for (unsigned i = 1; i < n_threads; i++) { /* the caller's thread is worker 0 */
        g_args[i] = (worker_arg){s, i};
        if (pthread_create(&s->threads[i], NULL, worker, &g_args[i]) != 0) {
            fprintf(stderr, "bench: pthread_create failed\n");
            exit(1);
        }
    }
    return s;
}

int bench_stream_has_nontemporal(const bench_stream *s)
{
    return s->avx2;
}

void bench_stream_run(bench_stream *s, int nontemporal)
{
    s->nontemporal = nontemporal && s->avx2;
    if (s->n_threads > 1)
        pthread_barrier_wait(&s->start);
    stream_slice(s, 0);
    if (s->n_threads > 1)
        pthread_barrier_wait(&s->done);
}

void bench_stream_destroy(bench_stream *s)
{
    if (!s)
        return;
    s->quit = 1;
    if (s->n_threads > 1) {
        pthread_barrier_wait(&s->start);
        for (unsigned i = 1; i < s->n_threads; i++)
            pthread_join(s->threads[i], NULL);
    }
    pthread_barrier_destroy(&s->start);
    pthread_barrier_destroy(&s->done);
    free(s->threads);
    free(s->src);
    free(s->dst);
    free(s);
}
