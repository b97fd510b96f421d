/*! ripple — concentric ripples on a square pond: the smallest complete celwater effect, built
 *  outside the tree (see CMakeLists.txt here). It shows the whole interface: read params once
 *  in the constructor, answer evaluate(frame) as a pure function of the frame.
 *
 *  | parameter  | type    | units | default | range  | animatable |
 *  |------------|---------|-------|---------|--------|------------|
 *  | size       | number  | m     | 20      | > 0    | no         |
 *  | grid       | integer | -     | 64      | 2-1024 | no         |
 *  | amplitude  | number  | m     | 0.1     | >= 0   | no         |
 *  | wavelength | number  | m     | 2       | > 0    | no         |
 *  | speed      | number  | m/s   | 1       | any    | no         |
 */
#include <celwater/effect.h>

#include <glm/geometric.hpp>

#include <cmath>

extern const char* const celwater_schema_ripple;

namespace {

class RippleEffect : public celwater::Effect {
public:
    explicit RippleEffect(const celwater::EffectContext& c)
        : mFps(c.frames.fps), mResolution(c.resolution), mSize(c.params.get<double>("size")),
          mGrid(c.params.get<int>("grid")), mAmplitude(c.params.get<double>("amplitude")),
          mK(2.0 * M_PI / c.params.get<double>("wavelength")), mSpeed(c.params.get<double>("speed")) {}

    celwater::FrameData evaluate(double frame, const celwater::Interrupter*) const override {
        const double t = frame / mFps;
        celwater::FrameData d;
        d.frame = frame;
        auto& m = d.surface;
        m.nu = m.nv = mGrid;
        celwater::HeightField h;
        h.name = "height";
        h.nx = h.nz = mGrid;
        h.voxelSize = mSize / (mGrid - 1);
        h.origin = {-mSize / 2, -mSize / 2};
        for (int j = 0; j < mGrid; ++j)
            for (int i = 0; i < mGrid; ++i) {
                double x = -mSize / 2 + i * h.voxelSize, z = -mSize / 2 + j * h.voxelSize;
                double r = std::sqrt(x * x + z * z), phase = mK * (r - mSpeed * t);
                double y = mAmplitude * std::sin(phase);
                double dydr = mAmplitude * mK * std::cos(phase);
                glm::dvec3 n = r > 1e-9 ? glm::dvec3(-dydr * x / r, 1.0, -dydr * z / r) : glm::dvec3(0, 1, 0);
                m.points.emplace_back(x, y, z);
                m.normals.emplace_back(glm::normalize(n));
                m.velocities.emplace_back(0.0, -mAmplitude * mK * mSpeed * std::cos(phase), 0.0);
                m.st.emplace_back(static_cast<float>(i) / (mGrid - 1), static_cast<float>(j) / (mGrid - 1));
                h.values.push_back(static_cast<float>(y));
            }
        d.fields.push_back(std::move(h));
        celwater::TextureLayer crest;
        crest.name = "crest";
        crest.materialInput = "diffuse";
        crest.image = celwater::Image(mResolution, mResolution, {"crest"});
        for (int y = 0; y < mResolution; ++y)
            for (int x = 0; x < mResolution; ++x) {
                double px = ((x + 0.5) / mResolution - 0.5) * mSize, pz = (0.5 - (y + 0.5) / mResolution) * mSize;
                double phase = mK * (std::sqrt(px * px + pz * pz) - mSpeed * t);
                crest.image.at(x, y, 0) = std::sin(phase) > 0.9 ? 1.0f : 0.0f;
            }
        d.layers.push_back(std::move(crest));
        d.camera.xform.translate = {0.0, mSize * 0.6, mSize * 0.8};
        d.camera.xform.rotateXYZ = {-35.0f, 0.0f, 0.0f};
        return d;
    }

private:
    double mFps;
    int mResolution;
    double mSize;
    int mGrid;
    double mAmplitude, mK, mSpeed;
};

}  // namespace

CELWATER_EXPORT_EFFECT(ripple, "Concentric ripples on a pond (external example effect)", celwater_schema_ripple,
                       RippleEffect)
