/* pool.c - the context's persistent worker pool. Workers sleep on a condition variable between calls; a call
 * hands out chunk ranges through an atomic counter, and the calling thread works too. Which thread runs a chunk
 * never changes how its vertices are computed, so results do not depend on the thread count. */
#include "internal.h"

#include <stdlib.h>

/* Takes chunk ranges until none are left. */
static void drain(skl_pool *pool)
{
    const size_t n = pool->n_chunks, task = pool->task;
    for (;;) {
        size_t c0 = atomic_fetch_add_explicit(&pool->next_chunk, task, memory_order_relaxed);
        if (c0 >= n) break;
        size_t c1 = c0 + task < n ? c0 + task : n;
        pool->fn(pool->args, c0, c1);
    }
}

static void worker_main(void *arg)
{
    skl_pool *pool = arg;
    uint64_t seen = 0;
    skl_mutex_lock(&pool->mutex);
    for (;;) {
        while (!pool->stop && pool->generation == seen) skl_cond_wait(&pool->work_cv, &pool->mutex);
        if (pool->stop) break;
        seen = pool->generation;
        /* Woken after the caller closed the call (it ran out of chunks first): nothing to do, and the job's
         * arguments may be gone already. */
        if (!pool->open) continue;
        pool->joined++;
        skl_mutex_unlock(&pool->mutex);
        drain(pool);
        skl_mutex_lock(&pool->mutex);
        if (--pool->joined == 0) skl_cond_signal(&pool->done_cv);
    }
    skl_mutex_unlock(&pool->mutex);
}

int32_t skl_pool_start(skl_pool *pool, uint32_t n_threads)
{
    pool->n_threads = n_threads;
    pool->n_workers = 0;
    pool->threads = NULL;
    pool->generation = 0;
    pool->joined = 0;
    pool->open = 0;
    pool->stop = 0;
    pool->fn = NULL;
    pool->args = NULL;
    pool->n_chunks = 0;
    atomic_init(&pool->next_chunk, 0);
    if (skl_mutex_init(&pool->mutex) != 0) return SKL_ERR_THREADS;
    if (skl_cond_init(&pool->work_cv) != 0) {
        skl_mutex_destroy(&pool->mutex);
        return SKL_ERR_THREADS;
    }
    if (skl_cond_init(&pool->done_cv) != 0) {
        skl_cond_destroy(&pool->work_cv);
        skl_mutex_destroy(&pool->mutex);
        return SKL_ERR_THREADS;
    }
    if (n_threads > 1) {
        pool->threads = calloc(n_threads - 1, sizeof(skl_thread));
        if (!pool->threads) {
            skl_pool_stop(pool);
            return SKL_ERR_OUT_OF_MEMORY;
        }
        for (uint32_t i = 0; i + 1 < n_threads; i++) {
            if (skl_thread_start(&pool->threads[i], worker_main, pool) != 0) {
                skl_pool_stop(pool);
                return SKL_ERR_THREADS;
            }
            pool->n_workers++;
        }
    }
    return SKL_OK;
}

void skl_pool_stop(skl_pool *pool)
{
    skl_mutex_lock(&pool->mutex);
    pool->stop = 1;
    skl_cond_broadcast(&pool->work_cv);
    skl_mutex_unlock(&pool->mutex);
    for (uint32_t i = 0; i < pool->n_workers; i++) skl_thread_join(pool->threads[i]);
    free(pool->threads);
    pool->threads = NULL;
    pool->n_workers = 0;
    skl_cond_destroy(&pool->done_cv);
    skl_cond_destroy(&pool->work_cv);
    skl_mutex_destroy(&pool->mutex);
}

void skl_pool_run(skl_pool *pool, skl_kernel_fn fn, const skl_kernel_args *args, size_t n_chunks)
{
    /* Too little work to be worth waking anyone (a wake-up costs about as much as 2k vertices): the calling
     * thread does it all, with the same per-vertex code. */
    if (pool->n_workers == 0 || n_chunks < SKL_MIN_PARALLEL_CHUNKS) {
        fn(args, 0, n_chunks);
        return;
    }
    /* Long contiguous ranges: a thread streaming its own stretch of memory keeps the prefetchers and DRAM pages
     * busy, where interleaved short tasks measured up to 2x slower once the kernels were memory-bound. A few
     * ranges a thread are left for load balancing. */
    const size_t task = n_chunks / ((size_t)SKL_TASKS_PER_THREAD * pool->n_threads);
    skl_mutex_lock(&pool->mutex);
    pool->task = task > SKL_MIN_TASK_CHUNKS ? task : SKL_MIN_TASK_CHUNKS;
    pool->fn = fn;
    pool->args = args;
    pool->n_chunks = n_chunks;
    atomic_store_explicit(&pool->next_chunk, 0, memory_order_relaxed);
    pool->joined = 0;
    pool->open = 1;
    pool->generation++;
    skl_cond_broadcast(&pool->work_cv);
    skl_mutex_unlock(&pool->mutex);
    drain(pool);
    /* Out of chunks: close the call, so that a worker not running yet (a busy machine: it may wait for a core for
     * milliseconds) does not join it, and wait only for those that joined, which may still be in their last
     * range. Which thread ran a chunk never changes its result. */
    skl_mutex_lock(&pool->mutex);
    pool->open = 0;
    while (pool->joined > 0) skl_cond_wait(&pool->done_cv, &pool->mutex);
    skl_mutex_unlock(&pool->mutex);
}
