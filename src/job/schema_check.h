// celwater — JSON Schema checks with readable problems: one line per problem naming the JSON path,
// what was expected and what was found; unknown keys get a "did you mean". Validation is
// valijson's (draft 7); this file only turns its findings into messages and fills defaults.
#ifndef CELWATER_JOB_SCHEMA_CHECK_H
#define CELWATER_JOB_SCHEMA_CHECK_H

#include "job/job.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace celwater::job {

/// Checks `instance` against `schema`. `rootPath` prefixes every path ("" for the job itself,
/// "params" for an effect's parameters). Returns the problems, sorted by line:
/// `frames.step: expected an integer >= 1, found 0`.
std::vector<Problem> checkAgainstSchema(const nlohmann::json& instance,
                                            const nlohmann::json& schema,
                                            const std::string& rootPath);

/// Fills every missing property that has a `default` in `schema`, recursively (objects that are
/// present or defaulted are descended into).
void applyDefaults(nlohmann::json& instance, const nlohmann::json& schema);

/// The closest of `candidates` to `word` by edit distance, or "" if none is close.
std::string closestMatch(const std::string& word, const std::vector<std::string>& candidates);

/// A short rendering of a JSON value for messages: strings quoted, long values cut.
std::string describeValue(const nlohmann::json& value);

}  // namespace celwater::job

#endif
