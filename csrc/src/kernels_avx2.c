/* kernels_avx2.c - AVX2/FMA kernels. First step: not written yet, so the CPU check says no and the context
 * always takes the scalar kernels. */
#include "internal.h"

int skl_cpu_has_avx2(void) { return 0; }
void skl_lbs_avx2(const skl_kernel_args *a, size_t c0, size_t c1) { skl_lbs_scalar(a, c0, c1); }
void skl_lbs_n_avx2(const skl_kernel_args *a, size_t c0, size_t c1) { skl_lbs_n_scalar(a, c0, c1); }
void skl_dqs_avx2(const skl_kernel_args *a, size_t c0, size_t c1) { skl_dqs_scalar(a, c0, c1); }
void skl_dqs_n_avx2(const skl_kernel_args *a, size_t c0, size_t c1) { skl_dqs_n_scalar(a, c0, c1); }
