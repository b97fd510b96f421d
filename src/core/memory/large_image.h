// celwater — allocation of large frame images (tens to hundreds of MB: the caustics maps, the shot).
//
// A fresh image that big comes from new pages every frame (the allocator maps and unmaps it),
// and filling it costs one page fault per 4 KiB page, more than the drawing itself. On Linux
// the pixel storage is reserved first and marked MADV_HUGEPAGE before it is touched, so it
// faults in 2 MiB pages where the system allows (transparent huge pages in "madvise" or
// "always" mode), and the pages are first touched from all threads (the kernel clears them
// then, in parallel); elsewhere, or when the kernel declines, it is an ordinary allocation.
// The image is the same either way: same size, same fill. Better still, reuseLargeImage keeps an
// earlier frame's image when the caller overwrites every pixel anyway.
#ifndef CELWATER_CORE_MEMORY_LARGE_IMAGE_H
#define CELWATER_CORE_MEMORY_LARGE_IMAGE_H

#include <celwater/image.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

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
    constexpr std::size_t kHuge = std::size_t(1) << 21;
    img.pixels.reserve(n);
    if (n * sizeof(float) >= 4 * kHuge) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
        const auto begin = reinterpret_cast<std::uintptr_t>(img.pixels.data());
        const std::uintptr_t lo = (begin + kHuge - 1) & ~std::uintptr_t(kHuge - 1);
        const std::uintptr_t hi = (begin + n * sizeof(float)) & ~std::uintptr_t(kHuge - 1);
        if (hi > lo) madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
#endif
        // Fresh pages are cleared by the kernel on first touch: fault them from every thread
        // (one write per 4 KiB page of the allocated storage) before the fill below.
        float* const storage = img.pixels.data();
        const std::size_t perPage = 4096 / sizeof(float);
        const std::size_t pages = (n + perPage - 1) / perPage;
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, pages, 512),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                              for (std::size_t p = r.begin(); p != r.end(); ++p)
                                  storage[p * perPage] = 0.0f;
                          });
    }
    img.pixels.resize(n, fill);
    return img;
}

/// Makes `img` a width × height image with these channels for a caller that overwrites every
/// pixel: an image that already has that shape keeps its storage and its old values (no fresh
/// pages, no fill); any other is replaced by makeLargeImage(..., fill).
inline void reuseLargeImage(Image& img, int width, int height,
                            const std::vector<std::string>& channels, float fill = 0.0f) {
    if (img.width == width && img.height == height && img.channels == channels &&
        img.pixels.size() == static_cast<std::size_t>(width > 0 ? width : 0) *
                                 static_cast<std::size_t>(height > 0 ? height : 0) *
                                 channels.size())
        return;
    img = makeLargeImage(width, height, channels, fill);
}

}  // namespace celwater

#endif  // CELWATER_CORE_MEMORY_LARGE_IMAGE_H
