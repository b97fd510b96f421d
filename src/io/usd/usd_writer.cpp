#include "io/usd/usd_writer.h"

#include "io/atomic_file.h"
#include "io/usd/usd_runtime.h"

#include "core/geometry/grid_mesh.h"

#include <nlohmann/json.hpp>

#include <pxr/sdf/assetPath.h>
#include <pxr/sdf/attributeSpec.h>
#include <pxr/sdf/changeBlock.h>
#include <pxr/sdf/layer.h>
#include <pxr/sdf/listOp.h>
#include <pxr/sdf/path.h>
#include <pxr/sdf/primSpec.h>
#include <pxr/sdf/reference.h>
#include <pxr/sdf/relationshipSpec.h>
#include <pxr/sdf/types.h>
#include <pxr/tf/errorMark.h>
#include <pxr/vt/array.h>
#include <pxr/vt/dictionary.h>
#include <pxr/vt/value.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <functional>
#include <new>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <stdexcept>

namespace celwater::io {

namespace fs = std::filesystem;
using namespace pxr;

namespace {

// Prim paths of USD_LAYOUT.md §2.
const SdfPath kWorld("/World");
const SdfPath kFx("/World/FX");
const SdfPath kWater("/World/FX/Water");
const SdfPath kGeom("/World/FX/Water/Geom");
const SdfPath kSurface("/World/FX/Water/Geom/WaterSurface");
const SdfPath kLooks("/World/FX/Water/Looks");
const SdfPath kMaterial("/World/FX/Water/Looks/WaterMat");
const SdfPath kHeight("/World/FX/WaterHeight");
const SdfPath kVolume("/World/FX/WaterHeight/HeightVolume");
const SdfPath kCameras("/World/Cameras");
const SdfPath kCamera("/World/Cameras/ShotCam");
const SdfPath kLights("/World/Lights");
// The copies of a repeating sea's patch (FrameData::surfaceRepeat; docs/USD_TILES.md).
const SdfPath kTiles("/World/FX/Water/Tiles");
const SdfPath kPatch("/World/FX/Water/Tiles/Prototypes/Patch");

const std::string kMeshStem = "water_mesh";

struct XformSample {
    GfVec3d translate;
    GfVec3f rotate;
    bool operator==(const XformSample& o) const {
        return translate == o.translate && rotate == o.rotate;
    }
};

struct CameraSample {
    XformSample xform;
    float focalLength, horizontalAperture, verticalAperture, focusDistance, fStop;
    GfVec2f clippingRange;
};

struct PlacementSample {
    GfVec2f scale;
    float rotation;
    GfVec2f translation;
    bool operator==(const PlacementSample& o) const {
        return scale == o.scale && rotation == o.rotation && translation == o.translation;
    }
};

struct LightSample {
    XformSample xform;
    GfVec3f color;
    float intensity, angle;
};

struct Bounds {
    GfVec3f min{std::numeric_limits<float>::max()};
    GfVec3f max{std::numeric_limits<float>::lowest()};
    bool empty() const { return min[0] > max[0]; }
    void extend(const GfVec3f& p) {
        for (int k = 0; k < 3; ++k) {
            min[k] = std::min(min[k], p[k]);
            max[k] = std::max(max[k], p[k]);
        }
    }
    void extend(const Bounds& b) {
        if (b.empty()) return;
        extend(b.min);
        extend(b.max);
    }
    VtVec3fArray extent() const { return VtVec3fArray{min, max}; }
};

// What finish() needs of every frame: a few hundred bytes.
struct SmallSamples {
    CameraSample camera;
    std::map<std::string, XformSample> props;           // by prim path below /World
    std::map<std::string, PlacementSample> placements;  // by texture layer name (placed ones)
    std::map<std::string, LightSample> lights;
    Bounds meshBounds;
    Bounds fieldBounds;
    // The written mesh's period (Lx, Lz), last minus first vertex, as the shot renderer reads
    // it; only for a surface that repeats (the copies are placed from the stage's first frame).
    std::optional<GfVec2d> period;
};

// ---- Small samples as JSON (a frame's record): floats go through doubles, exactly. ----
using nlohmann::json;

template <class V>
json vec(const V& v, int n) {
    json a = json::array();
    for (int k = 0; k < n; ++k) a.push_back(static_cast<double>(v[k]));
    return a;
}
template <class V>
V unvec(const json& a, int n) {
    V v;
    if (!a.is_array() || static_cast<int>(a.size()) != n) throw std::runtime_error("bad vector");
    for (int k = 0; k < n; ++k) v[k] = static_cast<typename V::ScalarType>(a.at(k).get<double>());
    return v;
}
json toJson(const XformSample& x) { return {{"t", vec(x.translate, 3)}, {"r", vec(x.rotate, 3)}}; }
XformSample xformFrom(const json& j) {
    return {unvec<GfVec3d>(j.at("t"), 3), unvec<GfVec3f>(j.at("r"), 3)};
}
json toJson(const Bounds& b) {
    if (b.empty()) return nullptr;
    return {vec(b.min, 3), vec(b.max, 3)};
}
Bounds boundsFrom(const json& j) {
    Bounds b;
    if (j.is_null()) return b;
    b.min = unvec<GfVec3f>(j.at(0), 3);
    b.max = unvec<GfVec3f>(j.at(1), 3);
    return b;
}
json toJson(const SmallSamples& s) {
    const CameraSample& c = s.camera;
    json j;
    j["camera"] = {{"xform", toJson(c.xform)}, {"focal", c.focalLength}, {"hap", c.horizontalAperture},
                   {"vap", c.verticalAperture}, {"focus", c.focusDistance}, {"fstop", c.fStop},
                   {"clip", vec(c.clippingRange, 2)}};
    j["props"] = json::object();
    for (const auto& [path, x] : s.props) j["props"][path] = toJson(x);
    j["placements"] = json::object();
    for (const auto& [name, p] : s.placements)
        j["placements"][name] = {{"s", vec(p.scale, 2)}, {"r", p.rotation}, {"t", vec(p.translation, 2)}};
    j["lights"] = json::object();
    for (const auto& [name, l] : s.lights)
        j["lights"][name] = {{"xform", toJson(l.xform)}, {"color", vec(l.color, 3)},
                             {"intensity", l.intensity}, {"angle", l.angle}};
    j["mesh_bounds"] = toJson(s.meshBounds);
    j["field_bounds"] = toJson(s.fieldBounds);
    if (s.period) j["period"] = vec(*s.period, 2);
    return j;
}
float num(const json& j) { return static_cast<float>(j.get<double>()); }
SmallSamples smallFrom(const json& j) {
    SmallSamples s;
    const json& c = j.at("camera");
    s.camera = {xformFrom(c.at("xform")), num(c.at("focal")), num(c.at("hap")), num(c.at("vap")),
                num(c.at("focus")), num(c.at("fstop")), unvec<GfVec2f>(c.at("clip"), 2)};
    for (const auto& [path, x] : j.at("props").items()) s.props[path] = xformFrom(x);
    for (const auto& [name, p] : j.at("placements").items())
        s.placements[name] = {unvec<GfVec2f>(p.at("s"), 2), num(p.at("r")), unvec<GfVec2f>(p.at("t"), 2)};
    for (const auto& [name, l] : j.at("lights").items())
        s.lights[name] = {xformFrom(l.at("xform")), unvec<GfVec3f>(l.at("color"), 3),
                          num(l.at("intensity")), num(l.at("angle"))};
    s.meshBounds = boundsFrom(j.at("mesh_bounds"));
    s.fieldBounds = boundsFrom(j.at("field_bounds"));
    if (j.contains("period")) s.period = unvec<GfVec2d>(j.at("period"), 2);
    return s;
}

// The looks and sky as the structure record carries them (floats exact through doubles).
json toJson(const glm::vec3& v) { return {v.x, v.y, v.z}; }
glm::vec3 vec3From(const json& j) { return {num(j.at(0)), num(j.at(1)), num(j.at(2))}; }
json toJson(const MaterialLook& m) {
    return {{"target", m.target}, {"color", toJson(m.color)}, {"overlay", m.overlayLayer},
            {"channel", m.overlayChannel}, {"overlayColor", toJson(m.overlayColor)},
            {"roughness", m.roughness}, {"ior", m.ior}, {"opacity", m.opacity},
            {"seeThrough", m.seeThroughLayer}, {"emissive", m.emissive}};
}
MaterialLook lookFrom(const json& j) {
    MaterialLook m;
    m.target = j.at("target").get<std::string>();
    m.color = vec3From(j.at("color"));
    m.overlayLayer = j.at("overlay").get<std::string>();
    m.overlayChannel = j.at("channel").get<std::string>();
    m.overlayColor = vec3From(j.at("overlayColor"));
    m.roughness = num(j.at("roughness"));
    m.ior = num(j.at("ior"));
    m.opacity = num(j.at("opacity"));
    m.seeThroughLayer = j.at("seeThrough").get<std::string>();
    m.emissive = j.at("emissive").get<bool>();
    return m;
}

struct MeshSamples {
    VtVec3fArray points, normals, velocities, accelerations;
    VtVec3fArray extent;
};

struct TextureInfo {
    std::string name;        // layer name: file stem
    std::string shader;      // "FoamTex"
    std::string connectTo;   // Surface input name or ""
    bool hasColor = false;
    bool placed = false;     // repeat == false: a UsdTransform2d places it (sampled), black outside
    std::string target;      // "" = the water material, else a scene mesh's name
    bool sky = false;        // the dome's environment (SkyLook::textureLayer): on no material
};

struct PropInfo {
    std::string path;   // below /World
    std::string asset;  // as authored in the reference (resolved, layer-relative or absolute)
};

// ---------------------------------------------------------------------------------------------
// Small conversions.

XformSample toSample(const Xform& x) {
    return {GfVec3d(x.translate.x, x.translate.y, x.translate.z),
            GfVec3f(x.rotateXYZ.x, x.rotateXYZ.y, x.rotateXYZ.z)};
}

GfVec3f gf(const glm::vec3& v) { return GfVec3f(v.x, v.y, v.z); }

// Written in place into uninitialised elements (the elements are 3 floats either way): a
// grid-1024 frame has four such arrays of a million points, zero-filled and then overwritten
// before.
VtVec3fArray toArray(const std::vector<glm::vec3>& v) {
    static_assert(sizeof(GfVec3f) == sizeof(glm::vec3), "both are three floats");
    VtVec3fArray out;
    out.resize(v.size(), [&](GfVec3f* begin, GfVec3f* end) {
        for (std::size_t i = 0; begin + i != end; ++i)
            new (begin + i) GfVec3f(v[i].x, v[i].y, v[i].z);
    });
    return out;
}

int frameNumber(double frame) { return static_cast<int>(std::lround(frame)); }

// "foam" -> "FoamTex"; anything that is not an identifier character becomes '_'.
std::string shaderName(const std::string& layer) {
    std::string s = layer;
    for (char& c : s)
        if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_') c = '_';
    if (s.empty() || std::isdigit(static_cast<unsigned char>(s[0]))) s.insert(0, "_");
    s[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(s[0])));
    return s + "Tex";
}

std::string identifier(const std::string& name) {
    std::string s = name;
    for (char& c : s)
        if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_') c = '_';
    if (s.empty() || std::isdigit(static_cast<unsigned char>(s[0]))) s.insert(0, "_");
    return s;
}

// Path of an output file relative to the folder layers/ (where every non-root layer lives).
std::string fromLayers(const std::string& outRelative) {
    const std::string prefix = "layers/";
    if (outRelative.compare(0, prefix.size(), prefix) == 0)
        return "./" + outRelative.substr(prefix.size());
    return "../" + outRelative;
}

// ---------------------------------------------------------------------------------------------
// Authoring helpers (all inside one SdfChangeBlock per layer).

SdfPrimSpecHandle definePrim(const SdfLayerHandle& layer, const SdfPath& path,
                             const std::string& typeName, const std::string& kind = "") {
    SdfPrimSpecHandle prim = layer->GetPrimAtPath(path);
    if (!prim) {
        const SdfPath parent = path.GetParentPath();
        prim = parent == SdfPath::AbsoluteRootPath()
                   ? SdfPrimSpec::New(layer, path.GetName(), SdfSpecifierDef, typeName)
                   : SdfPrimSpec::New(layer->GetPrimAtPath(parent), path.GetName(),
                                      SdfSpecifierDef, typeName);
    }
    if (!prim) throw std::runtime_error("cannot define prim " + path.GetString());
    if (!kind.empty()) prim->SetKind(TfToken(kind));
    return prim;
}

// The ancestors every layer defines (USD_LAYOUT §2 types and kinds).
void defineWorld(const SdfLayerHandle& layer) { definePrim(layer, kWorld, "Xform", "assembly"); }
void defineWater(const SdfLayerHandle& layer) {
    defineWorld(layer);
    definePrim(layer, kFx, "Xform", "group");
    definePrim(layer, kWater, "Xform", "component");
}

SdfAttributeSpecHandle attr(const SdfPrimSpecHandle& prim, const std::string& name,
                            const SdfValueTypeName& type,
                            SdfVariability variability = SdfVariabilityVarying) {
    SdfAttributeSpecHandle a = SdfAttributeSpec::New(prim, name, type, variability, false);
    if (!a) throw std::runtime_error("cannot create attribute " + prim->GetPath().GetString() +
                                     "." + name);
    return a;
}

template <class T>
SdfAttributeSpecHandle attr(const SdfPrimSpecHandle& prim, const std::string& name,
                            const SdfValueTypeName& type, const T& value,
                            SdfVariability variability = SdfVariabilityVarying) {
    SdfAttributeSpecHandle a = attr(prim, name, type, variability);
    a->SetDefaultValue(VtValue(value));
    return a;
}

// Explicit list items (not prepends), as UsdShade's ConnectToSource and SetTargets author them.
void connect(const SdfAttributeSpecHandle& a, const SdfPath& source) {
    a->GetConnectionPathList().GetExplicitItems().push_back(source);
}

void target(const SdfRelationshipSpecHandle& r, const SdfPath& path) {
    r->GetTargetPathList().GetExplicitItems().push_back(path);
}

void setInterpolation(const SdfLayerHandle& layer, const SdfAttributeSpecHandle& a) {
    layer->SetField(a->GetPath(), TfToken("interpolation"), VtValue(TfToken("vertex")));
}

// Whether a value differs between two of the recorded frames.
template <class T>
bool varies(const std::map<int, T>& samples) {
    return std::any_of(samples.begin(), samples.end(),
                       [&](const auto& s) { return !(s.second == samples.begin()->second); });
}

// Xform ops in XformCommonAPI order: one default value when the transform is the same in every
// recorded frame (a fixed camera, the sun), else a time sample at each. Decided where every frame
// of the stage is known (single mode's frames, or the last step reading every task's record),
// never by a task guessing at frames it did not render, so the bytes do not depend on chunking.
void authorXformOps(const SdfLayerHandle& layer, const SdfPrimSpecHandle& prim,
                    const std::map<int, XformSample>& samples) {
    auto t = attr(prim, "xformOp:translate", SdfValueTypeNames->Double3);
    auto r = attr(prim, "xformOp:rotateXYZ", SdfValueTypeNames->Float3);
    attr(prim, "xformOpOrder", SdfValueTypeNames->TokenArray,
         VtTokenArray{TfToken("xformOp:translate"), TfToken("xformOp:rotateXYZ")},
         SdfVariabilityUniform);
    if (!samples.empty() && !varies(samples)) {
        t->SetDefaultValue(VtValue(samples.begin()->second.translate));
        r->SetDefaultValue(VtValue(samples.begin()->second.rotate));
        return;
    }
    for (const auto& [frame, s] : samples) {
        layer->SetTimeSample(t->GetPath(), frame, s.translate);
        layer->SetTimeSample(r->GetPath(), frame, s.rotate);
    }
}

// A value that may or may not vary: default = first sample, time samples only if it varies.
template <class T>
void authorMaybeAnimated(const SdfLayerHandle& layer, const SdfPrimSpecHandle& prim,
                         const std::string& name, const SdfValueTypeName& type,
                         const std::map<int, T>& samples, const T& fallback) {
    auto a = attr(prim, name, type, samples.empty() ? fallback : samples.begin()->second);
    if (!varies(samples)) return;
    for (const auto& [frame, v] : samples) layer->SetTimeSample(a->GetPath(), frame, v);
}

// Quads (core/geometry/grid_mesh) and texture coordinates of a grid mesh.
struct GridTopology {
    VtIntArray faceVertexCounts, faceVertexIndices;
    VtVec2fArray st;
};

GridTopology gridTopology(const SurfaceMesh& m) {
    GridTopology t;
    const std::vector<int> indices = gridFaceVertexIndices(m.nu, m.nv);
    t.faceVertexCounts.assign(indices.size() / 4, 4);
    t.faceVertexIndices.assign(indices.begin(), indices.end());
    t.st.resize(m.st.size());
    for (std::size_t k = 0; k < m.st.size(); ++k) t.st[k] = GfVec2f(m.st[k].x, m.st[k].y);
    return t;
}

// Every k-th of n grid lines, k the smallest step that keeps at most `most` of them, the last
// line kept (so the mesh spans the same area).
std::vector<int> coarseLines(int n, int most) {
    const int k = (n - 1 + most - 2) / (most - 1);
    std::vector<int> keep;
    for (int i = 0; i < n - 1; i += k) keep.push_back(i);
    keep.push_back(n - 1);
    return keep;
}

// Topology, st, subdivision, sidedness and (with a material) the binding of a grid Mesh.
SdfPrimSpecHandle authorGridStatics(const SdfLayerHandle& layer, const SdfPath& path,
                                    const GridTopology& t, const SdfPath& material) {
    SdfPrimSpecHandle mesh = definePrim(layer, path, "Mesh");
    SdfTokenListOp schemas;
    schemas.SetPrependedItems({TfToken("MaterialBindingAPI")});
    layer->SetField(path, TfToken("apiSchemas"), VtValue(schemas));
    attr(mesh, "faceVertexCounts", SdfValueTypeNames->IntArray, t.faceVertexCounts);
    attr(mesh, "faceVertexIndices", SdfValueTypeNames->IntArray, t.faceVertexIndices);
    attr(mesh, "subdivisionScheme", SdfValueTypeNames->Token, TfToken("none"),
         SdfVariabilityUniform);
    attr(mesh, "doubleSided", SdfValueTypeNames->Bool, true, SdfVariabilityUniform);
    setInterpolation(layer, attr(mesh, "primvars:st", SdfValueTypeNames->TexCoord2fArray, t.st));
    if (!material.IsEmpty())
        target(SdfRelationshipSpec::New(mesh, "material:binding", false), material);
    return mesh;
}

// The prim paths of a static scene mesh named N: /World/FX/N/{Geom/NSurface, Looks/NMat}.
struct SceneMeshPaths {
    SdfPath root, geom, surface, looks, material;
    std::string stem;  // layer file stem: lower-case identifier
};

SceneMeshPaths sceneMeshPaths(const std::string& name) {
    const std::string id = identifier(name);
    SceneMeshPaths p;
    p.root = kFx.AppendChild(TfToken(id));
    p.geom = p.root.AppendChild(TfToken("Geom"));
    p.surface = p.geom.AppendChild(TfToken(id + "Surface"));
    p.looks = p.root.AppendChild(TfToken("Looks"));
    p.material = p.looks.AppendChild(TfToken(id + "Mat"));
    p.stem = id;
    for (char& c : p.stem) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return p;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

struct UsdStageWriter::Impl {
    UsdStageInfo info;
    // Structure (constant over the job).
    bool hasMesh = false;
    int nu = 0, nv = 0;
    GridTopology topology;
    bool hasAccelerations = false;
    int repeat = 0;  // FrameData::surfaceRepeat: copies of the patch on each side
    // Shader displacement (UsdStageInfo::shaderDisplacement): the mesh is written flat on
    // these grid lines of the effect's nu × nv grid.
    bool flat = false;
    std::vector<int> keepU, keepV;
    std::vector<TextureInfo> textures;
    std::vector<std::string> fields;  // grid names, structure order
    std::vector<std::string> lightNames;
    std::vector<PropInfo> props;
    std::vector<MaterialLook> looks;  // at most one per target
    SkyLook sky;
    std::vector<SceneMesh> sceneMeshes;  // static: authored from the structure frame
    std::vector<std::string> sceneMeshNames;  // the same, by name (all a record carries)
    std::string structureJson;  // the names and flags above, for the first frame's record
    CameraSample fallbackCamera;
    std::map<std::string, LightSample> fallbackLights;
    Bounds fallbackMeshBounds, fallbackFieldBounds;

    std::mutex mutex;
    std::map<int, SmallSamples> small;
    std::map<int, MeshSamples> mesh;  // Single mode only

    Impl(UsdStageInfo i, const FrameData& structure);
    explicit Impl(UsdStageInfo i) : info(std::move(i)) {}
    void initFrames();
    void initStructure(const FrameData& structure, bool skeleton);
    void fromRecord(const std::string& record);

    void checkJobFrame(const FrameData& frame) const;
    void checkFrame(const FrameData& frame) const;
    SmallSamples smallSamples(const FrameData& frame) const;
    SurfaceMesh flatten(const SurfaceMesh& m) const;
    const SurfaceMesh& writtenSurface(const FrameData& frame, SurfaceMesh& scratch) const {
        return flat ? (scratch = flatten(frame.surface)) : frame.surface;
    }
    MeshSamples meshSamples(const FrameData& frame) const;

    void setStageMetadata(const SdfLayerHandle& layer) const;
    void writeLayer(const std::string& relative,
                    const std::function<void(const SdfLayerHandle&)>& author) const;

    Bounds meshBoundsUnion() const;
    void authorMeshStatics(const SdfLayerHandle& layer, const Bounds* extent) const;
    void authorMeshSampleSpecs(const SdfLayerHandle& layer, bool withMetadata) const;
    void authorMeshSamples(const SdfLayerHandle& layer, int frame, const MeshSamples& s) const;

    void writeClip(int frame, const MeshSamples& s) const;
    std::string writeTiles() const;
    std::vector<std::string> writeMeshLayers();
    std::vector<std::string> writeClipStructure() const;
    std::string writeClipExtent() const;
    void authorMaterial(const SdfLayerHandle& layer, const SdfPath& material,
                        const std::string& target) const;
    SdfPath authorPlacement(const SdfLayerHandle& layer, const SdfPath& material,
                            const TextureInfo& t, const SdfPath& in) const;
    const MaterialLook* lookOf(const std::string& target) const;
    void authorSurfaceLook(const SdfPrimSpecHandle& surface, const MaterialLook* look,
                           const SdfPath& overlay, const SdfPath& seeThrough) const;
    void authorOverlay(const SdfPrimSpecHandle& tex, const MaterialLook& look, bool hasColor) const;
    void authorSeeThrough(const SdfPrimSpecHandle& tex, const MaterialLook& look) const;
    void checkLooks() const;
    void checkOverlays(const FrameData& frame) const;
    void authorSky(const SdfLayerHandle& layer) const;
    void tagWorkingSpace(const SdfAttributeSpecHandle& colour) const {
        if (colour && !info.workingSpace.empty()) colour->SetColorSpace(TfToken(info.workingSpace));
    }
    void writeLook() const;
    std::vector<std::string> writeSceneMesh(const SceneMesh& m) const;
    bool sceneMeshHasLook(const std::string& name) const;
    std::string writeSceneLook(const std::string& name) const;
    std::string resolveAsset(const std::string& asset) const;
    void writeHeight() const;
    void writeCamera() const;
    void writeLights() const;
    void writeProps() const;
    void writeRoot(const std::vector<std::string>& subLayers) const;
};

UsdStageWriter::Impl::Impl(UsdStageInfo i, const FrameData& structure) : info(std::move(i)) {
    initFrames();
    initStructure(structure, false);
}

void UsdStageWriter::Impl::initFrames() {
    if (info.frames.empty()) throw std::runtime_error("USD stage: the job has no frames");
    std::sort(info.frames.begin(), info.frames.end());
    info.frames.erase(std::unique(info.frames.begin(), info.frames.end()), info.frames.end());
    if (!(info.fps > 0.0)) throw std::runtime_error("USD stage: fps must be positive");
}

// `skeleton`: a FrameData rebuilt from a record, with names and flags but no arrays.
void UsdStageWriter::Impl::initStructure(const FrameData& structure, bool skeleton) {
    const SurfaceMesh& m = structure.surface;
    hasMesh = skeleton ? hasMesh : !m.empty();
    if (hasMesh && !skeleton) {
        nu = m.nu;
        nv = m.nv;
        const std::size_t n = static_cast<std::size_t>(nu) * static_cast<std::size_t>(nv);
        if (m.points.size() != n || m.normals.size() != n || m.velocities.size() != n ||
            m.st.size() != n || (!m.accelerations.empty() && m.accelerations.size() != n))
            throw std::runtime_error("USD stage: surface arrays do not match its " +
                                     std::to_string(nu) + "x" + std::to_string(nv) + " grid");
        hasAccelerations = !m.accelerations.empty();
    }
    if (structure.surfaceRepeat < 0)
        throw std::runtime_error("USD stage: the surface's repeat count " +
                                 std::to_string(structure.surfaceRepeat) + " is negative");
    repeat = hasMesh ? structure.surfaceRepeat : 0;
    std::set<std::string> meshNames;
    for (const SceneMesh& sm : structure.meshes) {
        const SurfaceMesh& g = sm.mesh;
        const std::size_t n = static_cast<std::size_t>(std::max(0, g.nu)) * std::max(0, g.nv);
        if (sm.name.empty() || (!skeleton && (g.empty() || g.points.size() != n ||
                                              g.normals.size() != n || g.st.size() != n)))
            throw std::runtime_error("USD stage: scene mesh '" + sm.name +
                                     "' has no name or arrays that do not match its grid");
        if (identifier(sm.name) == "Water" || !meshNames.insert(identifier(sm.name)).second)
            throw std::runtime_error("USD stage: two meshes named " + sm.name);
        if (!skeleton) sceneMeshes.push_back(sm);
        sceneMeshNames.push_back(sm.name);
    }
    std::set<std::string> propPaths;
    for (const Prop& prop : structure.props) {
        const std::string path = "/World/" + prop.path;
        if (prop.path.empty() || !SdfPath::IsValidPathString(path) ||
            !SdfPath(path).IsPrimPath() || !propPaths.insert(prop.path).second)
            throw std::runtime_error("USD stage: bad or repeated prop path '" + prop.path + "'");
        props.push_back({prop.path, resolveAsset(prop.asset)});
    }
    nlohmann::json sj;
    sj["mesh"] = hasMesh;
    sj["accelerations"] = hasAccelerations;
    sj["repeat"] = repeat;
    sj["meshes"] = sceneMeshNames;
    sj["props"] = nlohmann::json::array();
    for (const Prop& prop : structure.props) sj["props"].push_back({{"path", prop.path}, {"asset", prop.asset}});
    sj["layers"] = nlohmann::json::array();
    for (const TextureLayer& layer : structure.layers)
        sj["layers"].push_back({{"name", layer.name}, {"color", layer.hasColor},
                                {"input", layer.materialInput}, {"repeat", layer.repeat},
                                {"target", layer.target}});
    sj["fields"] = nlohmann::json::array();
    for (const HeightField& f : structure.fields) sj["fields"].push_back(f.name);
    sj["lights"] = nlohmann::json::array();
    for (const DistantLight& l : structure.lights) sj["lights"].push_back(l.name);
    looks = structure.looks;
    sky = structure.sky;
    sj["looks"] = json::array();
    for (const MaterialLook& m : looks) sj["looks"].push_back(toJson(m));
    sj["sky"] = {{"color", toJson(sky.color)}, {"intensity", sky.intensity},
                 {"texture", sky.textureLayer}};

    std::set<std::string> seen;
    std::set<std::string> connected;
    for (const TextureLayer& layer : structure.layers) {
        TextureInfo t;
        t.name = layer.name;
        t.shader = shaderName(layer.name);
        t.hasColor = layer.hasColor;
        if (layer.name.empty()) throw std::runtime_error("USD stage: a texture layer has no name");
        if (!seen.insert(t.shader).second)
            throw std::runtime_error("USD stage: two texture layers map to shader " + t.shader);
        t.placed = !layer.repeat;
        t.target = layer.target;
        if (!t.target.empty() && !meshNames.count(identifier(t.target)))
            throw std::runtime_error("USD stage: texture layer '" + layer.name +
                                     "' targets unknown mesh '" + t.target + "'");
        const std::string& in = layer.materialInput;
        if (in == "diffuse") t.connectTo = "diffuseColor";
        else if (in == "emissive") t.connectTo = "emissiveColor";
        else if (in == "displacement") t.connectTo = "displacement";
        else if (!in.empty())
            throw std::runtime_error("USD stage: texture layer '" + layer.name +
                                     "' has unknown materialInput '" + in + "'");
        // One source per Surface input: the first layer wins, later ones stay unconnected.
        if (!t.connectTo.empty() && !connected.insert(t.target + "/" + t.connectTo).second)
            t.connectTo.clear();
        t.sky = t.target.empty() && !sky.textureLayer.empty() && t.name == sky.textureLayer;
        if (t.sky && (!t.hasColor || !t.connectTo.empty() || t.placed))
            throw std::runtime_error("USD stage: the sky's texture layer '" + t.name +
                                     "' must be a repeating colour layer on no material");
        textures.push_back(t);
    }
    // Without its layer (textures not written) the dome is its colour alone.
    if (std::none_of(textures.begin(), textures.end(), [](const TextureInfo& t) { return t.sky; }))
        sky.textureLayer.clear();
    checkLooks();
    // A flat mesh only where a displacement map can take over its shape.
    if (!skeleton)
        flat = hasMesh && info.shaderDisplacement >= 1 &&
               std::any_of(textures.begin(), textures.end(), [](const TextureInfo& t) {
                   return t.target.empty() && t.connectTo == "displacement";
               });
    sj["flat"] = flat;
    structureJson = sj.dump();
    if (hasMesh && !skeleton) {
        if (flat) {
            keepU = coarseLines(nu, std::max(2, info.shaderDisplacement));  // 1 counts as 2
            keepV = coarseLines(nv, std::max(2, info.shaderDisplacement));
        }
        topology = gridTopology(flat ? flatten(m) : m);
    }
    std::set<std::string> fieldSeen;
    for (const HeightField& f : structure.fields) {
        if (f.name.empty()) throw std::runtime_error("USD stage: a height field has no name");
        if (fieldSeen.insert(identifier(f.name)).second) fields.push_back(f.name);
    }
    for (const DistantLight& l : structure.lights) {
        if (std::find(lightNames.begin(), lightNames.end(), identifier(l.name)) != lightNames.end() ||
            (identifier(l.name) == "Sky" && structure.sky.intensity > 0.0f))
            throw std::runtime_error("USD stage: two lights named " + l.name);
        lightNames.push_back(identifier(l.name));
    }

    SmallSamples fallback = smallSamples(structure);
    fallbackCamera = fallback.camera;
    fallbackLights = fallback.lights;
    fallbackMeshBounds = fallback.meshBounds;
    fallbackFieldBounds = fallback.fieldBounds;
}

// The structure as samplesRecord() wrote it for the first frame: a FrameData skeleton (names and
// flags, no arrays) through the same checks as an evaluated frame; the fallbacks from its samples.
void UsdStageWriter::Impl::fromRecord(const std::string& record) {
    try {
        const json r = json::parse(record);
        const json& sj = r.at("structure");
        FrameData skeleton;
        skeleton.frame = info.frames.front();
        hasMesh = sj.at("mesh").get<bool>();
        hasAccelerations = sj.at("accelerations").get<bool>();
        skeleton.surfaceRepeat = sj.at("repeat").get<int>();
        flat = sj.at("flat").get<bool>();
        for (const auto& name : sj.at("meshes")) skeleton.meshes.push_back({name.get<std::string>(), {}});
        for (const auto& p : sj.at("props")) {
            Prop prop;
            prop.path = p.at("path").get<std::string>();
            prop.asset = p.at("asset").get<std::string>();
            skeleton.props.push_back(prop);
        }
        for (const auto& l : sj.at("layers")) {
            TextureLayer layer;
            layer.name = l.at("name").get<std::string>();
            layer.hasColor = l.at("color").get<bool>();
            layer.materialInput = l.at("input").get<std::string>();
            layer.repeat = l.at("repeat").get<bool>();
            layer.target = l.at("target").get<std::string>();
            skeleton.layers.push_back(std::move(layer));
        }
        for (const auto& f : sj.at("fields")) {
            HeightField field;
            field.name = f.get<std::string>();
            skeleton.fields.push_back(std::move(field));
        }
        for (const auto& l : sj.at("lights")) {
            DistantLight light;
            light.name = l.get<std::string>();
            skeleton.lights.push_back(std::move(light));
        }
        for (const auto& m : sj.at("looks")) skeleton.looks.push_back(lookFrom(m));
        skeleton.sky = {vec3From(sj.at("sky").at("color")), num(sj.at("sky").at("intensity")),
                        sj.at("sky").at("texture").get<std::string>()};
        initStructure(skeleton, true);
        const SmallSamples first = smallFrom(r);
        fallbackCamera = first.camera;
        fallbackLights = first.lights;
        fallbackMeshBounds = first.meshBounds;
        fallbackFieldBounds = first.fieldBounds;
        for (const std::string& name : lightNames)
            if (!fallbackLights.count(name))
                throw std::runtime_error("no samples of light " + name);
    } catch (const std::exception& e) {
        throw std::runtime_error(std::string("USD stage: the first frame's record: ") + e.what());
    }
}

void UsdStageWriter::Impl::checkJobFrame(const FrameData& frame) const {
    const int f = frameNumber(frame.frame);
    // File names carry whole frame numbers: a subframe would silently take a neighbour's name.
    if (std::abs(frame.frame - f) > 1e-6)
        throw std::runtime_error("USD stage: frame " + std::to_string(frame.frame) +
                                 " is not a whole frame");
    if (!std::binary_search(info.frames.begin(), info.frames.end(), f))
        throw std::runtime_error("USD stage: frame " + std::to_string(f) +
                                 " is not one of the job's frames");
}

void UsdStageWriter::Impl::checkFrame(const FrameData& frame) const {
    checkJobFrame(frame);
    checkOverlays(frame);
    const int f = frameNumber(frame.frame);
    if (!hasMesh) return;
    const SurfaceMesh& m = frame.surface;
    const std::size_t n = static_cast<std::size_t>(nu) * static_cast<std::size_t>(nv);
    if (m.nu != nu || m.nv != nv || m.points.size() != n || m.normals.size() != n ||
        m.velocities.size() != n || (hasAccelerations && m.accelerations.size() != n))
        throw std::runtime_error("USD stage: frame " + std::to_string(f) +
                                 ": surface topology or array sizes differ from the job's");
}

SmallSamples UsdStageWriter::Impl::smallSamples(const FrameData& frame) const {
    SmallSamples s;
    const Camera& c = frame.camera;
    // Lens and film back are in tenths of a scene unit: mm / 100 on a meter stage (§7).
    const float mmToTenths = 1.0f / 100.0f;
    s.camera = {toSample(c.xform), c.focalLength * mmToTenths, c.horizontalAperture * mmToTenths,
                c.verticalAperture * mmToTenths, c.focusDistance, c.fStop,
                GfVec2f(c.clippingRange.x, c.clippingRange.y)};
    for (const Prop& prop : frame.props) s.props[prop.path] = toSample(prop.xform);
    for (const TextureLayer& l : frame.layers)
        if (!l.repeat)
            s.placements[l.name] = {GfVec2f(l.placement.scale.x, l.placement.scale.y),
                                    l.placement.rotation,
                                    GfVec2f(l.placement.translation.x, l.placement.translation.y)};
    for (const DistantLight& l : frame.lights)
        s.lights[identifier(l.name)] = {toSample(l.xform), GfVec3f(l.color.x, l.color.y, l.color.z),
                                        l.intensity, l.angle};
    SurfaceMesh scratch;
    const SurfaceMesh& written = writtenSurface(frame, scratch);
    for (const glm::vec3& p : written.points) s.meshBounds.extend(GfVec3f(p.x, p.y, p.z));
    // As the shot renderer tiles it (ShotLook::tileRepeat).
    if (repeat > 0 && !written.empty() &&
        written.points.size() == static_cast<std::size_t>(written.nu) * written.nv) {
        const glm::dvec2 period = surfacePeriod(written);
        s.period = GfVec2d(period.x, period.y);
    }
    for (const HeightField& f : frame.fields) {
        if (f.nx <= 0 || f.nz <= 0) continue;
        // Samples are voxel centres of a one-voxel slab at y = 0.
        const float h = static_cast<float>(0.5 * f.voxelSize);
        const float x0 = static_cast<float>(f.origin.x), z0 = static_cast<float>(f.origin.y);
        const float x1 = static_cast<float>(f.origin.x + (f.nx - 1) * f.voxelSize);
        const float z1 = static_cast<float>(f.origin.y + (f.nz - 1) * f.voxelSize);
        s.fieldBounds.extend(GfVec3f(x0 - h, -h, z0 - h));
        s.fieldBounds.extend(GfVec3f(x1 + h, h, z1 + h));
    }
    return s;
}

MeshSamples UsdStageWriter::Impl::meshSamples(const FrameData& frame) const {
    MeshSamples s;
    SurfaceMesh scratch;
    const SurfaceMesh& m = writtenSurface(frame, scratch);
    s.points = toArray(m.points);
    s.normals = toArray(m.normals);
    s.velocities = toArray(m.velocities);
    if (hasAccelerations) s.accelerations = toArray(m.accelerations);
    Bounds b;
    for (const GfVec3f& p : s.points) b.extend(p);
    s.extent = b.extent();
    return s;
}

// The flat coarse mesh of shader displacement: the kept grid lines' vertices on the water
// plane (their horizontal displacement kept: the map's height lifts them where the effect did),
// facing up, with no vertical motion.
SurfaceMesh UsdStageWriter::Impl::flatten(const SurfaceMesh& m) const {
    SurfaceMesh out;
    out.nu = static_cast<int>(keepU.size());
    out.nv = static_cast<int>(keepV.size());
    const bool acc = !m.accelerations.empty();
    for (int j : keepV)
        for (int i : keepU) {
            const std::size_t k = static_cast<std::size_t>(j) * m.nu + i;
            const glm::vec3 p = m.points[k], v = m.velocities[k];
            out.points.emplace_back(p.x, 0.0f, p.z);
            out.normals.emplace_back(0.0f, 1.0f, 0.0f);
            out.velocities.emplace_back(v.x, 0.0f, v.z);
            if (acc) out.accelerations.emplace_back(m.accelerations[k].x, 0.0f, m.accelerations[k].z);
            if (!m.st.empty()) out.st.push_back(m.st[k]);
        }
    return out;
}

void UsdStageWriter::Impl::setStageMetadata(const SdfLayerHandle& layer) const {
    layer->SetDefaultPrim(TfToken("World"));
    layer->SetField(SdfPath::AbsoluteRootPath(), TfToken("upAxis"), VtValue(TfToken("Y")));
    layer->SetField(SdfPath::AbsoluteRootPath(), TfToken("metersPerUnit"), VtValue(1.0));
    layer->SetTimeCodesPerSecond(info.fps);
    layer->SetFramesPerSecond(info.fps);
    layer->SetStartTimeCode(info.frames.front());
    layer->SetEndTimeCode(info.frames.back());
}

// Creates the layer at a temporary sibling (same extension: Sdf picks the format by it),
// authors it in one change block, saves, then renames it into place.
void UsdStageWriter::Impl::writeLayer(
    const std::string& relative, const std::function<void(const SdfLayerHandle&)>& author) const {
    const fs::path finalPath = info.paths.absolute(relative);
    std::error_code ec;
    fs::create_directories(finalPath.parent_path(), ec);
    if (ec)
        throw std::runtime_error(finalPath.string() + ": cannot create folder: " + ec.message());
    AtomicPath out(finalPath);
    {
        TfErrorMark mark;
        SdfLayerRefPtr layer = SdfLayer::CreateNew(out.temp().string());
        if (!layer) throw std::runtime_error(finalPath.string() + ": cannot create USD layer");
        {
            SdfChangeBlock block;
            setStageMetadata(layer);
            author(layer);
        }
        const bool saved = layer->Save();
        if (!saved || !mark.IsClean()) {
            std::string why = saved ? "" : "save failed";
            for (const TfError& e : mark) why += (why.empty() ? "" : "; ") + e.GetCommentary();
            mark.Clear();
            throw std::runtime_error(finalPath.string() + ": cannot write USD layer: " + why);
        }
    }
    out.commit();
}

Bounds UsdStageWriter::Impl::meshBoundsUnion() const {
    Bounds b;
    for (const auto& [frame, s] : small) b.extend(s.meshBounds);
    return b.empty() ? fallbackMeshBounds : b;
}

// Statics of WaterSurface: topology, st, binding, metadata, and the conservative extent default
// when given (single mode; in clips mode a layer of the last step holds it: writeMeshLayers).
void UsdStageWriter::Impl::authorMeshStatics(const SdfLayerHandle& layer, const Bounds* extent) const {
    defineWater(layer);
    definePrim(layer, kGeom, "Scope");
    const bool hasLook = std::any_of(textures.begin(), textures.end(),
                                     [](const TextureInfo& t) { return t.target.empty() && !t.sky; });
    authorGridStatics(layer, kSurface, topology, hasLook ? kMaterial : SdfPath());
    authorMeshSampleSpecs(layer, true);
    if (extent)
        layer->GetAttributeAtPath(kSurface.AppendProperty(TfToken("extent")))
            ->SetDefaultValue(VtValue(extent->extent()));
}

// Specs of the sampled attributes (topology and single layers with metadata; manifest, clips).
void UsdStageWriter::Impl::authorMeshSampleSpecs(const SdfLayerHandle& layer,
                                                 bool withMetadata) const {
    SdfPrimSpecHandle mesh = layer->GetPrimAtPath(kSurface);
    attr(mesh, "points", SdfValueTypeNames->Point3fArray);
    auto normals = attr(mesh, "normals", SdfValueTypeNames->Normal3fArray);
    if (withMetadata) setInterpolation(layer, normals);
    attr(mesh, "velocities", SdfValueTypeNames->Vector3fArray);
    if (hasAccelerations) attr(mesh, "accelerations", SdfValueTypeNames->Vector3fArray);
    attr(mesh, "extent", SdfValueTypeNames->Float3Array);
}

void UsdStageWriter::Impl::authorMeshSamples(const SdfLayerHandle& layer, int frame,
                                             const MeshSamples& s) const {
    auto set = [&](const char* name, const VtVec3fArray& v) {
        layer->SetTimeSample(kSurface.AppendProperty(TfToken(name)), frame, v);
    };
    set("points", s.points);
    set("normals", s.normals);
    set("velocities", s.velocities);
    if (hasAccelerations) set("accelerations", s.accelerations);
    set("extent", s.extent);
}

void UsdStageWriter::Impl::writeClip(int frame, const MeshSamples& s) const {
    writeLayer(info.paths.clip(kMeshStem, frame), [&](const SdfLayerHandle& layer) {
        defineWater(layer);
        definePrim(layer, kGeom, "Scope");
        definePrim(layer, kSurface, "Mesh");
        authorMeshSampleSpecs(layer, false);
        authorMeshSamples(layer, frame, s);
    });
}

// The copies of the repeating patch around it: one PointInstancer whose one prototype references
// the water's Geom scope (an internal reference: the mesh data stays in the mesh layers, the
// clips anchored on /World/FX/Water and the material binding carry through it), with a position
// per copy, (a·Lx, 0, b·Lz) for a, b in [−k, k] but (0, 0), rows of constant b in the order the
// shot renderer draws them. The period is the stage's first frame's, so it does not depend on
// which frames a process rendered. docs/USD_TILES.md.
std::string UsdStageWriter::Impl::writeTiles() const {
    const std::string tiles = info.paths.layer("water_tiles.usda");
    const SmallSamples& first = small.at(info.frames.front());
    if (!first.period)
        throw std::runtime_error("USD stage: no period of the repeating surface at frame " +
                                 std::to_string(info.frames.front()));
    const GfVec2d period = *first.period;
    writeLayer(tiles, [&](const SdfLayerHandle& layer) {
        defineWater(layer);
        SdfPrimSpecHandle instancer = definePrim(layer, kTiles, "PointInstancer");
        target(SdfRelationshipSpec::New(instancer, "prototypes", false), kPatch);
        VtVec3fArray positions;
        for (int b = -repeat; b <= repeat; ++b)
            for (int a = -repeat; a <= repeat; ++a)
                if (a != 0 || b != 0)
                    positions.push_back(GfVec3f(static_cast<float>(a * period[0]), 0.0f,
                                                static_cast<float>(b * period[1])));
        attr(instancer, "positions", SdfValueTypeNames->Point3fArray, positions);
        attr(instancer, "protoIndices", SdfValueTypeNames->IntArray,
             VtIntArray(positions.size(), 0));
        // Conservative, as the mesh's: every frame's bounds, moved to the outermost copies.
        Bounds b = meshBoundsUnion();
        const GfVec3f reach(static_cast<float>(repeat * std::abs(period[0])), 0.0f,
                            static_cast<float>(repeat * std::abs(period[1])));
        if (!b.empty()) {
            b.min -= reach;
            b.max += reach;
            attr(instancer, "extent", SdfValueTypeNames->Float3Array, b.extent());
        }
        definePrim(layer, kPatch.GetParentPath(), "Scope");
        SdfPrimSpecHandle patch = definePrim(layer, kPatch, "Scope");
        patch->GetReferenceList().Prepend(SdfReference(std::string(), kGeom));
    });
    return tiles;
}

std::vector<std::string> UsdStageWriter::Impl::writeMeshLayers() {
    std::vector<std::string> written;
    const std::string anchor = info.paths.layer(kMeshStem + ".usda");
    if (info.mode == UsdMode::Single) {
        for (int f : info.frames)
            if (!mesh.count(f))
                throw std::runtime_error(info.paths.absolute(anchor).string() +
                                         ": single-layer mode has no mesh for frame " +
                                         std::to_string(f) + " (add every frame, or use clips)");
        const std::string data = info.paths.layer(kMeshStem + ".usdc");
        writeLayer(data, [&](const SdfLayerHandle& layer) {
            const Bounds extent = meshBoundsUnion();
            authorMeshStatics(layer, &extent);
            for (const auto& [frame, s] : mesh) authorMeshSamples(layer, frame, s);
        });
        written.push_back(data);
        writeLayer(anchor, [&](const SdfLayerHandle& layer) {
            defineWater(layer);
            layer->SetSubLayerPaths({fromLayers(data)});
        });
        written.push_back(anchor);
        return written;
    }

    // Clips: the topology and the clip manifest were written with the first frame
    // (writeClipStructure); the anchor names every frame's clip, above the extent default.
    const std::string topology = info.paths.layer(kMeshStem + ".topology.usdc");
    const std::string manifest = info.paths.layer(kMeshStem + ".manifest.usdc");
    const std::string extent = writeClipExtent();
    written.push_back(extent);
    writeLayer(anchor, [&](const SdfLayerHandle& layer) {
        defineWater(layer);
        // Explicit clips (not a template): a missing clip warns instead of interpolating (§8).
        VtArray<SdfAssetPath> assets;
        VtVec2dArray active, times;
        for (std::size_t k = 0; k < info.frames.size(); ++k) {
            const int f = info.frames[k];
            assets.push_back(SdfAssetPath(fromLayers(info.paths.clip(kMeshStem, f))));
            active.push_back(GfVec2d(f, static_cast<double>(k)));
            times.push_back(GfVec2d(f, f));
        }
        VtDictionary set;
        set["primPath"] = VtValue(kWater.GetString());
        set["manifestAssetPath"] = VtValue(SdfAssetPath(fromLayers(manifest)));
        set["assetPaths"] = VtValue(assets);
        set["active"] = VtValue(active);
        set["times"] = VtValue(times);
        VtDictionary clips;
        clips["default"] = VtValue(set);
        layer->SetField(kWater, TfToken("clips"), VtValue(clips));
        layer->SetSubLayerPaths({fromLayers(extent), fromLayers(topology)});
    });
    written.push_back(anchor);
    return written;
}

// The conservative extent default (§4), the union of every frame's extent as the records give
// it: known to the last step only, so a small layer of its own below the anchor (a default in
// the anchor itself would be stronger than the clips' samples; one below it is weaker, as the
// topology's would be).
std::string UsdStageWriter::Impl::writeClipExtent() const {
    const std::string extent = info.paths.layer(kMeshStem + ".extent.usda");
    writeLayer(extent, [&](const SdfLayerHandle& layer) {
        defineWater(layer);
        definePrim(layer, kGeom, "Scope");
        attr(definePrim(layer, kSurface, "Mesh"), "extent", SdfValueTypeNames->Float3Array,
             meshBoundsUnion().extent());
    });
    return extent;
}

// The clip set's frame-independent layers: statics (no extent default: a task knows only its
// own frames; the last step writes the job's) and the clip manifest.
std::vector<std::string> UsdStageWriter::Impl::writeClipStructure() const {
    const std::string topology = info.paths.layer(kMeshStem + ".topology.usdc");
    const std::string manifest = info.paths.layer(kMeshStem + ".manifest.usdc");
    writeLayer(topology, [&](const SdfLayerHandle& layer) { authorMeshStatics(layer, nullptr); });
    writeLayer(manifest, [&](const SdfLayerHandle& layer) {
        defineWater(layer);
        definePrim(layer, kGeom, "Scope");
        definePrim(layer, kSurface, "Mesh");
        authorMeshSampleSpecs(layer, false);
    });
    return {topology, manifest};
}

// A UsdPreviewSurface material at `material` fed by the texture layers aimed at `target`
// ("" = the water). Placed layers get a UsdTransform2d between the st reader and the texture,
// sampled per frame (a map that follows a ship), and are black outside their map.
void UsdStageWriter::Impl::authorMaterial(const SdfLayerHandle& layer, const SdfPath& material,
                                          const std::string& target) const {
    SdfPrimSpecHandle mat = definePrim(layer, material, "Material");
    const SdfPath surfacePath = material.AppendChild(TfToken("Surface"));
    const SdfPath readerPath = material.AppendChild(TfToken("StReader"));
    std::vector<const TextureInfo*> mine;
    for (const TextureInfo& t : textures)
        if (t.target == target && !t.sky) mine.push_back(&t);

    connect(attr(mat, "outputs:surface", SdfValueTypeNames->Token),
            surfacePath.AppendProperty(TfToken("outputs:surface")));
    // The water mesh's points already carry the displacement: a shader displacement on top
    // would displace twice in every renderer that honours it (Blender 4.4 does). The map is
    // still authored (DisplacementTex), unconnected, unless the mesh is written flat.
    const bool meshDisplaced = target.empty() && hasMesh && !flat;
    const bool displaced = !meshDisplaced &&
                           std::any_of(mine.begin(), mine.end(), [](const TextureInfo* t) {
                               return t->connectTo == "displacement";
                           });
    if (displaced)
        connect(attr(mat, "outputs:displacement", SdfValueTypeNames->Token),
                surfacePath.AppendProperty(TfToken("outputs:displacement")));

    // The effect's look sets the colour inputs: its overlay layer feeds one of them, other
    // colour layers stay in the material unconnected.
    const MaterialLook* look = lookOf(target);
    const TextureInfo* overlay = nullptr;
    const TextureInfo* seeThrough = nullptr;  // the opacity's map
    for (const TextureInfo* t : mine) {
        if (look && t->name == look->overlayLayer) overlay = t;
        if (look && t->name == look->seeThroughLayer && !t->hasColor) seeThrough = t;
    }
    auto lookSets = [&](const TextureInfo* t) {
        return look && (t == overlay || t == seeThrough || t->connectTo == "diffuseColor" ||
                        t->connectTo == "emissiveColor");
    };

    SdfPrimSpecHandle surface = definePrim(layer, surfacePath, "Shader");
    attr(surface, "info:id", SdfValueTypeNames->Token, TfToken("UsdPreviewSurface"),
         SdfVariabilityUniform);
    for (const TextureInfo* t : mine) {
        if (t->connectTo.empty() || (t->connectTo == "displacement" && !displaced) || lookSets(t))
            continue;
        const SdfPath tex = material.AppendChild(TfToken(t->shader));
        if (t->connectTo == "displacement")
            connect(attr(surface, "inputs:displacement", SdfValueTypeNames->Float),
                    tex.AppendProperty(TfToken("outputs:g")));  // dy: the height
        else
            connect(attr(surface, "inputs:" + t->connectTo, SdfValueTypeNames->Color3f),
                    tex.AppendProperty(TfToken("outputs:rgb")));
    }
    authorSurfaceLook(surface, look,
                      overlay ? material.AppendChild(TfToken(overlay->shader))
                                    .AppendProperty(TfToken("outputs:rgb"))
                              : SdfPath(),
                      seeThrough ? material.AppendChild(TfToken(seeThrough->shader))
                                       .AppendProperty(TfToken("outputs:r"))
                                 : SdfPath());
    attr(surface, "outputs:surface", SdfValueTypeNames->Token);
    if (displaced) attr(surface, "outputs:displacement", SdfValueTypeNames->Token);

    for (const TextureInfo* t : mine) {
        SdfPrimSpecHandle tex = definePrim(layer, material.AppendChild(TfToken(t->shader)),
                                           "Shader");
        attr(tex, "info:id", SdfValueTypeNames->Token, TfToken("UsdUVTexture"),
             SdfVariabilityUniform);
        // One path per frame (USD has no frame token); default = first frame for importers
        // that read the default only.
        auto file = attr(tex, "inputs:file", SdfValueTypeNames->Asset,
                         SdfAssetPath(fromLayers(info.paths.texture(t->name, info.frames.front()))));
        for (int f : info.frames)
            layer->SetTimeSample(file->GetPath(), f,
                                 SdfAssetPath(fromLayers(info.paths.texture(t->name, f))));
        // Colour EXRs are scene-linear: "raw" keeps Storm from decoding sRGB; colorSpace
        // names their working space for colour-managed renderers.
        if (t->hasColor && !info.workingSpace.empty())
            file->SetColorSpace(TfToken(info.workingSpace));
        SdfPath stSource = readerPath.AppendProperty(TfToken("outputs:result"));
        if (t->placed) stSource = authorPlacement(layer, material, *t, stSource);
        connect(attr(tex, "inputs:st", SdfValueTypeNames->Float2), stSource);
        attr(tex, "inputs:sourceColorSpace", SdfValueTypeNames->Token, TfToken("raw"));
        const TfToken wrap(t->placed ? "black" : "repeat");
        attr(tex, "inputs:wrapS", SdfValueTypeNames->Token, wrap);
        attr(tex, "inputs:wrapT", SdfValueTypeNames->Token, wrap);
        if (t == overlay) authorOverlay(tex, *look, t->hasColor);
        if (t == seeThrough) authorSeeThrough(tex, *look);
        attr(tex, "outputs:rgb", SdfValueTypeNames->Float3);
        if (t == seeThrough) attr(tex, "outputs:r", SdfValueTypeNames->Float);
        if (t->connectTo == "displacement") attr(tex, "outputs:g", SdfValueTypeNames->Float);
    }

    SdfPrimSpecHandle reader = definePrim(layer, readerPath, "Shader");
    attr(reader, "info:id", SdfValueTypeNames->Token, TfToken("UsdPrimvarReader_float2"),
         SdfVariabilityUniform);
    attr(reader, "inputs:varname", SdfValueTypeNames->String, std::string("st"));
    attr(reader, "outputs:result", SdfValueTypeNames->Float2);
}

const MaterialLook* UsdStageWriter::Impl::lookOf(const std::string& target) const {
    for (const MaterialLook& m : looks)
        if (m.target == target) return &m;
    return nullptr;
}

// A look names a known mesh, once per mesh.
void UsdStageWriter::Impl::checkLooks() const {
    std::set<std::string> targets;
    for (const MaterialLook& m : looks) {
        const bool meshKnown = m.target.empty() ||
                               std::find(sceneMeshNames.begin(), sceneMeshNames.end(), m.target) !=
                                   sceneMeshNames.end();
        if (!meshKnown || !targets.insert(m.target).second)
            throw std::runtime_error("USD stage: a look for unknown or repeated mesh '" +
                                     m.target + "'");
    }
}

// A data overlay is its one channel (UsdUVTexture reads it as r = g = b), and so is a
// see-through layer, a data layer: checked on frames, which have the images (the structure has
// names only).
void UsdStageWriter::Impl::checkOverlays(const FrameData& frame) const {
    for (const MaterialLook& m : looks)
        for (const TextureLayer& l : frame.layers) {
            if (l.target != m.target) continue;
            if (l.name == m.overlayLayer && !l.hasColor &&
                l.image.channels != std::vector<std::string>{m.overlayChannel})
                throw std::runtime_error("USD stage: the look's overlay '" + l.name +
                                         "' is not the one channel '" + m.overlayChannel + "'");
            if (l.name == m.seeThroughLayer && (l.hasColor || l.image.channelCount() != 1))
                throw std::runtime_error("USD stage: the look's see-through layer '" + l.name +
                                         "' is not a data layer of one channel");
        }
}

// UsdPreviewSurface inputs of a look (none: the former glossy default). `overlay`: the
// overlay texture's output, or empty for the base colour alone; `seeThrough`: the see-through
// texture's r (authorSeeThrough), or empty for the look's opacity alone.
void UsdStageWriter::Impl::authorSurfaceLook(const SdfPrimSpecHandle& surface,
                                             const MaterialLook* look, const SdfPath& overlay,
                                             const SdfPath& seeThrough) const {
    if (!look) {
        attr(surface, "inputs:roughness", SdfValueTypeNames->Float, 0.1f);
        return;
    }
    auto colour = [&](const std::string& name, const GfVec3f& value) {
        auto a = attr(surface, "inputs:" + name, SdfValueTypeNames->Color3f, value);
        tagWorkingSpace(a);
        return a;
    };
    // Emissive: black diffuse, so lights change nothing but the specular (the cel look is flat).
    const std::string input = look->emissive ? "emissiveColor" : "diffuseColor";
    if (look->emissive) colour("diffuseColor", GfVec3f(0.0f));
    auto base = colour(input, gf(look->color));
    if (!overlay.IsEmpty()) connect(base, overlay);
    attr(surface, "inputs:roughness", SdfValueTypeNames->Float, look->roughness);
    attr(surface, "inputs:ior", SdfValueTypeNames->Float, look->ior);
    auto opacity = attr(surface, "inputs:opacity", SdfValueTypeNames->Float, look->opacity);
    if (!seeThrough.IsEmpty()) connect(opacity, seeThrough);
}

// The opacity from a see-through map m (r = g = b): out.r = m · (−opacity) + opacity, i.e.
// opacity · (1 − m); outside a placed map (black) the look's opacity. Data, not tagged.
void UsdStageWriter::Impl::authorSeeThrough(const SdfPrimSpecHandle& tex,
                                            const MaterialLook& look) const {
    const float o = look.opacity;
    attr(tex, "inputs:scale", SdfValueTypeNames->Float4, GfVec4f(-o, -o, -o, 1.0f));
    attr(tex, "inputs:bias", SdfValueTypeNames->Float4, GfVec4f(o, o, o, 0.0f));
}

// UsdUVTexture's out = texel · scale + bias on the overlay: a mask m (r = g = b) gives
// base + m · (overlay − base); a premultiplied colour layer gives base + overlay · rgb.
void UsdStageWriter::Impl::authorOverlay(const SdfPrimSpecHandle& tex, const MaterialLook& look,
                                         bool hasColor) const {
    const glm::vec3 scale = hasColor ? look.overlayColor : look.overlayColor - look.color;
    auto s = attr(tex, "inputs:scale", SdfValueTypeNames->Float4,
                  GfVec4f(scale.x, scale.y, scale.z, 1.0f));
    auto b = attr(tex, "inputs:bias", SdfValueTypeNames->Float4,
                  GfVec4f(look.color.x, look.color.y, look.color.z, 0.0f));
    // The bias is a colour, and so is a data layer's scale (a difference of two); a colour
    // layer's gain is not (a per-channel factor stays what it is in any space).
    tagWorkingSpace(b);
    if (!hasColor) tagWorkingSpace(s);
}

// <Tex>Placement: UsdTransform2d of the reader's st, its inputs sampled at every frame.
SdfPath UsdStageWriter::Impl::authorPlacement(const SdfLayerHandle& layer, const SdfPath& material,
                                              const TextureInfo& t, const SdfPath& in) const {
    const std::string name = t.shader.substr(0, t.shader.size() - 3) + "Placement";
    SdfPrimSpecHandle xf = definePrim(layer, material.AppendChild(TfToken(name)), "Shader");
    attr(xf, "info:id", SdfValueTypeNames->Token, TfToken("UsdTransform2d"),
         SdfVariabilityUniform);
    connect(attr(xf, "inputs:in", SdfValueTypeNames->Float2), in);
    std::map<int, GfVec2f> scale, translation;
    std::map<int, float> rotation;
    for (const auto& [frame, s] : small) {
        auto it = s.placements.find(t.name);
        if (it == s.placements.end()) continue;
        scale[frame] = it->second.scale;
        rotation[frame] = it->second.rotation;
        translation[frame] = it->second.translation;
    }
    authorMaybeAnimated(layer, xf, "inputs:scale", SdfValueTypeNames->Float2, scale,
                        GfVec2f(1.0f));
    authorMaybeAnimated(layer, xf, "inputs:rotation", SdfValueTypeNames->Float, rotation, 0.0f);
    authorMaybeAnimated(layer, xf, "inputs:translation", SdfValueTypeNames->Float2, translation,
                        GfVec2f(0.0f));
    attr(xf, "outputs:result", SdfValueTypeNames->Float2);
    return xf->GetPath().AppendProperty(TfToken("outputs:result"));
}

void UsdStageWriter::Impl::writeLook() const {
    writeLayer(info.paths.layer("water_look.usda"), [&](const SdfLayerHandle& layer) {
        defineWater(layer);
        definePrim(layer, kLooks, "Scope");
        authorMaterial(layer, kMaterial, "");
    });
}

namespace {
void defineSceneRoot(const SdfLayerHandle& layer, const SceneMeshPaths& sp) {
    defineWorld(layer);
    definePrim(layer, kFx, "Xform", "group");
    definePrim(layer, sp.root, "Xform", "component");
}
}  // namespace

bool UsdStageWriter::Impl::sceneMeshHasLook(const std::string& name) const {
    return std::any_of(textures.begin(), textures.end(),
                       [&](const TextureInfo& t) { return t.target == name; });
}

// The material of a static scene mesh (text; its placements are sampled per frame).
std::string UsdStageWriter::Impl::writeSceneLook(const std::string& name) const {
    const SceneMeshPaths sp = sceneMeshPaths(name);
    const std::string look = info.paths.layer(sp.stem + "_look.usda");
    writeLayer(look, [&](const SdfLayerHandle& layer) {
        defineSceneRoot(layer, sp);
        definePrim(layer, sp.looks, "Scope");
        authorMaterial(layer, sp.material, name);
    });
    return look;
}

// The geometry of a static scene mesh (crate), opening alone; the same for every frame.
std::vector<std::string> UsdStageWriter::Impl::writeSceneMesh(const SceneMesh& m) const {
    const SceneMeshPaths sp = sceneMeshPaths(m.name);
    auto defineRoot = [&](const SdfLayerHandle& layer) { defineSceneRoot(layer, sp); };
    const bool hasLook = sceneMeshHasLook(m.name);
    const std::string geom = info.paths.layer(sp.stem + "_mesh.usdc");
    writeLayer(geom, [&](const SdfLayerHandle& layer) {
        defineRoot(layer);
        definePrim(layer, sp.geom, "Scope");
        SdfPrimSpecHandle mesh = authorGridStatics(layer, sp.surface, gridTopology(m.mesh),
                                                   hasLook ? sp.material : SdfPath());
        attr(mesh, "points", SdfValueTypeNames->Point3fArray, toArray(m.mesh.points));
        setInterpolation(layer, attr(mesh, "normals", SdfValueTypeNames->Normal3fArray,
                                     toArray(m.mesh.normals)));
        Bounds b;
        for (const glm::vec3& q : m.mesh.points) b.extend(GfVec3f(q.x, q.y, q.z));
        attr(mesh, "extent", SdfValueTypeNames->Float3Array, b.extent());
    });
    return {geom};
}

void UsdStageWriter::Impl::writeHeight() const {
    writeLayer(info.paths.layer("water_height.usda"), [&](const SdfLayerHandle& layer) {
        defineWorld(layer);
        definePrim(layer, kFx, "Xform", "group");
        definePrim(layer, kHeight, "Xform", "component");
        SdfPrimSpecHandle volume = definePrim(layer, kVolume, "Volume");
        Bounds b;
        for (const auto& [frame, s] : small) b.extend(s.fieldBounds);
        if (b.empty()) b = fallbackFieldBounds;
        if (!b.empty()) attr(volume, "extent", SdfValueTypeNames->Float3Array, b.extent());
        for (const std::string& name : fields) {
            const SdfPath fieldPath = kVolume.AppendChild(TfToken(identifier(name)));
            // custom = true, as UsdVolVolume::CreateFieldRelationship makes it.
            target(SdfRelationshipSpec::New(volume, "field:" + identifier(name), true), fieldPath);
            SdfPrimSpecHandle asset = definePrim(layer, fieldPath, "OpenVDBAsset");
            auto file = attr(asset, "filePath", SdfValueTypeNames->Asset,
                             SdfAssetPath(fromLayers(info.paths.vdb(info.frames.front()))));
            for (int f : info.frames)
                layer->SetTimeSample(file->GetPath(), f,
                                     SdfAssetPath(fromLayers(info.paths.vdb(f))));
            attr(asset, "fieldName", SdfValueTypeNames->Token, TfToken(name));
            attr(asset, "fieldDataType", SdfValueTypeNames->Token, TfToken("float"));
        }
    });
}

void UsdStageWriter::Impl::writeCamera() const {
    writeLayer(info.paths.layer("camera.usda"), [&](const SdfLayerHandle& layer) {
        defineWorld(layer);
        definePrim(layer, kCameras, "Scope");
        SdfPrimSpecHandle cam = definePrim(layer, kCamera, "Camera");
        std::map<int, XformSample> xforms;
        std::map<int, float> focal, hap, vap, focus, fstop;
        std::map<int, GfVec2f> clip;
        for (const auto& [frame, s] : small) {
            xforms[frame] = s.camera.xform;
            focal[frame] = s.camera.focalLength;
            hap[frame] = s.camera.horizontalAperture;
            vap[frame] = s.camera.verticalAperture;
            focus[frame] = s.camera.focusDistance;
            fstop[frame] = s.camera.fStop;
            clip[frame] = s.camera.clippingRange;
        }
        if (xforms.empty()) xforms[info.frames.front()] = fallbackCamera.xform;
        authorXformOps(layer, cam, xforms);
        const CameraSample& c = fallbackCamera;
        authorMaybeAnimated(layer, cam, "focalLength", SdfValueTypeNames->Float, focal,
                            c.focalLength);
        authorMaybeAnimated(layer, cam, "horizontalAperture", SdfValueTypeNames->Float, hap,
                            c.horizontalAperture);
        authorMaybeAnimated(layer, cam, "verticalAperture", SdfValueTypeNames->Float, vap,
                            c.verticalAperture);
        authorMaybeAnimated(layer, cam, "focusDistance", SdfValueTypeNames->Float, focus,
                            c.focusDistance);
        authorMaybeAnimated(layer, cam, "fStop", SdfValueTypeNames->Float, fstop, c.fStop);
        authorMaybeAnimated(layer, cam, "clippingRange", SdfValueTypeNames->Float2, clip,
                            c.clippingRange);
        attr(cam, "projection", SdfValueTypeNames->Token, TfToken("perspective"));
    });
}

// The sky as a DomeLight "Sky" (constant over the job).
void UsdStageWriter::Impl::authorSky(const SdfLayerHandle& layer) const {
    if (!(sky.intensity > 0.0f)) return;
    SdfPrimSpecHandle dome = definePrim(layer, kLights.AppendChild(TfToken("Sky")), "DomeLight");
    const bool textured = !sky.textureLayer.empty();
    tagWorkingSpace(attr(dome, "inputs:color", SdfValueTypeNames->Color3f,
                         textured ? GfVec3f(1.0f) : gf(sky.color)));
    attr(dome, "inputs:intensity", SdfValueTypeNames->Float, sky.intensity);
    if (!textured) return;
    // The environment, one file per frame as the materials' textures (default = first frame).
    auto file = attr(dome, "inputs:texture:file", SdfValueTypeNames->Asset,
                     SdfAssetPath(fromLayers(info.paths.texture(sky.textureLayer, info.frames.front()))));
    for (int f : info.frames)
        layer->SetTimeSample(file->GetPath(), f,
                             SdfAssetPath(fromLayers(info.paths.texture(sky.textureLayer, f))));
    tagWorkingSpace(file);
    attr(dome, "inputs:texture:format", SdfValueTypeNames->Token, TfToken("latlong"));
}

void UsdStageWriter::Impl::writeLights() const {
    writeLayer(info.paths.layer("lights.usda"), [&](const SdfLayerHandle& layer) {
        defineWorld(layer);
        definePrim(layer, kLights, "Scope");
        authorSky(layer);
        for (const std::string& name : lightNames) {
            SdfPrimSpecHandle light =
                definePrim(layer, kLights.AppendChild(TfToken(name)), "DistantLight");
            std::map<int, XformSample> xforms;
            std::map<int, float> intensity, angle;
            std::map<int, GfVec3f> color;
            for (const auto& [frame, s] : small) {
                auto it = s.lights.find(name);
                if (it == s.lights.end()) continue;
                xforms[frame] = it->second.xform;
                intensity[frame] = it->second.intensity;
                angle[frame] = it->second.angle;
                color[frame] = it->second.color;
            }
            const LightSample& fb = fallbackLights.at(name);
            if (xforms.empty()) xforms[info.frames.front()] = fb.xform;
            authorXformOps(layer, light, xforms);
            authorMaybeAnimated(layer, light, "inputs:intensity", SdfValueTypeNames->Float,
                                intensity, fb.intensity);
            authorMaybeAnimated(layer, light, "inputs:color", SdfValueTypeNames->Color3f, color,
                                fb.color);
            tagWorkingSpace(layer->GetAttributeAtPath(
                light->GetPath().AppendProperty(TfToken("inputs:color"))));
            authorMaybeAnimated(layer, light, "inputs:angle", SdfValueTypeNames->Float, angle,
                                fb.angle);
        }
    });
}

// Every prop: an Xform (kind component) referencing its asset, with sampled xform ops; props
// below /World/Props sit in a group Xform.
void UsdStageWriter::Impl::writeProps() const {
    writeLayer(info.paths.layer("props.usda"), [&](const SdfLayerHandle& layer) {
        defineWorld(layer);
        for (const PropInfo& prop : props) {
            const SdfPath path("/World/" + prop.path);
            std::vector<SdfPath> chain;
            for (SdfPath a = path.GetParentPath(); a != kWorld; a = a.GetParentPath())
                chain.push_back(a);
            for (auto it = chain.rbegin(); it != chain.rend(); ++it)
                definePrim(layer, *it, "Xform", "group");
            SdfPrimSpecHandle prim = definePrim(layer, path, "Xform", "component");
            if (!prop.asset.empty())
                prim->GetReferenceList().Prepend(SdfReference(prop.asset));
            std::map<int, XformSample> xforms;
            for (const auto& [frame, s] : small) {
                auto it = s.props.find(prop.path);
                if (it != s.props.end()) xforms[frame] = it->second;
            }
            authorXformOps(layer, prim, xforms);
        }
    });
}

// A prop's asset as the reference authors it: absolute paths stay; relative ones are taken
// from the job file's folder and written relative to layers/, so the stage and the assets
// can move together.
std::string UsdStageWriter::Impl::resolveAsset(const std::string& asset) const {
    if (asset.empty()) return asset;
    const fs::path given(asset);
    if (given.is_absolute()) return asset;
    const fs::path base = info.assetBase.empty() ? fs::current_path() : fs::path(info.assetBase);
    const fs::path absolute = fs::weakly_canonical(fs::absolute(base / given));
    const fs::path layers = fs::weakly_canonical(fs::absolute(info.paths.absolute("layers")));
    const fs::path rel = absolute.lexically_relative(layers);
    return rel.empty() ? absolute.string() : rel.generic_string();
}

void UsdStageWriter::Impl::writeRoot(const std::vector<std::string>& subLayers) const {
    writeLayer(info.paths.rootLayer(), [&](const SdfLayerHandle& layer) {
        std::vector<std::string> paths;
        for (const std::string& s : subLayers) paths.push_back("./" + s);
        layer->SetSubLayerPaths(paths);
    });
}

// ---------------------------------------------------------------------------------------------

UsdStageWriter::UsdStageWriter(UsdStageInfo info, const FrameData& structure) {
    initUsdRuntime();
    mImpl = std::make_unique<Impl>(std::move(info), structure);
}

UsdStageWriter::UsdStageWriter(UsdStageInfo info, const std::string& firstFrameRecord) {
    initUsdRuntime();
    if (info.mode != UsdMode::Clips)
        throw std::runtime_error("USD stage: a stage from records needs clips mode");
    mImpl = std::make_unique<Impl>(std::move(info));
    mImpl->initFrames();
    mImpl->fromRecord(firstFrameRecord);
}

UsdStageWriter::~UsdStageWriter() = default;

std::vector<std::string> UsdStageWriter::addFrame(const FrameData& frame) {
    Impl& d = *mImpl;
    d.checkFrame(frame);
    const int f = frameNumber(frame.frame);
    SmallSamples small = d.smallSamples(frame);
    std::vector<std::string> written;
    if (d.hasMesh) {
        MeshSamples mesh = d.meshSamples(frame);
        if (d.info.mode == UsdMode::Clips) {
            d.writeClip(f, mesh);  // outside the lock: clips are written in parallel
            written.push_back(d.info.paths.clip(kMeshStem, f));
        } else {
            std::lock_guard<std::mutex> lock(d.mutex);
            d.mesh[f] = std::move(mesh);
        }
    }
    std::lock_guard<std::mutex> lock(d.mutex);
    d.small[f] = std::move(small);
    return written;
}

std::string UsdStageWriter::samplesRecord(const FrameData& frame) const {
    const Impl& d = *mImpl;
    d.checkJobFrame(frame);
    json j = toJson(d.smallSamples(frame));
    if (frameNumber(frame.frame) == d.info.frames.front()) j["structure"] = json::parse(d.structureJson);
    return j.dump();
}

void UsdStageWriter::addSamplesRecord(int frame, const std::string& record) {
    Impl& d = *mImpl;
    if (!std::binary_search(d.info.frames.begin(), d.info.frames.end(), frame))
        throw std::runtime_error("USD stage: frame " + std::to_string(frame) +
                                 " is not one of the job's frames");
    SmallSamples small;
    try {
        small = smallFrom(json::parse(record));
    } catch (const std::exception& e) {
        throw std::runtime_error("USD stage: the record of frame " + std::to_string(frame) + ": " + e.what());
    }
    std::lock_guard<std::mutex> lock(d.mutex);
    d.small[frame] = std::move(small);
}

std::vector<std::string> UsdStageWriter::writeStructureLayers(const FrameData& firstFrame) {
    Impl& d = *mImpl;
    if (d.info.mode != UsdMode::Clips) return {};
    d.checkFrame(firstFrame);
    std::vector<std::string> written;
    if (d.hasMesh) written = d.writeClipStructure();
    for (const SceneMesh& m : d.sceneMeshes)
        for (std::string& f : d.writeSceneMesh(m)) written.push_back(std::move(f));
    return written;
}

std::vector<std::string> UsdStageWriter::finish() {
    Impl& d = *mImpl;
    std::lock_guard<std::mutex> lock(d.mutex);
    const bool clips = d.info.mode == UsdMode::Clips;
    for (int f : d.info.frames)
        if (!d.small.count(f))
            throw std::runtime_error("USD stage: no samples of frame " + std::to_string(f));
    std::vector<std::string> written;
    std::vector<std::string> subLayers;  // strongest first
    const OutputPaths& p = d.info.paths;

    d.writeCamera();
    written.push_back(p.layer("camera.usda"));
    subLayers.push_back(p.layer("camera.usda"));
    if (!d.lightNames.empty() || d.sky.intensity > 0.0f) {
        d.writeLights();
        written.push_back(p.layer("lights.usda"));
        subLayers.push_back(p.layer("lights.usda"));
    }
    if (!d.props.empty()) {
        d.writeProps();
        written.push_back(p.layer("props.usda"));
        subLayers.push_back(p.layer("props.usda"));
    }
    if (!d.fields.empty()) {
        d.writeHeight();
        written.push_back(p.layer("water_height.usda"));
        subLayers.push_back(p.layer("water_height.usda"));
    }
    if (!d.textures.empty()) {
        d.writeLook();
        written.push_back(p.layer("water_look.usda"));
        subLayers.push_back(p.layer("water_look.usda"));
    }
    if (d.hasMesh) {
        for (std::string& s : d.writeMeshLayers()) written.push_back(std::move(s));
        subLayers.push_back(p.layer(kMeshStem + ".usda"));
    }
    if (d.hasMesh && d.repeat > 0) {
        std::string tiles = d.writeTiles();
        subLayers.push_back(tiles);
        written.push_back(std::move(tiles));
    }
    // Static scene meshes: geometry (written here in single mode, with the first frame in
    // clips mode) and material, in that order as sublayers.
    for (const std::string& name : d.sceneMeshNames) {
        const SceneMeshPaths sp = sceneMeshPaths(name);
        const std::string geom = p.layer(sp.stem + "_mesh.usdc");
        if (!clips) {
            auto it = std::find_if(d.sceneMeshes.begin(), d.sceneMeshes.end(),
                                   [&](const SceneMesh& m) { return m.name == name; });
            d.writeSceneMesh(*it);
            written.push_back(geom);
        }
        subLayers.push_back(geom);
        if (d.sceneMeshHasLook(name)) {
            std::string look = d.writeSceneLook(name);
            subLayers.push_back(look);
            written.push_back(std::move(look));
        }
    }
    // The root last: it appears only once everything it names is in place.
    d.writeRoot(subLayers);
    written.push_back(p.rootLayer());
    return written;
}

}  // namespace celwater::io
