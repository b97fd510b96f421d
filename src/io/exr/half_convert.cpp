#include "io/exr/half_convert.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define CELWATER_HAVE_F16C_PATH 1
#endif

namespace celwater::io {

namespace {

void oneAtATime(const float* src, std::size_t count, Imath::half* dst) {
    for (std::size_t i = 0; i < count; ++i) dst[i] = Imath::half(src[i]);
}

#if defined(CELWATER_HAVE_F16C_PATH)
bool haveF16c() {
    static const bool have = __builtin_cpu_supports("avx") && __builtin_cpu_supports("f16c");
    return have;
}

// Returns how many values it converted (a multiple of 8); the caller does the rest.
__attribute__((target("avx,f16c"))) std::size_t eightAtATime(const float* src, std::size_t count,
                                                              Imath::half* dst) {
    std::size_t i = 0;
    for (; i + 8 <= count; i += 8) {
        const __m256 v = _mm256_loadu_ps(src + i);
        if (_mm256_movemask_ps(_mm256_cmp_ps(v, v, _CMP_UNORD_Q)) != 0) {
            oneAtATime(src + i, 8, dst + i);
            continue;
        }
        const __m128i h = _mm256_cvtps_ph(v, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
        _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + i), h);
    }
    return i;
}
#endif

}  // namespace

void floatsToHalves(const float* src, std::size_t count, Imath::half* dst, bool wide) {
    std::size_t done = 0;
#if defined(CELWATER_HAVE_F16C_PATH)
    if (wide && haveF16c()) done = eightAtATime(src, count, dst);
#else
    (void)wide;
#endif
    oneAtATime(src + done, count - done, dst + done);
}

}  // namespace celwater::io
