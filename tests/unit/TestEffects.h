// Built effect plugins loaded as the CLI loads them, and exact comparison of their frames:
// shared by the effect-level unit tests.
#ifndef CELWATER_TESTS_UNIT_TESTEFFECTS_H
#define CELWATER_TESTS_UNIT_TESTEFFECTS_H

#include "core/math/srgb.h"
#include "job/job.h"
#include "job/plugin_loader.h"

#include <celwater/effect.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace celwater::test {

/// A built effect and its context; `plugin` is declared first so that it outlives `effect`.
struct Loaded {
    std::shared_ptr<job::EffectPlugin> plugin;
    EffectContext context;
    std::unique_ptr<Effect> effect;
    RenderSettings settings;
};

/// The example job `file`, small, with `overrides`; the plugin from the build tree.
inline Loaded load(const std::string& file, const std::vector<std::string>& overrides) {
    nlohmann::json doc =
        job::readJobFile(std::filesystem::path(CELWATER_SOURCE_DIR) / "examples" / file);
    for (const std::string& o : overrides) job::applyOverride(doc, o);
    job::Job parsed = job::parseJob(std::move(doc));
    Loaded l;
    l.plugin = job::loadEffect(
        parsed.effect, {std::filesystem::path(CELWATER_BINARY_DIR) / "lib" / "celwater" / "plugins"});
    job::checkParams(parsed, l.plugin->paramsSchema());
    l.context = job::effectContext(parsed, "Linear Rec.709 (sRGB)",
                                   [](const glm::vec3& v) { return srgbToLinear(v); });
    l.settings = {parsed.output.renderWidth, parsed.output.renderHeight};
    return l;
}

inline void expectSameImage(const Image& a, const Image& b, const std::string& what) {
    EXPECT_EQ(a.width, b.width) << what;
    EXPECT_EQ(a.height, b.height) << what;
    EXPECT_EQ(a.channels, b.channels) << what;
    EXPECT_TRUE(a.pixels == b.pixels) << what << ": pixels differ";
}

/// Everything a writer reads, compared exactly.
inline void expectSameFrame(const FrameData& a, const FrameData& b) {
    EXPECT_EQ(a.frame, b.frame);
    EXPECT_TRUE(a.surface.points == b.surface.points);
    EXPECT_TRUE(a.surface.normals == b.surface.normals);
    EXPECT_TRUE(a.surface.velocities == b.surface.velocities);
    EXPECT_TRUE(a.surface.st == b.surface.st);
    EXPECT_EQ(a.surfaceRepeat, b.surfaceRepeat);
    ASSERT_EQ(a.layers.size(), b.layers.size());
    for (std::size_t i = 0; i < a.layers.size(); ++i) {
        EXPECT_EQ(a.layers[i].name, b.layers[i].name);
        EXPECT_EQ(a.layers[i].materialInput, b.layers[i].materialInput);
        EXPECT_EQ(a.layers[i].floatChannels, b.layers[i].floatChannels);
        EXPECT_EQ(a.layers[i].repeat, b.layers[i].repeat);
        EXPECT_TRUE(a.layers[i].placement.scale == b.layers[i].placement.scale &&
                    a.layers[i].placement.rotation == b.layers[i].placement.rotation &&
                    a.layers[i].placement.translation == b.layers[i].placement.translation);
        expectSameImage(a.layers[i].image, b.layers[i].image, "layer " + a.layers[i].name);
    }
    ASSERT_EQ(a.fields.size(), b.fields.size());
    for (std::size_t i = 0; i < a.fields.size(); ++i)
        EXPECT_TRUE(a.fields[i].values == b.fields[i].values) << a.fields[i].name;
    EXPECT_EQ(a.lights.size(), b.lights.size());
    ASSERT_EQ(a.props.size(), b.props.size());
    for (std::size_t i = 0; i < a.props.size(); ++i) {
        EXPECT_EQ(a.props[i].path, b.props[i].path);
        EXPECT_EQ(a.props[i].xform.translate, b.props[i].xform.translate);
        EXPECT_EQ(a.props[i].xform.rotateXYZ, b.props[i].xform.rotateXYZ);
    }
    EXPECT_EQ(a.meshes.size(), b.meshes.size());
    expectSameImage(a.render, b.render, "render");
}

}  // namespace celwater::test

#endif  // CELWATER_TESTS_UNIT_TESTEFFECTS_H
