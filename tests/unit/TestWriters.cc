// The EXR, VDB and PNG writers: read back with the libraries' own readers, same bytes twice,
// clear errors, and no temporary left behind. WritesSamplesForTheIntegrationTest leaves files in
// $CELWATER_TEST_OUT (if set) for tests/integration/test_writers.py to check with other readers.
#include "io/color/color.h"
#include "io/exr/exr_writer.h"
#include "io/exr/half_convert.h"
#include "io/preview/preview_writer.h"
#include "io/vdb/vdb_writer.h"
#include "TestUtil.h"

#include <Imath/half.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <openvdb/openvdb.h>
#include <tbb/global_control.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <stdexcept>

namespace fs = std::filesystem;
using celwater::HeightField;
using celwater::Image;
using celwater::TextureLayer;
namespace cio = celwater::io;

class WritersTest : public ::testing::Test {
protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        mDir = fs::path(::testing::TempDir()) / "celwater_writers" / info->name();
        fs::remove_all(mDir);
        fs::create_directories(mDir);
    }
    void TearDown() override {
        if (!HasFailure()) fs::remove_all(mDir);
    }

    static Image pattern(int w, int h, std::vector<std::string> channels) {
        Image img(w, h, std::move(channels));
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                for (int c = 0; c < img.channelCount(); ++c)
                    img.at(x, y, c) = 0.013f * x - 0.021f * y + 0.5f * c + (y == 0 ? 3.0f : 0.0f);
        return img;
    }
    static std::vector<HeightField> fields(int nx, int nz) {
        HeightField h;
        h.name = "height";
        h.nx = nx;
        h.nz = nz;
        h.voxelSize = 0.25;
        h.origin = {-3.0, 2.0};
        h.values.resize(static_cast<std::size_t>(nx) * nz);
        for (int k = 0; k < nz; ++k)
            for (int i = 0; i < nx; ++i)
                h.values[static_cast<std::size_t>(k) * nx + i] = 0.01f * i - 0.37f * k + 1e-3f;
        h.values[0] = 0.0f;  // equal to the background: must still be an active voxel
        HeightField m = h;
        m.name = "mask";
        for (std::size_t i = 0; i < m.values.size(); ++i) m.values[i] = (i % 3) ? 1.0f : 0.0f;
        return {h, m};
    }
    static std::string bytesOf(const fs::path& p) {
        std::ifstream in(p, std::ios::binary);
        return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    }
    // Names in the folder other than `keep` (e.g. temporaries).
    std::vector<std::string> strays(const std::vector<std::string>& keep = {}) const {
        std::vector<std::string> out;
        for (const auto& e : fs::directory_iterator(mDir)) {
            const std::string n = e.path().filename().string();
            if (std::find(keep.begin(), keep.end(), n) == keep.end()) out.push_back(n);
        }
        return out;
    }
    static std::string errorOf(const std::function<void()>& f) { return celwater::test::errorOf(f); }
    static fs::path testOut() { return celwater::test::testOut(); }

    fs::path mDir;
};

TEST_F(WritersTest, ExrReadsBackWithNamesHalfAndHeader) {
    const Image img = pattern(37, 23, {"R", "G", "B", "A"});
    cio::ExrOptions o;
    o.colorSpace = "ACEScg";
    o.layerName = "caustics";
    o.frame = 1001;
    o.dataChannels = {"A"};
    const fs::path path = mDir / "caustics.1001.exr";
    cio::writeExr(path, img, o);
    EXPECT_EQ(strays({"caustics.1001.exr"}), std::vector<std::string>{});

    auto in = OIIO::ImageInput::open(path.string());
    ASSERT_TRUE(in) << OIIO::geterror();
    const OIIO::ImageSpec& spec = in->spec();
    EXPECT_EQ(spec.width, 37);
    EXPECT_EQ(spec.height, 23);
    EXPECT_EQ(spec.channelnames, img.channels);
    EXPECT_EQ(spec.format, OIIO::TypeDesc::HALF);
    EXPECT_EQ(spec.get_string_attribute("compression"), "piz");
    EXPECT_EQ(spec.get_string_attribute("colorspace"), "ACEScg");
    EXPECT_EQ(spec.get_string_attribute("celwater/layer"), "caustics");
    EXPECT_EQ(spec.get_int_attribute("celwater/frame"), 1001);
    EXPECT_EQ(spec.get_string_attribute("celwater/dataChannels"), "A");
    EXPECT_EQ(spec.get_string_attribute("DateTime"), "");  // no clock in the header
    const OIIO::ParamValue* chroma = spec.find_attribute("chromaticities");
    ASSERT_NE(chroma, nullptr);
    ASSERT_EQ(chroma->type(), OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, 8));
    const float* c = static_cast<const float*>(chroma->data());
    const float ap1[8] = {0.713f, 0.293f, 0.165f, 0.830f, 0.128f, 0.044f, 0.32168f, 0.33767f};
    for (int i = 0; i < 8; ++i) EXPECT_FLOAT_EQ(c[i], ap1[i]) << i;

    std::vector<float> back(img.pixels.size());
    ASSERT_TRUE(in->read_image(0, 0, 0, 4, OIIO::TypeDesc::FLOAT, back.data()));
    for (std::size_t i = 0; i < back.size(); ++i)
        ASSERT_EQ(back[i], static_cast<float>(Imath::half(img.pixels[i]))) << i;
    EXPECT_NEAR(back[0], 3.0f, 1e-3f);  // row 0 is the first scanline (the top)
}

TEST_F(WritersTest, ExrSameBytesTwiceAndEveryCompression) {
    const Image img = pattern(64, 40, {"R", "G", "B"});
    for (const std::string& comp : cio::exrCompressions()) {
        cio::ExrOptions o;
        o.compression = comp;
        o.colorSpace = "Linear Rec.709 (sRGB)";
        const fs::path a = mDir / ("a_" + comp + ".exr"), b = mDir / ("b_" + comp + ".exr");
        cio::writeExr(a, img, o);
        cio::writeExr(b, img, o);
        EXPECT_EQ(bytesOf(a), bytesOf(b)) << comp;
        auto in = OIIO::ImageInput::open(a.string());
        ASSERT_TRUE(in) << comp;
        EXPECT_EQ(in->spec().get_string_attribute("compression"), comp);
        const float* chroma =
            static_cast<const float*>(in->spec().find_attribute("chromaticities")->data());
        EXPECT_FLOAT_EQ(chroma[6], 0.3127f);  // D65
        if (comp == "none" || comp == "rle" || comp == "zips" || comp == "zip" || comp == "piz" ||
            comp == "pxr24") {
            std::vector<float> back(img.pixels.size());
            ASSERT_TRUE(in->read_image(0, 0, 0, 3, OIIO::TypeDesc::FLOAT, back.data()));
            for (std::size_t i = 0; i < back.size(); ++i)
                ASSERT_EQ(back[i], static_cast<float>(Imath::half(img.pixels[i])))
                    << comp << " " << i;
        }
    }
}

TEST_F(WritersTest, SameBytesWhateverTheThreadCount) {
    const Image img = pattern(300, 200, {"R", "G", "B", "A"});
    cio::ColorManager cm;
    cio::setExrThreads(4);
    cio::writeExr(mDir / "many.exr", img, {});
    cio::writePreviewPng(mDir / "many.png", img, cm);
    cio::setExrThreads(1);
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        cio::writeExr(mDir / "one.exr", img, {});
        cio::writePreviewPng(mDir / "one.png", img, cm);
    }
    cio::setExrThreads(0);
    EXPECT_EQ(bytesOf(mDir / "many.exr"), bytesOf(mDir / "one.exr"));
    EXPECT_EQ(bytesOf(mDir / "many.png"), bytesOf(mDir / "one.png"));
}

TEST_F(WritersTest, ExrUnknownCompressionThrowsNamingItAndWritesNothing) {
    cio::ExrOptions o;
    o.compression = "lzma";
    const std::string err =
        errorOf([&] { cio::writeExr(mDir / "x.exr", pattern(4, 4, {"Y"}), o); });
    EXPECT_NE(err.find("'lzma'"), std::string::npos) << err;
    EXPECT_NE(err.find("piz"), std::string::npos) << err;
    EXPECT_EQ(strays(), std::vector<std::string>{});
}

TEST_F(WritersTest, ExrErrorsLeaveNoTemporary) {
    Image bad = pattern(4, 4, {"R", "G", "B"});
    bad.pixels.pop_back();
    EXPECT_NE(errorOf([&] { cio::writeExr(mDir / "x.exr", bad, {}); }).find("expected"),
              std::string::npos);
    EXPECT_NE(errorOf([&] { cio::writeExr(mDir / "x.exr", pattern(2, 2, {"R", "R"}), {}); })
                  .find("twice"),
              std::string::npos);
    // A failure after the temporary is complete: the final name is a folder, so the rename fails.
    fs::create_directories(mDir / "taken.exr" / "inside");
    EXPECT_NE(errorOf([&] { cio::writeExr(mDir / "taken.exr", pattern(4, 4, {"Y"}), {}); }),
              "");
    EXPECT_EQ(strays({"taken.exr"}), std::vector<std::string>{});
}

TEST_F(WritersTest, LayerExrTagsColourAndData) {
    TextureLayer foam;
    foam.name = "foam";
    foam.hasColor = true;
    foam.image = pattern(8, 8, {"R", "G", "B", "A", "coverage"});
    cio::ExrOptions o;
    o.frame = 7;
    cio::writeLayerExr(mDir / "foam.exr", foam, "ACEScg", o);
    TextureLayer mask;
    mask.name = "mask";
    mask.image = pattern(8, 8, {"mask"});
    cio::writeLayerExr(mDir / "mask.exr", mask, "ACEScg", o);

    auto colour = OIIO::ImageInput::open((mDir / "foam.exr").string());
    ASSERT_TRUE(colour);
    EXPECT_EQ(colour->spec().get_string_attribute("colorspace"), "ACEScg");
    EXPECT_EQ(colour->spec().get_string_attribute("celwater/dataChannels"), "A,coverage");
    EXPECT_EQ(colour->spec().get_string_attribute("celwater/layer"), "foam");
    EXPECT_EQ(colour->spec().get_int_attribute("celwater/frame"), 7);
    auto data = OIIO::ImageInput::open((mDir / "mask.exr").string());
    ASSERT_TRUE(data);
    EXPECT_EQ(data->spec().get_string_attribute("colorspace"), "Raw");
    // The working space's primaries (the contract), though the channels are data, not colour.
    const OIIO::ParamValue* dataChroma = data->spec().find_attribute("chromaticities");
    ASSERT_NE(dataChroma, nullptr);
    EXPECT_FLOAT_EQ(static_cast<const float*>(dataChroma->data())[0], 0.713f);
    // A mask alone is also written as Y, which readers of R, G, B, A or luminance take.
    EXPECT_EQ(data->spec().get_string_attribute("celwater/dataChannels"), "mask,Y");
    ASSERT_EQ(data->spec().nchannels, 2);
    std::vector<float> both(static_cast<std::size_t>(data->spec().width) * data->spec().height * 2);
    ASSERT_TRUE(data->read_image(0, 0, 0, 2, OIIO::TypeDesc::FLOAT, both.data()));
    for (std::size_t i = 0; i < both.size(); i += 2) ASSERT_EQ(both[i], both[i + 1]);
}

TEST_F(WritersTest, AutoCompressionPicksPizForContinuousToneAndZipForTheRest) {
    cio::ExrOptions o;
    o.compression = cio::kAutoCompression;
    TextureLayer flat;
    flat.name = "foam";
    flat.image = pattern(64, 64, {"foam"});
    TextureLayer tone = flat;
    tone.name = "displacement";
    tone.continuousTone = true;
    cio::writeLayerExr(mDir / "flat.exr", flat, "ACEScg", o);
    cio::writeLayerExr(mDir / "tone.exr", tone, "ACEScg", o);
    auto compression = [&](const char* file) {
        auto in = OIIO::ImageInput::open((mDir / file).string());
        return in ? std::string(in->spec().get_string_attribute("compression")) : std::string("unreadable");
    };
    EXPECT_EQ(compression("flat.exr"), "zip");
    EXPECT_EQ(compression("tone.exr"), "piz");
    // zlib level 1, not OpenEXR's 6: the same pixels written as plain zip differ in bytes.
    o.compression = "zip";
    cio::writeLayerExr(mDir / "zip6.exr", flat, "ACEScg", o);
    EXPECT_NE(bytesOf(mDir / "flat.exr"), bytesOf(mDir / "zip6.exr"));
}

TEST_F(WritersTest, VdbReadsBackAsSlabWithWorldPlacement) {
    const auto in = fields(19, 11);
    cio::VdbOptions o;
    o.frame = 1001;
    const fs::path path = mDir / "height.1001.vdb";
    cio::writeHeightVdb(path, in, o);
    EXPECT_EQ(strays({"height.1001.vdb"}), std::vector<std::string>{});

    openvdb::io::File file(path.string());
    file.open();
    EXPECT_EQ(file.getMetadata()->metaValue<int32_t>("celwater:frame"), 1001);
    auto grids = file.getGrids();
    ASSERT_EQ(grids->size(), 2u);
    for (std::size_t g = 0; g < 2; ++g) {
        auto grid = openvdb::gridPtrCast<openvdb::FloatGrid>((*grids)[g]);
        ASSERT_TRUE(grid);
        EXPECT_EQ(grid->getName(), in[g].name);
        EXPECT_EQ(grid->activeVoxelCount(), static_cast<openvdb::Index64>(19 * 11));
        EXPECT_EQ(grid->voxelSize(), openvdb::Vec3d(0.25));
        EXPECT_EQ(grid->getGridClass(), openvdb::GRID_UNKNOWN);
        EXPECT_EQ(grid->metaValue<int32_t>("celwater:frame"), 1001);
        EXPECT_EQ(grid->metaValue<std::string>("celwater:units"), "meters");
        EXPECT_EQ(grid->indexToWorld(openvdb::Coord(0, 0, 0)), openvdb::Vec3d(-3.0, 0.0, 2.0));
        EXPECT_EQ(grid->indexToWorld(openvdb::Coord(4, 0, 2)), openvdb::Vec3d(-2.0, 0.0, 2.5));
        const openvdb::CoordBBox box = grid->evalActiveVoxelBoundingBox();
        EXPECT_EQ(box, openvdb::CoordBBox(openvdb::Coord(0, 0, 0), openvdb::Coord(18, 0, 10)));
        auto acc = grid->getConstAccessor();
        for (int k = 0; k < 11; ++k)
            for (int i = 0; i < 19; ++i) {
                ASSERT_TRUE(acc.isValueOn(openvdb::Coord(i, 0, k)));
                ASSERT_EQ(acc.getValue(openvdb::Coord(i, 0, k)), in[g].values[k * 19 + i]);
            }
    }
    file.close();
}

TEST_F(WritersTest, VdbSameBytesTwiceWithAValidUuid) {
    const auto in = fields(70, 45);
    cio::writeHeightVdb(mDir / "a.vdb", in);
    cio::writeHeightVdb(mDir / "b.vdb", in);
    const std::string a = bytesOf(mDir / "a.vdb");
    EXPECT_EQ(a, bytesOf(mDir / "b.vdb"));
    auto other = in;
    other[0].values[5] += 1.0f;
    cio::writeHeightVdb(mDir / "c.vdb", other);
    openvdb::io::File fa((mDir / "a.vdb").string()), fc((mDir / "c.vdb").string());
    fa.open();
    fc.open();
    EXPECT_NE(fa.getUniqueTag(), fc.getUniqueTag());  // different content, different UUID
    EXPECT_EQ(fa.getUniqueTag().size(), 36u);
    EXPECT_EQ(fa.getUniqueTag()[14], '5');  // name-based (version 5)
}

TEST_F(WritersTest, VdbErrorsLeaveNothing) {
    auto bad = fields(4, 4);
    bad[1].values.pop_back();
    EXPECT_NE(errorOf([&] { cio::writeHeightVdb(mDir / "h.vdb", bad); }).find("'mask'"),
              std::string::npos);
    auto dup = fields(4, 4);
    dup[1].name = "height";
    EXPECT_NE(errorOf([&] { cio::writeHeightVdb(mDir / "h.vdb", dup); }).find("two"),
              std::string::npos);
    EXPECT_NE(errorOf([&] { cio::writeHeightVdb(mDir / "h.vdb", {}); }), "");
    fs::create_directories(mDir / "taken.vdb" / "inside");
    EXPECT_NE(errorOf([&] { cio::writeHeightVdb(mDir / "taken.vdb", fields(4, 4)); }), "");
    EXPECT_EQ(strays({"taken.vdb"}), std::vector<std::string>{});
}

TEST_F(WritersTest, PreviewPngRoundTrip) {
    cio::ColorManager cm;
    Image img = pattern(33, 17, {"R", "G", "B", "A"});
    for (float& v : img.pixels) v = std::abs(v) * 0.3f;
    cio::writePreviewPng(mDir / "p.png", img, cm);
    cio::writePreviewPng(mDir / "q.png", img, cm);
    EXPECT_EQ(bytesOf(mDir / "p.png"), bytesOf(mDir / "q.png"));
    auto in = OIIO::ImageInput::open((mDir / "p.png").string());
    ASSERT_TRUE(in);
    EXPECT_EQ(in->spec().width, 33);
    EXPECT_EQ(in->spec().height, 17);
    EXPECT_EQ(in->spec().nchannels, 3);
    EXPECT_EQ(in->spec().format, OIIO::TypeDesc::UINT8);
    std::vector<std::uint8_t> back(33 * 17 * 3);
    ASSERT_TRUE(in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, back.data()));
    EXPECT_EQ(back, cio::previewPixels(img, cm));
    EXPECT_EQ(strays({"p.png", "q.png"}), std::vector<std::string>{});
}

TEST_F(WritersTest, DisplayBytesClampAndRoundHalfUp) {
    EXPECT_EQ(cio::toDisplayByte(-1.0f), 0);
    EXPECT_EQ(cio::toDisplayByte(std::nanf("")), 0);
    EXPECT_EQ(cio::toDisplayByte(2.0f), 255);
    EXPECT_EQ(cio::toDisplayByte(0.5f / 255.0f), 1);
    EXPECT_EQ(cio::toDisplayByte(0.49f / 255.0f), 0);
    EXPECT_EQ(cio::toDisplayByte(0.5f), 128);  // 127.5 rounds up
}

TEST_F(WritersTest, WritesSamplesForTheIntegrationTest) {
    const fs::path out = testOut();
    if (out.empty()) GTEST_SKIP() << "CELWATER_TEST_OUT not set";
    cio::ColorManager cm;
    TextureLayer caustics;
    caustics.name = "caustics";
    caustics.hasColor = true;
    caustics.image = pattern(64, 32, {"R", "G", "B", "A"});
    cio::ExrOptions o;
    o.frame = 1001;
    cio::writeLayerExr(out / "textures" / "caustics.1001.exr", caustics, cm.workingSpace(), o);
    TextureLayer mask;
    mask.name = "mask";
    mask.image = pattern(48, 24, {"mask"});
    cio::writeLayerExr(out / "textures" / "mask.1001.exr", mask, cm.workingSpace(), o);
    cio::VdbOptions vo;
    vo.frame = 1001;
    cio::writeHeightVdb(out / "vdb" / "height.1001.vdb", fields(40, 24), vo);
    cio::writePreviewPng(out / "preview" / "preview.1001.png", caustics.image, cm);
}

// Timing, not a check: run with --gtest_also_run_disabled_tests --gtest_filter='*Timing*'.
TEST_F(WritersTest, DISABLED_Timing) {
    using Clock = std::chrono::steady_clock;
    auto time = [](const char* what, const std::function<void()>& f) {
        f();  // warm up (plugin loading, first-use tables)
        double best = 1e30;
        for (int i = 0; i < 5; ++i) {
            const auto t0 = Clock::now();
            f();
            best = std::min(best, std::chrono::duration<double, std::milli>(Clock::now() - t0)
                                      .count());
        }
        std::printf("%-40s best of 5: %8.1f ms\n", what, best);
    };
    const Image rgba = pattern(2048, 2048, {"R", "G", "B", "A"});
    const Image single = pattern(1024, 1024, {"mask"});
    for (const char* comp : {"piz", "zip", "none"}) {
        cio::ExrOptions o;
        o.compression = comp;
        o.colorSpace = "ACEScg";
        time((std::string("EXR 2048^2 RGBA half ") + comp).c_str(),
             [&] { cio::writeExr(mDir / "rgba.exr", rgba, o); });
    }
    cio::ExrOptions d;
    time("EXR 1024^2 single channel piz", [&] { cio::writeExr(mDir / "one.exr", single, d); });
    auto hf = fields(1024, 1024);
    hf.pop_back();
    time("VDB 1024^2 height slab", [&] { cio::writeHeightVdb(mDir / "h.vdb", hf); });
    cio::ColorManager cm;
    time("PNG preview 2048^2 (OCIO + PNG)",
         [&] { cio::writePreviewPng(mDir / "p.png", rgba, cm); });
}

TEST_F(WritersTest, FloatChannelsKeepExactIntegers) {
    celwater::TextureLayer layer;
    layer.name = "ids";
    layer.floatChannels = {"cellid"};
    layer.image = celwater::Image(4, 2, {"line", "cellid"});
    for (int x = 0; x < 4; ++x) layer.image.at(x, 0, 1) = 4097.0f + static_cast<float>(x);  // > 2048: not a half
    cio::writeLayerExr(mDir / "ids.exr", layer, "ACEScg");
    auto in = OIIO::ImageInput::open((mDir / "ids.exr").string());
    ASSERT_TRUE(in);
    const OIIO::ImageSpec& spec = in->spec();
    ASSERT_EQ(spec.channelformats.size(), 2u);
    const int id = spec.channelindex("cellid");  // EXR keeps channels sorted by name
    const int line = spec.channelindex("line");
    ASSERT_TRUE(id >= 0 && line >= 0);
    EXPECT_EQ(spec.channelformats[id], OIIO::TypeDesc::FLOAT);
    EXPECT_EQ(spec.channelformats[line], OIIO::TypeDesc::HALF);
    std::vector<float> px(4 * 2 * 2);
    ASSERT_TRUE(in->read_image(0, 0, 0, 2, OIIO::TypeDesc::FLOAT, px.data()));
    for (int x = 0; x < 4; ++x) EXPECT_EQ(px[x * 2 + id], 4097.0f + static_cast<float>(x));
}

// floatsToHalves gives Imath::half's bits on every path: F16C eight at a time where the CPU has
// it, one at a time else. Every 251st float bit pattern (both signs: normals, values that round to
// half denormals, to zero, to infinity, ties), every pattern near the rounding boundaries of the
// half range, and NaNs (quiet, signalling, with payloads) in groups and alone.
TEST(HalfConvertTest, SameBitsAsImathEverywhere) {
    std::vector<float> in;
    auto add = [&](std::uint32_t bits) {
        float f;
        std::memcpy(&f, &bits, sizeof f);
        in.push_back(f);
    };
    for (std::uint64_t b = 0; b <= 0xffffffffull; b += 251) add(std::uint32_t(b));
    for (std::uint32_t edge : {0x33000000u, 0x38800000u, 0x477fe000u, 0x7f800000u})
        for (std::uint32_t d = 0; d < 4096; ++d) {
            add(edge - 2048 + d);
            add((edge - 2048 + d) | 0x80000000u);
        }
    for (std::uint32_t nan : {0x7fc00000u, 0x7f800001u, 0x7fa00000u, 0xffc00123u, 0x7f80e000u})
        for (int k = 0; k < 9; ++k) add(k == 4 ? nan : 0x3f800000u + std::uint32_t(k));
    const std::size_t n = in.size();  // odd on purpose: a tail after the groups of eight
    std::vector<Imath::half> wide(n), one(n);
    cio::floatsToHalves(in.data(), n, wide.data(), true);
    cio::floatsToHalves(in.data(), n, one.data(), false);
    std::size_t differ = 0, first = n;
    for (std::size_t i = 0; i < n; ++i) {
        const std::uint16_t want = Imath::half(in[i]).bits();
        EXPECT_EQ(one[i].bits(), want);
        if (wide[i].bits() != want && ++differ == 1) first = i;
    }
    EXPECT_EQ(differ, 0u) << "first at " << first;
}
