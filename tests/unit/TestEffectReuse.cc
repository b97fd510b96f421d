// Effect::evaluateInto and render reuse an earlier frame's FrameData: the built plugins, loaded
// as the CLI loads them, must give exactly what a fresh evaluate gives, whatever was there.
#include "TestEffects.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

using namespace celwater;
using namespace celwater::test;

namespace {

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

TEST(TestEffectReuse, WakeEvaluateIntoAnEarlierFrameGivesTheSameFrame) {
    Loaded l = load("wake.json", {"params.ocean.grid=64", "output.resolution=128",
                                  "output.render_resolution=[96,54]", "params.mesh.margin=10"});
    checkReuse(l);
}
