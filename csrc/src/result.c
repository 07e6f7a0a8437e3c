/* result.c - the ABI version and the names of result codes. */
#include "internal.h"

SKL_API uint32_t skl_abi_version(void)
{
    return SKL_ABI_VERSION;
}

SKL_API const char *skl_result_string(int32_t code)
{
    switch (code) {
    case SKL_OK: return "ok";
    case SKL_ERR_NULL_ARGUMENT: return "a required pointer is NULL";
    case SKL_ERR_INVALID_SIZE: return "a count is zero, too large, or disagrees with the bind";
    case SKL_ERR_BONE_INDEX: return "an influence names a bone index >= n_bones";
    case SKL_ERR_OFFSETS: return "CSR offsets do not start at 0, decrease, or overrun";
    case SKL_ERR_NOT_FINITE: return "NaN or infinity in an input";
    case SKL_ERR_OUT_OF_RANGE: return "a negative weight, or a magnitude above SKL_MAX_ABS_VALUE";
    case SKL_ERR_TOO_MANY_INFLUENCES: return "a vertex keeps more than SKL_MAX_INFLUENCES influences";
    case SKL_ERR_METHOD: return "unknown skinning method";
    case SKL_ERR_NO_NORMALS: return "normals requested from a bind made without rest normals";
    case SKL_ERR_OPTIONS: return "an option is out of its range";
    case SKL_ERR_OUT_OF_MEMORY: return "out of memory";
    case SKL_ERR_THREADS: return "the worker pool could not be started";
    case SKL_ERR_BUSY: return "the context is already running a call on another thread";
    case SKL_ERR_NO_CENTERS: return "SKL_METHOD_COR needs the bind's centres: call skl_bind_compute_cor first";
    case SKL_ERR_TRIANGLES: return "a triangle names a vertex >= n_vertices, or one vertex twice";
    case SKL_ERR_ALIGNMENT: return "an array is not aligned to its element type (4 bytes for float and uint32)";
    case SKL_ERR_BATCH: return "some items of the batch failed: each item's result says why";
    case SKL_ERR_ORDER_NEEDED:
        return "this pose needs some vertices' own order of influences, which the bind was not given yet";
    default: return "unknown result code";
    }
}
