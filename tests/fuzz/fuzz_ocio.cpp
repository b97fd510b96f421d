// Fuzz target 3: the OCIO config path handling (src/io/color: --ocio-config / $OCIO). Input:
// the first byte picks what the path points at, the rest is the file's content (or the path
// text itself). Kinds: 0 a regular file with the content, 1 a folder, 2 a FIFO, 3 /dev/zero,
// 4 the content as the path (ocio://..., relative, missing, ...), 5 the content as $OCIO with
// an empty --ocio-config. Invariant: a path or config that cannot be used is a
// std::runtime_error with a message naming the path; never a crash or a hang (a FIFO or
// /dev/zero must not be opened for reading).
#include "io/color/color.h"

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <string>

#include <sys/stat.h>
#include <unistd.h>

namespace {

const std::string& workDir() {
    static const std::string dir = [] {
        const char* tmp = std::getenv("TMPDIR");
        std::string templ = std::string(tmp && *tmp ? tmp : "/tmp") + "/celwater-fuzz-ocio-XXXXXX";
        if (!::mkdtemp(templ.data())) std::abort();
        ::mkfifo((templ + "/fifo.ocio").c_str(), 0600);
        ::mkdir((templ + "/folder.ocio").c_str(), 0700);
        return templ;
    }();
    return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    const int kind = data[0] % 6;
    const std::string rest(reinterpret_cast<const char*>(data) + 1, size - 1);
    std::optional<std::string> configPath, envOcio;
    switch (kind) {
        case 0: {
            const std::string file = workDir() + "/config.ocio";
            std::ofstream(file, std::ios::binary | std::ios::trunc) << rest;
            configPath = file;
            break;
        }
        case 1: configPath = workDir() + "/folder.ocio"; break;
        case 2: configPath = workDir() + "/fifo.ocio"; break;
        case 3: configPath = "/dev/zero"; break;
        case 4: if (rest.find('\0') == std::string::npos) configPath = rest; break;
        default: if (rest.find('\0') == std::string::npos) envOcio = rest; break;
    }
    if (configPath && configPath->find('\0') != std::string::npos) return 0;
    try {
        celwater::io::ColorManager color(configPath, envOcio);
        (void)color.workingSpace();
        (void)color.colorSpaceNames();
        try {
            color.setWorkingSpace(rest.substr(0, 64));
        } catch (const std::runtime_error&) {
        }
    } catch (const std::runtime_error& e) {
        if (std::string(e.what()).empty()) __builtin_trap();
    }
    return 0;
}
