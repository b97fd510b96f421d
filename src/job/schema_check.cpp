#include "job/schema_check.h"

#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validation_results.hpp>
#include <valijson/validator.hpp>

#include <algorithm>
#include <set>

namespace celwater::job {

using nlohmann::json;

namespace {

std::string joinPath(const std::string& base, const std::string& key) {
    return base.empty() ? key : base + "." + key;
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
    if (s.contains("minLength") && s["minLength"].get<int>() > 0) parts.push_back("not empty");
    if (s.contains("pattern")) parts.push_back("matching " + s["pattern"].get<std::string>());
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
                     std::vector<std::string>& problems) {
    if (instance.is_object() && schema.contains("properties")) {
        const json& props = schema["properties"];
        std::vector<std::string> known;
        for (auto it = props.begin(); it != props.end(); ++it) known.push_back(it.key());
        const bool closed = schema.contains("additionalProperties") && schema["additionalProperties"] == false;
        for (auto it = instance.begin(); it != instance.end(); ++it) {
            const std::string p = joinPath(path, it.key());
            if (props.contains(it.key())) {
                findUnknownKeys(it.value(), props[it.key()], p, problems);
            } else if (closed) {
                std::string msg = p + ": unknown key";
                std::string guess = closestMatch(it.key(), known);
                if (!guess.empty()) msg += " (did you mean '" + guess + "'?)";
                else {
                    msg += "; expected one of ";
                    for (std::size_t i = 0; i < known.size(); ++i) msg += (i ? ", " : "") + known[i];
                }
                problems.push_back(msg);
            }
        }
    } else if (instance.is_array() && schema.contains("items") && schema["items"].is_object()) {
        for (std::size_t i = 0; i < instance.size(); ++i)
            findUnknownKeys(instance[i], schema["items"], path + "[" + std::to_string(i) + "]", problems);
    }
}

bool contains(const std::string& text, const char* what) { return text.find(what) != std::string::npos; }

}  // namespace

std::string describeValue(const json& value) {
    std::string s = value.dump();
    if (s.size() > 60) s = s.substr(0, 57) + "...";
    if (value.is_object()) return "an object";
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

std::vector<std::string> checkAgainstSchema(const json& instance, const json& schemaJson,
                                            const std::string& rootPath) {
    std::vector<std::string> problems;
    findUnknownKeys(instance, schemaJson, rootPath, problems);

    valijson::Schema schema;
    valijson::SchemaParser parser;
    valijson::adapters::NlohmannJsonAdapter schemaAdapter(schemaJson);
    parser.populateSchema(schemaAdapter, schema);
    valijson::Validator validator;
    valijson::ValidationResults results;
    valijson::adapters::NlohmannJsonAdapter target(instance);
    validator.validate(schema, target, &results);

    valijson::ValidationResults::Error error;
    while (results.popError(error)) {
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
            problems.push_back(p + ": expected " + expect + ", found nothing (required)");
            continue;
        }
        std::string expected = at.schema ? describeSchema(*at.schema) : d;
        std::string found = at.value ? describeValue(*at.value) + " (" + typeName(*at.value) + ")" : "nothing";
        std::string line = where + ": expected " + expected + ", found " + found;
        if (at.schema && at.schema->contains("enum") && at.value && at.value->is_string()) {
            std::vector<std::string> options;
            for (const auto& e : (*at.schema)["enum"])
                if (e.is_string()) options.push_back(e.get<std::string>());
            std::string guess = closestMatch(at.value->get<std::string>(), options);
            if (!guess.empty()) line += " (did you mean '" + guess + "'?)";
        }
        problems.push_back(line);
    }
    std::sort(problems.begin(), problems.end());
    problems.erase(std::unique(problems.begin(), problems.end()), problems.end());
    return problems;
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
