// celwater — colour management through OpenColorIO 2.1. One ColorManager per process (or job):
// it owns the config and caches the CPU processors the writers need.
#ifndef CELWATER_IO_COLOR_COLOR_H
#define CELWATER_IO_COLOR_COLOR_H

#include <celwater/image.h>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace celwater::io {

/// Names of linear Rec.709 in the configs a studio meets: the built-in's (and ACES CG
/// config's) name and alias, Blender's, OCIO's older conventions.
inline const char* const kLinearRec709Names[] = {"Linear Rec.709 (sRGB)", "Utility - Linear - sRGB",
                                                 "Linear Rec.709", "lin_rec709", "lin_srgb"};

/// The largest OCIO config file read (16 MiB; real configs are tens of kilobytes).
constexpr unsigned long long kMaxOcioConfigBytes = 16ull << 20;

/// Checks a config path before OpenColorIO opens it: it must be a readable regular file (not a
/// folder, a FIFO or a device such as /dev/zero, which would hang or fail obscurely) of at most
/// kMaxOcioConfigBytes. Throws std::runtime_error naming the path and what was found.
void checkConfigPath(const std::string& path);

/// Which config a ColorManager uses, in this order: an explicit path (`--ocio-config`), else the
/// value of `$OCIO` (passed in by the caller: the writers read no environment), else celwater's
/// built-in config — a small subset of the ACES CG config (ACES 1.3, OCIO 2.1) made of OCIO's
/// built-in transforms, because OCIO 2.1 has no built-in configs (`ocio://` arrived in 2.2).
///
/// Thread safety: all const methods may be called concurrently; setWorkingSpace() and
/// setDisplayView() may not run concurrently with anything else (call them before the frames).
class ColorManager {
public:
    /// Empty strings count as unset. Throws std::runtime_error (config that cannot be read or
    /// fails validation, no `scene_linear` role, no default display/view).
    ColorManager(std::optional<std::string> configPath, std::optional<std::string> envOcio);
    /// The built-in config.
    ColorManager();
    ~ColorManager();
    ColorManager(ColorManager&&) noexcept;
    ColorManager& operator=(ColorManager&&) noexcept;

    /// Where the config came from: its file path, or "built-in".
    const std::string& configSource() const;
    /// The config as `.ocio` text (for the built-in one, the file a user can copy and edit).
    std::string serializedConfig() const;

    /// The working space: the `scene_linear` role's colour space (ACEScg in the built-in config)
    /// unless setWorkingSpace() chose another.
    const std::string& workingSpace() const;
    /// Makes `name` (a colour space, alias or role of the config) the working space instead of
    /// the `scene_linear` role; empty keeps the current one. Rebuilds the cached processors.
    /// Throws std::runtime_error (unknown name, listing the colour spaces; a data space).
    void setWorkingSpace(const std::string& name);
    /// Name of the `data` role's colour space, or "Raw" when the config has no such role.
    const std::string& dataSpace() const;
    /// Active colour spaces, in config order.
    std::vector<std::string> colorSpaceNames() const;
    /// True if the config has this colour space (names, aliases or roles).
    bool hasColorSpace(const std::string& name) const;

    /// sRGB-encoded colour (role `color_picking`, else `sRGB - Texture`) to the working space.
    glm::vec3 srgbToWorking(glm::vec3 rgb) const;
    /// Any colour space to any other (processors cached per pair).
    glm::vec3 convert(glm::vec3 rgb, const std::string& from, const std::string& to) const;
    /// The working space's colours in linear Rec.709 (D65; Blender's scene-linear space) as a
    /// matrix, rec709 = M · working, by the config's own transform to the first linear Rec.709
    /// space it has (kLinearRec709Names); none when it has none or the transform is not a
    /// matrix (checked on a fourth colour).
    std::optional<glm::mat3> workingToLinearRec709() const;
    /// The R, G, B channels of `image` from colour space `from` to the working space, in place
    /// (other channels untouched). Throws std::runtime_error for an unknown `from`.
    void toWorking(Image& image, const std::string& from) const;
    /// The colour space sRGB-encoded values are read from (role `color_picking`, else
    /// `sRGB - Texture`), or "" when the config has neither.
    const std::string& srgbSpace() const;

    const std::string& displayName() const;
    const std::string& viewName() const;
    std::vector<std::string> displayNames() const;
    std::vector<std::string> viewNames(const std::string& display) const;
    /// Selects the display and view for toDisplay(); an empty display means the config's default
    /// display, an empty view the display's default view.
    /// Throws std::runtime_error listing the allowed names.
    void setDisplayView(const std::string& display, const std::string& view = "");

    /// Working space → display/view in place on the R, G, B channels (found by name); every
    /// other channel (alpha, data) is untouched. Throws if the image has no R, G, B channels.
    void toDisplay(Image& image) const;
    /// As toDisplay(), through tables baked from it on first use (io/color/display_lut.h: its
    /// curves as 1D tables, the rest as 3D cubes of 82³ nodes), about 10x faster on one core.
    /// After 8-bit rounding, within 1 code value of toDisplay() on more than 99.9 % of the
    /// example shots' pixels, at most 2 where the bake checks itself between the cubes' nodes
    /// (else it is dropped and this is exact); pixels outside the tables' domain go through
    /// toDisplay() (tests/unit/TestColor.cc).
    void toDisplayPreview(Image& image) const;
    /// The same on `count` packed R, G, B pixels in place (for callers that work a row at a
    /// time, such as the preview writer).
    void toDisplayPreview(float* rgb, std::size_t count) const;

    /// The built-in config's text, without constructing a manager.
    static std::string builtinConfigText();

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

/// Display-encoded float → 8 bit: clamp to [0, 1], then round half up (v * 255 + 0.5, floored).
/// NaN gives 0.
inline std::uint8_t toDisplayByte(float v) {
    // Clamped to [0, 1] (NaN to 0) by selects, not branches, so that the row loop vectorises;
    // rounded half up (truncation is floor for the positive v · 255 + 0.5).
    v = v > 0.0f ? v : 0.0f;
    v = v < 1.0f ? v : 1.0f;
    return static_cast<std::uint8_t>(static_cast<int>(v * 255.0f + 0.5f));
}

/// R, G, B of `count` pixels `stride` floats apart (at channels r, g, b) to packed R, G, B
/// triples, and back: how an image's rows meet ColorManager's packed-pixel transforms.
void packRgb(const float* image, std::size_t count, std::size_t stride, int r, int g, int b,
             float* rgb);
void unpackRgb(const float* rgb, std::size_t count, std::size_t stride, int r, int g, int b,
               float* image);

}  // namespace celwater::io

#endif  // CELWATER_IO_COLOR_COLOR_H
