/* platform.c - threads, locks, aligned memory and the CPU count (platform.h): Win32 on Windows (SRW locks,
 * condition variables, _beginthreadex; nothing beyond KERNEL32 and the C runtime), POSIX threads elsewhere. */
#if defined(__linux__)
#define _DEFAULT_SOURCE /* madvise and MADV_HUGEPAGE, which -D_POSIX_C_SOURCE alone hides */
#endif
#if defined(__APPLE__)
#define _DARWIN_C_SOURCE /* sysconf(_SC_NPROCESSORS_ONLN), which -D_POSIX_C_SOURCE alone hides on macOS */
#endif
#if defined(_WIN32)
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
#include <process.h>
#else
#include <unistd.h>
#endif
#if defined(__linux__)
#include <sys/mman.h>
#endif
#if defined(__APPLE__)
#include <sys/sysctl.h>
#endif

#include "platform.h"

#include <stdlib.h>
#if SKL_X86_64
#include <cpuid.h>
#endif

/* A thread's entry: fn and arg travel in a small heap block the new thread frees. */
typedef struct thread_start {
    void (*fn)(void *);
    void *arg;
} thread_start;

#if defined(_WIN32)

_Static_assert(sizeof(skl_mutex) == sizeof(SRWLOCK) && _Alignof(skl_mutex) >= _Alignof(SRWLOCK), "skl_mutex");
_Static_assert(sizeof(skl_cond) == sizeof(CONDITION_VARIABLE) && _Alignof(skl_cond) >= _Alignof(CONDITION_VARIABLE),
               "skl_cond");
#define SRW(m) ((SRWLOCK *)(void *)(m))
#define CV(c) ((CONDITION_VARIABLE *)(void *)(c))

int skl_mutex_init(skl_mutex *m)
{
    InitializeSRWLock(SRW(m));
    return 0;
}
void skl_mutex_destroy(skl_mutex *m) { (void)m; } /* SRW locks hold no resources */
void skl_mutex_lock(skl_mutex *m) { AcquireSRWLockExclusive(SRW(m)); }
int skl_mutex_trylock(skl_mutex *m) { return TryAcquireSRWLockExclusive(SRW(m)) != 0; }
void skl_mutex_unlock(skl_mutex *m) { ReleaseSRWLockExclusive(SRW(m)); }

int skl_cond_init(skl_cond *c)
{
    InitializeConditionVariable(CV(c));
    return 0;
}
void skl_cond_destroy(skl_cond *c) { (void)c; }
void skl_cond_wait(skl_cond *c, skl_mutex *m) { SleepConditionVariableSRW(CV(c), SRW(m), INFINITE, 0); }
void skl_cond_signal(skl_cond *c) { WakeConditionVariable(CV(c)); }
void skl_cond_broadcast(skl_cond *c) { WakeAllConditionVariable(CV(c)); }

static unsigned __stdcall thread_main(void *p)
{
    thread_start s = *(thread_start *)p;
    free(p);
    s.fn(s.arg);
    return 0;
}

int skl_thread_start(skl_thread *t, void (*fn)(void *), void *arg)
{
    thread_start *s = malloc(sizeof *s);
    if (!s) return -1;
    s->fn = fn;
    s->arg = arg;
    /* _beginthreadex rather than CreateThread: the C runtime sets itself up for the new thread */
    uintptr_t h = _beginthreadex(NULL, 0, thread_main, s, 0, NULL);
    if (h == 0) {
        free(s);
        return -1;
    }
    *t = (skl_thread)h;
    return 0;
}

void skl_thread_join(skl_thread t)
{
    WaitForSingleObject((HANDLE)t, INFINITE);
    CloseHandle((HANDLE)t);
}

uint32_t skl_cpu_count(void)
{
    /* every processor group: a Windows machine with more than 64 logical CPUs has several */
    DWORD n = GetActiveProcessorCount(ALL_PROCESSOR_GROUPS);
    return n > 0 ? (uint32_t)n : 1u;
}

#else

int skl_mutex_init(skl_mutex *m) { return pthread_mutex_init(m, NULL); }
void skl_mutex_destroy(skl_mutex *m) { pthread_mutex_destroy(m); }
void skl_mutex_lock(skl_mutex *m) { pthread_mutex_lock(m); }
int skl_mutex_trylock(skl_mutex *m) { return pthread_mutex_trylock(m) == 0; }
void skl_mutex_unlock(skl_mutex *m) { pthread_mutex_unlock(m); }

int skl_cond_init(skl_cond *c) { return pthread_cond_init(c, NULL); }
void skl_cond_destroy(skl_cond *c) { pthread_cond_destroy(c); }
void skl_cond_wait(skl_cond *c, skl_mutex *m) { pthread_cond_wait(c, m); }
void skl_cond_signal(skl_cond *c) { pthread_cond_signal(c); }
void skl_cond_broadcast(skl_cond *c) { pthread_cond_broadcast(c); }

static void *thread_main(void *p)
{
    thread_start s = *(thread_start *)p;
    free(p);
    s.fn(s.arg);
    return NULL;
}

int skl_thread_start(skl_thread *t, void (*fn)(void *), void *arg)
{
    thread_start *s = malloc(sizeof *s);
    if (!s) return -1;
    s->fn = fn;
    s->arg = arg;
    if (pthread_create(t, NULL, thread_main, s) != 0) {
        free(s);
        return -1;
    }
    return 0;
}

void skl_thread_join(skl_thread t) { pthread_join(t, NULL); }

uint32_t skl_cpu_count(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n > 0 ? (uint32_t)(n < (long)UINT32_MAX ? n : (long)UINT32_MAX) : 1u;
}

#endif

#if SKL_X86_64
enum { CPU_AVX2 = 1, CPU_AVX512 = 2 };

/* Which register states the OS saves on a thread switch (XCR0): an instruction set is usable only when the CPU has
 * it and the OS saves its registers. */
static uint64_t xcr0(void)
{
    uint32_t lo, hi;
    __asm__ volatile("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
    return ((uint64_t)hi << 32) | lo;
}

static int os_saves_avx512(uint64_t x)
{
#if defined(__APPLE__)
    /* macOS turns the AVX-512 state on for a thread at its first AVX-512 instruction, so XCR0 does not show it
     * beforehand; the kernel's own flags say whether it will. */
    (void)x;
    static const char *const names[] = {"hw.optional.avx512f", "hw.optional.avx512dq", "hw.optional.avx512vl",
                                        "hw.optional.avx512bw"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        int on = 0;
        size_t len = sizeof on;
        if (sysctlbyname(names[i], &on, &len, NULL, 0) != 0 || !on) return 0;
    }
    return 1;
#else
    return (x & 0xE6u) == 0xE6u; /* XMM, YMM, opmask, ZMM 0-15 upper halves, ZMM 16-31 */
#endif
}

static uint32_t x86_features(void)
{
    unsigned a, b, c, d;
    if (!__get_cpuid(1, &a, &b, &c, &d)) return 0;
    const unsigned fma = 1u << 12, osxsave = 1u << 27, avx = 1u << 28;
    if ((c & (fma | osxsave | avx)) != (fma | osxsave | avx)) return 0;
    const uint64_t x = xcr0();
    if ((x & 6u) != 6u) return 0; /* XMM and YMM state */
    if (!__get_cpuid_count(7, 0, &a, &b, &c, &d)) return 0;
    if (!(b & (1u << 5))) return 0; /* AVX2 */
    const unsigned avx512 = (1u << 16) | (1u << 17) | (1u << 30) | (1u << 31); /* F, DQ, BW, VL */
    return CPU_AVX2 | ((b & avx512) == avx512 && os_saves_avx512(x) ? CPU_AVX512 : 0u);
}

int skl_cpu_has_avx2(void) { return (x86_features() & CPU_AVX2) != 0; }
int skl_cpu_has_avx512(void) { return (x86_features() & CPU_AVX512) != 0; }
#else
int skl_cpu_has_avx2(void) { return 0; }
int skl_cpu_has_avx512(void) { return 0; }
#endif

void *skl_aligned_alloc(size_t bytes)
{
    const size_t align = 64, head = sizeof(void *);
    if (bytes > SIZE_MAX - align - head) return NULL;
    unsigned char *raw = malloc(bytes + align + head);
    if (!raw) return NULL;
    unsigned char *p = raw + head + (align - ((uintptr_t)(raw + head) & (align - 1)) % align);
    ((void **)(void *)p)[-1] = raw;
    return p;
}

void skl_aligned_free(void *p)
{
    if (p) free(((void **)p)[-1]);
}

void skl_hint_huge_pages(void *p, size_t bytes)
{
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    const uintptr_t huge = (uintptr_t)2 << 20;
    if (!p || bytes < 2 * huge) return;
    const uintptr_t a = ((uintptr_t)p + huge - 1) & ~(huge - 1), e = ((uintptr_t)p + bytes) & ~(huge - 1);
    if (e > a) (void)madvise((void *)a, (size_t)(e - a), MADV_HUGEPAGE); /* a hint: its failure changes nothing */
#else
    (void)p;
    (void)bytes;
#endif
}
