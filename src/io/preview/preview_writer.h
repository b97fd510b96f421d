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

/// The R, G, B channels (found by name) of `sceneLinear` (working space) through the manager's
/// display/view, as 8-bit RGB rows (alpha and other channels dropped: previews are for looking).
/// Through ColorManager::toDisplayPreview (the transform baked into tables) and toDisplayByte:
/// within 1 code value of the exact transform's bytes (see ColorManager).
std::vector<std::uint8_t> previewPixels(const Image& sceneLinear, const ColorManager& color);

/// Writes previewPixels() as an RGB PNG through AtomicPath. Same input → same bytes.
/// Throws std::runtime_error.
void writePreviewPng(const std::filesystem::path& finalPath, const Image& sceneLinear,
                     const ColorManager& color);

}  // namespace celwater::io

#endif  // CELWATER_IO_PREVIEW_PREVIEW_WRITER_H
