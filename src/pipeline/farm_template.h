// celwater — the job as an Open Job Description template (the format AWS Deadline Cloud runs;
// openjd-cli runs it locally): a Frames step with one task per chunk, then a Finish step. The
// template is made once, as data (TemplateNode); the YAML `celwater farm` prints and the dict the
// Python module's farm() returns are both read off that one tree.
#ifndef CELWATER_PIPELINE_FARM_TEMPLATE_H
#define CELWATER_PIPELINE_FARM_TEMPLATE_H

#include "job/job.h"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace celwater::pipeline {

/// "1001-1024", "1-9:2", "1,5": an OpenJD range expression of sorted frames.
std::string openJdRange(const std::vector<int>& frames);
/// The tasks OpenJD makes of sorted `frames` in chunks of at most `chunk` (the template's
/// CONTIGUOUS chunking): ceil(frames / chunk) for a plain range.
std::size_t openJdTaskCount(const std::vector<int>& frames, int chunk);

/// A YAML value as the template is written: a mapping (keys in order), a sequence (block, or
/// flow `[a, b]` wrapped before the items in `breaks`), or a scalar (plain or single-quoted
/// text, or an integer). The style is the printed form's only; the data is the same without it.
struct TemplateNode {
    enum class Kind { Map, List, FlowList, Plain, Quoted, Integer };
    Kind kind = Kind::Plain;
    std::string text;
    long long number = 0;
    std::vector<std::pair<std::string, TemplateNode>> entries;  ///< Map
    std::vector<TemplateNode> items;                            ///< List, FlowList
    std::vector<std::size_t> breaks;                            ///< FlowList: items that start a line
};

/// What the template runs: `celwater render JOB --out OUT --usd-mode clips --frames CHUNK
/// --resume` with `overrides` as --set, then `celwater farm JOB --out OUT --finish`.
struct FarmTemplateOptions {
    std::string celwater;  ///< the binary the tasks run; "" = this installation's, else `celwater`
    std::string jobFile;   ///< the job file (made absolute)
    std::string outDir;    ///< the folder every task writes into (made absolute)
    std::string frames;    ///< a --frames spec; "" = the job's range
    int chunk = 0;         ///< frames per task
    std::vector<std::string> overrides;  ///< --set KEY=VALUE, in every task
};

struct FarmTemplate {
    TemplateNode tree;
    std::vector<int> frames;  ///< the frames the template renders
    std::size_t tasks = 0;    ///< of the Frames step
};

/// The template of `job`. The binary, job file, output folder, frames and chunk size are template
/// parameters with the given values as defaults. Throws ArgumentError (--chunk below 1, --frames
/// that do not select frames of the job, a --set holding OpenJD's `{{`).
FarmTemplate makeFarmTemplate(const job::Job& job, const FarmTemplateOptions& options);

/// The template as `celwater farm` prints it: a comment saying what it does, then the tree.
std::string toYaml(const FarmTemplate& farm);
/// The template as data (what the YAML reads as): objects, arrays, strings and integers.
nlohmann::ordered_json toJson(const TemplateNode& node);

}  // namespace celwater::pipeline

#endif
