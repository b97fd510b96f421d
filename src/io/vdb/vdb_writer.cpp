#include "io/vdb/vdb_writer.h"

#include "io/atomic_file.h"

#include <boost/uuid/name_generator_sha1.hpp>
#include <boost/uuid/string_generator.hpp>
#include <boost/uuid/uuid_io.hpp>
#include <openvdb/openvdb.h>
#include <tbb/parallel_for.h>
#include <xxhash.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <memory>
#include <mutex>
#include <set>
#include <stdexcept>

namespace celwater::io {

namespace fs = std::filesystem;

namespace {

// OpenVDB's file header: int64 magic, uint32 file version, uint32 library major, uint32 library
// minor, char has-grid-offsets, then the 36-character UUID text (io::Archive::writeHeader).
constexpr std::size_t kUuidOffset = 8 + 4 + 4 + 4 + 1;
constexpr std::size_t kUuidLength = 36;

// Namespace of celwater's name-based (RFC 4122 version 5) VDB file UUIDs.
const char* const kUuidNamespace = "6f1c3a52-8d0e-4b7a-9c55-2e4f0d8b7a13";

bool looksLikeUuid(const std::string& bytes, std::size_t at) {
    if (bytes.size() < at + kUuidLength) return false;
    for (std::size_t i = 0; i < kUuidLength; ++i) {
        const char c = bytes[at + i];
        const bool dash = (i == 8 || i == 13 || i == 18 || i == 23);
        if (dash ? c != '-' : !std::isxdigit(static_cast<unsigned char>(c))) return false;
    }
    return true;
}

// OpenVDB writes a random UUID into every file, so two runs of one job would differ. Replace it
// with a UUID derived from everything else in the file: same content, same bytes; different
// content, different UUID (which is all readers use it for: telling files apart).
void makeUuidDeterministic(const fs::path& path) {
    // One read of the whole file (through istreambuf_iterator, a character at a time, it cost
    // about a tenth of a frame's VDB stage).
    std::string bytes(static_cast<std::size_t>(fs::file_size(path)), '\0');
    {
        std::ifstream in(path, std::ios::binary);
        in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        if (!in || in.gcount() != static_cast<std::streamsize>(bytes.size()))
            throw std::runtime_error("cannot read back " + path.string());
    }
    if (!looksLikeUuid(bytes, kUuidOffset))
        throw std::runtime_error("VDB " + path.string() + ": no UUID at the expected header "
                                 "offset (OpenVDB file layout changed?)");
    XXH3_state_t* state = XXH3_createState();
    XXH3_128bits_reset(state);
    XXH3_128bits_update(state, bytes.data(), kUuidOffset);
    XXH3_128bits_update(state, bytes.data() + kUuidOffset + kUuidLength,
                        bytes.size() - kUuidOffset - kUuidLength);
    XXH128_canonical_t digest;
    XXH128_canonicalFromHash(&digest, XXH3_128bits_digest(state));
    XXH3_freeState(state);

    boost::uuids::name_generator_sha1 gen(boost::uuids::string_generator()(kUuidNamespace));
    const std::string uuid = boost::uuids::to_string(gen(digest.digest, sizeof(digest.digest)));

    std::fstream f(path, std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(static_cast<std::streamoff>(kUuidOffset));
    f.write(uuid.data(), static_cast<std::streamsize>(uuid.size()));
    f.flush();
    if (!f) throw std::runtime_error("cannot write " + path.string());
}

void checkFields(const fs::path& path, const std::vector<HeightField>& fields) {
    const std::string what = "VDB " + path.string() + ": ";
    if (fields.empty()) throw std::runtime_error(what + "no height fields to write");
    std::set<std::string> names;
    for (const auto& f : fields) {
        if (f.name.empty()) throw std::runtime_error(what + "a height field has no name");
        if (!names.insert(f.name).second)
            throw std::runtime_error(what + "two height fields are named '" + f.name + "'");
        if (f.nx <= 0 || f.nz <= 0)
            throw std::runtime_error(what + "field '" + f.name + "' is empty (" +
                                     std::to_string(f.nx) + "x" + std::to_string(f.nz) + ")");
        if (f.values.size() != static_cast<std::size_t>(f.nx) * static_cast<std::size_t>(f.nz))
            throw std::runtime_error(what + "field '" + f.name + "' holds " +
                                     std::to_string(f.values.size()) + " values, expected " +
                                     std::to_string(static_cast<std::size_t>(f.nx) * f.nz));
        if (!(f.voxelSize > 0.0) || !std::isfinite(f.voxelSize))
            throw std::runtime_error(what + "field '" + f.name + "' has voxel size " +
                                     std::to_string(f.voxelSize) + " (must be > 0)");
    }
}

// Every sample is an active voxel, even where it equals the background (no pruning): the
// slab's active mask is the height field's domain. The leaves are made whole, in parallel, and
// then added: the same tree (and file) as setting each voxel through an accessor, which cost
// a hash lookup and a branch per voxel.
void fillSlab(const HeightField& f, openvdb::FloatTree& tree) {
    using Leaf = openvdb::FloatTree::LeafNodeType;
    constexpr int kDim = static_cast<int>(Leaf::DIM);
    const int lx = (f.nx + kDim - 1) / kDim, lz = (f.nz + kDim - 1) / kDim;
    std::vector<std::unique_ptr<Leaf>> leaves(static_cast<std::size_t>(lx) * lz);
    tbb::parallel_for(0, lz, [&](int bz) {
        for (int bx = 0; bx < lx; ++bx) {
            auto leaf = std::make_unique<Leaf>(openvdb::Coord(bx * kDim, 0, bz * kDim),
                                               tree.background(), false);
            const int i1 = std::min(f.nx, (bx + 1) * kDim), k1 = std::min(f.nz, (bz + 1) * kDim);
            for (int k = bz * kDim; k < k1; ++k)
                for (int i = bx * kDim; i < i1; ++i)
                    leaf->setValueOn(Leaf::coordToOffset(openvdb::Coord(i, 0, k)),
                                     f.values[static_cast<std::size_t>(k) * f.nx + i]);
            leaves[static_cast<std::size_t>(bz) * lx + bx] = std::move(leaf);
        }
    });
    for (auto& leaf : leaves) tree.addLeaf(leaf.release());  // the tree owns it from here
}

}  // namespace

void initializeVdb() {
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
}

void writeHeightVdb(const fs::path& finalPath, const std::vector<HeightField>& fields,
                    const VdbOptions& options) {
    checkFields(finalPath, fields);
    initializeVdb();

    openvdb::GridCPtrVec grids;
    for (const auto& f : fields) {
        auto grid = openvdb::FloatGrid::create(0.0f);
        grid->setName(f.name);
        grid->setGridClass(openvdb::GRID_UNKNOWN);
        auto xform = openvdb::math::Transform::createLinearTransform(f.voxelSize);
        xform->postTranslate(openvdb::Vec3d(f.origin.x, 0.0, f.origin.y));
        grid->setTransform(xform);
        grid->setSaveFloatAsHalf(options.halfFloat);
        grid->insertMeta("celwater:units", openvdb::StringMetadata("meters"));
        if (options.frame)
            grid->insertMeta("celwater:frame", openvdb::Int32Metadata(*options.frame));

        fillSlab(f, grid->tree());
        grids.push_back(grid);
    }

    openvdb::MetaMap fileMeta;
    fileMeta.insertMeta("creator", openvdb::StringMetadata("celwater"));
    if (options.frame)
        fileMeta.insertMeta("celwater:frame", openvdb::Int32Metadata(*options.frame));

    AtomicPath out(finalPath);
    try {
        openvdb::io::File file(out.temp().string());
        // One-voxel slabs fill each 8³ leaf to 12.5%: active mask + Blosc is small and fast.
        file.setCompression(openvdb::io::COMPRESS_ACTIVE_MASK | openvdb::io::COMPRESS_BLOSC);
        file.write(grids, fileMeta);
        file.close();
    } catch (const openvdb::Exception& e) {
        throw std::runtime_error("VDB " + finalPath.string() + ": " + e.what());
    }
    makeUuidDeterministic(out.temp());
    out.commit();
}

}  // namespace celwater::io
