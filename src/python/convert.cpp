#include "python/convert.h"

#include <cmath>

namespace celwater::python {

namespace py = pybind11;

nlohmann::json toJson(py::handle value, const std::string& where) {
    const std::string at = where.empty() ? "(job)" : where;
    if (value.is_none()) return nullptr;
    if (py::isinstance<py::bool_>(value)) return value.cast<bool>();
    if (py::isinstance<py::int_>(value)) {
        // JSON integers as the job reader takes them: 64-bit, signed or not.
        int overflow = 0;
        const long long n = PyLong_AsLongLongAndOverflow(value.ptr(), &overflow);
        if (overflow == 0) return n;
        if (overflow > 0) {
            const unsigned long long u = PyLong_AsUnsignedLongLong(value.ptr());
            if (!PyErr_Occurred()) return u;
            PyErr_Clear();
        }
        throw py::value_error(at + ": expected an integer within 64 bits, found " + py::str(value).cast<std::string>());
    }
    if (py::isinstance<py::float_>(value)) {
        const double d = value.cast<double>();
        if (!std::isfinite(d))
            throw py::value_error(at + ": expected a finite number, found " + py::str(value).cast<std::string>());
        return d;
    }
    if (py::isinstance<py::str>(value)) return value.cast<std::string>();
    if (py::isinstance<py::dict>(value)) {
        nlohmann::json out = nlohmann::json::object();
        for (auto item : py::reinterpret_borrow<py::dict>(value)) {
            if (!py::isinstance<py::str>(item.first))
                throw py::type_error(at + ": expected string keys, found " +
                                     py::repr(item.first).cast<std::string>());
            const std::string key = item.first.cast<std::string>();
            out[key] = toJson(item.second, where.empty() ? key : where + "." + key);
        }
        return out;
    }
    if (py::isinstance<py::list>(value) || py::isinstance<py::tuple>(value)) {
        nlohmann::json out = nlohmann::json::array();
        std::size_t i = 0;
        for (auto item : value) out.push_back(toJson(item, at + "[" + std::to_string(i++) + "]"));
        return out;
    }
    // NumPy scalars and arrays (an evaluated frame's values put back in a job) read as numbers.
    if (py::hasattr(value, "tolist") && !py::isinstance<py::str>(value)) return toJson(value.attr("tolist")(), where);
    throw py::type_error(at + ": expected a JSON value (dict, list, str, int, float, bool or None), found " +
                         py::str(py::type::handle_of(value).attr("__name__")).cast<std::string>());
}

namespace {

template <typename Json>
py::object convert(const Json& value) {
    switch (value.type()) {
        case nlohmann::json::value_t::null:
            return py::none();
        case nlohmann::json::value_t::boolean:
            return py::bool_(value.template get<bool>());
        case nlohmann::json::value_t::number_integer:
            return py::int_(value.template get<std::int64_t>());
        case nlohmann::json::value_t::number_unsigned:
            return py::int_(value.template get<std::uint64_t>());
        case nlohmann::json::value_t::number_float:
            return py::float_(value.template get<double>());
        case nlohmann::json::value_t::string:
            return py::str(value.template get_ref<const std::string&>());
        case nlohmann::json::value_t::array: {
            py::list out;
            for (const auto& item : value) out.append(convert(item));
            return std::move(out);
        }
        case nlohmann::json::value_t::object: {
            py::dict out;
            for (auto it = value.begin(); it != value.end(); ++it) out[py::str(it.key())] = convert(it.value());
            return std::move(out);
        }
        default:
            return py::none();  // binary and discarded values do not occur in a job
    }
}

}  // namespace

py::object toPython(const nlohmann::json& value) { return convert(value); }
py::object toPython(const nlohmann::ordered_json& value) { return convert(value); }

}  // namespace celwater::python
