// Effect::evaluateInto and render reuse an earlier frame's FrameData: the built plugins, loaded
// as the CLI loads them, must give exactly what a fresh evaluate gives, whatever was there.
#include "core/math/srgb.h"
#include "job/job.h"
#include "job/plugin_loader.h"

#include <celwater/effect.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

using namespace celwater;

namespace {

/// A built effect and its context; `plugin` is declared first so that it outlives `effect`.
struct Loaded {
    std::shared_ptr<job::EffectPlugin> plugin;
    EffectContext context;
    std::unique_ptr<Effect> effect;
    RenderSettings settings;
};

/// The example job `file`, small, with `overrides`; the plugin from the build tree.
Loaded load(const std::string& file, const std::vector<std::string>& overrides) {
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

void expectSameImage(const Image& a, const Image& b, const std::string& what) {
    EXPECT_EQ(a.width, b.width) << what;
    EXPECT_EQ(a.height, b.height) << what;
    EXPECT_EQ(a.channels, b.channels) << what;
    EXPECT_TRUE(a.pixels == b.pixels) << what << ": pixels differ";
}

/// Everything a writer reads, compared exactly.
void expectSameFrame(const FrameData& a, const FrameData& b) {
    EXPECT_EQ(a.frame, b.frame);
    EXPECT_TRUE(a.surface.points == b.surface.points);
    EXPECT_TRUE(a.surface.normals == b.surface.normals);
    EXPECT_TRUE(a.surface.velocities == b.surface.velocities);
    EXPECT_TRUE(a.surface.st == b.surface.st);
    ASSERT_EQ(a.layers.size(), b.layers.size());
    for (std::size_t i = 0; i < a.layers.size(); ++i) {
        EXPECT_EQ(a.layers[i].name, b.layers[i].name);
        EXPECT_EQ(a.layers[i].materialInput, b.layers[i].materialInput);
        EXPECT_EQ(a.layers[i].floatChannels, b.layers[i].floatChannels);
        expectSameImage(a.layers[i].image, b.layers[i].image, "layer " + a.layers[i].name);
    }
    ASSERT_EQ(a.fields.size(), b.fields.size());
    for (std::size_t i = 0; i < a.fields.size(); ++i)
        EXPECT_TRUE(a.fields[i].values == b.fields[i].values) << a.fields[i].name;
    EXPECT_EQ(a.lights.size(), b.lights.size());
    EXPECT_EQ(a.props.size(), b.props.size());
    EXPECT_EQ(a.meshes.size(), b.meshes.size());
    expectSameImage(a.render, b.render, "render");
}

/// Frame 1003 fresh against frame 1003 evaluated into frame 1011's rendered FrameData, and
/// rendered there; then once more into the same FrameData (steady state).
void checkReuse(Loaded& l) {
    l.effect = l.plugin->create(l.context);
    FrameData fresh = l.effect->evaluate(1003.0);
    FrameData reused;
    l.effect->evaluateInto(1011.0, reused);
    l.effect->render(reused, l.settings);
    ASSERT_FALSE(reused.render.empty());

    l.effect->evaluateInto(1003.0, reused);
    expectSameFrame(fresh, reused);  // evaluate's answer has no render: none left behind
    l.effect->render(fresh, l.settings);
    l.effect->render(reused, l.settings);
    expectSameFrame(fresh, reused);

    l.effect->evaluateInto(1003.0, reused);
    l.effect->render(reused, l.settings);
    expectSameFrame(fresh, reused);
}

}  // namespace

TEST(TestEffectReuse, CausticsEvaluateIntoAnEarlierFrameGivesTheSameFrame) {
    Loaded l = load("caustics.json", {"output.resolution=256", "output.render_resolution=[192,108]",
                                      });
    checkReuse(l);
}

TEST(TestEffectReuse, CausticsWithoutRenderNeedsStillRendersTheSame) {
    // A job that writes no shot: evaluate skips the render's mip pyramid; a host that renders
    // anyway gets the same picture, the pyramid made from the layer.
    Loaded with = load("caustics.json", {"output.resolution=256", "output.render_resolution=[192,108]"});
    Loaded without = load("caustics.json", {"output.resolution=256", "output.render_resolution=[192,108]"});
    without.context.needs.render = false;
    with.effect = with.plugin->create(with.context);
    without.effect = without.plugin->create(without.context);
    FrameData a = with.effect->evaluate(1005.0);
    FrameData b = without.effect->evaluate(1005.0);
    with.effect->render(a, with.settings);
    without.effect->render(b, without.settings);
    expectSameFrame(a, b);
}

TEST(TestEffectReuse, OceanEvaluateIntoAnEarlierFrameGivesTheSameFrame) {
    Loaded l = load("ocean.json", {"params.grid=64", "output.resolution=64",
                                   "output.render_resolution=[96,54]"});
    checkReuse(l);
}
