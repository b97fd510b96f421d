#include "job/job.h"

#include "job/schema_check.h"

#include <xxhash.h>

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <set>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

extern const char* const celwater_schema_job;

namespace celwater::job {

using nlohmann::json;

Problem problem(std::string path, std::string expected, std::string found, const std::string& note) {
    std::string line = path + ": expected " + expected + ", found " + found + note;
    return {std::move(path), std::move(expected), std::move(found), std::move(line)};
}

Problem problemFromLine(std::string line) {
    Problem p;
    const std::size_t colon = line.find(": ");
    std::size_t rest = std::string::npos;  // where "expected ..." starts
    if (line.rfind("expected ", 0) == 0) rest = 0;
    else if (colon != std::string::npos && line.compare(colon, 11, ": expected ") == 0) rest = colon + 2;
    if (rest != std::string::npos) {
        p.path = rest == 0 ? "" : line.substr(0, colon);
        const std::size_t found = line.find(", found ", rest);
        p.expected = line.substr(rest + 9, found == std::string::npos ? std::string::npos : found - rest - 9);
        if (found != std::string::npos) p.found = line.substr(found + 8);
    } else if (colon != std::string::npos) {
        p.path = line.substr(0, colon);
        p.found = line.substr(colon + 2);
    } else {
        p.found = line;
    }
    p.line = std::move(line);
    return p;
}

namespace {
std::vector<std::string> linesOf(const std::vector<Problem>& problems) {
    std::vector<std::string> lines;
    for (const Problem& p : problems) lines.push_back(p.line);
    return lines;
}
std::vector<Problem> problemsOf(const std::vector<std::string>& lines) {
    std::vector<Problem> problems;
    for (const std::string& line : lines) problems.push_back(problemFromLine(line));
    return problems;
}
}  // namespace

JobError::JobError(std::vector<Problem> problems)
    : std::runtime_error(problems.empty() ? "bad job" : problems.front().line),
      mProblems(std::move(problems)), mLines(linesOf(mProblems)) {}

JobError::JobError(const std::vector<std::string>& lines) : JobError(problemsOf(lines)) {}

const json& jobSchema() {
    static const json schema = json::parse(celwater_schema_job);
    return schema;
}

namespace {

/// How a value's JSON text is checked before it becomes a document: nesting depth, duplicate
/// keys, numbers that do not fit (1e400), with the JSON path of each problem. nlohmann's own
/// parser keeps the last of duplicate keys silently and throws out_of_range for 1e400, so this
/// SAX pass runs first; the DOM is built only from text that passed it.
class CheckingSax : public nlohmann::json_sax<json> {
public:
    explicit CheckingSax(std::string root) : mRoot(std::move(root)) {}

    bool null() override { return element(); }
    bool boolean(bool) override { return element(); }
    bool number_integer(number_integer_t) override { return element(); }
    bool number_unsigned(number_unsigned_t) override { return element(); }
    bool number_float(number_float_t, const string_t&) override { return element(); }
    bool string(string_t&) override { return element(); }
    bool binary(binary_t&) override { return element(); }
    bool start_object(std::size_t) override { return push(false); }
    bool key(string_t& k) override {
        Frame& f = mStack.back();
        f.key = k;
        if (!f.keys.insert(k).second)
            problems.push_back({path(), "each key once in an object", "a duplicate key",
                                fmt::format("{}: duplicate key (a key may appear once in an object)", path())});
        return problems.size() < kMaxProblems;
    }
    bool end_object() override { return pop(); }
    bool start_array(std::size_t) override { return push(true); }
    bool end_array() override { return pop(); }
    bool parse_error(std::size_t position, const std::string& token,
                     const nlohmann::detail::exception& ex) override {
        if (ex.id == 406) {  // out_of_range: number overflow
            problems.push_back(problem(path().empty() ? "(value)" : path(),
                                       "a number within the range of a double", shorten(token)));
        } else {
            syntaxError = true;
            errorByte = position;
            errorText = ex.what();
        }
        return false;
    }

    std::vector<Problem> problems;
    bool syntaxError = false;
    std::size_t errorByte = 0;
    std::string errorText;

private:
    struct Frame {
        bool array = false;
        std::size_t index = 0;
        std::string key;
        std::set<std::string> keys;
    };

    static std::string shorten(const std::string& s) { return s.size() > 40 ? s.substr(0, 37) + "..." : s; }

    std::string path() const {
        std::string p = mRoot;
        for (const Frame& f : mStack) {
            if (f.array) p += "[" + std::to_string(f.index) + "]";
            else p += (p.empty() ? "" : ".") + shorten(f.key);
        }
        return p;
    }
    bool element() {
        if (!mStack.empty() && mStack.back().array) ++mStack.back().index;
        return true;
    }
    bool push(bool array) {
        if (mStack.size() >= kMaxJsonDepth) {
            problems.push_back(problem(path().empty() ? "(value)" : path(),
                                       fmt::format("at most {} levels of nested objects and arrays", kMaxJsonDepth),
                                       "more"));
            return false;
        }
        mStack.push_back(Frame{array, 0, {}, {}});
        return true;
    }
    bool pop() {
        mStack.pop_back();
        return element();
    }

    static constexpr std::size_t kMaxProblems = 20;
    std::string mRoot;
    std::vector<Frame> mStack;
};

/// Line:column of a byte offset, for humans.
std::string lineColumn(const std::string& s, std::size_t byte) {
    std::size_t line = 1, col = 1;
    for (std::size_t i = 0; i + 1 < byte && i < s.size(); ++i) {
        if (s[i] == '\n') {
            ++line;
            col = 1;
        } else {
            ++col;
        }
    }
    return fmt::format("{}:{}", line, col);
}

std::string cutParseError(const std::string& what) {
    std::size_t cut = what.find(": ", what.find("parse error"));
    return cut == std::string::npos ? what : what.substr(cut + 2);
}

const char* fileKind(const struct stat& st) {
    if (S_ISDIR(st.st_mode)) return "a folder";
    if (S_ISFIFO(st.st_mode)) return "a FIFO (named pipe)";
    if (S_ISCHR(st.st_mode)) return "a character device";
    if (S_ISBLK(st.st_mode)) return "a block device";
    if (S_ISSOCK(st.st_mode)) return "a socket";
    return "not a regular file";
}

}  // namespace

bool isValidUtf8(const std::string& s) {
    std::size_t i = 0;
    const std::size_t n = s.size();
    while (i < n) {
        const unsigned char c = static_cast<unsigned char>(s[i]);
        std::size_t len = 0;
        std::uint32_t cp = 0;
        if (c < 0x80) {
            ++i;
            continue;
        } else if ((c & 0xE0) == 0xC0) {
            len = 2;
            cp = c & 0x1F;
        } else if ((c & 0xF0) == 0xE0) {
            len = 3;
            cp = c & 0x0F;
        } else if ((c & 0xF8) == 0xF0) {
            len = 4;
            cp = c & 0x07;
        } else {
            return false;
        }
        if (i + len > n) return false;
        for (std::size_t k = 1; k < len; ++k) {
            const unsigned char d = static_cast<unsigned char>(s[i + k]);
            if ((d & 0xC0) != 0x80) return false;
            cp = (cp << 6) | (d & 0x3F);
        }
        // overlong forms, surrogates, beyond U+10FFFF
        if ((len == 2 && cp < 0x80) || (len == 3 && cp < 0x800) || (len == 4 && cp < 0x10000) ||
            (cp >= 0xD800 && cp <= 0xDFFF) || cp > 0x10FFFF)
            return false;
        i += len;
    }
    return true;
}

std::string printableText(const std::string& s, std::size_t max) {
    std::string out;
    std::size_t i = 0;
    while (i < s.size()) {
        if (out.size() >= max) {
            out += "...";
            break;
        }
        const unsigned char c = static_cast<unsigned char>(s[i]);
        std::size_t len = c < 0x80 ? 1 : (c & 0xE0) == 0xC0 ? 2 : (c & 0xF0) == 0xE0 ? 3 : (c & 0xF8) == 0xF0 ? 4 : 0;
        if (len > 1 && i + len <= s.size() && isValidUtf8(s.substr(i, len))) {
            out.append(s, i, len);
            i += len;
        } else if (len == 1 && c >= 0x20 && c != 0x7F) {
            out += static_cast<char>(c);
            ++i;
        } else {
            out += fmt::format("\\x{:02x}", c);
            ++i;
        }
    }
    return out;
}

json parseJsonText(const std::string& text, const std::string& where, const std::string& root) {
    CheckingSax sax(root);
    const bool ok = json::sax_parse(text, &sax);
    if (sax.syntaxError)
        throw JobError({fmt::format("{}:{}: invalid JSON: {}", where, lineColumn(text, sax.errorByte),
                                    printableText(cutParseError(sax.errorText)))});
    if (!sax.problems.empty()) throw JobError(sax.problems);
    if (!ok) throw JobError({fmt::format("{}: invalid JSON", where)});
    return json::parse(text);  // cannot fail: the same text passed the checking pass
}

std::string readJobText(const std::filesystem::path& path) {
    // O_NONBLOCK: opening a FIFO must not wait for a writer. Only regular files are read.
    const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0)
        throw JobError({fmt::format("cannot read the job file ({})", std::strerror(errno))});
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        const std::string kind = ::fstat(fd, &st) == 0 ? fileKind(st) : "unreadable";
        ::close(fd);
        throw JobError({fmt::format("cannot read the job file: expected a regular file, found {}", kind)});
    }
    auto tooBig = [&](std::uint64_t size) {
        return JobError({fmt::format("cannot read the job file: expected at most {} bytes (16 MiB), found {}",
                                     kMaxJobFileBytes, size)});
    };
    if (static_cast<std::uint64_t>(st.st_size) > kMaxJobFileBytes) {
        ::close(fd);
        throw tooBig(static_cast<std::uint64_t>(st.st_size));
    }
    std::string text;
    text.reserve(static_cast<std::size_t>(st.st_size));
    char buffer[65536];
    while (true) {
        const ssize_t n = ::read(fd, buffer, sizeof(buffer));
        if (n < 0) {
            if (errno == EINTR) continue;
            const int err = errno;
            ::close(fd);
            throw JobError({fmt::format("cannot read the job file ({})", std::strerror(err))});
        }
        if (n == 0) break;
        text.append(buffer, static_cast<std::size_t>(n));
        if (text.size() > kMaxJobFileBytes) {  // grew while being read
            ::close(fd);
            throw tooBig(text.size());
        }
    }
    ::close(fd);
    return text;
}

json parseJobText(const std::string& text, const std::string& where) {
    json doc = parseJsonText(text, where, "");
    if (!doc.is_object())
        throw JobError({fmt::format("{}: expected a JSON object, found {}", where, doc.type_name())});
    return doc;
}

json readJobFile(const std::filesystem::path& path) { return parseJobText(readJobText(path), path.string()); }

void applyOverride(json& document, const std::string& assignment) {
    if (!isValidUtf8(assignment))
        throw JobError({"--set: expected UTF-8 text, found invalid bytes"});
    const std::size_t eq = assignment.find('=');
    if (eq == std::string::npos || eq == 0)
        throw JobError({fmt::format("--set {}: expected KEY=VALUE (e.g. params.grid=512)", assignment)});
    const std::string key = assignment.substr(0, eq);
    const std::string text = assignment.substr(eq + 1);
    json value;
    try {
        value = parseJsonText(text, "--set " + key, key);
    } catch (const JobError& e) {
        // Numbers that overflow, duplicate keys, too deep: real JSON with a problem. Anything else
        // is not JSON at all: a plain string (e.g. --set output.compression=zip).
        if (e.problems().empty() || e.problems().front().find("invalid JSON") != std::string::npos) value = text;
        else throw JobError({fmt::format("--set {}", e.problems().front())});
    }
    if (std::count(key.begin(), key.end(), '.') >= static_cast<long>(kMaxJsonDepth))
        throw JobError({fmt::format("--set {}: expected a key of at most {} segments", key.substr(0, 40), kMaxJsonDepth)});
    json* node = &document;
    std::size_t start = 0;
    std::string walked;
    while (true) {
        std::size_t dot = key.find('.', start);
        std::string part = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
        if (part.empty()) throw JobError({fmt::format("--set {}: empty key segment in '{}'", assignment, key)});
        walked += (walked.empty() ? "" : ".") + part;
        const bool last = dot == std::string::npos;
        if (node->is_array()) {
            std::size_t index = 0;
            const bool digits = !part.empty() && part.size() <= 9 &&
                                std::all_of(part.begin(), part.end(), [](char c) { return c >= '0' && c <= '9'; });
            if (!digits)
                throw JobError({fmt::format("--set {}: {} is an array, expected an index, found '{}'",
                                            assignment, walked.substr(0, walked.size() - part.size() - 1), part)});
            index = std::stoul(part);
            if (index >= node->size())
                throw JobError({fmt::format("--set {}: index {} out of range (array of {})", assignment, index, node->size())});
            node = &(*node)[index];
        } else {
            if (!node->is_object()) *node = json::object();
            node = &(*node)[part];
        }
        if (last) break;
        start = dot + 1;
    }
    *node = std::move(value);
}

const json* valueAt(const json& document, const std::string& key) {
    const json* node = &document;
    std::size_t start = 0;
    while (node) {
        const std::size_t dot = key.find('.', start);
        const std::string part = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
        if (node->is_object()) {
            const auto it = node->find(part);
            node = it == node->end() ? nullptr : &*it;
        } else if (node->is_array()) {
            const bool digits = !part.empty() && part.size() <= 9 &&
                                std::all_of(part.begin(), part.end(), [](char c) { return c >= '0' && c <= '9'; });
            const std::size_t index = digits ? std::stoul(part) : node->size();
            node = index < node->size() ? &(*node)[index] : nullptr;
        } else {
            node = nullptr;
        }
        if (dot == std::string::npos) break;
        start = dot + 1;
    }
    return node;
}

json withDefaults(json document, const json* paramsSchema) {
    applyDefaults(document, jobSchema());
    if (paramsSchema && document.contains("params") && document["params"].is_object())
        applyDefaults(document["params"], *paramsSchema);
    return document;
}

std::vector<int> Job::frameList() const {
    std::vector<int> out;
    for (int f = frames.start; f <= frames.end; f += frames.step) out.push_back(f);
    return out;
}

std::string Job::hash() const {
    const std::string canonical = document.dump();  // keys sorted by nlohmann's std::map
    XXH128_hash_t h = XXH3_128bits(canonical.data(), canonical.size());
    return fmt::format("{:016x}{:016x}", h.high64, h.low64);
}

std::size_t longestFileName(const std::string& jobName, int padding, int firstFrame, int lastFrame,
                            std::string* example) {
    auto tokenWidth = [&](int frame) {
        const std::int64_t f = frame;
        const std::string digits = std::to_string(f < 0 ? -f : f);
        return std::max<std::size_t>(static_cast<std::size_t>(std::max(padding, 1)), digits.size() + (f < 0 ? 1 : 0));
    };
    const std::size_t frameWidth = std::max(tokenWidth(firstFrame), tokenWidth(lastFrame));
    // The longest fixed parts, from io/paths.h and io/atomic_file.cpp: render/NAME.####.exr,
    // preview/NAME.####.png, NAME.usda; the temporary is "." + stem + ".tmp-" + host + "-" + pid
    // + "-" + counter + extension.
    constexpr std::size_t kHost = 64;     // HOST_NAME_MAX
    constexpr std::size_t kPid = 10;      // digits of a 32-bit pid
    constexpr std::size_t kCounter = 10;  // digits of a 32-bit counter
    const std::string stem = jobName + "." + std::string(frameWidth, '#');
    const std::string ext = ".exr";  // ".exr", ".png" and ".usda" minus the frame are no longer
    const std::size_t temp = 1 + stem.size() + 5 + kHost + 1 + kPid + 1 + kCounter + ext.size();
    if (example)
        *example = "." + stem + ".tmp-<host>-<pid>-<n>" + ext;
    return temp;
}

Job parseJob(json document) {
    std::vector<Problem> problems = checkAgainstSchema(document, jobSchema(), "");
    if (!problems.empty()) throw JobError(problems);
    applyDefaults(document, jobSchema());

    Job job;
    job.name = document["name"].get<std::string>();
    job.effect = document["effect"].get<std::string>();
    const json& fr = document["frames"];
    job.frames.start = fr["start"].get<int>();
    job.frames.end = fr["end"].get<int>();
    job.frames.step = fr["step"].get<int>();
    job.frames.fps = fr["fps"].get<double>();
    if (job.frames.end < job.frames.start)
        problems.push_back(problem("frames.end", fmt::format("an integer >= frames.start ({})", job.frames.start),
                                   std::to_string(job.frames.end)));
    const json& out = document["output"];
    job.output.resolution = out["resolution"].get<int>();
    job.output.renderWidth = out["render_resolution"][0].get<int>();
    job.output.renderHeight = out["render_resolution"][1].get<int>();
    job.output.compression = out["compression"].get<std::string>();
    job.output.renderCompression = out["render_compression"].get<std::string>();
    job.output.renderAovs = 0;
    if (out["render_aovs"].is_string()) {
        job.output.renderAovs = kAovAll;
    } else {
        static const std::pair<const char*, unsigned> kGroups[] = {
            {"depth", kAovDepth},   {"normal", kAovNormal}, {"position", kAovPosition},
            {"motion", kAovMotion}, {"matte", kAovMattes},  {"cryptomatte", kAovCryptomatte}};
        for (const auto& g : out["render_aovs"])
            for (const auto& [name, bit] : kGroups)
                if (g == name) job.output.renderAovs |= bit;
    }
    job.output.colorspace = out["colorspace"].get<std::string>();
    job.output.display = out["display"].get<std::string>();
    job.output.view = out["view"].get<std::string>();
    job.output.padding = out["padding"].get<int>();
    job.output.usdMode = out["usd_mode"].get<std::string>();
    job.output.usdShaderDisplacement = out["usd_shader_displacement"].get<int>();
    {
        std::string example;
        const std::size_t longest = longestFileName(job.name, job.output.padding, job.frames.start,
                                                    job.frames.end, &example);
        if (longest > kMaxFileNameBytes) {
            const std::size_t allowed = job.name.size() - (longest - kMaxFileNameBytes);
            problems.push_back(problem(
                "name",
                fmt::format("at most {} bytes with output.padding {} and these frames, so that every "
                            "file name a render writes fits {} bytes (the longest is the temporary {}, {} bytes)",
                            longest - job.name.size() > kMaxFileNameBytes ? 0 : allowed, job.output.padding,
                            kMaxFileNameBytes,
                            example.size() > 80 ? example.substr(0, 20) + "..." + example.substr(example.size() - 50)
                                                : example,
                            longest),
                fmt::format("{} bytes", job.name.size())));
        }
    }
    auto writes = [&](const char* what) {
        for (const auto& w : out["write"])
            if (w == what) return true;
        return false;
    };
    job.output.writeUsd = writes("usd");
    job.output.writeTextures = writes("textures");
    job.output.writeVdb = writes("vdb");
    job.output.writeRender = writes("render");
    job.output.writePreview = writes("preview");
    job.seed = document["seed"].get<std::uint64_t>();
    if (!problems.empty()) throw JobError(problems);
    job.document = std::move(document);
    return job;
}

EffectContext effectContext(const Job& job, std::string workingSpace,
                            std::function<glm::vec3(const glm::vec3&)> srgbToWorking) {
    EffectContext ctx;
    ctx.jobName = job.name;
    ctx.frames = job.frames;
    ctx.resolution = job.output.resolution;
    ctx.seed = job.seed;
    ctx.params = Params(job.document.at("params"), "params");
    const OutputSettings& out = job.output;
    const bool shot = out.writeRender || out.writePreview;  // the shot needs surface and maps
    ctx.needs.surface = out.writeUsd || shot;
    ctx.needs.layers = out.writeTextures || shot;
    ctx.needs.fields = out.writeVdb;
    ctx.needs.render = shot;
    ctx.workingSpace = std::move(workingSpace);
    ctx.srgbToWorking = std::move(srgbToWorking);
    return ctx;
}

void checkParams(Job& job, const json& paramsSchema) {
    json& params = job.document["params"];
    std::vector<Problem> problems = checkAgainstSchema(params, paramsSchema, "params");
    if (!problems.empty()) throw JobError(problems);
    applyDefaults(params, paramsSchema);
}

}  // namespace celwater::job
