#include "io/image/image_reader.h"

#include "io/install/install_dirs.h"

#include <fmt/format.h>

#include <dlfcn.h>

#include <mutex>
#include <stdexcept>
#include <system_error>

namespace celwater::io {

namespace fs = std::filesystem;

namespace {

using ReadFn = bool (*)(const char*, ReadImage*, std::string*);

/// The installation's module (io/install), loaded on first use and kept for the process.
ReadFn readerModule() {
    static std::once_flag once;
    static ReadFn fn = nullptr;
    static std::string problem;
    std::call_once(once, [] {
        const fs::path module = installedImageModule();
        void* handle = ::dlopen(module.c_str(), RTLD_NOW | RTLD_LOCAL);
        if (!handle) {
            const char* why = ::dlerror();
            problem = fmt::format("the image reader module could not be loaded ({}): {}",
                                  module.string(), why ? why : "unknown error");
            return;
        }
        fn = reinterpret_cast<ReadFn>(::dlsym(handle, "celwater_read_image_rgb"));
        if (!fn) problem = fmt::format("{} has no celwater_read_image_rgb", module.string());
    });
    if (!fn) throw std::runtime_error(problem);
    return fn;
}

}  // namespace

ReadImage readImageRgb(const fs::path& path) {
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    if (ec || !fs::exists(st)) throw std::runtime_error("expected an image file, found nothing there");
    if (!fs::is_regular_file(st))
        throw std::runtime_error("expected an image file, found a folder or a special file");
    ReadImage out;
    std::string error;
    if (!readerModule()(path.c_str(), &out, &error)) throw std::runtime_error(error);
    return out;
}

}  // namespace celwater::io
