// celwater Python module — JSON documents to Python values and back: a job's dict is the job
// file's JSON, value for value.
#ifndef CELWATER_PYTHON_CONVERT_H
#define CELWATER_PYTHON_CONVERT_H

#include <nlohmann/json.hpp>
#include <pybind11/pybind11.h>

#include <string>

namespace celwater::python {

/// dict (str keys), list / tuple, str, int, float, bool, None; anything else raises TypeError
/// naming `where` (the JSON path reached).
nlohmann::json toJson(pybind11::handle value, const std::string& where = "");

pybind11::object toPython(const nlohmann::json& value);
pybind11::object toPython(const nlohmann::ordered_json& value);

}  // namespace celwater::python

#endif
