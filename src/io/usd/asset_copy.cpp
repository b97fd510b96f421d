// Assets copied into the output folder (see asset_copy.h).
#include "io/usd/asset_copy.h"

#include "io/atomic_file.h"
#include "io/manifest/manifest.h"
#include "io/usd/usd_runtime.h"

#include <pxr/sdf/assetPath.h>
#include <pxr/sdf/attributeSpec.h>
#include <pxr/sdf/fileFormat.h>
#include <pxr/sdf/layer.h>
#include <pxr/sdf/path.h>
#include <pxr/sdf/types.h>
#include <pxr/tf/errorMark.h>
#include <pxr/vt/array.h>
#include <pxr/vt/value.h>

#include <algorithm>
#include <cctype>
#include <functional>
#include <set>
#include <stdexcept>
#include <system_error>

namespace celwater::io {

namespace fs = std::filesystem;
using namespace pxr;

namespace {

/// Whether `path` names a USD layer Sdf reads and writes as text or crate (a usdz package is
/// copied whole: the paths inside it are the package's own).
bool isLayer(const fs::path& path) {
    std::string ext = path.extension().string();
    if (!ext.empty()) ext.erase(0, 1);
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    return ext == "usd" || ext == "usda" || ext == "usdc";
}

std::string chainText(const std::vector<std::string>& chain) {
    std::string s;
    for (const std::string& c : chain) s += (s.empty() ? "" : " -> ") + c;
    return s;
}

/// The file an asset path authored in `layer` names: anchored at the layer as the resolver
/// does, and present on disk.
fs::path resolveIn(const SdfLayerHandle& layer, const std::string& authored) {
    if (authored.find("<UDIM>") != std::string::npos)
        throw std::runtime_error(layer->GetRealPath() + ": the asset path '" + authored +
                                 "' has a <UDIM> token, whose tiles are not copied: use "
                                 "output.assets = \"reference\"");
    const fs::path found(layer->ComputeAbsolutePath(authored));
    std::error_code ec;
    if (!fs::is_regular_file(found, ec))
        throw std::runtime_error(layer->GetRealPath() + ": cannot find the asset '" + authored + "'");
    return fs::canonical(found);
}

/// Every attribute spec of `layer` whose values are asset paths.
std::vector<SdfPath> assetAttributes(const SdfLayerHandle& layer) {
    std::vector<SdfPath> found;
    layer->Traverse(SdfPath::AbsoluteRootPath(), [&](const SdfPath& path) {
        if (layer->GetSpecType(path) != SdfSpecTypeAttribute) return;
        const SdfAttributeSpecHandle a = layer->GetAttributeAtPath(path);
        const SdfValueTypeName type = a ? a->GetTypeName() : SdfValueTypeName();
        if (type == SdfValueTypeNames->Asset || type == SdfValueTypeNames->AssetArray)
            found.push_back(path);
    });
    std::sort(found.begin(), found.end());
    return found;
}

/// `value` (an asset or an array of them) with each non-empty path replaced by `rename`'s.
VtValue renamed(const VtValue& value, const std::function<std::string(const std::string&)>& rename) {
    auto one = [&](const SdfAssetPath& p) {
        return p.GetAssetPath().empty() ? p : SdfAssetPath(rename(p.GetAssetPath()));
    };
    if (value.IsHolding<SdfAssetPath>()) return VtValue(one(value.UncheckedGet<SdfAssetPath>()));
    if (value.IsHolding<VtArray<SdfAssetPath>>()) {
        VtArray<SdfAssetPath> out = value.UncheckedGet<VtArray<SdfAssetPath>>();
        for (SdfAssetPath& p : out) p = one(p);
        return VtValue(out);
    }
    return value;
}

}  // namespace

namespace {

/// The asset itself, canonical, checked: a file, and a layer Sdf opens (Unreadable otherwise).
fs::path readableAsset(const fs::path& source) {
    std::error_code ec;
    if (!fs::is_regular_file(source, ec)) throw AssetCopier::Unreadable("cannot find the asset " + source.string());
    const fs::path canonical = fs::canonical(source);
    if (isLayer(canonical)) {
        TfErrorMark mark;
        const bool opens = static_cast<bool>(SdfLayer::FindOrOpen(canonical.string())) && mark.IsClean();
        mark.Clear();
        if (!opens) throw AssetCopier::Unreadable(canonical.string() + ": cannot open as a USD layer");
    }
    return canonical;
}

/// Every asset path `layer` authors that copyLayer rewrites: its composition dependencies and
/// its attributes' asset values (defaults and samples), each once.
std::vector<std::string> authoredAssets(const SdfLayerHandle& layer) {
    std::set<std::string> found = layer->GetCompositionAssetDependencies();
    for (const SdfPath& path : assetAttributes(layer)) {
        const SdfAttributeSpecHandle a = layer->GetAttributeAtPath(path);
        std::vector<VtValue> values;
        if (a->HasDefaultValue()) values.push_back(a->GetDefaultValue());
        for (double t : layer->ListTimeSamplesForPath(path)) {
            VtValue v;
            layer->QueryTimeSample(path, t, &v);
            values.push_back(v);
        }
        for (const VtValue& v : values)
            renamed(v, [&](const std::string& p) { found.insert(p); return p; });
    }
    return {found.begin(), found.end()};
}

void checkFile(const fs::path& source, std::vector<std::string>& chain, std::set<std::string>& seen) {
    const std::string key = source.string();
    if (std::find(chain.begin(), chain.end(), key) != chain.end())
        throw std::runtime_error("the assets compose each other in a cycle: " + chainText(chain) + " -> " + key);
    if (!isLayer(source) || !seen.insert(key).second) return;
    TfErrorMark mark;
    const SdfLayerRefPtr layer = SdfLayer::FindOrOpen(key);
    if (!layer || !mark.IsClean()) {
        mark.Clear();
        throw std::runtime_error(key + ": cannot open as a USD layer");
    }
    chain.push_back(key);
    for (const std::string& authored : authoredAssets(layer)) checkFile(resolveIn(layer, authored), chain, seen);
    chain.pop_back();
}

}  // namespace

void AssetCopier::check(const fs::path& source) {
    initUsdRuntime();
    std::vector<std::string> chain;
    std::set<std::string> seen;
    checkFile(readableAsset(source), chain, seen);
}

std::string AssetCopier::copy(const fs::path& source) {
    initUsdRuntime();
    const fs::path canonical = readableAsset(source);
    removeStaleTemporaries(mPaths.absolute(mPaths.assetsDir()));  // a killed run's
    std::vector<std::string> chain;
    return copyFile(canonical, chain);
}

std::vector<std::string> AssetCopier::files() const {
    std::vector<std::string> out;
    for (const auto& [source, copy] : mCopied) out.push_back(copy);
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
}

// `source` is canonical; `chain` the layers that compose it, outermost first (for cycles).
std::string AssetCopier::copyFile(const fs::path& source, std::vector<std::string>& chain) {
    const std::string key = source.string();
    if (auto it = mCopied.find(key); it != mCopied.end()) return it->second;
    if (std::find(chain.begin(), chain.end(), key) != chain.end())
        throw std::runtime_error("the assets compose each other in a cycle: " + chainText(chain) +
                                 " -> " + key);
    std::string copied;
    if (isLayer(source)) {
        chain.push_back(key);
        copied = copyLayer(source, chain);
        chain.pop_back();
    } else {
        AtomicPath out(mPaths.absolute(mPaths.asset(source.filename().string())));
        std::error_code ec;
        fs::copy_file(source, out.temp(), fs::copy_options::overwrite_existing, ec);
        if (ec) throw std::runtime_error("cannot copy " + key + " into " + out.temp().string() +
                                         ": " + ec.message());
        copied = place(out.temp(), source);
    }
    mCopied[key] = copied;
    return copied;
}

std::string AssetCopier::copyLayer(const fs::path& source, std::vector<std::string>& chain) {
    TfErrorMark mark;
    const SdfLayerRefPtr layer = SdfLayer::FindOrOpen(source.string());
    if (!layer || !mark.IsClean()) {
        mark.Clear();
        throw std::runtime_error(source.string() + ": cannot open as a USD layer");
    }
    // The copy is an anonymous layer with the same content: the source is never changed.
    const SdfLayerRefPtr copy = SdfLayer::CreateAnonymous("asset" + source.extension().string());
    copy->TransferContent(layer);
    // A copied dependency is a sibling of the copy: "./<name>".
    auto copyOf = [&](const std::string& authored) {
        return "./" + fs::path(copyFile(resolveIn(layer, authored), chain)).filename().string();
    };
    for (const std::string& dep : layer->GetCompositionAssetDependencies())
        copy->UpdateCompositionAssetDependency(dep, copyOf(dep));
    for (const SdfPath& path : assetAttributes(layer)) {
        const SdfAttributeSpecHandle a = copy->GetAttributeAtPath(path);
        if (a->HasDefaultValue()) a->SetDefaultValue(renamed(a->GetDefaultValue(), copyOf));
        for (double t : copy->ListTimeSamplesForPath(path)) {
            VtValue v;
            copy->QueryTimeSample(path, t, &v);
            copy->SetTimeSample(path, t, renamed(v, copyOf));
        }
    }
    AtomicPath out(mPaths.absolute(mPaths.asset(source.filename().string())));
    if (!copy->Export(out.temp().string()) || !mark.IsClean()) {
        std::string why;
        for (const TfError& e : mark) why += (why.empty() ? "" : "; ") + e.GetCommentary();
        mark.Clear();
        throw std::runtime_error("cannot write the copy of " + source.string() + ": " + why);
    }
    return place(out.temp(), source);
}

// Moves the written `temp` to its content-hashed name: `<stem>.<hash>.<ext>` in assets/. A file
// of that name is the same content (another task's, or an earlier run's): it is kept.
std::string AssetCopier::place(const fs::path& temp, const fs::path& source) {
    const std::string hash = recordFile(temp).hash.substr(0, 16);
    const std::string name = source.stem().string() + "." + hash + source.extension().string();
    const std::string relative = mPaths.asset(name);
    const fs::path final = mPaths.absolute(relative);
    std::error_code ec;
    if (fs::is_regular_file(final, ec)) {
        fs::remove(temp, ec);
        return relative;
    }
    fs::rename(temp, final, ec);
    if (ec) throw std::runtime_error("cannot move " + temp.string() + " to " + final.string() + ": " +
                                     ec.message());
    return relative;
}

}  // namespace celwater::io
