// celwater — where each output file of a job goes (the output contract of DESIGN.md). The one
// place that spells file names: writers, the USD stage (asset paths) and the manifest all ask here.
#ifndef CELWATER_IO_PATHS_H
#define CELWATER_IO_PATHS_H

#include <filesystem>
#include <string>

namespace celwater::io {

class OutputPaths {
public:
    OutputPaths(std::filesystem::path outDir, std::string jobName, int padding = 4)
        : mOut(std::move(outDir)), mName(std::move(jobName)), mPadding(padding) {}

    const std::filesystem::path& outDir() const { return mOut; }
    const std::string& jobName() const { return mName; }
    int padding() const { return mPadding; }

    /// Frame number padded with zeros ("1001", "0007"; negative frames keep their sign: "-007").
    std::string frameToken(int frame) const {
        std::string digits = std::to_string(frame < 0 ? -frame : frame);
        int width = mPadding - (frame < 0 ? 1 : 0);
        if (static_cast<int>(digits.size()) < width)
            digits.insert(0, static_cast<std::size_t>(width) - digits.size(), '0');
        return frame < 0 ? "-" + digits : digits;
    }

    // Paths relative to the output folder (as recorded in the manifest).
    std::string rootLayer() const { return mName + ".usda"; }
    std::string layer(const std::string& stem) const { return "layers/" + stem; }
    std::string clip(const std::string& stem, int frame) const {
        return "layers/clips/" + stem + "." + frameToken(frame) + ".usdc";
    }
    std::string texture(const std::string& layerName, int frame) const {
        return "textures/" + layerName + "." + frameToken(frame) + ".exr";
    }
    std::string vdb(int frame) const { return "vdb/height." + frameToken(frame) + ".vdb"; }
    std::string render(int frame) const { return "render/" + mName + "." + frameToken(frame) + ".exr"; }
    std::string preview(int frame) const { return "preview/" + mName + "." + frameToken(frame) + ".png"; }
    std::string manifest() const { return "manifest.json"; }
    /// The facts a DCC helper reads beside the stage (io/usd/dcc_facts.h).
    std::string dccFacts() const { return mName + ".dcc.json"; }
    /// The copies of the assets the stage composes (io/usd/asset_copy.h).
    std::string assetsDir() const { return "assets"; }
    std::string asset(const std::string& fileName) const { return "assets/" + fileName; }
    /// A frame's own record (io/manifest): written by the frame's task, merged into
    /// manifest.json by the step that completes the job, then removed.
    std::string recordsDir() const { return ".frames"; }
    std::string record(int frame) const { return ".frames/" + frameToken(frame) + ".json"; }

    std::filesystem::path absolute(const std::string& relative) const { return mOut / relative; }

private:
    std::filesystem::path mOut;
    std::string mName;
    int mPadding;
};

}  // namespace celwater::io

#endif  // CELWATER_IO_PATHS_H
