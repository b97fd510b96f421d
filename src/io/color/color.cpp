#include "io/color/color.h"

#include "io/color/display_lut.h"

#include <OpenColorIO/OpenColorIO.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdint>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <utility>

#include <cerrno>
#include <cstring>

#include <sys/stat.h>
#include <unistd.h>

namespace celwater::io {

namespace OCIO = OCIO_NAMESPACE;

namespace {

const char* const kBuiltinSource = "built-in";

OCIO::TransformRcPtr builtin(const char* style,
                             OCIO::TransformDirection dir = OCIO::TRANSFORM_DIR_FORWARD) {
    auto t = OCIO::BuiltinTransform::Create();
    t->setStyle(style);
    t->setDirection(dir);
    return t;
}

// ACES2065-1 → linear Rec.709 (D65, Bradford), through AP1 with OCIO's built-in transforms.
OCIO::GroupTransformRcPtr ap0ToLinearRec709() {
    auto g = OCIO::GroupTransform::Create();
    g->appendTransform(builtin("ACEScg_to_ACES2065-1", OCIO::TRANSFORM_DIR_INVERSE));
    g->appendTransform(builtin("UTILITY - ACES-AP1_to_LINEAR-REC709_BFD"));
    return g;
}

OCIO::ColorSpaceRcPtr makeSpace(const char* name, const char* family, const char* description,
                                const char* encoding, OCIO::ReferenceSpaceType ref =
                                    OCIO::REFERENCE_SPACE_SCENE) {
    auto cs = OCIO::ColorSpace::Create(ref);
    cs->setName(name);
    cs->setFamily(family);
    cs->setDescription(description);
    if (encoding[0] != '\0') cs->setEncoding(encoding);
    cs->setBitDepth(OCIO::BIT_DEPTH_F32);
    return cs;
}

// The names, roles and transforms follow the ACES CG config (cg-config-v1.0.0_aces-v1.3_ocio-v2.1)
// so that scenes and comps set up against it agree with our files.
OCIO::ConstConfigRcPtr buildBuiltinConfig() {
    auto config = OCIO::Config::Create();
    config->setName("celwater-builtin_aces-v1.3_ocio-v2.1");
    config->setDescription(
        "celwater's built-in config: a subset of the ACES CG config (ACES 1.3) made of "
        "OpenColorIO 2.1 built-in transforms. Used when neither --ocio-config nor $OCIO is set.");

    auto aces = makeSpace("ACES2065-1", "ACES", "The Academy Color Encoding System reference "
                          "colour space.", "scene-linear");
    aces->addAlias("aces2065_1");
    aces->addAlias("ACES - ACES2065-1");
    aces->addAlias("lin_ap0");
    config->addColorSpace(aces);

    auto cg = makeSpace("ACEScg", "ACES", "Convert ACEScg to ACES2065-1", "scene-linear");
    cg->addAlias("ACES - ACEScg");
    cg->addAlias("lin_ap1");
    cg->addCategory("working-space");
    cg->setTransform(builtin("ACEScg_to_ACES2065-1"), OCIO::COLORSPACE_DIR_TO_REFERENCE);
    config->addColorSpace(cg);

    auto cct = makeSpace("ACEScct", "ACES", "Convert ACEScct to ACES2065-1", "log");
    cct->addAlias("ACES - ACEScct");
    cct->addAlias("acescct_ap1");
    cct->setTransform(builtin("ACEScct_to_ACES2065-1"), OCIO::COLORSPACE_DIR_TO_REFERENCE);
    config->addColorSpace(cct);

    auto lin709 = makeSpace("Linear Rec.709 (sRGB)", "Utility",
                            "Convert ACES2065-1 to linear Rec.709 primaries, D65 white point",
                            "scene-linear");
    lin709->addAlias("lin_rec709_srgb");
    lin709->addAlias("lin_rec709");
    lin709->addAlias("lin_srgb");
    lin709->addAlias("Utility - Linear - sRGB");
    lin709->addCategory("working-space");
    lin709->setTransform(ap0ToLinearRec709(), OCIO::COLORSPACE_DIR_FROM_REFERENCE);
    config->addColorSpace(lin709);

    auto srgbTx = makeSpace("sRGB - Texture", "Utility", "Convert ACES2065-1 to sRGB",
                            "sdr-video");
    srgbTx->addAlias("srgb_tx");
    srgbTx->addAlias("srgb_texture");
    srgbTx->addAlias("Utility - sRGB - Texture");
    srgbTx->addAlias("Input - Generic - sRGB - Texture");
    {
        auto g = ap0ToLinearRec709();
        auto curve = OCIO::ExponentWithLinearTransform::Create();
        curve->setGamma({2.4, 2.4, 2.4, 1.0});
        curve->setOffset({0.055, 0.055, 0.055, 0.0});
        curve->setDirection(OCIO::TRANSFORM_DIR_INVERSE);
        g->appendTransform(curve);
        srgbTx->setTransform(g, OCIO::COLORSPACE_DIR_FROM_REFERENCE);
    }
    config->addColorSpace(srgbTx);

    auto raw = makeSpace("Raw", "Utility", "The utility \"Raw\" colour space: data, never "
                         "converted.", "data");
    raw->addAlias("Utility - Raw");
    raw->setIsData(true);
    config->addColorSpace(raw);

    // Display-referred side: CIE XYZ D65 is the display connection space.
    auto xyz = makeSpace("CIE-XYZ-D65", "", "The \"CIE XYZ (D65)\" display connection colour "
                         "space.", "display-linear", OCIO::REFERENCE_SPACE_DISPLAY);
    xyz->addAlias("cie_xyz_d65");
    config->addColorSpace(xyz);
    auto srgbDisplay = makeSpace("sRGB - Display", "Display", "Convert CIE XYZ (D65 white) to "
                                 "sRGB (piecewise EOTF)", "sdr-video",
                                 OCIO::REFERENCE_SPACE_DISPLAY);
    srgbDisplay->addAlias("srgb_display");
    srgbDisplay->setTransform(builtin("DISPLAY - CIE-XYZ-D65_to_sRGB"),
                              OCIO::COLORSPACE_DIR_FROM_REFERENCE);
    config->addColorSpace(srgbDisplay);

    auto acesSdr = OCIO::ViewTransform::Create(OCIO::REFERENCE_SPACE_SCENE);
    acesSdr->setName("ACES 1.0 - SDR Video");
    acesSdr->setDescription("Component of ACES Output Transforms for SDR D65 video");
    acesSdr->setTransform(builtin("ACES-OUTPUT - ACES2065-1_to_CIE-XYZ-D65 - SDR-VIDEO_1.0"),
                          OCIO::VIEWTRANSFORM_DIR_FROM_REFERENCE);
    config->addViewTransform(acesSdr);
    auto untone = OCIO::ViewTransform::Create(OCIO::REFERENCE_SPACE_SCENE);
    untone->setName("Un-tone-mapped");
    untone->setTransform(builtin("UTILITY - ACES-AP0_to_CIE-XYZ-D65_BFD"),
                         OCIO::VIEWTRANSFORM_DIR_FROM_REFERENCE);
    config->addViewTransform(untone);
    config->setDefaultViewTransformName("Un-tone-mapped");

    // The first view is the display's default: the ACES one.
    config->addDisplayView("sRGB - Display", "ACES 1.0 - SDR Video", "ACES 1.0 - SDR Video",
                           "sRGB - Display", "", "", "");
    config->addDisplayView("sRGB - Display", "Un-tone-mapped", "Un-tone-mapped", "sRGB - Display",
                           "", "", "");
    config->addDisplayView("sRGB - Display", "Raw", "Raw", "");
    config->setActiveDisplays("sRGB - Display");
    config->setActiveViews("ACES 1.0 - SDR Video, Un-tone-mapped, Raw");
    config->setInactiveColorSpaces("CIE-XYZ-D65, sRGB - Display");

    config->setRole(OCIO::ROLE_SCENE_LINEAR, "ACEScg");
    config->setRole(OCIO::ROLE_REFERENCE, "ACES2065-1");
    config->setRole(OCIO::ROLE_RENDERING, "ACEScg");
    config->setRole(OCIO::ROLE_COMPOSITING_LOG, "ACEScct");
    config->setRole(OCIO::ROLE_COLOR_TIMING, "ACEScct");
    config->setRole("aces_interchange", "ACES2065-1");
    config->setRole("cie_xyz_d65_interchange", "CIE-XYZ-D65");
    config->setRole(OCIO::ROLE_COLOR_PICKING, "sRGB - Texture");
    config->setRole(OCIO::ROLE_MATTE_PAINT, "sRGB - Texture");
    config->setRole(OCIO::ROLE_TEXTURE_PAINT, "sRGB - Texture");
    config->setRole(OCIO::ROLE_DATA, "Raw");

    auto rules = config->getFileRules()->createEditableCopy();
    rules->setDefaultRuleColorSpace("ACES2065-1");
    config->setFileRules(rules);

    config->validate();  // throws: a broken built-in config is a programming error
    return config;
}


// ---- The preview transform (ColorManager::toDisplayPreview): a DisplayLut. ----

// Per-channel curves: baked into 1D tables. A clamp (Range) joins whichever run it is in.
bool isCurve(OCIO::TransformType t) {
    return t == OCIO::TRANSFORM_TYPE_LOG || t == OCIO::TRANSFORM_TYPE_LOG_AFFINE ||
           t == OCIO::TRANSFORM_TYPE_LOG_CAMERA || t == OCIO::TRANSFORM_TYPE_EXPONENT ||
           t == OCIO::TRANSFORM_TYPE_EXPONENT_WITH_LINEAR ||
           t == OCIO::TRANSFORM_TYPE_GRADING_RGB_CURVE || t == OCIO::TRANSFORM_TYPE_LUT1D;
}

DisplayLut::Apply applyWith(const OCIO::ConstCPUProcessorRcPtr& cpu) {
    return [cpu](float* rgb, std::size_t count) {
        OCIO::PackedImageDesc desc(rgb, static_cast<long>(count), 1, 3);
        cpu->apply(desc);
    };
}

// The largest difference in 8-bit code values (as the preview rounds them: clamped to [0, 1],
// round half up) between the LUT and the exact transform between the first cube's nodes.
int worstCodeValueError(const DisplayLut& lut, const DisplayLut::Apply& exact) {
    std::vector<float> at = DisplayLut::probePoints(), want = at;
    exact(want.data(), want.size() / 3);
    lut.apply(at.data(), at.size() / 3);
    int worst = 0;
    for (std::size_t k = 0; k < at.size(); ++k)
        worst = std::max(worst, std::abs(int(toDisplayByte(at[k])) - int(toDisplayByte(want[k]))));
    return worst;
}

// The display transform baked into a DisplayLut, from the optimised processor's ops cut into
// runs of curves and of the rest. Null when the transform does nothing (the Raw view), when
// OCIO refuses, or when the tables are more than 2 code values off the exact transform between
// their nodes (an unusual config): then the preview is exact.
std::shared_ptr<const DisplayLut> bakePreview(const OCIO::ConstConfigRcPtr& config,
                                              const OCIO::ConstProcessorRcPtr& processor,
                                              const OCIO::ConstCPUProcessorRcPtr& exact) {
    if (processor->isNoOp()) return nullptr;
    try {
        auto group = processor->getOptimizedProcessor(OCIO::OPTIMIZATION_DEFAULT)
                         ->createGroupTransform();
        std::vector<OCIO::GroupTransformRcPtr> groups;
        std::vector<DisplayLut::Run> runs;
        for (int i = 0; i < group->getNumTransforms(); ++i) {
            const auto type = group->getTransform(i)->getTransformType();
            const bool joins = type == OCIO::TRANSFORM_TYPE_RANGE && !groups.empty();
            if (!joins && (groups.empty() || runs.back().perChannel != isCurve(type))) {
                groups.push_back(OCIO::GroupTransform::Create());
                runs.push_back({nullptr, isCurve(type)});
            }
            groups.back()->appendTransform(group->getTransform(i)->createEditableCopy());
        }
        for (std::size_t i = 0; i < runs.size(); ++i)
            runs[i].apply = applyWith(config->getProcessor(groups[i])->getDefaultCPUProcessor());
        auto lut = std::make_shared<const DisplayLut>(runs, applyWith(exact));
        if (worstCodeValueError(*lut, applyWith(exact)) > 2) return nullptr;
        return lut;
    } catch (const OCIO::Exception&) {
        return nullptr;
    }
}

std::string joinNames(const std::vector<std::string>& names) {
    std::string out;
    for (const auto& n : names) out += (out.empty() ? "'" : ", '") + n + "'";
    return out;
}

}  // namespace

struct ColorManager::Impl {
    OCIO::ConstConfigRcPtr config;
    std::string source;
    std::string working;
    std::string data = "Raw";
    std::string srgbSpace;  // empty when the config has none
    std::string display;
    std::string view;
    OCIO::ConstCPUProcessorRcPtr srgbToWorking;
    OCIO::ConstCPUProcessorRcPtr toDisplay;
    OCIO::ConstProcessorRcPtr displayProcessor;
    // toDisplayPreview's LUT, baked on first use (null: the exact transform); replaced with
    // toDisplay.
    struct Preview {
        std::once_flag once;
        std::shared_ptr<const DisplayLut> lut;
    };
    std::shared_ptr<Preview> preview = std::make_shared<Preview>();

    const DisplayLut* previewLut() const {
        std::call_once(preview->once, [this] {
            preview->lut = bakePreview(config, displayProcessor, toDisplay);
        });
        return preview->lut.get();
    }

    mutable std::mutex cacheMutex;
    mutable std::map<std::pair<std::string, std::string>, OCIO::ConstCPUProcessorRcPtr> cache;

    std::string where() const {
        return source == kBuiltinSource ? std::string("the built-in OCIO config")
                                        : "OCIO config '" + source + "'";
    }

    OCIO::ConstCPUProcessorRcPtr processor(const std::string& from, const std::string& to) const {
        std::lock_guard<std::mutex> lock(cacheMutex);
        auto key = std::make_pair(from, to);
        auto it = cache.find(key);
        if (it != cache.end()) return it->second;
        OCIO::ConstCPUProcessorRcPtr cpu;
        try {
            cpu = config->getProcessor(from.c_str(), to.c_str())->getDefaultCPUProcessor();
        } catch (const OCIO::Exception& e) {
            throw std::runtime_error(where() + ": cannot convert '" + from + "' to '" + to +
                                     "': " + e.what());
        }
        cache.emplace(key, cpu);
        return cpu;
    }

    void buildDisplay(const std::string& d, const std::string& v) {
        auto t = OCIO::DisplayViewTransform::Create();
        t->setSrc(working.c_str());
        t->setDisplay(d.c_str());
        t->setView(v.c_str());
        try {
            auto processor = config->getProcessor(t);
            toDisplay = processor->getDefaultCPUProcessor();
            displayProcessor = processor;
            preview = std::make_shared<Preview>();
        } catch (const OCIO::Exception& e) {
            throw std::runtime_error(where() + ": cannot build display '" + d + "' view '" + v +
                                     "': " + e.what());
        }
        display = d;
        view = v;
    }
};

void checkConfigPath(const std::string& path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0)
        throw std::runtime_error("OCIO config '" + path + "': cannot read it (" + std::strerror(errno) + ")");
    if (!S_ISREG(st.st_mode)) {
        const char* kind = S_ISDIR(st.st_mode)    ? "a folder"
                           : S_ISFIFO(st.st_mode) ? "a FIFO (named pipe)"
                           : S_ISCHR(st.st_mode)  ? "a character device"
                           : S_ISBLK(st.st_mode)  ? "a block device"
                                                  : "not a regular file";
        throw std::runtime_error("OCIO config '" + path + "': expected a .ocio file, found " + kind);
    }
    if (static_cast<unsigned long long>(st.st_size) > kMaxOcioConfigBytes)
        throw std::runtime_error("OCIO config '" + path + "': expected at most " +
                                 std::to_string(kMaxOcioConfigBytes) + " bytes (16 MiB), found " +
                                 std::to_string(st.st_size));
    if (::access(path.c_str(), R_OK) != 0)
        throw std::runtime_error("OCIO config '" + path + "': cannot read it (" + std::strerror(errno) + ")");
}

ColorManager::ColorManager() : ColorManager(std::nullopt, std::nullopt) {}

ColorManager::ColorManager(std::optional<std::string> configPath,
                           std::optional<std::string> envOcio)
    : mImpl(std::make_unique<Impl>()) {
    Impl& m = *mImpl;
    std::string path;
    if (configPath && !configPath->empty()) path = *configPath;
    else if (envOcio && !envOcio->empty()) path = *envOcio;

    if (path.empty()) {
        m.source = kBuiltinSource;
        m.config = buildBuiltinConfig();
    } else {
        m.source = path;
        if (path.rfind("ocio://", 0) == 0)
            throw std::runtime_error("OCIO config '" + path + "': built-in 'ocio://' configs "
                                     "need OpenColorIO 2.2 or later; this build has " +
                                     std::string(OCIO::GetVersion()) +
                                     ". Give the path of a .ocio file.");
        checkConfigPath(path);
        try {
            m.config = OCIO::Config::CreateFromFile(path.c_str());
            m.config->validate();
        } catch (const OCIO::Exception& e) {
            throw std::runtime_error("OCIO config '" + path + "': " + e.what());
        }
    }

    auto sceneLinear = m.config->getColorSpace(OCIO::ROLE_SCENE_LINEAR);
    if (!sceneLinear)
        throw std::runtime_error(m.where() + " has no 'scene_linear' role (the working space)");
    m.working = sceneLinear->getName();
    if (auto dataCs = m.config->getColorSpace(OCIO::ROLE_DATA)) m.data = dataCs->getName();

    for (const char* candidate : {OCIO::ROLE_COLOR_PICKING, "sRGB - Texture", "srgb_tx"}) {
        if (auto cs = m.config->getColorSpace(candidate)) {
            m.srgbSpace = cs->getName();
            break;
        }
    }
    if (!m.srgbSpace.empty()) m.srgbToWorking = m.processor(m.srgbSpace, m.working);

    const char* display = m.config->getDefaultDisplay();
    if (!display || !*display) throw std::runtime_error(m.where() + " has no display");
    const char* view = m.config->getDefaultView(display);
    if (!view || !*view)
        throw std::runtime_error(m.where() + ": display '" + display + "' has no view");
    m.buildDisplay(display, view);
}

ColorManager::~ColorManager() = default;
ColorManager::ColorManager(ColorManager&&) noexcept = default;
ColorManager& ColorManager::operator=(ColorManager&&) noexcept = default;

const std::string& ColorManager::configSource() const { return mImpl->source; }

std::string ColorManager::serializedConfig() const {
    std::ostringstream os;
    mImpl->config->serialize(os);
    return os.str();
}

std::string ColorManager::builtinConfigText() {
    std::ostringstream os;
    buildBuiltinConfig()->serialize(os);
    return os.str();
}

const std::string& ColorManager::workingSpace() const { return mImpl->working; }
const std::string& ColorManager::dataSpace() const { return mImpl->data; }

std::vector<std::string> ColorManager::colorSpaceNames() const {
    std::vector<std::string> names;
    const int n = mImpl->config->getNumColorSpaces();
    for (int i = 0; i < n; ++i) names.emplace_back(mImpl->config->getColorSpaceNameByIndex(i));
    return names;
}

bool ColorManager::hasColorSpace(const std::string& name) const {
    return static_cast<bool>(mImpl->config->getColorSpace(name.c_str()));
}

glm::vec3 ColorManager::srgbToWorking(glm::vec3 rgb) const {
    if (!mImpl->srgbToWorking)
        throw std::runtime_error(mImpl->where() + " has neither a 'color_picking' role nor an "
                                 "'sRGB - Texture' colour space to read sRGB colours from");
    float px[3] = {rgb.r, rgb.g, rgb.b};
    mImpl->srgbToWorking->applyRGB(px);
    return {px[0], px[1], px[2]};
}

glm::vec3 ColorManager::convert(glm::vec3 rgb, const std::string& from,
                                const std::string& to) const {
    for (const std::string* name : {&from, &to})
        if (!hasColorSpace(*name))
            throw std::runtime_error(mImpl->where() + " has no colour space '" + *name +
                                     "'; it has " + joinNames(colorSpaceNames()));
    float px[3] = {rgb.r, rgb.g, rgb.b};
    mImpl->processor(from, to)->applyRGB(px);
    return {px[0], px[1], px[2]};
}

std::optional<glm::mat3> ColorManager::workingToLinearRec709() const {
    for (const char* name : kLinearRec709Names) {
        if (!hasColorSpace(name)) continue;
        glm::mat3 m;
        for (int col = 0; col < 3; ++col) {
            glm::vec3 unit(0.0f);
            unit[col] = 1.0f;
            m[col] = convert(unit, workingSpace(), name);
        }
        const glm::vec3 probe(0.3f, 0.5f, 0.7f);
        const glm::vec3 diff = m * probe - convert(probe, workingSpace(), name);
        if (std::max({std::abs(diff.x), std::abs(diff.y), std::abs(diff.z)}) > 1e-4f) return std::nullopt;
        return m;
    }
    return std::nullopt;
}

const std::string& ColorManager::displayName() const { return mImpl->display; }
const std::string& ColorManager::viewName() const { return mImpl->view; }

std::vector<std::string> ColorManager::displayNames() const {
    std::vector<std::string> names;
    const int n = mImpl->config->getNumDisplays();
    for (int i = 0; i < n; ++i) names.emplace_back(mImpl->config->getDisplay(i));
    return names;
}

std::vector<std::string> ColorManager::viewNames(const std::string& display) const {
    std::vector<std::string> names;
    const int n = mImpl->config->getNumViews(display.c_str());
    for (int i = 0; i < n; ++i) names.emplace_back(mImpl->config->getView(display.c_str(), i));
    return names;
}

void ColorManager::setWorkingSpace(const std::string& name) {
    if (name.empty()) return;
    Impl& m = *mImpl;
    auto cs = m.config->getColorSpace(name.c_str());
    if (!cs)
        throw std::runtime_error(m.where() + " has no colour space '" + name + "'; it has " +
                                 joinNames(colorSpaceNames()));
    if (cs->isData())
        throw std::runtime_error("'" + name + "' is a data colour space and cannot be the "
                                 "working space");
    if (cs->getReferenceSpaceType() == OCIO::REFERENCE_SPACE_DISPLAY)
        throw std::runtime_error("'" + name + "' is display-referred and cannot be the working "
                                 "space");
    const std::string previous = m.working;
    m.working = cs->getName();
    try {
        if (!m.srgbSpace.empty()) m.srgbToWorking = m.processor(m.srgbSpace, m.working);
        m.buildDisplay(m.display, m.view);
    } catch (...) {
        m.working = previous;
        if (!m.srgbSpace.empty()) m.srgbToWorking = m.processor(m.srgbSpace, m.working);
        throw;
    }
}

void ColorManager::setDisplayView(const std::string& displayIn, const std::string& view) {
    const std::string display =
        displayIn.empty() ? std::string(mImpl->config->getDefaultDisplay()) : displayIn;
    const auto displays = displayNames();
    if (std::find(displays.begin(), displays.end(), display) == displays.end())
        throw std::runtime_error(mImpl->where() + " has no display '" + display +
                                 "'; displays: " + joinNames(displays));
    const auto views = viewNames(display);
    std::string chosen = view.empty() ? std::string(mImpl->config->getDefaultView(display.c_str()))
                                      : view;
    if (std::find(views.begin(), views.end(), chosen) == views.end())
        throw std::runtime_error(mImpl->where() + ": display '" + display + "' has no view '" +
                                 chosen + "'; views: " + joinNames(views));
    mImpl->buildDisplay(display, chosen);
}

namespace {
void applyRgb(Image& image, const DisplayLut::Apply& apply);
}  // namespace

void ColorManager::toDisplay(Image& image) const { applyRgb(image, applyWith(mImpl->toDisplay)); }

void ColorManager::toWorking(Image& image, const std::string& from) const {
    if (!hasColorSpace(from))
        throw std::runtime_error(mImpl->where() + " has no colour space '" + from + "'; it has " +
                                 joinNames(colorSpaceNames()));
    applyRgb(image, applyWith(mImpl->processor(from, mImpl->working)));
}

const std::string& ColorManager::srgbSpace() const { return mImpl->srgbSpace; }

void ColorManager::toDisplayPreview(Image& image) const {
    applyRgb(image, [this](float* rgb, std::size_t count) { toDisplayPreview(rgb, count); });
}

void ColorManager::toDisplayPreview(float* rgb, std::size_t count) const {
    if (const DisplayLut* lut = mImpl->previewLut())
        lut->apply(rgb, count);
    else
        applyWith(mImpl->toDisplay)(rgb, count);
}

// RGBA (R, G, B first, four channels) is what celwater's renders hold: its own loops, a
// pixel a move; any other layout takes the general loop.
void packRgb(const float* image, std::size_t count, std::size_t stride, int r, int g, int b,
             float* rgb) {
    if (stride == 4 && r == 0 && g == 1 && b == 2 && count > 0) {
        // A pixel's 16 bytes at a time; the alpha lands on the next pixel's red, which the
        // next copy overwrites (the last pixel copies its 12 bytes alone).
        for (std::size_t x = 0; x + 1 < count; ++x)
            std::memcpy(rgb + 3 * x, image + 4 * x, 4 * sizeof(float));
        std::memcpy(rgb + 3 * (count - 1), image + 4 * (count - 1), 3 * sizeof(float));
        return;
    }
    for (std::size_t x = 0; x < count; ++x) {
        rgb[3 * x + 0] = image[x * stride + r];
        rgb[3 * x + 1] = image[x * stride + g];
        rgb[3 * x + 2] = image[x * stride + b];
    }
}

void unpackRgb(const float* rgb, std::size_t count, std::size_t stride, int r, int g, int b,
               float* image) {
    if (stride == 4 && r == 0 && g == 1 && b == 2) {
        for (std::size_t x = 0; x < count; ++x)
            std::memcpy(image + 4 * x, rgb + 3 * x, 3 * sizeof(float));
        return;
    }
    for (std::size_t x = 0; x < count; ++x) {
        image[x * stride + r] = rgb[3 * x + 0];
        image[x * stride + g] = rgb[3 * x + 1];
        image[x * stride + b] = rgb[3 * x + 2];
    }
}

namespace {
void applyRgb(Image& image, const DisplayLut::Apply& apply) {
    const int r = image.channelIndex("R"), g = image.channelIndex("G"),
              b = image.channelIndex("B");
    if (r < 0 || g < 0 || b < 0)
        throw std::runtime_error("toDisplay: the image has no R, G, B channels");
    if (image.empty()) return;
    const std::size_t nch = image.channels.size();
    const int width = image.width;
    // Each pixel is converted on its own, so the chunking cannot change the result.
    tbb::parallel_for(tbb::blocked_range<int>(0, image.height, 16),
                      [&](const tbb::blocked_range<int>& rows) {
        std::vector<float> rgb(static_cast<std::size_t>(width) * 3);
        for (int y = rows.begin(); y != rows.end(); ++y) {
            float* row = image.pixels.data() + static_cast<std::size_t>(y) * width * nch;
            packRgb(row, static_cast<std::size_t>(width), nch, r, g, b, rgb.data());
            apply(rgb.data(), static_cast<std::size_t>(width));
            unpackRgb(rgb.data(), static_cast<std::size_t>(width), nch, r, g, b, row);
        }
    });
}

}  // namespace

}  // namespace celwater::io
