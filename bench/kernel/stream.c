/* stream.c - the streaming reference: move the bytes one deform must move, with plain copies, on n threads.
 *
 * A deform reads its bind and the matrices and writes the outputs; no kernel can beat memory doing just that. Here
 * each thread takes an equal slice: memcpy for the part that is both read and written, a read loop for the rest.
 * The pool is persistent (like the library's) so thread start-up is not timed. */
#define _POSIX_C_SOURCE 200809L
#include "bench.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct bench_stream {
    unsigned n_threads;
    unsigned char *src; /* read_bytes */
    unsigned char *dst; /* write_bytes */
    size_t read_bytes, write_bytes;
    pthread_t *threads;
    pthread_barrier_t start, done;
    int quit;
    uint64_t sink[64]; /* one slot a thread, 8 apart: keeps the read loop from being optimised away */
};

typedef struct worker_arg {
    bench_stream *s;
    unsigned index;
} worker_arg;

static worker_arg g_args[256];

static size_t slice(size_t total, unsigned n, unsigned i)
{
    return total / n * i & ~(size_t)63; /* cache-line aligned slice starts; the last slice takes the remainder */
}

static void stream_slice(bench_stream *s, unsigned i)
{
    unsigned n = s->n_threads;
    size_t both = s->read_bytes < s->write_bytes ? s->read_bytes : s->write_bytes;
    size_t c0 = slice(both, n, i), c1 = i + 1 == n ? both : slice(both, n, i + 1);
    memcpy(s->dst + c0, s->src + c0, c1 - c0);
    if (s->write_bytes > both) { /* more written than read: the rest is a plain fill */
        size_t w = s->write_bytes - both;
        size_t w0 = slice(w, n, i), w1 = i + 1 == n ? w : slice(w, n, i + 1);
        memset(s->dst + both + w0, (int)i, w1 - w0);
    }
    size_t r = s->read_bytes - both; /* more read than written: a read loop over the rest */
    size_t r0 = slice(r, n, i) & ~(size_t)7, r1 = i + 1 == n ? r : slice(r, n, i + 1);
    const unsigned char *p = s->src + both;
    uint64_t a0 = 0, a1 = 0, a2 = 0, a3 = 0;
    size_t j = r0;
    for (; j + 32 <= r1; j += 32) {
        uint64_t w[4];
        memcpy(w, p + j, sizeof w);
        a0 += w[0];
        a1 ^= w[1];
        a2 += w[2];
        a3 ^= w[3];
    }
    for (; j < r1; j++)
        a0 += p[j];
    s->sink[(i * 8u) % 64u] += a0 + a1 + a2 + a3;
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
    if (n_threads < 1 || n_threads > 256)
        return NULL;
    bench_stream *s = calloc(1, sizeof *s);
    if (!s)
        return NULL;
    s->n_threads = n_threads;
    s->read_bytes = read_bytes;
    s->write_bytes = write_bytes;
    s->src = bench_alloc(read_bytes);
    s->dst = bench_alloc(write_bytes);
    for (size_t i = 0; i < read_bytes; i += 4096)
        s->src[i] = (unsigned char)(i >> 12);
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

void bench_stream_run(bench_stream *s)
{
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
