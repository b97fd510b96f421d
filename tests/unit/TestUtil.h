// Helpers shared by the unit tests.
#ifndef CELWATER_TESTS_UNIT_TESTUTIL_H
#define CELWATER_TESTS_UNIT_TESTUTIL_H

#include <cstdlib>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>

namespace celwater::test {

/// The message of the std::runtime_error that `f` throws, or "" when it throws nothing.
inline std::string errorOf(const std::function<void()>& f) {
    try {
        f();
    } catch (const std::runtime_error& e) {
        return e.what();
    }
    return "";
}

/// $CELWATER_TEST_OUT: where tests leave files for the Python readers' tests; empty when unset.
inline std::filesystem::path testOut() {
    const char* out = std::getenv("CELWATER_TEST_OUT");
    return out && *out ? std::filesystem::path(out) : std::filesystem::path();
}

}  // namespace celwater::test

#endif  // CELWATER_TESTS_UNIT_TESTUTIL_H
