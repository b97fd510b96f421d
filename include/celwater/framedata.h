// celwater — what an effect answers for one frame. Writers turn it into files; they never add content.
#ifndef CELWATER_FRAMEDATA_H
#define CELWATER_FRAMEDATA_H

#include <celwater/image.h>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace celwater {

/// A regular grid mesh on the water plane (scene Y up, meters). Vertex (i, j) is
/// `points[j * nu + i]`; quad (i, j) joins (i,j) (i+1,j) (i+1,j+1) (i,j+1). The topology and
/// `st` must be the same on every frame of a job (USD keeps them unsampled).
struct SurfaceMesh {
    int nu = 0;  ///< vertices along +X (u)
    int nv = 0;  ///< vertices along +Z (v)
    std::vector<glm::vec3> points;         ///< meters
    std::vector<glm::vec3> normals;        ///< unit, per vertex
    std::vector<glm::vec3> velocities;     ///< meters per second (analytic, not differenced)
    std::vector<glm::vec3> accelerations;  ///< meters per second², may be empty
    std::vector<glm::vec2> st;             ///< texture coordinates, per vertex, in [0, 1]

    bool empty() const { return nu < 2 || nv < 2; }
};

/// One texture map, written as `textures/<name>.####.exr`.
struct TextureLayer {
    std::string name;  ///< file stem and USD shader name stem, e.g. "foam", "caustics"
    /// Colour channels (R, G, B) are scene-linear in the working space and tagged so in the EXR
    /// header; every other channel is data and is never converted.
    bool hasColor = false;
    /// Material input the layer drives in USD: "diffuse", "emissive", "displacement" or "" (none).
    std::string materialInput;
    /// Channels stored as 32-bit float (exact integers such as cell ids above 2048); every
    /// other channel is half float.
    std::vector<std::string> floatChannels;
    Image image;
};

/// A height field on the water plane, written as a one-voxel-thick FloatGrid slab.
/// Sample (i, k) sits at world (origin.x + i * voxelSize, 0, origin.y + k * voxelSize);
/// `values[k * nx + i]`.
struct HeightField {
    std::string name;  ///< grid name: "height", "mask"
    int nx = 0;
    int nz = 0;
    double voxelSize = 1.0;  ///< meters
    glm::dvec2 origin{0.0};  ///< world (x, z) of sample (0, 0), meters
    std::vector<float> values;
};

/// Translate then rotate (XformCommonAPI order), rotations in degrees about X, Y, Z.
struct Xform {
    glm::dvec3 translate{0.0};
    glm::vec3 rotateXYZ{0.0f};
};

/// A perspective camera looking down its local -Z with +Y up. Lens and film back in millimetres.
struct Camera {
    Xform xform;
    float focalLength = 35.0f;         ///< mm
    float horizontalAperture = 36.0f;  ///< mm
    float verticalAperture = 20.25f;   ///< mm
    float focusDistance = 10.0f;       ///< meters
    float fStop = 0.0f;                ///< 0 = no depth of field
    glm::vec2 clippingRange{0.1f, 10000.0f};  ///< meters
};

/// A light infinitely far away (the sun), shining along its local -Z.
struct DistantLight {
    std::string name = "Sun";
    Xform xform;
    glm::vec3 color{1.0f};  ///< working space, linear
    float intensity = 1.0f;
    float angle = 0.53f;  ///< degrees, angular diameter
};

/// The whole answer of `Effect::evaluate(frame)`.
struct FrameData {
    double frame = 0.0;                ///< the frame number (USD time code)
    SurfaceMesh surface;               ///< may be empty (an effect without a displaced mesh)
    std::vector<TextureLayer> layers;  ///< texture maps
    std::vector<HeightField> fields;   ///< height fields (same grid for all of one frame)
    Camera camera;                     ///< the shot camera
    std::optional<Xform> ship;         ///< the ship's transform, if the effect has one
    std::vector<DistantLight> lights;
    Image render;                      ///< the shot through the camera, filled by Effect::render
    /// Opaque to hosts and writers: what an effect hands from evaluate to render of the same
    /// frame (e.g. a mip pyramid of a layer), and its buffers to the next evaluateInto. Hosts
    /// keep it with the FrameData, never read it, never give one effect's FrameData to another,
    /// and drop it before unloading the effect's module (its deleter is the module's code).
    std::shared_ptr<void> effectState;
};

}  // namespace celwater

#endif  // CELWATER_FRAMEDATA_H
