#include "pipeline/farm_template.h"

#include "pipeline/prepare.h"

#include "io/install/install_dirs.h"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>

namespace celwater::pipeline {

namespace {

// A YAML single-quoted scalar.
std::string quoted(const std::string& s) {
    std::string out = "'";
    for (char c : s) {
        if (c == '\'') out += "''";
        else out += c;
    }
    return out + "'";
}

}  // namespace

std::string openJdRange(const std::vector<int>& frames) {
    // Runs of equal steps: "1001-1024", "1-9:2", "5"; comma-joined.
    std::string out;
    std::size_t i = 0;
    while (i < frames.size()) {
        std::size_t j = i;
        int step = 0;
        if (i + 1 < frames.size()) {
            step = frames[i + 1] - frames[i];
            j = i + 1;
            while (j + 1 < frames.size() && frames[j + 1] - frames[j] == step) ++j;
        }
        if (!out.empty()) out += ",";
        if (j == i) out += std::to_string(frames[i]);
        else if (j == i + 1 && step != 1) {
            out += std::to_string(frames[i]);
            j = i;  // a pair with a gap: the second starts the next run
        } else if (step == 1) out += fmt::format("{}-{}", frames[i], frames[j]);
        else out += fmt::format("{}-{}:{}", frames[i], frames[j], step);
        i = j + 1;
    }
    return out;
}

std::size_t openJdTaskCount(const std::vector<int>& frames, int chunk) {
    // As openjd-model divides a CHUNK[INT] range with rangeConstraint CONTIGUOUS: each run of
    // consecutive integers alone, into ceil(run / chunk) chunks (a stepped range is runs of one).
    std::size_t tasks = 0;
    std::size_t i = 0;
    while (i < frames.size()) {
        std::size_t j = i + 1;
        while (j < frames.size() && frames[j] == frames[j - 1] + 1) ++j;
        tasks += (j - i + static_cast<std::size_t>(chunk) - 1) / static_cast<std::size_t>(chunk);
        i = j;
    }
    return tasks;
}

namespace {

using Kind = TemplateNode::Kind;

TemplateNode plain(std::string text) { return {Kind::Plain, std::move(text)}; }
TemplateNode quotedText(std::string text) { return {Kind::Quoted, std::move(text)}; }
TemplateNode integer(long long n) {
    TemplateNode node{Kind::Integer};
    node.number = n;
    return node;
}
TemplateNode map(std::vector<std::pair<std::string, TemplateNode>> entries) {
    TemplateNode node{Kind::Map};
    node.entries = std::move(entries);
    return node;
}
TemplateNode list(std::vector<TemplateNode> items) {
    TemplateNode node{Kind::List};
    node.items = std::move(items);
    return node;
}
/// Single-quoted items, on two lines from `breakAt` on (0 = one line).
TemplateNode quotedFlow(const std::vector<std::string>& texts, std::size_t breakAt = 0) {
    TemplateNode node{Kind::FlowList};
    for (const std::string& t : texts) node.items.push_back(quotedText(t));
    if (breakAt > 0) node.breaks.push_back(breakAt);
    return node;
}

/// One of the template's parameters: its name, type, default and what it is.
TemplateNode parameter(const char* name, const char* type, TemplateNode value, const char* description) {
    std::vector<std::pair<std::string, TemplateNode>> entries{
        {"name", plain(name)}, {"type", plain(type)}, {"default", std::move(value)}};
    if (std::string(type) == "INT") entries.emplace_back("minValue", integer(1));
    entries.emplace_back("description", plain(description));
    return map(std::move(entries));
}

TemplateNode runAction(std::vector<std::string> args, const std::vector<std::string>& overrides,
                       std::size_t breakAt) {
    for (const std::string& o : overrides) {
        args.emplace_back("--set");
        args.push_back(o);
    }
    return map({{"actions",
                 map({{"onRun", map({{"command", quotedText("{{Param.Celwater}}")},
                                     {"args", quotedFlow(args, breakAt)}})}})}});
}

// ---- YAML: the layout `celwater farm` has always printed ----

std::string scalarText(const TemplateNode& node) {
    if (node.kind == Kind::Integer) return std::to_string(node.number);
    if (node.kind == Kind::Plain) return node.text;
    return quoted(node.text);
}

std::string flowText(const TemplateNode& node, std::size_t column) {
    std::string out = "[";
    for (std::size_t i = 0; i < node.items.size(); ++i) {
        const bool wrap = std::find(node.breaks.begin(), node.breaks.end(), i) != node.breaks.end();
        if (i > 0) out += wrap ? ",\n" + std::string(column + 1, ' ') : ", ";
        out += scalarText(node.items[i]);
    }
    return out + "]";
}

void emitMap(const TemplateNode& node, std::size_t indent, std::string& out, bool firstInline = false);

/// The value of `key`, whose line (at `indent`) has been started: scalars and flow lists on the
/// same line, blocks below it, two columns in.
void emitValue(const std::string& key, const TemplateNode& value, std::size_t indent, std::string& out) {
    switch (value.kind) {
        case Kind::Map:
            out += "\n";
            emitMap(value, indent + 2, out);
            return;
        case Kind::List:
            out += "\n";
            for (const TemplateNode& item : value.items) {
                out += std::string(indent + 2, ' ') + "- ";
                emitMap(item, indent + 4, out, true);
            }
            return;
        case Kind::FlowList:
            out += " " + flowText(value, indent + key.size() + 2) + "\n";
            return;
        default:
            out += " " + scalarText(value) + "\n";
    }
}

void emitMap(const TemplateNode& node, std::size_t indent, std::string& out, bool firstInline) {
    for (std::size_t i = 0; i < node.entries.size(); ++i) {
        const auto& [key, value] = node.entries[i];
        if (!(firstInline && i == 0)) out += std::string(indent, ' ');
        out += key + ":";
        emitValue(key, value, indent, out);
    }
}

}  // namespace

FarmTemplate makeFarmTemplate(const job::Job& job, const FarmTemplateOptions& o) {
    namespace fs = std::filesystem;
    if (o.chunk < 1)
        throw ArgumentError({fmt::format("--chunk: expected frames per task, at least 1, found {}", o.chunk)});
    FarmTemplate farm;
    farm.frames = selectFrames(o.frames, job.frameList());
    for (const std::string& s : o.overrides)
        if (s.find("{{") != std::string::npos)
            throw ArgumentError({fmt::format("--set {}: expected no '{{{{' (OpenJD reads it as a format string)", s)});
    farm.tasks = openJdTaskCount(farm.frames, o.chunk);
    std::string celwater = o.celwater;
    if (celwater.empty()) celwater = io::installedCommand().string();
    if (celwater.empty()) celwater = "celwater";
    const std::string jobFile = fs::absolute(o.jobFile).lexically_normal().string();
    const std::string outDir = fs::absolute(o.outDir).lexically_normal().string();

    // STRING, not PATH: OpenJD takes a PATH default relative to the template's folder, and this
    // template is made before anyone knows where it will be saved.
    TemplateNode parameters = list({
        parameter("Celwater", "STRING", quotedText(celwater),
                  "The celwater binary (a command on PATH, or an absolute path)."),
        parameter("JobFile", "STRING", quotedText(jobFile), "The celwater job (JSON), an absolute path."),
        parameter("OutDir", "STRING", quotedText(outDir),
                  "The output folder every task writes into, an absolute path."),
        parameter("Frames", "STRING", quotedText(openJdRange(farm.frames)),
                  "Frames to render, of the job's (an OpenJD range expression, e.g. 1001-1100)."),
        parameter("ChunkSize", "INT", integer(o.chunk), "Frames per task."),
    });
    TemplateNode frames = map({
        {"name", plain("Frames")},
        {"parameterSpace",
         map({{"taskParameterDefinitions",
               list({map({{"name", plain("Frames")},
                          {"type", plain("CHUNK[INT]")},
                          {"range", quotedText("{{Param.Frames}}")},
                          {"chunks", map({{"defaultTaskCount", quotedText("{{Param.ChunkSize}}")},
                                          {"rangeConstraint", plain("CONTIGUOUS")}})}})})}})},
        {"script", runAction({"render", "{{Param.JobFile}}", "--out", "{{Param.OutDir}}", "--usd-mode", "clips",
                              "--frames", "{{Task.Param.Frames}}", "--resume"},
                             o.overrides, 6)},
    });
    TemplateNode finish = map({
        {"name", plain("Finish")},
        {"dependencies", list({map({{"dependsOn", plain("Frames")}})})},
        {"script", runAction({"farm", "{{Param.JobFile}}", "--out", "{{Param.OutDir}}", "--finish"}, o.overrides, 0)},
    });
    TemplateNode extensions{Kind::FlowList};
    extensions.items.push_back(plain("TASK_CHUNKING"));
    farm.tree = map({
        {"specificationVersion", quotedText("jobtemplate-2023-09")},
        {"extensions", std::move(extensions)},
        {"name", quotedText("celwater " + job.name)},
        {"parameterDefinitions", std::move(parameters)},
        {"steps", list({std::move(frames), std::move(finish)})},
    });
    return farm;
}

std::string toYaml(const FarmTemplate& farm) {
    std::string t;
    t += "# An Open Job Description template (the format AWS Deadline Cloud runs; openjd-cli runs it\n";
    t += "# locally), printed by `celwater farm`. Step Frames: one task per chunk of ChunkSize frames, each\n";
    t += "# writing its frames' files, USD value clips and records into OutDir (a task costs its own frames;\n";
    t += "# a killed task run again redoes only its unfinished frames). Step Finish: every frame present and\n";
    t += "# whole by its hash (else it fails naming the frames), then the stage and manifest.json, written\n";
    t += "# from the records without evaluating a frame. The same bytes as one `celwater render --usd-mode clips`.\n";
    emitMap(farm.tree, 0, t);
    return t;
}

nlohmann::ordered_json toJson(const TemplateNode& node) {
    switch (node.kind) {
        case Kind::Map: {
            nlohmann::ordered_json out = nlohmann::ordered_json::object();
            for (const auto& [key, value] : node.entries) out[key] = toJson(value);
            return out;
        }
        case Kind::List:
        case Kind::FlowList: {
            nlohmann::ordered_json out = nlohmann::ordered_json::array();
            for (const TemplateNode& item : node.items) out.push_back(toJson(item));
            return out;
        }
        case Kind::Integer:
            return node.number;
        default:
            return node.text;
    }
}

}  // namespace celwater::pipeline
