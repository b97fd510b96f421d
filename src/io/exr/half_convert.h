// celwater — floats to OpenEXR halves, many at a time.
//
// Imath::half(float) is a software conversion on a baseline x86-64 build (Imath uses the F16C
// instruction only when the whole build targets it): ~7 ns a value, a tenth of a caustics
// frame's export. Where the CPU has F16C (checked at run time), eight values convert in one
// instruction. Both round to nearest, ties to even; a group of eight holding a NaN takes
// Imath's conversion (F16C quiets a signalling NaN, Imath keeps its payload), so the bits are
// Imath's on every CPU.
#ifndef CELWATER_IO_EXR_HALF_CONVERT_H
#define CELWATER_IO_EXR_HALF_CONVERT_H

#include <Imath/half.h>

#include <cstddef>

namespace celwater::io {

/// dst[i] = Imath::half(src[i]) for i < count, bit for bit. `wide = false` forces the one at a
/// time path (for tests).
void floatsToHalves(const float* src, std::size_t count, Imath::half* dst, bool wide = true);

}  // namespace celwater::io

#endif  // CELWATER_IO_EXR_HALF_CONVERT_H
