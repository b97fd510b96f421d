#include "core/render/aov.h"

#include "core/math/xform.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace celwater {

std::string propObject(const Prop& prop) { return "/World/" + prop.path; }
std::string meshObject(const SceneMesh& mesh) { return "/World/FX/" + mesh.name; }

std::vector<std::string> shotObjects(const FrameData& data) {
    std::vector<std::string> out{kWaterObject};
    for (const Prop& p : data.props) out.push_back(propObject(p));
    for (const SceneMesh& m : data.meshes) out.push_back(meshObject(m));
    out.push_back(kSkyObject);
    return out;
}

namespace {

std::uint32_t murmur3(const std::string& s) {
    const auto* data = reinterpret_cast<const std::uint8_t*>(s.data());
    const std::size_t len = s.size();
    std::uint32_t h = 0;
    const std::uint32_t c1 = 0xcc9e2d51u, c2 = 0x1b873593u;
    auto rotl = [](std::uint32_t x, int r) { return (x << r) | (x >> (32 - r)); };
    const std::size_t blocks = len / 4;
    for (std::size_t i = 0; i < blocks; ++i) {
        std::uint32_t k = std::uint32_t(data[4 * i]) | std::uint32_t(data[4 * i + 1]) << 8 |
                          std::uint32_t(data[4 * i + 2]) << 16 | std::uint32_t(data[4 * i + 3]) << 24;
        k *= c1;
        k = rotl(k, 15);
        k *= c2;
        h ^= k;
        h = rotl(h, 13);
        h = h * 5 + 0xe6546b64u;
    }
    const std::uint8_t* tail = data + blocks * 4;
    std::uint32_t k = 0;
    switch (len & 3) {
        case 3: k ^= std::uint32_t(tail[2]) << 16; [[fallthrough]];
        case 2: k ^= std::uint32_t(tail[1]) << 8; [[fallthrough]];
        case 1:
            k ^= tail[0];
            k *= c1;
            k = rotl(k, 15);
            k *= c2;
            h ^= k;
    }
    h ^= std::uint32_t(len);
    h ^= h >> 16;
    h *= 0x85ebca6bu;
    h ^= h >> 13;
    h *= 0xc2b2ae35u;
    h ^= h >> 16;
    return h;
}

}  // namespace

std::uint32_t cryptomatteHash(const std::string& name) {
    std::uint32_t h = murmur3(name);
    const std::uint32_t exponent = (h >> 23) & 0xffu;
    if (exponent == 0 || exponent == 0xffu) h ^= 1u << 23;
    return h;
}

float cryptomatteId(std::uint32_t hash) {
    float f;
    std::memcpy(&f, &hash, sizeof f);
    return f;
}

std::string cryptomatteKey(const std::string& layerName) {
    char hex[9];
    std::snprintf(hex, sizeof hex, "%08x", murmur3(layerName));
    return std::string(hex, 7);
}

std::vector<std::uint32_t> matteObjects(const std::vector<MatteElement>& mattes,
                                        const std::vector<std::string>& objects) {
    std::vector<std::uint32_t> out;
    for (const MatteElement& e : mattes) {
        std::uint32_t index = kNoObject;
        for (std::size_t k = 0; k < objects.size() && !e.object.empty(); ++k)
            if (objects[k] == e.object) index = std::uint32_t(k);
        out.push_back(index);
    }
    return out;
}

bool aovFloatChannel(const std::string& name) {
    return name == "Z" || name.rfind("P.", 0) == 0 || name.rfind(kCryptoLayer, 0) == 0;
}

AovLayout::AovLayout(unsigned g, const std::vector<MatteElement>& elements,
                     const std::vector<std::string>& objects)
    : groups(g) {
    channels = {"R", "G", "B", "A"};
    auto add = [&](std::initializer_list<const char*> names) {
        const int first = int(channels.size());
        for (const char* c : names) channels.emplace_back(c);
        return first;
    };
    if (g & kAovDepth) z = add({"Z"});
    if (g & kAovNormal) n = add({"N.X", "N.Y", "N.Z"});
    if (g & kAovPosition) p = add({"P.X", "P.Y", "P.Z"});
    if (g & kAovMotion) {
        forward = add({"forward.u", "forward.v"});
        backward = add({"backward.u", "backward.v"});
    }
    if (elements.size() > std::size_t(kMaxMattes))
        throw std::invalid_argument("more than " + std::to_string(kMaxMattes) + " matte elements");
    if ((g & kAovMattes) && !elements.empty()) {
        matte = int(channels.size());
        mattes = int(elements.size());
        for (const MatteElement& e : elements) channels.push_back("matte_" + e.name + ".A");
    }
    if (g & kAovCryptomatte) {
        crypto = int(channels.size());
        for (int layer = 0; layer < kCryptoRanks / 2; ++layer)
            for (const char* c : {"R", "G", "B", "A"}) {
                char name[32];
                std::snprintf(name, sizeof name, "%s%02d.%s", kCryptoLayer, layer, c);
                channels.emplace_back(name);
            }
        for (const std::string& o : objects) objectIds.push_back(cryptomatteId(cryptomatteHash(o)));
    }
    channelCount = int(channels.size());
}

PixelAovs::PixelAovs(const AovLayout& layout)
    : mLayout(&layout), mMattes(std::size_t(layout.mattes), 0.0f),
      mCoverage(layout.objectIds.size(), 0.0f) {
    mTouched.reserve(8);
}

void PixelAovs::clear() {
    mHave = false;
    mBest = AovFragment();
    std::fill(mMattes.begin(), mMattes.end(), 0.0f);
    for (std::uint32_t o : mTouched) mCoverage[o] = 0.0f;
    mTouched.clear();
}

void PixelAovs::add(const AovFragment& f, const float* mattes) {
    if (!mHave || f.weight > mBest.weight) {
        mBest = f;
        mHave = true;
    }
    if (mattes)
        for (std::size_t k = 0; k < mMattes.size(); ++k) mMattes[k] += f.weight * mattes[k];
    if (!mCoverage.empty() && f.object < mCoverage.size()) {
        if (mCoverage[f.object] == 0.0f &&
            std::find(mTouched.begin(), mTouched.end(), f.object) == mTouched.end())
            mTouched.push_back(f.object);
        mCoverage[f.object] += f.weight;
    }
}

namespace {

/// Z, N, P and the motion of fragment f into the pixel's channels.
void writeSurface(const AovLayout& L, const AovFragment& f, float* px) {
    if (L.z >= 0) px[L.z] = f.depth;
    if (L.n >= 0)
        for (int c = 0; c < 3; ++c) px[L.n + c] = f.normal[c];
    if (L.p >= 0)
        for (int c = 0; c < 3; ++c) px[L.p + c] = f.position[c];
    if (L.forward >= 0) {
        px[L.forward] = f.forward.x;
        px[L.forward + 1] = f.forward.y;
        px[L.backward] = f.backward.x;
        px[L.backward + 1] = f.backward.y;
    }
}

}  // namespace

void PixelAovs::write(float* px) const {
    const AovLayout& L = *mLayout;
    const AovFragment& b = mBest;
    writeSurface(L, b, px);  // without a fragment: the sky's far depth, zeros
    for (int k = 0; k < L.mattes; ++k) px[L.matte + k] = std::min(1.0f, mMattes[std::size_t(k)]);
    if (L.crypto >= 0) {
        // Ranks by coverage, ties by object order (deterministic).
        std::uint32_t order[16];
        int count = 0;
        for (std::uint32_t o : mTouched)
            if (count < 16) order[count++] = o;
        std::sort(order, order + count, [&](std::uint32_t a, std::uint32_t c) {
            return mCoverage[a] != mCoverage[c] ? mCoverage[a] > mCoverage[c] : a < c;
        });
        for (int r = 0; r < kCryptoRanks; ++r) {
            const bool have = r < count;
            px[L.crypto + 2 * r] = have ? L.objectIds[order[r]] : 0.0f;
            px[L.crypto + 2 * r + 1] = have ? mCoverage[order[r]] : 0.0f;
        }
    }
}

void PixelAovs::writeWhole(const AovFragment& f, const float* mattes, float* px) const {
    const AovLayout& L = *mLayout;
    writeSurface(L, f, px);
    for (int k = 0; k < L.mattes; ++k) px[L.matte + k] = mattes ? std::min(1.0f, mattes[k]) : 0.0f;
    if (L.crypto >= 0) {
        float* c = px + L.crypto;
        std::fill(c, c + 2 * kCryptoRanks, 0.0f);
        if (f.object < L.objectIds.size()) {
            c[0] = L.objectIds[f.object];
            c[1] = 1.0f;
        }
    }
}

ShotMotion shotMotion(const Effect& effect, const FrameData& data, const RenderSettings& settings) {
    ShotMotion m;
    if (!(settings.aovs & kAovMotion)) return m;
    m.dt = 1.0 / (settings.fps > 0.0 ? settings.fps : 24.0);
    m.before = effect.pose(data.frame - 1.0);
    m.after = effect.pose(data.frame + 1.0);
    return m;
}

PixelProjector::PixelProjector(const Camera& camera, int width, int height)
    : viewRot(glm::transpose(rotationXYZ(camera.xform.rotateXYZ))),
      eye(camera.xform.translate),
      f(double(camera.focalLength) / double(camera.horizontalAperture) * double(width)),
      cx(0.5 * width),
      cy(0.5 * height) {}

bool PixelProjector::project(const glm::dvec3& world, glm::dvec2& pixel) const {
    const glm::dvec3 c = viewRot * (world - eye);
    if (!(c.z < -1e-6)) return false;
    pixel = {cx + f * c.x / -c.z, cy - f * c.y / -c.z};
    return true;
}

bool PixelProjector::projectDirection(const glm::dvec3& dir, glm::dvec2& pixel) const {
    const glm::dvec3 c = viewRot * dir;
    if (!(c.z < -1e-9)) return false;
    pixel = {cx + f * c.x / -c.z, cy - f * c.y / -c.z};
    return true;
}

std::array<float, 16> worldToCameraMatrix(const Camera& camera) {
    const glm::dmat3 r = rotationXYZ(camera.xform.rotateXYZ);  // world from camera, columns = axes
    const glm::dvec3 e = camera.xform.translate;
    // Camera coordinates (x right, y up, z forward = −local z): c_j = axis_j · (p − e).
    const glm::dvec3 axis[3] = {r[0], r[1], -r[2]};
    std::array<float, 16> m{};
    for (int j = 0; j < 3; ++j) {
        for (int i = 0; i < 3; ++i) m[std::size_t(i * 4 + j)] = float(axis[j][i]);
        m[std::size_t(12 + j)] = float(-glm::dot(axis[j], e));
    }
    m[15] = 1.0f;
    return m;
}

std::array<float, 16> worldToNdcMatrix(const Camera& camera, int width, int height) {
    const std::array<float, 16> c = worldToCameraMatrix(camera);
    const double a = double(camera.focalLength) / double(camera.horizontalAperture);
    const double aspect = double(width) / double(std::max(height, 1));
    // Camera to NDC (row vectors): X = a·x + ½z, Y = −a·aspect·y + ½z, Z = 1, W = z.
    double proj[4][4] = {{a, 0, 0, 0}, {0, -a * aspect, 0, 0}, {0.5, 0.5, 0, 1}, {0, 0, 1, 0}};
    std::array<float, 16> out{};
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
            double s = 0.0;
            for (int k = 0; k < 4; ++k) s += double(c[std::size_t(i * 4 + k)]) * proj[k][j];
            out[std::size_t(i * 4 + j)] = float(s);
        }
    return out;
}

}  // namespace celwater
