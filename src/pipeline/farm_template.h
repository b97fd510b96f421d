// celwater — the job as an Open Job Description template (the format AWS Deadline Cloud runs;
// openjd-cli runs it locally): a Frames step with one task per chunk, then a Finish step.
#ifndef CELWATER_PIPELINE_FARM_TEMPLATE_H
#define CELWATER_PIPELINE_FARM_TEMPLATE_H

#include <cstddef>
#include <string>
#include <vector>

namespace celwater::pipeline {

/// "1001-1024", "1-9:2", "1,5": an OpenJD range expression of sorted frames.
std::string openJdRange(const std::vector<int>& frames);
/// The tasks OpenJD makes of sorted `frames` in chunks of at most `chunk` (the template's
/// CONTIGUOUS chunking): ceil(frames / chunk) for a plain range.
std::size_t openJdTaskCount(const std::vector<int>& frames, int chunk);

/// The template (YAML): tasks run `celwater render JOB --out OUT --usd-mode clips --frames CHUNK
/// --resume` with `overrides` as --set, then `celwater farm JOB --out OUT --finish`. The binary,
/// job file, output folder, frames and chunk size are template parameters with these defaults.
std::string farmTemplate(const std::string& jobName, const std::string& celwater, const std::string& jobFile,
                         const std::string& outDir, const std::string& frames, int chunk,
                         const std::vector<std::string>& overrides);

}  // namespace celwater::pipeline

#endif
