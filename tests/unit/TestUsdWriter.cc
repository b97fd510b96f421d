// UsdStageWriter on a synthetic job. Writes `single/` and `clips/` stages into
// $CELWATER_USD_TEST_OUT (default: a fresh temporary folder) for tests/integration/test_usd.py,
// which reads them back with usd-core.
#include "io/usd/usd_writer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <iterator>
#include <sstream>
#include <thread>

#include <unistd.h>

namespace fs = std::filesystem;
using namespace celwater;
using celwater::io::OutputPaths;
using celwater::io::UsdMode;
using celwater::io::UsdStageInfo;
using celwater::io::UsdStageWriter;

namespace {

const std::vector<int> kFrames{1001, 1002, 1003, 1004};

fs::path outRoot() {
    static const fs::path root = [] {
        const char* env = std::getenv("CELWATER_USD_TEST_OUT");
        if (env && *env) return fs::path(env);
        return fs::temp_directory_path() / ("celwater-usd-test-" + std::to_string(::getpid()));
    }();
    return root;
}

fs::path freshDir(const std::string& name) {
    fs::path dir = outRoot() / name;
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

// A size x size grid on the water plane with travelling sine waves (analytic velocities).
FrameData makeFrame(int frame, int size = 16) {
    FrameData d;
    d.frame = frame;
    const double t = frame / 24.0;
    SurfaceMesh& m = d.surface;
    m.nu = size;
    m.nv = size;
    for (int j = 0; j < m.nv; ++j) {
        for (int i = 0; i < m.nu; ++i) {
            const float x = static_cast<float>(i) * 0.5f, z = static_cast<float>(j) * 0.5f;
            const double phase = 0.8 * x + 0.3 * z - 2.0 * t;
            const float y = static_cast<float>(0.1 * std::sin(phase));
            const float dydt = static_cast<float>(-0.2 * std::cos(phase));
            m.points.emplace_back(x, y, z);
            glm::vec3 n(-0.08f * std::cos(phase), 1.0f, -0.03f * std::cos(phase));
            m.normals.push_back(n / std::sqrt(n.x * n.x + n.y * n.y + n.z * n.z));
            m.velocities.emplace_back(0.0f, dydt, 0.0f);
            m.accelerations.emplace_back(0.0f, static_cast<float>(-0.4 * std::sin(phase)), 0.0f);
            m.st.emplace_back(i / (size - 1.0f), j / (size - 1.0f));
        }
    }
    auto layer = [](std::string name, bool color, std::string input) {
        TextureLayer l;
        l.name = std::move(name);
        l.hasColor = color;
        l.materialInput = std::move(input);
        l.image = Image(4, 4, color ? std::vector<std::string>{"R", "G", "B"}
                                    : std::vector<std::string>{"Y"});
        return l;
    };
    d.layers.push_back(layer("foam", false, "diffuse"));
    d.layers.push_back(layer("caustics", true, "emissive"));
    d.layers.push_back(layer("displacement", false, "displacement"));
    d.layers.push_back(layer("scatter", true, ""));
    for (const char* name : {"height", "mask"}) {
        HeightField f;
        f.name = name;
        f.nx = 8;
        f.nz = 8;
        f.voxelSize = 1.0;
        f.origin = glm::dvec2(-4.0, -4.0);
        f.values.assign(64, 0.5f);
        d.fields.push_back(f);
    }
    d.camera.xform.translate = glm::dvec3(4.0, 3.0 + 0.1 * (frame - 1001), 12.0);
    d.camera.xform.rotateXYZ = glm::vec3(-15.0f, 0.0f, 0.0f);
    d.camera.focalLength = 35.0f;
    d.props.push_back(Prop{"Ship", "",
                           Xform{glm::dvec3(0.5 * (frame - 1001), 0.0, 2.0),
                                 glm::vec3(0.0f, 10.0f, 0.0f)}});
    DistantLight sun;
    sun.xform.rotateXYZ = glm::vec3(-40.0f, 30.0f, 0.0f);
    sun.intensity = 3.0f;
    d.lights.push_back(sun);
    return d;
}

UsdStageInfo makeInfo(const fs::path& dir, UsdMode mode) {
    UsdStageInfo info{OutputPaths(dir, "shot"), kFrames, 24.0, mode, "ACEScg"};
    return info;
}

using FrameOf = FrameData (*)(int frame);
FrameData plainFrame(int frame) { return makeFrame(frame); }

// Adds `order` with `threads` threads, then finishes. Returns every path written.
std::vector<std::string> writeStage(const fs::path& dir, UsdMode mode, std::vector<int> order,
                                    int threads, FrameOf makeFrame = plainFrame) {
    UsdStageWriter writer(makeInfo(dir, mode), makeFrame(1003));
    std::vector<std::vector<std::string>> perThread(threads);
    std::vector<std::thread> pool;
    for (int k = 0; k < threads; ++k) {
        pool.emplace_back([&, k] {
            for (std::size_t i = k; i < order.size(); i += threads) {
                for (std::string& s : writer.addFrame(makeFrame(order[i])))
                    perThread[k].push_back(std::move(s));
                // Clips: the job's first frame also writes the frame-independent layers.
                if (order[i] == kFrames.front())
                    for (std::string& s : writer.writeStructureLayers(makeFrame(order[i])))
                        perThread[k].push_back(std::move(s));
            }
        });
    }
    for (std::thread& t : pool) t.join();
    std::vector<std::string> all;
    for (auto& v : perThread) all.insert(all.end(), v.begin(), v.end());
    for (std::string& s : writer.finish()) all.push_back(std::move(s));
    std::sort(all.begin(), all.end());
    return all;
}

std::vector<std::string> filesUnder(const fs::path& dir) {
    std::vector<std::string> out;
    for (const auto& e : fs::recursive_directory_iterator(dir))
        if (e.is_regular_file()) out.push_back(fs::relative(e.path(), dir).string());
    std::sort(out.begin(), out.end());
    return out;
}

std::string readAll(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
}

std::vector<std::string> expectedCommon() {
    return {"layers/camera.usda", "layers/lights.usda",     "layers/props.usda",
            "layers/water_height.usda", "layers/water_look.usda", "layers/water_mesh.usda",
            "shot.dcc.json", "shot.usda"};
}

}  // namespace

TEST(UsdWriter, SingleLayer) {
    const fs::path dir = freshDir("single");
    std::vector<std::string> written =
        writeStage(dir, UsdMode::Single, {1004, 1001, 1003, 1002}, 3);
    std::vector<std::string> expected = expectedCommon();
    expected.push_back("layers/water_mesh.usdc");
    std::sort(expected.begin(), expected.end());
    EXPECT_EQ(written, expected);
    EXPECT_EQ(filesUnder(dir), expected);  // no temporaries left behind
    EXPECT_NE(readAll(dir / "shot.usda").find("./layers/camera.usda"), std::string::npos);
}

TEST(UsdWriter, Clips) {
    const fs::path dir = freshDir("clips");
    std::vector<std::string> written =
        writeStage(dir, UsdMode::Clips, {1002, 1004, 1001, 1003}, 4);
    std::vector<std::string> expected = expectedCommon();
    for (const char* s : {"layers/water_mesh.topology.usdc", "layers/water_mesh.manifest.usdc",
                          "layers/water_mesh.extent.usda", "layers/clips/water_mesh.1001.usdc", "layers/clips/water_mesh.1002.usdc",
                          "layers/clips/water_mesh.1003.usdc", "layers/clips/water_mesh.1004.usdc"})
        expected.push_back(s);
    std::sort(expected.begin(), expected.end());
    EXPECT_EQ(written, expected);
    EXPECT_EQ(filesUnder(dir), expected);
}

// Same inputs, other frame order and thread count: the same bytes.
TEST(UsdWriter, Deterministic) {
    for (UsdMode mode : {UsdMode::Single, UsdMode::Clips}) {
        const std::string name = mode == UsdMode::Single ? "single" : "clips";
        const fs::path a = freshDir("det_" + name + "_a"), b = freshDir("det_" + name + "_b");
        writeStage(a, mode, {1001, 1002, 1003, 1004}, 1);
        writeStage(b, mode, {1003, 1001, 1004, 1002}, 4);
        ASSERT_EQ(filesUnder(a), filesUnder(b));
        for (const std::string& f : filesUnder(a))
            EXPECT_EQ(readAll(a / f), readAll(b / f)) << name << ": " << f;
        fs::remove_all(a);
        fs::remove_all(b);
    }
}

// A farm job into `farm`: two frame tasks write clips and records (the first frame's task also
// the structure layers), a last step writes the rest from the records alone. The same bytes as
// one process writing everything (into `one`), whichever frame serves as structure.
void expectFarmMatchesOneProcess(const fs::path& one, const fs::path& farm, FrameOf makeFrame) {
    writeStage(one, UsdMode::Clips, kFrames, 2, makeFrame);
    std::map<int, std::string> records;
    {
        UsdStageWriter taskA(makeInfo(farm, UsdMode::Clips), makeFrame(1002));
        UsdStageWriter taskB(makeInfo(farm, UsdMode::Clips), makeFrame(1004));
        taskB.addFrame(makeFrame(1004));
        taskA.addFrame(makeFrame(1001));
        taskA.writeStructureLayers(makeFrame(1001));
        taskB.addFrame(makeFrame(1003));
        taskA.addFrame(makeFrame(1002));
        for (int f : {1001, 1002}) records[f] = taskA.samplesRecord(makeFrame(f));
        for (int f : {1003, 1004}) records[f] = taskB.samplesRecord(makeFrame(f));
    }
    UsdStageWriter last(makeInfo(farm, UsdMode::Clips), records.at(1001));
    for (int f : {1004, 1002, 1003, 1001}) last.addSamplesRecord(f, records.at(f));
    last.finish();
    ASSERT_EQ(filesUnder(one), filesUnder(farm));
    for (const std::string& f : filesUnder(one))
        EXPECT_EQ(readAll(one / f), readAll(farm / f)) << f;
    fs::remove_all(one);
    fs::remove_all(farm);
}

TEST(UsdWriter, FarmChunksMatchOneProcess) {
    expectFarmMatchesOneProcess(freshDir("farm_one"), freshDir("farm_chunks"), plainFrame);
}

// A repeating surface (FrameData::surfaceRepeat): the copies' PointInstancer is written by the
// last step, in both modes, placed by the period of the stage's first frame; a farm gives the
// same bytes as one process whichever frame gave the structure. The period here changes a
// little from frame to frame (the last column stretched), as float rounding of a displaced
// periodic mesh does.
FrameData repeatingFrame(int frame) {
    FrameData d = makeFrame(frame);
    d.surfaceRepeat = 2;
    for (int j = 0; j < d.surface.nv; ++j)
        d.surface.points[static_cast<std::size_t>(j) * d.surface.nu + d.surface.nu - 1].x +=
            1e-3f * static_cast<float>(frame - 1000);
    return d;
}

TEST(UsdWriter, RepeatingSurfaceTiles) {
    for (UsdMode mode : {UsdMode::Single, UsdMode::Clips}) {
        const fs::path dir = freshDir("tiles");
        UsdStageWriter writer(makeInfo(dir, mode), repeatingFrame(1003));
        for (int f : {1004, 1002, 1001, 1003}) writer.addFrame(repeatingFrame(f));
        if (mode == UsdMode::Clips) writer.writeStructureLayers(repeatingFrame(1001));
        const std::vector<std::string> written = writer.finish();
        EXPECT_NE(std::find(written.begin(), written.end(), "layers/water_tiles.usda"),
                  written.end());
        const std::string tiles = readAll(dir / "layers" / "water_tiles.usda");
        EXPECT_NE(tiles.find("def PointInstancer \"Tiles\""), std::string::npos) << tiles;
        EXPECT_NE(tiles.find("prepend references = </World/FX/Water/Geom>"), std::string::npos)
            << tiles;
        // Frame 1001's period: 7.5 + 0.001 along X, 7.5 along Z; 24 copies, (0, 0) left out.
        EXPECT_NE(tiles.find("(-15.002, 0, -15)"), std::string::npos) << tiles;
        EXPECT_NE(tiles.find("(15.002, 0, 15)"), std::string::npos) << tiles;
        EXPECT_EQ(tiles.find("(0, 0, 0)"), std::string::npos) << tiles;
        EXPECT_NE(readAll(dir / "shot.usda").find("./layers/water_tiles.usda"), std::string::npos);
    }
    expectFarmMatchesOneProcess(freshDir("tiles_one"), freshDir("tiles_farm"), repeatingFrame);
    fs::remove_all(outRoot() / "tiles");
}

TEST(UsdWriter, Errors) {
    const fs::path dir = freshDir("errors");
    {
        UsdStageWriter writer(makeInfo(dir, UsdMode::Single), makeFrame(1001));
        EXPECT_THROW(writer.addFrame(makeFrame(999)), std::runtime_error);  // not a job frame
        FrameData sub = makeFrame(1001);
        sub.frame = 1001.5;
        EXPECT_THROW(writer.samplesRecord(sub), std::runtime_error);
        FrameData bad = makeFrame(1001);
        bad.surface.points.pop_back();
        EXPECT_THROW(writer.addFrame(bad), std::runtime_error);
        writer.addFrame(makeFrame(1001));
        try {
            writer.finish();  // frames 1002-1004 missing in single mode
            ADD_FAILURE() << "finish() did not throw";
        } catch (const std::runtime_error& e) {
            EXPECT_NE(std::string(e.what()).find("1002"), std::string::npos) << e.what();
        }
    }
    {
        FrameData negative = makeFrame(1001);
        negative.surfaceRepeat = -1;
        EXPECT_THROW(UsdStageWriter(makeInfo(dir, UsdMode::Single), negative), std::runtime_error);
    }
    {
        FrameData unknown = makeFrame(1001);
        unknown.layers[0].materialInput = "specular";
        EXPECT_THROW(UsdStageWriter(makeInfo(dir, UsdMode::Single), unknown), std::runtime_error);
    }
    {
        // The output folder is a regular file: the error names the file.
        std::ofstream(dir / "blocker") << "x";
        UsdStageWriter writer(makeInfo(dir / "blocker", UsdMode::Clips), makeFrame(1001));
        try {
            writer.addFrame(makeFrame(1001));
            ADD_FAILURE() << "addFrame() did not throw";
        } catch (const std::runtime_error& e) {
            EXPECT_NE(std::string(e.what()).find("water_mesh.1001.usdc"), std::string::npos)
                << e.what();
        }
    }
    fs::remove_all(dir);
}

// USD_LAYOUT §10's size (256 x 256 vertices, 100 frames), 4 threads; only with CELWATER_USD_PERF=1.
TEST(UsdWriter, LargeJobTiming) {
    if (!std::getenv("CELWATER_USD_PERF")) GTEST_SKIP() << "set CELWATER_USD_PERF=1 to run";
    std::vector<int> frames;
    for (int f = 1001; f <= 1100; ++f) frames.push_back(f);
    for (UsdMode mode : {UsdMode::Clips, UsdMode::Single}) {
        const fs::path dir = freshDir("large");
        const auto start = std::chrono::steady_clock::now();
        UsdStageInfo info{OutputPaths(dir, "shot"), frames, 24.0, mode, "ACEScg"};
        UsdStageWriter writer(info, makeFrame(1001, 256));
        std::vector<std::thread> pool;
        for (int k = 0; k < 4; ++k)
            pool.emplace_back([&, k] {
                for (std::size_t i = k; i < frames.size(); i += 4)
                    writer.addFrame(makeFrame(frames[i], 256));
            });
        for (std::thread& t : pool) t.join();
        writer.finish();
        const double s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        std::uintmax_t bytes = 0;
        for (const auto& e : fs::recursive_directory_iterator(dir))
            if (e.is_regular_file()) bytes += e.file_size();
        std::printf("%s: %.2f s, %.1f MB\n", mode == UsdMode::Clips ? "clips" : "single", s,
                    bytes / 1e6);
        fs::remove_all(dir);
    }
}
