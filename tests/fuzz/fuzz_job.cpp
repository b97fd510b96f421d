// Fuzz target 1: the job reader, `--set` overrides and schema validation — everything the CLI
// does with a job before it loads an effect, plus the params check against the built-in effects'
// schemas. Input: the job text, then `--set` assignments, separated by NUL bytes (argv cannot
// hold NUL, so every split is one the command line could give).
// Invariant: bad input is a JobError; any other exception, a crash, a hang or a sanitizer
// report is a bug.
#include "job/job.h"
#include "job/schema_check.h"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

extern const char* const celwater_fuzz_schema_ocean;
extern const char* const celwater_fuzz_schema_caustics;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace celwater::job;
    static const nlohmann::json ocean = nlohmann::json::parse(celwater_fuzz_schema_ocean);
    static const nlohmann::json caustics = nlohmann::json::parse(celwater_fuzz_schema_caustics);

    const std::string input(reinterpret_cast<const char*>(data), size);
    std::vector<std::string> parts;
    std::size_t start = 0;
    while (true) {
        const std::size_t nul = input.find('\0', start);
        parts.push_back(input.substr(start, nul == std::string::npos ? std::string::npos : nul - start));
        if (nul == std::string::npos) break;
        start = nul + 1;
    }
    try {
        nlohmann::json doc = parseJobText(parts[0], "job.json");
        for (std::size_t i = 1; i < parts.size(); ++i) applyOverride(doc, parts[i]);
        Job job = parseJob(doc);
        (void)job.hash();
        checkParams(job, job.effect == "caustics" ? caustics : ocean);
        (void)job.document.dump();
    } catch (const JobError& e) {
        if (e.problems().empty()) __builtin_trap();  // a JobError must say what is wrong
        for (const auto& line : e.problems())
            if (line.empty() || !isValidUtf8(line)) __builtin_trap();  // messages are printable text
    }
    return 0;
}
