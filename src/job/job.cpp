#include "job/job.h"

#include "job/schema_check.h"

#include <xxhash.h>

#include <fmt/format.h>

#include <fstream>
#include <sstream>

extern const char* const celwater_schema_job;

namespace celwater::job {

using nlohmann::json;

JobError::JobError(std::vector<std::string> problems)
    : std::runtime_error(problems.empty() ? "bad job" : problems.front()), mProblems(std::move(problems)) {}

const json& jobSchema() {
    static const json schema = json::parse(celwater_schema_job);
    return schema;
}

json readJobFile(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw JobError({fmt::format("{}: cannot read the job file", path.string())});
    std::stringstream text;
    text << in.rdbuf();
    try {
        json doc = json::parse(text.str());
        if (!doc.is_object())
            throw JobError({fmt::format("{}: expected a JSON object, found {}", path.string(), doc.type_name())});
        return doc;
    } catch (const json::parse_error& e) {
        // nlohmann reports a byte offset; turn it into line:column for humans.
        const std::string s = text.str();
        std::size_t line = 1, col = 1;
        for (std::size_t i = 0; i + 1 < e.byte && i < s.size(); ++i) {
            if (s[i] == '\n') {
                ++line;
                col = 1;
            } else {
                ++col;
            }
        }
        std::string what = e.what();
        std::size_t cut = what.find(": ", what.find("parse error"));
        throw JobError({fmt::format("{}:{}:{}: invalid JSON: {}", path.string(), line, col,
                                    cut == std::string::npos ? what : what.substr(cut + 2))});
    }
}

void applyOverride(json& document, const std::string& assignment) {
    const std::size_t eq = assignment.find('=');
    if (eq == std::string::npos || eq == 0)
        throw JobError({fmt::format("--set {}: expected KEY=VALUE (e.g. params.grid=512)", assignment)});
    const std::string key = assignment.substr(0, eq);
    const std::string text = assignment.substr(eq + 1);
    json value;
    try {
        value = json::parse(text);
    } catch (const json::parse_error&) {
        value = text;  // not JSON: a plain string (e.g. --set output.compression=zip)
    }
    json* node = &document;
    std::size_t start = 0;
    std::string walked;
    while (true) {
        std::size_t dot = key.find('.', start);
        std::string part = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
        if (part.empty()) throw JobError({fmt::format("--set {}: empty key segment in '{}'", assignment, key)});
        walked += (walked.empty() ? "" : ".") + part;
        const bool last = dot == std::string::npos;
        if (node->is_array()) {
            std::size_t index = 0;
            try {
                index = std::stoul(part);
            } catch (const std::exception&) {
                throw JobError({fmt::format("--set {}: {} is an array, expected an index, found '{}'",
                                            assignment, walked.substr(0, walked.size() - part.size() - 1), part)});
            }
            if (index >= node->size())
                throw JobError({fmt::format("--set {}: index {} out of range (array of {})", assignment, index, node->size())});
            node = &(*node)[index];
        } else {
            if (!node->is_object()) *node = json::object();
            node = &(*node)[part];
        }
        if (last) break;
        start = dot + 1;
    }
    *node = value;
}

std::vector<int> Job::frameList() const {
    std::vector<int> out;
    for (int f = frames.start; f <= frames.end; f += frames.step) out.push_back(f);
    return out;
}

std::string Job::hash() const {
    const std::string canonical = document.dump();  // keys sorted by nlohmann's std::map
    XXH128_hash_t h = XXH3_128bits(canonical.data(), canonical.size());
    return fmt::format("{:016x}{:016x}", h.high64, h.low64);
}

Job parseJob(json document) {
    std::vector<std::string> problems = checkAgainstSchema(document, jobSchema(), "");
    if (!problems.empty()) throw JobError(problems);
    applyDefaults(document, jobSchema());

    Job job;
    job.name = document["name"].get<std::string>();
    job.effect = document["effect"].get<std::string>();
    const json& fr = document["frames"];
    job.frames.start = fr["start"].get<int>();
    job.frames.end = fr["end"].get<int>();
    job.frames.step = fr["step"].get<int>();
    job.frames.fps = fr["fps"].get<double>();
    if (job.frames.end < job.frames.start)
        problems.push_back(fmt::format("frames.end: expected an integer >= frames.start ({}), found {}",
                                       job.frames.start, job.frames.end));
    const json& out = document["output"];
    job.output.resolution = out["resolution"].get<int>();
    job.output.renderWidth = out["render_resolution"][0].get<int>();
    job.output.renderHeight = out["render_resolution"][1].get<int>();
    job.output.compression = out["compression"].get<std::string>();
    job.output.colorspace = out["colorspace"].get<std::string>();
    job.output.display = out["display"].get<std::string>();
    job.output.view = out["view"].get<std::string>();
    job.output.padding = out["padding"].get<int>();
    job.output.usdMode = out["usd_mode"].get<std::string>();
    auto writes = [&](const char* what) {
        for (const auto& w : out["write"])
            if (w == what) return true;
        return false;
    };
    job.output.writeUsd = writes("usd");
    job.output.writeTextures = writes("textures");
    job.output.writeVdb = writes("vdb");
    job.output.writeRender = writes("render");
    job.output.writePreview = writes("preview");
    job.seed = document["seed"].get<std::uint64_t>();
    if (!problems.empty()) throw JobError(problems);
    job.document = std::move(document);
    return job;
}

EffectContext effectContext(const Job& job, std::string workingSpace,
                            std::function<glm::vec3(const glm::vec3&)> srgbToWorking) {
    EffectContext ctx;
    ctx.jobName = job.name;
    ctx.frames = job.frames;
    ctx.resolution = job.output.resolution;
    ctx.seed = job.seed;
    ctx.params = Params(job.document.at("params"), "params");
    const OutputSettings& out = job.output;
    const bool shot = out.writeRender || out.writePreview;  // the shot needs surface and maps
    ctx.needs.surface = out.writeUsd || shot;
    ctx.needs.layers = out.writeTextures || shot;
    ctx.needs.fields = out.writeVdb;
    ctx.needs.render = shot;
    ctx.workingSpace = std::move(workingSpace);
    ctx.srgbToWorking = std::move(srgbToWorking);
    return ctx;
}

void checkParams(Job& job, const json& paramsSchema) {
    json& params = job.document["params"];
    std::vector<std::string> problems = checkAgainstSchema(params, paramsSchema, "params");
    if (!problems.empty()) throw JobError(problems);
    applyDefaults(params, paramsSchema);
}

}  // namespace celwater::job
