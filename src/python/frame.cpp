#include "python/frame.h"

#include "core/geometry/grid_mesh.h"

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <string>

namespace celwater::python {

namespace py = pybind11;
using namespace pybind11::literals;

static_assert(sizeof(glm::vec3) == 3 * sizeof(float) && sizeof(glm::vec2) == 2 * sizeof(float),
              "glm vectors must be packed for the NumPy views");
static_assert(sizeof(glm::dvec3) == 3 * sizeof(double) && sizeof(glm::dvec2) == 2 * sizeof(double),
              "glm vectors must be packed for the NumPy views");

namespace {

/// Clears NumPy's WRITEABLE flag (as arr.setflags(write=False), without a Python call per array).
void readOnly(py::array& a) {
    py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
}

}  // namespace

std::unique_ptr<FrameData> FramePool::take() {
    std::lock_guard<std::mutex> lock(mMutex);
    if (mFree.empty()) return std::make_unique<FrameData>();
    std::unique_ptr<FrameData> data = std::move(mFree.back());
    mFree.pop_back();
    return data;
}

void FramePool::give(std::unique_ptr<FrameData> data) {
    std::lock_guard<std::mutex> lock(mMutex);
    // Two are enough for a loop that keeps the previous frame while evaluating the next.
    if (mFree.size() < 2) mFree.push_back(std::move(data));
}

std::pair<py::object, py::object> TopologyCache::faces(int nu, int nv) {
    auto it = mFaces.find({nu, nv});
    if (it != mFaces.end()) return it->second;
    const std::vector<int> indices = gridFaceVertexIndices(nu, nv);
    py::array_t<std::int32_t> counts(static_cast<py::ssize_t>(indices.size() / 4));
    std::fill(counts.mutable_data(), counts.mutable_data() + counts.size(), 4);
    py::array_t<std::int32_t> faceIndices(static_cast<py::ssize_t>(indices.size()));
    std::copy(indices.begin(), indices.end(), faceIndices.mutable_data());
    readOnly(counts);
    readOnly(faceIndices);
    return mFaces[{nu, nv}] = {counts, faceIndices};
}

namespace {

/// Owns an evaluated frame for as long as an array of it lives.
struct FrameOwner {
    std::unique_ptr<FrameData> data;
    std::shared_ptr<FramePool> pool;
    ~FrameOwner() {
        if (pool && data) pool->give(std::move(data));
    }
};

class Views {
public:
    explicit Views(py::capsule owner) : mOwner(std::move(owner)) {}

    template <typename T>
    py::object array(const T* data, std::vector<py::ssize_t> shape) const {
        std::vector<py::ssize_t> strides(shape.size());
        py::ssize_t stride = sizeof(T);
        for (std::size_t i = shape.size(); i-- > 0;) {
            strides[i] = stride;
            stride *= shape[i];
        }
        py::array out(py::dtype::of<T>(), shape, strides, data, mOwner);
        readOnly(out);
        return std::move(out);
    }
    py::object vec3(const std::vector<glm::vec3>& v) const {
        return array(v.empty() ? nullptr : &v[0].x, {static_cast<py::ssize_t>(v.size()), 3});
    }
    py::object vec2(const std::vector<glm::vec2>& v) const {
        return array(v.empty() ? nullptr : &v[0].x, {static_cast<py::ssize_t>(v.size()), 2});
    }
    py::object image(const Image& image) const {
        if (image.empty()) return py::none();
        return array(image.pixels.data(), {image.height, image.width, image.channelCount()});
    }
    py::object translate(const Xform& x) const { return array(&x.translate.x, {3}); }
    py::object rotate(const Xform& x) const { return array(&x.rotateXYZ.x, {3}); }

private:
    py::capsule mOwner;
};

py::object mesh(const py::module_& types, const Views& v, const SurfaceMesh& m, TopologyCache& topology) {
    auto [counts, indices] = topology.faces(m.nu, m.nv);
    return types.attr("Mesh")("nu"_a = m.nu, "nv"_a = m.nv, "points"_a = v.vec3(m.points),
                              "normals"_a = v.vec3(m.normals), "velocities"_a = v.vec3(m.velocities),
                              "accelerations"_a = v.vec3(m.accelerations), "st"_a = v.vec2(m.st),
                              "face_vertex_counts"_a = counts, "face_vertex_indices"_a = indices);
}

}  // namespace

py::object frameObject(std::unique_ptr<FrameData> data, const std::shared_ptr<FramePool>& pool,
                       TopologyCache& topology) {
    const FrameData& f = *data;
    const Views v(py::capsule(new FrameOwner{std::move(data), pool},
                              [](void* p) { delete static_cast<FrameOwner*>(p); }));
    const py::module_ types = py::module_::import("celwater._types");
    py::dict layers;
    for (const TextureLayer& l : f.layers) {
        const Transform2d& t = l.placement;
        layers[py::str(l.name)] = types.attr("Layer")(
            "name"_a = l.name, "pixels"_a = v.image(l.image), "channels"_a = l.image.channels,
            "has_color"_a = l.hasColor, "material_input"_a = l.materialInput, "float_channels"_a = l.floatChannels,
            "repeat"_a = l.repeat, "target"_a = l.target,
            "placement"_a = types.attr("Placement")("scale"_a = py::make_tuple(t.scale.x, t.scale.y),
                                                    "rotation"_a = t.rotation,
                                                    "translation"_a = py::make_tuple(t.translation.x, t.translation.y)));
    }
    py::dict fields;
    for (const HeightField& h : f.fields)
        fields[py::str(h.name)] = types.attr("HeightField")(
            "name"_a = h.name, "values"_a = v.array(h.values.data(), {h.nz, h.nx}), "voxel_size"_a = h.voxelSize,
            "origin"_a = v.array(&h.origin.x, {2}));
    const Camera& c = f.camera;
    py::object camera = types.attr("Camera")(
        "translate"_a = v.translate(c.xform), "rotate_xyz"_a = v.rotate(c.xform), "focal_length"_a = c.focalLength,
        "horizontal_aperture"_a = c.horizontalAperture, "vertical_aperture"_a = c.verticalAperture,
        "focus_distance"_a = c.focusDistance, "f_stop"_a = c.fStop,
        "clipping_range"_a = py::make_tuple(c.clippingRange.x, c.clippingRange.y));
    py::list props;
    for (const Prop& p : f.props)
        props.append(types.attr("Prop")("path"_a = p.path, "asset"_a = p.asset, "translate"_a = v.translate(p.xform),
                                        "rotate_xyz"_a = v.rotate(p.xform)));
    py::list lights;
    for (const DistantLight& l : f.lights)
        lights.append(types.attr("Light")("name"_a = l.name, "translate"_a = v.translate(l.xform),
                                          "rotate_xyz"_a = v.rotate(l.xform), "color"_a = v.array(&l.color.x, {3}),
                                          "intensity"_a = l.intensity, "angle"_a = l.angle));
    py::dict meshes;
    for (const SceneMesh& m : f.meshes) meshes[py::str(m.name)] = mesh(types, v, m.mesh, topology);
    return types.attr("Frame")(
        "frame"_a = f.frame, "surface"_a = f.surface.empty() ? py::none() : mesh(types, v, f.surface, topology),
        "surface_repeat"_a = f.surfaceRepeat, "layers"_a = layers, "fields"_a = fields, "camera"_a = camera,
        "props"_a = props, "lights"_a = lights, "meshes"_a = meshes, "render"_a = v.image(f.render),
        "render_channels"_a = f.render.channels);
}

}  // namespace celwater::python
