// celwater — preview images: scene-linear frames through the OCIO display/view to 8-bit PNG
// (written with libpng itself).
#ifndef CELWATER_IO_PREVIEW_PREVIEW_WRITER_H
#define CELWATER_IO_PREVIEW_PREVIEW_WRITER_H

#include "io/color/color.h"

#include <celwater/image.h>

#include <cstdint>
#include <filesystem>
#include <vector>

namespace celwater::io {

/// Display-encoded float → 8 bit: clamp to [0, 1], then round half up (v * 255 + 0.5, floored).
/// NaN gives 0.
inline std::uint8_t toDisplayByte(float v) {
    // Clamped to [0, 1] (NaN to 0) by selects, not branches, so that the row loop vectorises;
    // rounded half up (truncation is floor for the positive v · 255 + 0.5).
    v = v > 0.0f ? v : 0.0f;
    v = v < 1.0f ? v : 1.0f;
    return static_cast<std::uint8_t>(static_cast<int>(v * 255.0f + 0.5f));
}

/// The R, G, B channels (found by name) of `sceneLinear` (working space) through the manager's
/// display/view, as 8-bit RGB rows (alpha and other channels dropped: previews are for looking).
/// Through ColorManager::toDisplayPreview (its curves baked into 1D LUTs): about 1 channel in
/// 10^5 is 1 code value off the exact transform's bytes.
std::vector<std::uint8_t> previewPixels(const Image& sceneLinear, const ColorManager& color);

/// Writes previewPixels() as an RGB PNG through AtomicPath. Same input → same bytes.
/// Throws std::runtime_error.
void writePreviewPng(const std::filesystem::path& finalPath, const Image& sceneLinear,
                     const ColorManager& color);

}  // namespace celwater::io

#endif  // CELWATER_IO_PREVIEW_PREVIEW_WRITER_H
