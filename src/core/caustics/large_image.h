// celwater — allocation of the caustics effect's large frame images (tens to hundreds of MB).
//
// A fresh image that big comes from new pages every frame (the allocator maps and unmaps it),
// and filling it costs one page fault per 4 KiB page, more than the drawing itself. On Linux
// the pixel storage is reserved first and marked MADV_HUGEPAGE before it is touched, so it
// faults in 2 MiB pages where the system allows (transparent huge pages in "madvise" or
// "always" mode); elsewhere, or when the kernel declines, it is an ordinary allocation. The
// image is the same either way: same size, same fill.
#ifndef CELWATER_CORE_CAUSTICS_LARGE_IMAGE_H
#define CELWATER_CORE_CAUSTICS_LARGE_IMAGE_H

#include <celwater/image.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace celwater {

/// Image(width, height, channels, fill), its storage preferably in huge pages.
inline Image makeLargeImage(int width, int height, std::vector<std::string> channels,
                            float fill = 0.0f) {
    Image img;
    img.width = width;
    img.height = height;
    img.channels = std::move(channels);
    const std::size_t n = static_cast<std::size_t>(width > 0 ? width : 0) *
                          static_cast<std::size_t>(height > 0 ? height : 0) *
                          img.channels.size();
    img.pixels.reserve(n);
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    constexpr std::uintptr_t kHuge = std::uintptr_t(1) << 21;
    if (n * sizeof(float) >= 4 * kHuge) {
        const auto begin = reinterpret_cast<std::uintptr_t>(img.pixels.data());
        const std::uintptr_t lo = (begin + kHuge - 1) & ~(kHuge - 1);
        const std::uintptr_t hi = (begin + n * sizeof(float)) & ~(kHuge - 1);
        if (hi > lo) madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
    }
#endif
    img.pixels.resize(n, fill);
    return img;
}

}  // namespace celwater

#endif  // CELWATER_CORE_CAUSTICS_LARGE_IMAGE_H
