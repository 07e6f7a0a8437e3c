/* platform.h - what differs between Linux, macOS and Windows, x86-64 and arm64, in one place: threads and locks,
 * 64-byte aligned memory, the CPU count, and which instruction set's kernels a build compiles.
 *
 * Windows gets its own threads and locks (platform.c), so the DLL imports only system DLLs and no runtime DLL ships
 * beside it. No OS header is included here: the kernels never see <windows.h> and its macros. */
#ifndef SKINLAB_PLATFORM_H
#define SKINLAB_PLATFORM_H

#include <stddef.h>
#include <stdint.h>

/* The instruction set this file is compiled for. x86-64 builds carry the AVX2 and AVX-512 kernels (chosen at run
 * time by CPUID); an x86-only source file wraps its body in #if SKL_X86_64 so that every file of csrc/src builds on
 * every target. */
#if defined(__x86_64__) || defined(_M_X64)
#define SKL_X86_64 1
#else
#define SKL_X86_64 0
#endif
#if defined(__aarch64__) || defined(_M_ARM64)
#define SKL_ARM64 1
#else
#define SKL_ARM64 0
#endif

#if defined(_WIN32)
/* The same size and alignment as SRWLOCK and CONDITION_VARIABLE (one pointer each: checked in platform.c). */
typedef struct skl_mutex { void *opaque; } skl_mutex;
typedef struct skl_cond { void *opaque; } skl_cond;
typedef void *skl_thread; /* a HANDLE */
#else
#include <pthread.h>
typedef pthread_mutex_t skl_mutex;
typedef pthread_cond_t skl_cond;
typedef pthread_t skl_thread;
#endif

/* Each init returns 0 on success. trylock returns 1 when it took the lock, 0 when another thread holds it. */
int skl_mutex_init(skl_mutex *m);
void skl_mutex_destroy(skl_mutex *m);
void skl_mutex_lock(skl_mutex *m);
int skl_mutex_trylock(skl_mutex *m);
void skl_mutex_unlock(skl_mutex *m);
int skl_cond_init(skl_cond *c);
void skl_cond_destroy(skl_cond *c);
void skl_cond_wait(skl_cond *c, skl_mutex *m);
void skl_cond_signal(skl_cond *c);
void skl_cond_broadcast(skl_cond *c);

/* Starts fn(arg) on a new thread; 0 on success. skl_thread_join waits for it and releases it. */
int skl_thread_start(skl_thread *t, void (*fn)(void *), void *arg);
void skl_thread_join(skl_thread t);

/* What the CPU and the OS support, from CPUID and XGETBV (0 on any CPU but x86-64): AVX2 with FMA; AVX-512 F, DQ,
 * VL and BW (skl_cpu_has_avx512 implies skl_cpu_has_avx2). */
int skl_cpu_has_avx2(void);
int skl_cpu_has_avx512(void);

/* Logical CPUs this process may run on now (at least 1). */
uint32_t skl_cpu_count(void);

/* 64-byte aligned memory, released only by skl_aligned_free. One implementation on every OS (Windows has no
 * aligned_alloc whose memory free() takes): the block starts past a header, so a plain free() of it is an invalid
 * free that ASan and valgrind report on Linux, and a mismatch cannot wait for a Windows user to find it. */
void *skl_aligned_alloc(size_t bytes);
void skl_aligned_free(void *p);

/* A hint that [p, p + bytes) is large and about to be filled: on Linux its whole 2 MB pages become transparent huge
 * pages (madvise MADV_HUGEPAGE, for the kernels that have them in "madvise" mode), so filling it takes one page fault
 * a 2 MB instead of one a 4 KB (a bind of 1M vertices writes about 60 MB). Elsewhere, and for small blocks, nothing. */
void skl_hint_huge_pages(void *p, size_t bytes);

#endif
