// celwater — an effect's parameters: the job's `params` object after validation against the
// effect's schema, with the schema's defaults filled in. Read each value once, by name, in the
// effect's constructor; a missing key or a wrong type throws ParamError naming the JSON path.
#ifndef CELWATER_PARAMS_H
#define CELWATER_PARAMS_H

#include <nlohmann/json.hpp>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <stdexcept>
#include <string>
#include <vector>

namespace celwater {

class ParamError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

class Params {
public:
    Params() : mValue(nlohmann::json::object()) {}
    explicit Params(nlohmann::json value, std::string path = "params")
        : mValue(std::move(value)), mPath(std::move(path)) {}

    bool has(const std::string& key) const { return mValue.is_object() && mValue.contains(key); }

    /// The value at `key` as T (double, int, bool, std::string, ...).
    template <typename T>
    T get(const std::string& key) const {
        const nlohmann::json& v = at(key);
        try {
            return v.get<T>();
        } catch (const nlohmann::json::exception&) {
            throw ParamError(mPath + "." + key + ": unexpected type " + v.type_name());
        }
    }
    /// The value at `key`, or `fallback` when the key is absent (the default written at the call,
    /// so an effect created with a partial params object behaves as with the schema's defaults).
    template <typename T>
    T get(const std::string& key, const T& fallback) const {
        return has(key) ? get<T>(key) : fallback;
    }
    /// A 2- or 3-element number array.
    glm::dvec2 getVec2(const std::string& key) const {
        auto v = numbers(key, 2);
        return {v[0], v[1]};
    }
    glm::dvec3 getVec3(const std::string& key) const {
        auto v = numbers(key, 3);
        return {v[0], v[1], v[2]};
    }
    glm::dvec3 getVec3(const std::string& key, const glm::dvec3& fallback) const {
        return has(key) ? getVec3(key) : fallback;
    }
    /// A list of points, each a 2-element number array ([x, z] in the water plane).
    std::vector<glm::dvec2> getPoints2(const std::string& key) const {
        const nlohmann::json& v = at(key);
        if (!v.is_array()) throw ParamError(mPath + "." + key + ": expected an array of points");
        std::vector<glm::dvec2> out;
        out.reserve(v.size());
        for (std::size_t i = 0; i < v.size(); ++i) {
            const nlohmann::json& e = v[i];
            if (!e.is_array() || e.size() != 2 || !e[0].is_number() || !e[1].is_number())
                throw ParamError(mPath + "." + key + "[" + std::to_string(i) +
                                 "]: expected a point [x, z] of two numbers");
            out.emplace_back(e[0].get<double>(), e[1].get<double>());
        }
        return out;
    }
    /// A nested object as its own Params (paths stay readable: params.camera.fov).
    Params child(const std::string& key) const { return Params(at(key), mPath + "." + key); }
    /// The nested object, or an empty one (whose reads all take their fallbacks) if absent.
    Params childOrEmpty(const std::string& key) const {
        return has(key) ? child(key) : Params(nlohmann::json::object(), mPath + "." + key);
    }

    const nlohmann::json& json() const { return mValue; }
    const std::string& path() const { return mPath; }

private:
    const nlohmann::json& at(const std::string& key) const {
        if (!has(key)) throw ParamError(mPath + "." + key + ": missing");
        return mValue.at(key);
    }
    std::vector<double> numbers(const std::string& key, std::size_t n) const {
        const nlohmann::json& v = at(key);
        if (!v.is_array() || v.size() != n)
            throw ParamError(mPath + "." + key + ": expected an array of " + std::to_string(n) +
                             " numbers");
        std::vector<double> out;
        for (const auto& e : v) {
            if (!e.is_number()) throw ParamError(mPath + "." + key + ": expected numbers");
            out.push_back(e.get<double>());
        }
        return out;
    }

    nlohmann::json mValue;
    std::string mPath = "params";
};

}  // namespace celwater

#endif  // CELWATER_PARAMS_H
