// ColorManager: the built-in config, config precedence, conversions and display previews.
// Writes color_conversions.json and celwater_builtin.ocio into $CELWATER_TEST_OUT (if set) for
// tests/integration/test_writers.py to compare against PyPI OpenColorIO's ACES CG config.
#include "io/color/color.h"
#include "io/color/display_lut.h"
#include "io/preview/preview_writer.h"
#include "TestEffects.h"
#include "TestUtil.h"

#include <OpenColorIO/OpenColorIO.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

namespace fs = std::filesystem;
namespace OCIO = OCIO_NAMESPACE;
using celwater::Image;
using celwater::io::ColorManager;
using celwater::test::errorOf;

class ColorTest : public ::testing::Test {
protected:
    void SetUp() override {
        mOut = celwater::test::testOut();
        if (mOut.empty()) mOut = fs::path(::testing::TempDir()) / "celwater_color";
        fs::create_directories(mOut);
    }
    fs::path mOut;
};

TEST_F(ColorTest, BuiltinConfigValidatesAndRoundTrips) {
    ColorManager cm;
    EXPECT_EQ(cm.configSource(), "built-in");
    const std::string text = cm.serializedConfig();
    std::istringstream is(text);
    OCIO::ConstConfigRcPtr reread = OCIO::Config::CreateFromStream(is);
    EXPECT_NO_THROW(reread->validate());
    EXPECT_STREQ(reread->getColorSpace("scene_linear")->getName(), "ACEScg");
    EXPECT_EQ(text, ColorManager::builtinConfigText());
    std::ofstream(mOut / "celwater_builtin.ocio") << text;
}

TEST_F(ColorTest, BuiltinNamesAndRoles) {
    ColorManager cm;
    EXPECT_EQ(cm.workingSpace(), "ACEScg");
    EXPECT_EQ(cm.dataSpace(), "Raw");
    const auto names = cm.colorSpaceNames();
    for (const char* n : {"ACES2065-1", "ACEScg", "Linear Rec.709 (sRGB)", "sRGB - Texture", "Raw"})
        EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
    EXPECT_TRUE(cm.hasColorSpace("lin_ap1"));  // aliases resolve
    EXPECT_EQ(cm.displayName(), "sRGB - Display");
    EXPECT_EQ(cm.viewName(), "ACES 1.0 - SDR Video");
    const auto views = cm.viewNames("sRGB - Display");
    EXPECT_NE(std::find(views.begin(), views.end(), "Raw"), views.end());
}

TEST_F(ColorTest, SrgbToWorkingKeepsNeutralsNeutral) {
    ColorManager cm;
    const glm::vec3 white = cm.srgbToWorking(glm::vec3(1.0f));
    const glm::vec3 grey = cm.srgbToWorking(glm::vec3(0.5f));
    for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(white[c], 1.0f, 1e-5f);
        EXPECT_NEAR(grey[c], 0.2140411f, 1e-5f);  // the sRGB curve at 0.5
    }
    EXPECT_EQ(cm.srgbToWorking(glm::vec3(0.0f)), glm::vec3(0.0f));
}

TEST_F(ColorTest, WritesConversionsForTheIntegrationTest) {
    ColorManager cm;
    const std::vector<glm::vec3> srgb = {{1, 1, 1},   {0.5f, 0.5f, 0.5f}, {1, 0, 0},
                                         {0, 1, 0},   {0, 0, 1},          {0.2f, 0.45f, 0.7f},
                                         {0.05f, 0.8f, 0.6f}};
    nlohmann::json j;
    j["config"] = cm.configSource();
    j["working"] = cm.workingSpace();
    for (const auto& c : srgb) {
        const glm::vec3 w = cm.srgbToWorking(c);
        const glm::vec3 lin = cm.convert(c, "sRGB - Texture", "Linear Rec.709 (sRGB)");
        j["srgb_to_working"].push_back({{"in", {c.r, c.g, c.b}}, {"out", {w.r, w.g, w.b}}});
        j["srgb_to_lin709"].push_back({{"in", {c.r, c.g, c.b}}, {"out", {lin.r, lin.g, lin.b}}});
    }
    // Working space → sRGB display through the ACES 1.0 SDR video view.
    const std::vector<glm::vec3> scene = {{0.18f, 0.18f, 0.18f}, {1, 1, 1}, {0.5f, 0.1f, 0.05f},
                                          {0.02f, 0.3f, 0.6f},    {4, 4, 4}};
    Image img(static_cast<int>(scene.size()), 1, {"R", "G", "B", "A"});
    for (std::size_t i = 0; i < scene.size(); ++i) {
        for (int c = 0; c < 3; ++c) img.at(static_cast<int>(i), 0, c) = scene[i][c];
        img.at(static_cast<int>(i), 0, 3) = 0.25f;
    }
    cm.toDisplay(img);
    j["display"] = cm.displayName();
    j["view"] = cm.viewName();
    for (std::size_t i = 0; i < scene.size(); ++i) {
        const int x = static_cast<int>(i);
        j["working_to_display"].push_back(
            {{"in", {scene[i].r, scene[i].g, scene[i].b}},
             {"out", {img.at(x, 0, 0), img.at(x, 0, 1), img.at(x, 0, 2)}}});
        EXPECT_EQ(img.at(x, 0, 3), 0.25f);  // alpha untouched
    }
    std::ofstream(mOut / "color_conversions.json") << j.dump(2) << "\n";
}

TEST_F(ColorTest, ToDisplayLeavesDataChannelsAndOrderAlone) {
    ColorManager cm;
    Image img(3, 2, {"mask", "B", "G", "R"}, 0.0f);
    for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 3; ++x) {
            img.at(x, y, 0) = 7.0f;
            img.at(x, y, 1) = img.at(x, y, 2) = img.at(x, y, 3) = 0.18f;
        }
    cm.toDisplay(img);
    EXPECT_EQ(img.at(2, 1, 0), 7.0f);
    EXPECT_GT(img.at(2, 1, 3), 0.3f);  // mid grey lands around 0.39 in the ACES SDR view
    EXPECT_LT(img.at(2, 1, 3), 0.5f);
    Image noRgb(1, 1, {"height"});
    EXPECT_NE(errorOf([&] { cm.toDisplay(noRgb); }).find("R, G, B"), std::string::npos);
}

TEST_F(ColorTest, DisplayViewSelectionListsAllowedNames) {
    ColorManager cm;
    cm.setDisplayView("sRGB - Display", "Raw");
    EXPECT_EQ(cm.viewName(), "Raw");
    Image img(1, 1, {"R", "G", "B"}, 2.5f);
    cm.toDisplay(img);
    EXPECT_EQ(img.at(0, 0, 0), 2.5f);  // the Raw view does nothing
    cm.setDisplayView("sRGB - Display");
    EXPECT_EQ(cm.viewName(), "ACES 1.0 - SDR Video");

    const std::string badView = errorOf([&] { cm.setDisplayView("sRGB - Display", "Filmic"); });
    EXPECT_NE(badView.find("'Filmic'"), std::string::npos) << badView;
    EXPECT_NE(badView.find("'ACES 1.0 - SDR Video'"), std::string::npos) << badView;
    const std::string badDisplay = errorOf([&] { cm.setDisplayView("P3 - Display", ""); });
    EXPECT_NE(badDisplay.find("'sRGB - Display'"), std::string::npos) << badDisplay;
    EXPECT_EQ(cm.viewName(), "ACES 1.0 - SDR Video");  // unchanged after an error
}

TEST_F(ColorTest, WorkingSpaceCanBeChosen) {
    ColorManager cm;
    cm.setWorkingSpace("");  // keeps the scene_linear role
    EXPECT_EQ(cm.workingSpace(), "ACEScg");
    cm.setWorkingSpace("lin_srgb");  // aliases resolve to the colour space's name
    EXPECT_EQ(cm.workingSpace(), "Linear Rec.709 (sRGB)");
    const glm::vec3 red = cm.srgbToWorking(glm::vec3(1, 0, 0));
    EXPECT_NEAR(red.r, 1.0f, 1e-5f);  // sRGB primaries stay pure in linear Rec.709
    EXPECT_NEAR(red.g, 0.0f, 1e-5f);
    Image img(1, 1, {"R", "G", "B"}, 0.18f);
    cm.toDisplay(img);  // the display processor follows the working space
    EXPECT_GT(img.at(0, 0, 0), 0.3f);

    const std::string unknown = errorOf([&] { cm.setWorkingSpace("ACEScg2"); });
    EXPECT_NE(unknown.find("'ACEScg2'"), std::string::npos) << unknown;
    EXPECT_NE(unknown.find("'ACEScg'"), std::string::npos) << unknown;
    EXPECT_NE(errorOf([&] { cm.setWorkingSpace("Raw"); }).find("data"), std::string::npos);
    EXPECT_EQ(cm.workingSpace(), "Linear Rec.709 (sRGB)");  // unchanged after an error
    cm.setDisplayView("", "Raw");  // empty display: the default one
    EXPECT_EQ(cm.displayName(), "sRGB - Display");
    EXPECT_EQ(cm.viewName(), "Raw");
}

TEST_F(ColorTest, ConfigPrecedenceAndErrors) {
    const fs::path cfg = mOut / "precedence.ocio";
    std::ofstream(cfg) << ColorManager::builtinConfigText();

    EXPECT_EQ(ColorManager(std::nullopt, cfg.string()).configSource(), cfg.string());
    EXPECT_EQ(ColorManager(cfg.string(), std::string("/nowhere.ocio")).configSource(),
              cfg.string());
    EXPECT_EQ(ColorManager(std::string(), std::string()).configSource(), "built-in");

    const std::string missing = errorOf([] { ColorManager(std::string("/no/such.ocio"), {}); });
    EXPECT_NE(missing.find("/no/such.ocio"), std::string::npos) << missing;
    const std::string uri = errorOf([] { ColorManager({}, std::string("ocio://default")); });
    EXPECT_NE(uri.find("2.2"), std::string::npos) << uri;

    const fs::path broken = mOut / "broken.ocio";
    std::ofstream(broken) << "ocio_profile_version: 2\nroles: [\n";
    EXPECT_NE(errorOf([&] { ColorManager(broken.string(), {}); }).find("broken.ocio"),
              std::string::npos);

    ColorManager cm;
    const std::string noSpace = errorOf([&] { cm.convert(glm::vec3(1), "ACEScg", "Rec.2020"); });
    EXPECT_NE(noSpace.find("'Rec.2020'"), std::string::npos) << noSpace;
    EXPECT_NE(noSpace.find("'Linear Rec.709 (sRGB)'"), std::string::npos) << noSpace;
}

namespace {
// How far the preview transform is from the exact one on `image`, in 8-bit code values: the
// largest difference of any channel, and the pixels with a channel more than 1 off.
struct CodeValueError {
    int worst = 0;
    std::size_t pixelsOverOne = 0, pixels = 0;
};
CodeValueError previewError(const ColorManager& cm, const Image& image) {
    Image exact = image, fast = image;
    cm.toDisplay(exact);
    cm.toDisplayPreview(fast);
    CodeValueError e;
    const std::size_t nch = image.channels.size();
    e.pixels = image.pixels.size() / nch;
    for (std::size_t p = 0; p < e.pixels; ++p) {
        int worst = 0;
        for (std::size_t c = 0; c < 3; ++c)
            worst = std::max(worst, std::abs(int(celwater::io::toDisplayByte(exact.pixels[p * nch + c])) -
                                             int(celwater::io::toDisplayByte(fast.pixels[p * nch + c]))));
        e.worst = std::max(e.worst, worst);
        e.pixelsOverOne += worst > 1;
    }
    return e;
}
}  // namespace

// The preview transform (baked tables) against the exact one, in 8-bit code values: the lossy
// path's tolerance (issue 8: at most 1 off on 99.9 % of the pixels, at most 4 anywhere). Colours
// from -0.01 to 64 in 2^(1/8) steps on each channel (every hue and saturation a render makes,
// and far beyond), plus mid-steps.
TEST_F(ColorTest, PreviewTransformIsWithinOneCodeValue) {
    ColorManager cm;
    std::vector<float> levels = {-0.01f, -0.001f, 0.0f};
    for (float e = -12.0f; e <= 6.0f; e += 0.125f) levels.push_back(std::exp2(e));
    for (float e = -12.0f; e <= 6.0f; e += 0.125f) levels.push_back(std::exp2(e + 0.0625f) * 1.003f);
    const int n = static_cast<int>(levels.size());
    Image grid(n * n, n, {"R", "G", "B"});
    for (int b = 0; b < n; ++b)
        for (int g = 0; g < n; ++g)
            for (int r = 0; r < n; ++r) {
                grid.at(g * n + r, b, 0) = levels[r];
                grid.at(g * n + r, b, 1) = levels[g];
                grid.at(g * n + r, b, 2) = levels[b];
            }
    const CodeValueError e = previewError(cm, grid);
    EXPECT_LE(e.worst, 4);
    EXPECT_LE(e.pixelsOverOne, e.pixels / 1000) << e.pixelsOverOne << " of " << e.pixels;
    // The Raw view has nothing to bake: the preview is the exact (no-op) transform.
    cm.setDisplayView("sRGB - Display", "Raw");
    Image raw(1, 1, {"R", "G", "B"}, 0.3f);
    cm.toDisplayPreview(raw);
    EXPECT_EQ(raw.at(0, 0, 0), 0.3f);
}

// The same bound on what previews really show: the first frame of each example's shot, rendered
// in the built-in config's working space (ACEScg) as `celwater render` renders it, at a quarter
// of 1920x1080 (the same colours, fewer pixels).
TEST_F(ColorTest, PreviewTransformOnExampleShots) {
    ColorManager cm;
    for (const char* file : {"ocean.json", "caustics.json", "wake.json", "longshore.json"}) {
        celwater::test::Loaded l = celwater::test::load(file, {"output.render_resolution=[480,270]",
                                                              "output.resolution=256"});
        l.context.workingSpace = cm.workingSpace();
        l.context.srgbToWorking = [&cm](const glm::vec3& c) { return cm.srgbToWorking(c); };
        l.effect = l.plugin->create(l.context);
        celwater::FrameData data = l.effect->evaluate(l.context.frames.start, nullptr);
        l.effect->render(data, l.settings);
        const CodeValueError e = previewError(cm, data.render);
        EXPECT_GT(e.pixels, 100000u) << file;
        EXPECT_LE(e.worst, 4) << file;
        EXPECT_LE(e.pixelsOverOne, e.pixels / 1000) << file << ": " << e.pixelsOverOne << " of " << e.pixels;
    }
}

// Tables of a made-up transform with the preview's shape: a cube, a curve, a cube, a curve;
// `exact` is the whole transform.
struct MadeUpLut {
    static void curve(float* rgb, std::size_t n) {
        for (std::size_t k = 0; k < 3 * n; ++k)
            rgb[k] = std::copysign(std::pow(std::fabs(rgb[k]), 0.7f), rgb[k]);
    }
    static void mix(float* rgb, std::size_t n) {
        for (std::size_t p = 0; p < n; ++p) {
            float* c = rgb + 3 * p;
            const float r = c[0], g = c[1], b = c[2], m = std::sqrt(std::fabs(r * g)) * 0.1f;
            c[0] = 0.7f * r + 0.2f * g + 0.1f * b + m;
            c[1] = 0.1f * r + 0.8f * g + 0.1f * b;
            c[2] = 0.05f * r + 0.15f * g + 0.8f * b - 0.5f * m;
        }
    }
    static void exact(float* rgb, std::size_t n) {
        mix(rgb, n);
        curve(rgb, n);
        mix(rgb, n);
        curve(rgb, n);
    }
    celwater::io::DisplayLut lut{{{mix, false}, {curve, true}, {mix, false}, {curve, true}}, exact};
};

// DisplayLut eight pixels at a time (AVX2) gives the same bits as one at a time, on every kind of
// pixel: inside the tables, on their nodes and edges (0, kLow, the top), ties between channels
// (the tetrahedral interpolation's cases), and outside (negative, too large, NaN, infinity),
// which both leave to the exact transform.
TEST(DisplayLutTest, EightAtATimeGivesTheSameBits) {
    using celwater::io::DisplayLut;
    if (!DisplayLut::wideAvailable()) GTEST_SKIP() << "this CPU has no AVX2: one path only";
    const MadeUpLut made;
    const DisplayLut& lut = made.lut;
    const auto exact = MadeUpLut::exact;
    std::mt19937 rng(8);
    std::uniform_real_distribution<float> octave(-14.0f, 8.5f);
    std::uniform_int_distribution<int> kind(0, 9);
    const float top = std::ldexp(1.0f, DisplayLut::kTopExp);
    const float special[] = {0.0f, -0.0f, std::ldexp(1.0f, DisplayLut::kTopExp - DisplayLut::kOctaves),
                             top, std::nextafter(top, 1e9f), -1e-3f, 1e30f,
                             std::numeric_limits<float>::quiet_NaN(),
                             std::numeric_limits<float>::infinity()};
    const std::size_t count = 40003;  // not a multiple of 8: the tail goes one at a time
    std::vector<float> in(3 * count);
    for (std::size_t p = 0; p < count; ++p) {
        const int k = kind(rng);
        for (int ch = 0; ch < 3; ++ch) {
            float v = std::exp2(octave(rng));
            if (k == 0) v = special[(p + ch) % std::size(special)];
            if (k == 1 && ch > 0) v = in[3 * p];  // grey: every fraction ties
            if (k == 2 && ch == 2) v = in[3 * p + 1];
            if (k == 3 && ch == 1) v = in[3 * p];
            in[3 * p + ch] = v;
        }
    }
    std::vector<float> wide = in, one = in;
    lut.apply(wide.data(), count, true);
    lut.apply(one.data(), count, false);
    std::size_t differ = 0;
    for (std::size_t k = 0; k < wide.size(); ++k)
        differ += std::memcmp(&wide[k], &one[k], sizeof(float)) != 0;
    EXPECT_EQ(differ, 0u);
    // Pixels outside the first cube (a channel negative, past its top, NaN) took the exact
    // transform.
    std::size_t outside = 0;
    for (std::size_t p = 0; p < count; ++p) {
        const float* c = &in[3 * p];
        if (!std::any_of(c, c + 3, [&](float v) { return !(v >= 0.0f && v <= top); })) continue;
        float want[3] = {c[0], c[1], c[2]};
        exact(want, 1);
        for (int ch = 0; ch < 3; ++ch)
            EXPECT_TRUE(std::memcmp(&want[ch], &wide[3 * p + ch], sizeof(float)) == 0 ||
                        (std::isnan(want[ch]) && std::isnan(wide[3 * p + ch])))
                << "pixel " << p;
        ++outside;
    }
    EXPECT_GT(outside, 1000u);
}

// A run of equal pixels is transformed once (DisplayLut::apply): the result is what each pixel
// transformed alone gives, whatever the runs: long and short, across the chunks of 1024 pixels,
// neighbours that compare equal but differ in bits (0 and -0), NaN and pixels outside the tables.
TEST(DisplayLutTest, RepeatedPixelsGiveWhatEachPixelAloneGives) {
    const MadeUpLut made;
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> octave(-14.0f, 8.5f);
    std::uniform_int_distribution<int> runLength(1, 3000), kind(0, 5);
    const float special[] = {0.0f, -0.0f, -1e-3f, 1e30f, std::numeric_limits<float>::quiet_NaN()};
    std::vector<float> in;
    while (in.size() < 3 * 50000) {
        float c[3];
        const int k = kind(rng);
        for (int ch = 0; ch < 3; ++ch)
            c[ch] = k == 0 ? special[(in.size() / 3 + ch) % std::size(special)]
                           : std::exp2(octave(rng));
        if (k >= 4 && !in.empty()) {  // the last pixel but its blue: another value, or 0 and -0
            std::copy(in.end() - 3, in.end(), c);
            c[2] = k == 4 ? std::nextafter(c[2], 1e9f) : (std::signbit(c[2]) ? 0.0f : -0.0f);
            if (k == 5) in.end()[-1] = std::signbit(c[2]) ? 0.0f : -0.0f;
        }
        for (int n = k == 1 ? 1 : runLength(rng); n > 0; --n) in.insert(in.end(), c, c + 3);
    }
    const std::size_t count = in.size() / 3;
    std::vector<float> together = in, alone = in;
    made.lut.apply(together.data(), count);
    for (std::size_t p = 0; p < count; ++p) made.lut.apply(&alone[3 * p], 1);
    std::size_t differ = 0;
    for (std::size_t k = 0; k < together.size(); ++k)
        differ += std::memcmp(&together[k], &alone[k], sizeof(float)) != 0 &&
                  !(std::isnan(together[k]) && std::isnan(alone[k]));
    EXPECT_EQ(differ, 0u);
}
