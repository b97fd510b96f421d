#include "job/schema_check.h"

#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validation_results.hpp>
#include <valijson/validator.hpp>

#include <fmt/format.h>

#include <re2/re2.h>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <set>

namespace celwater::job {

using nlohmann::json;

namespace {

constexpr std::size_t kMaxProblems = 50;  ///< more lines than this help nobody

std::string joinPath(const std::string& base, const std::string& key) {
    return base.empty() ? key : base + "." + key;
}

/// `s` cut to about `max` bytes at a UTF-8 character boundary, "..." marking the cut.
std::string cutText(const std::string& s, std::size_t max) {
    if (s.size() <= max) return s;
    std::size_t end = max - 3;
    while (end > 0 && (static_cast<unsigned char>(s[end]) & 0xC0) == 0x80) --end;
    return s.substr(0, end) + "...";
}

std::string typeName(const json& v) {
    if (v.is_number_integer() || v.is_number_unsigned()) return "integer";
    if (v.is_number_float()) return "number";
    return v.type_name();
}

/// What a (sub)schema accepts, in words.
std::string describeSchema(const json& s) {
    std::vector<std::string> parts;
    if (s.contains("enum")) {
        std::string e = "one of ";
        for (std::size_t i = 0; i < s["enum"].size(); ++i)
            e += (i ? ", " : "") + describeValue(s["enum"][i]);
        return e;
    }
    std::string type;
    if (s.contains("type")) {
        const json& t = s["type"];
        if (t.is_string()) {
            type = t.get<std::string>();
        } else {
            for (std::size_t i = 0; i < t.size(); ++i) type += (i ? " or " : "") + t[i].get<std::string>();
        }
    }
    std::string article = (!type.empty() && std::string("aeiou").find(type[0]) != std::string::npos) ? "an " : "a ";
    std::string out = type.empty() ? "a value" : article + type;
    if (s.contains("minimum")) parts.push_back(">= " + s["minimum"].dump());
    if (s.contains("exclusiveMinimum")) parts.push_back("> " + s["exclusiveMinimum"].dump());
    if (s.contains("maximum")) parts.push_back("<= " + s["maximum"].dump());
    if (s.contains("exclusiveMaximum")) parts.push_back("< " + s["exclusiveMaximum"].dump());
    if (s.contains("minItems") && s.contains("maxItems") && s["minItems"] == s["maxItems"])
        parts.push_back("of " + s["minItems"].dump() + " items");
    else {
        if (s.contains("minItems")) parts.push_back("of at least " + s["minItems"].dump() + " items");
        if (s.contains("maxItems")) parts.push_back("of at most " + s["maxItems"].dump() + " items");
    }
    if (s.contains("minLength") && s["minLength"].is_number() && s["minLength"].get<double>() > 0)
        parts.push_back("not empty");
    if (s.contains("maxLength")) parts.push_back("of at most " + s["maxLength"].dump() + " characters");
    if (s.contains("pattern") && s["pattern"].is_string()) parts.push_back("matching " + s["pattern"].get<std::string>());
    if (s.contains("uniqueItems") && s["uniqueItems"] == true) parts.push_back("without duplicates");
    for (std::size_t i = 0; i < parts.size(); ++i) out += (i ? " and " : " ") + parts[i];
    return out;
}

/// The subschema and instance value at a valijson context ("<root>", "[frames]", "[0]", ...).
struct Located {
    const json* schema = nullptr;
    const json* value = nullptr;
    std::string path;
};

Located locate(const std::vector<std::string>& context, const json& schema, const json& instance,
               const std::string& rootPath) {
    Located at{&schema, &instance, rootPath};
    for (const std::string& raw : context) {
        if (raw == "<root>" || raw.size() < 2) continue;
        std::string key = raw.substr(1, raw.size() - 2);
        const json* sub = nullptr;
        const json* val = nullptr;
        if (at.value && at.value->is_array()) {
            std::size_t index = std::stoul(key);
            if (index < at.value->size()) val = &(*at.value)[index];
            if (at.schema && at.schema->contains("items")) sub = &(*at.schema)["items"];
            at.path += "[" + key + "]";
        } else {
            if (at.value && at.value->is_object() && at.value->contains(key)) val = &(*at.value)[key];
            if (at.schema && at.schema->contains("properties") && (*at.schema)["properties"].contains(key))
                sub = &(*at.schema)["properties"][key];
            at.path = joinPath(at.path, key);
        }
        at.schema = sub;
        at.value = val;
    }
    return at;
}

/// Unknown keys (objects with additionalProperties false), with a suggestion.
void findUnknownKeys(const json& instance, const json& schema, const std::string& path,
                     std::vector<Problem>& problems) {
    if (instance.is_object() && schema.contains("properties")) {
        const json& props = schema["properties"];
        std::vector<std::string> known;
        for (auto it = props.begin(); it != props.end(); ++it) known.push_back(it.key());
        const bool closed = schema.contains("additionalProperties") && schema["additionalProperties"] == false;
        for (auto it = instance.begin(); it != instance.end() && problems.size() < kMaxProblems; ++it) {
            const std::string p = joinPath(path, cutText(it.key(), 60));
            if (props.contains(it.key())) {
                findUnknownKeys(it.value(), props[it.key()], p, problems);
            } else if (closed) {
                std::string msg = p + ": unknown key";
                std::string expected;
                std::string guess = closestMatch(it.key(), known);
                if (!guess.empty()) {
                    msg += " (did you mean '" + guess + "'?)";
                    expected = "a known key (did you mean '" + guess + "'?)";
                } else {
                    expected = "one of ";
                    for (std::size_t i = 0; i < known.size(); ++i) expected += (i ? ", " : "") + known[i];
                    msg += "; expected " + expected;
                }
                problems.push_back({p, expected, "an unknown key", msg});
            }
        }
    } else if (instance.is_array() && schema.contains("items") && schema["items"].is_object()) {
        for (std::size_t i = 0; i < instance.size() && problems.size() < kMaxProblems; ++i)
            findUnknownKeys(instance[i], schema["items"], path + "[" + std::to_string(i) + "]", problems);
    }
}

bool contains(const std::string& text, const char* what) { return text.find(what) != std::string::npos; }

// ---- Checks celwater makes itself, before valijson sees the instance --------------------------
// valijson 1.0 checks `pattern` with std::regex, whose matcher recurses once per character (a
// 100,000-character name overflows the stack), and `uniqueItems` by comparing every pair (a
// million items take minutes). So these keywords are taken out of the schema valijson gets and
// checked here: patterns with RE2 (linear time, bounded memory, no recursion), uniqueness by
// sorting. Size bounds (maxLength, maxItems, maxProperties) are checked first; a value beyond
// one is reported without running the expensive checks on it.

/// Compiled RE2 patterns, shared by all checks (a schema has a handful).
const RE2* compiledPattern(const std::string& pattern, std::string& error) {
    static std::mutex mutex;
    static std::map<std::string, std::unique_ptr<RE2>> cache;
    std::lock_guard<std::mutex> lock(mutex);
    auto it = cache.find(pattern);
    if (it == cache.end()) {
        RE2::Options options;
        options.set_log_errors(false);
        it = cache.emplace(pattern, std::make_unique<RE2>(pattern, options)).first;
    }
    if (!it->second->ok()) {
        error = it->second->error();
        return nullptr;
    }
    return it->second.get();
}

std::size_t codePoints(const std::string& s) {
    std::size_t n = 0;
    for (unsigned char c : s)
        if ((c & 0xC0) != 0x80) ++n;
    return n;
}

bool boundExceeded(const json& schema, const char* keyword, std::size_t size) {
    if (!schema.contains(keyword) || !schema[keyword].is_number()) return false;
    const double bound = schema[keyword].get<double>();
    return static_cast<double>(size) > bound;
}

std::string foundText(const json& value) { return describeValue(value) + " (" + typeName(value) + ")"; }

struct OwnChecks {
    std::vector<Problem>& problems;
    bool oversized = false;  ///< a value beyond a size bound: skip valijson

    void add(Problem p) {
        if (problems.size() < kMaxProblems) problems.push_back(std::move(p));
    }

    void walk(const json& value, const json& schema, const std::string& path, std::size_t depth) {
        if (!schema.is_object() || depth > 200 || problems.size() >= kMaxProblems) return;
        const std::string where = path.empty() ? "(job)" : path;
        if (schema.contains("allOf") && schema["allOf"].is_array())
            for (const json& sub : schema["allOf"]) walk(value, sub, path, depth + 1);
        if (value.is_number_unsigned() &&
            value.get<std::uint64_t>() > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
            add(problem(where, describeSchema(schema) + " (and within 64-bit range)", foundText(value)));
            oversized = true;
            return;
        }
        if (value.is_string()) {
            const std::string& text = value.get_ref<const std::string&>();
            if (boundExceeded(schema, "maxLength", codePoints(text))) {
                add(problem(where, describeSchema(schema),
                            "a string of " + std::to_string(codePoints(text)) + " characters"));
                oversized = true;
                return;
            }
            if (schema.contains("pattern") && schema["pattern"].is_string()) {
                std::string error;
                const RE2* re = compiledPattern(schema["pattern"].get<std::string>(), error);
                if (!re)
                    add({where, "a pattern RE2 supports", schema["pattern"].dump() + ": " + error,
                         where + ": the schema's pattern " + schema["pattern"].dump() + " is not supported: " + error});
                else if (!RE2::PartialMatch(text, *re))
                    add(problem(where, describeSchema(schema), foundText(value)));
            }
        } else if (value.is_array()) {
            if (boundExceeded(schema, "maxItems", value.size())) {
                add(problem(where, describeSchema(schema), "an array of " + std::to_string(value.size()) + " items"));
                oversized = true;
                return;
            }
            if (schema.contains("uniqueItems") && schema["uniqueItems"] == true) {
                std::map<std::string, std::size_t> seen;  // canonical text -> first index
                for (std::size_t i = 0; i < value.size(); ++i) {
                    auto [it, fresh] = seen.emplace(value[i].dump(), i);
                    if (!fresh) {
                        add(problem(where, describeSchema(schema),
                                    describeValue(value[i]) + " at [" + std::to_string(it->second) + "] and [" +
                                        std::to_string(i) + "]"));
                        break;
                    }
                }
            }
            if (schema.contains("items")) {
                const json& items = schema["items"];
                if (items.is_object()) {
                    for (std::size_t i = 0; i < value.size(); ++i)
                        walk(value[i], items, path + "[" + std::to_string(i) + "]", depth + 1);
                } else if (items.is_array()) {
                    for (std::size_t i = 0; i < value.size(); ++i) {
                        const json& sub = i < items.size() ? items[i]
                                          : (schema.contains("additionalItems") ? schema["additionalItems"] : json());
                        walk(value[i], sub, path + "[" + std::to_string(i) + "]", depth + 1);
                    }
                }
            }
        } else if (value.is_object()) {
            if (boundExceeded(schema, "maxProperties", value.size())) {
                add(problem(where, "an object of at most " + schema["maxProperties"].dump() + " keys",
                            std::to_string(value.size())));
                oversized = true;
                return;
            }
            const json* props = schema.contains("properties") && schema["properties"].is_object() ? &schema["properties"] : nullptr;
            const json* extra = schema.contains("additionalProperties") && schema["additionalProperties"].is_object()
                                    ? &schema["additionalProperties"] : nullptr;
            for (auto it = value.begin(); it != value.end(); ++it) {
                const std::string p = joinPath(path, it.key());
                if (props && props->contains(it.key())) walk(it.value(), (*props)[it.key()], p, depth + 1);
                else if (extra) walk(it.value(), *extra, p, depth + 1);
            }
        }
    }
};

/// Where a keyword sits in a schema: "plain" places (reached through properties, items,
/// additionalProperties/Items and allOf) are checked by OwnChecks; anywhere else (anyOf, oneOf,
/// not, if/then/else, definitions, dependencies) OwnChecks cannot decide, so a pattern or
/// uniqueItems there is reported as unsupported instead of reaching std::regex.
void stripKeywords(json& schema, bool plain, const std::string& at, std::vector<Problem>& unsupported) {
    if (!schema.is_object()) return;
    for (const char* keyword : {"pattern", "uniqueItems", "patternProperties", "format", "propertyNames"}) {
        if (!schema.contains(keyword)) continue;
        const std::string k = keyword;
        const bool ownCheck = k == "pattern" || k == "uniqueItems";
        if (k == "patternProperties" || k == "propertyNames" || (ownCheck && !plain))
            unsupported.push_back({at, "a schema keyword celwater supports here", "'" + k + "'",
                                   "schema of " + at + ": the schema keyword '" + k + "' is not supported here"});
        schema.erase(keyword);  // "format" is an annotation in draft 7: not checked
    }
    for (auto it = schema.begin(); it != schema.end(); ++it) {
        const std::string& k = it.key();
        json& v = it.value();
        if (k == "properties" && v.is_object()) {
            for (auto p = v.begin(); p != v.end(); ++p) stripKeywords(p.value(), plain, joinPath(at, p.key()), unsupported);
        } else if ((k == "items" || k == "additionalItems") && v.is_object()) {
            stripKeywords(v, plain, at + "[]", unsupported);
        } else if (k == "items" && v.is_array()) {
            for (auto& sub : v) stripKeywords(sub, plain, at + "[]", unsupported);
        } else if (k == "additionalProperties" && v.is_object()) {
            stripKeywords(v, plain, joinPath(at, "*"), unsupported);
        } else if (k == "allOf" && v.is_array()) {
            for (auto& sub : v) stripKeywords(sub, plain, at, unsupported);
        } else if ((k == "anyOf" || k == "oneOf") && v.is_array()) {
            for (auto& sub : v) stripKeywords(sub, false, at, unsupported);
        } else if ((k == "not" || k == "if" || k == "then" || k == "else" || k == "contains") && v.is_object()) {
            stripKeywords(v, false, at, unsupported);
        } else if ((k == "definitions" || k == "dependencies" || k == "$defs") && v.is_object()) {
            for (auto d = v.begin(); d != v.end(); ++d) stripKeywords(d.value(), false, at, unsupported);
        }
    }
}

/// Sorted by line, each line once: the order the problems are printed in.
std::vector<Problem> sortedUnique(std::vector<Problem> problems) {
    std::sort(problems.begin(), problems.end(), [](const Problem& a, const Problem& b) { return a.line < b.line; });
    problems.erase(std::unique(problems.begin(), problems.end(),
                               [](const Problem& a, const Problem& b) { return a.line == b.line; }),
                   problems.end());
    return problems;
}

}  // namespace

std::string describeValue(const json& value) {
    if (value.is_object()) return "an object";
    if (value.is_array() && value.size() > 20) return "an array of " + std::to_string(value.size()) + " items";
    if (value.is_string() && value.get_ref<const std::string&>().size() > 1000)
        return "a string of " + std::to_string(value.get_ref<const std::string&>().size()) + " bytes";
    std::string s = cutText(value.dump(), 60);
    if (value.is_array()) return "an array " + s;
    return s;
}

std::string closestMatch(const std::string& word, const std::vector<std::string>& candidates) {
    // Optimal-string-alignment distance: a swap of two neighbours ("ocaen") is one typo.
    auto distance = [](const std::string& a, const std::string& b) {
        const std::size_t n = a.size(), m = b.size();
        std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1));
        for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
        for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
        for (std::size_t i = 1; i <= n; ++i)
            for (std::size_t j = 1; j <= m; ++j) {
                const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
                d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
                if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
                    d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
            }
        return d[n][m];
    };
    std::string best;
    std::size_t bestDistance = 0;
    for (const auto& c : candidates) {
        // Far longer or shorter words cannot be close; skip the quadratic distance for them.
        const std::size_t gap = word.size() > c.size() ? word.size() - c.size() : c.size() - word.size();
        if (gap > std::max<std::size_t>(1, std::max(word.size(), c.size()) / 3) || word.size() > 1000) continue;
        std::size_t d = distance(word, c);
        if (best.empty() || d < bestDistance) {
            best = c;
            bestDistance = d;
        }
    }
    // Close means: at most a third of the longer word is wrong (typos, not other words).
    std::size_t limit = std::max<std::size_t>(1, std::max(word.size(), best.size()) / 3);
    return (!best.empty() && bestDistance <= limit) ? best : std::string();
}

std::vector<Problem> checkAgainstSchema(const json& instance, const json& schemaJson,
                                        const std::string& rootPath) {
    std::vector<Problem> problems;
    findUnknownKeys(instance, schemaJson, rootPath, problems);
    if (problems.size() > kMaxProblems) problems.resize(kMaxProblems);

    json stripped = schemaJson;
    std::vector<Problem> unsupported;
    stripKeywords(stripped, true, rootPath.empty() ? "(job)" : rootPath, unsupported);
    if (!unsupported.empty()) {
        for (auto& u : unsupported) problems.push_back(u);
        return problems;
    }
    OwnChecks own{problems};
    own.walk(instance, schemaJson, rootPath, 0);
    if (own.oversized || problems.size() >= kMaxProblems) return sortedUnique(std::move(problems));

    valijson::Schema schema;
    valijson::SchemaParser parser;
    valijson::adapters::NlohmannJsonAdapter schemaAdapter(stripped);
    try {
        parser.populateSchema(schemaAdapter, schema);
    } catch (const std::exception& e) {
        const std::string where = rootPath.empty() ? "(job)" : rootPath;
        problems.push_back({where, "a valid schema", e.what(), fmt::format("{}: the schema is not valid: {}", where, e.what())});
        return problems;
    }
    valijson::Validator validator;
    valijson::ValidationResults results;
    valijson::adapters::NlohmannJsonAdapter target(instance);
    validator.validate(schema, target, &results);

    valijson::ValidationResults::Error error;
    std::size_t seen = 0;
    while (results.popError(error) && ++seen < 100000 && problems.size() < kMaxProblems) {
        const std::string& d = error.description;
        // Summaries of nested failures repeat their children; unknown keys are reported above.
        if (contains(d, "Failed to validate") || contains(d, "could not be validated") ||
            contains(d, "additionalProperties"))
            continue;
        Located at = locate(error.context, schemaJson, instance, rootPath);
        const std::string where = at.path.empty() ? "(job)" : at.path;
        if (contains(d, "Missing required property")) {
            std::size_t q = d.find('\'');
            std::string key = d.substr(q + 1, d.rfind('\'') - q - 1);
            std::string p = joinPath(at.path, key);
            std::string expect = "required";
            if (at.schema && at.schema->contains("properties") && (*at.schema)["properties"].contains(key))
                expect = describeSchema((*at.schema)["properties"][key]);
            problems.push_back(problem(p, expect, "nothing (required)"));
            continue;
        }
        std::string expected = at.schema ? describeSchema(*at.schema) : d;
        std::string found = at.value ? describeValue(*at.value) + " (" + typeName(*at.value) + ")" : "nothing";
        std::string note;
        if (at.schema && at.schema->contains("enum") && at.value && at.value->is_string()) {
            std::vector<std::string> options;
            for (const auto& e : (*at.schema)["enum"])
                if (e.is_string()) options.push_back(e.get<std::string>());
            std::string guess = closestMatch(at.value->get<std::string>(), options);
            if (!guess.empty()) note = " (did you mean '" + guess + "'?)";
        }
        problems.push_back(problem(where, expected, found, note));
    }
    return sortedUnique(std::move(problems));
}

void applyDefaults(json& instance, const json& schema) {
    if (!instance.is_object() || !schema.contains("properties")) return;
    for (auto it = schema["properties"].begin(); it != schema["properties"].end(); ++it) {
        const json& sub = it.value();
        if (!instance.contains(it.key()) && sub.contains("default")) instance[it.key()] = sub["default"];
        if (instance.contains(it.key())) {
            json& child = instance[it.key()];
            if (child.is_object()) {
                applyDefaults(child, sub);
            } else if (child.is_array() && sub.contains("items") && sub["items"].is_object()) {
                for (auto& item : child) applyDefaults(item, sub["items"]);
            }
        }
    }
}

}  // namespace celwater::job
