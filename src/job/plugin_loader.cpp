#include "job/plugin_loader.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <mutex>
#include <set>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <thread>

#include <dlfcn.h>
#include <fcntl.h>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

namespace celwater::job {

namespace fs = std::filesystem;

EffectPlugin::~EffectPlugin() {
    // Effects made by the module must be destroyed before this (the CLI keeps the plugin alive
    // longer than its effect). Closing is skipped: some libraries register atexit handlers.
}

std::shared_ptr<EffectPlugin> EffectPlugin::load(const fs::path& file) {
    dlerror();
    void* handle = ::dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
        const char* why = dlerror();
        throw PluginError(fmt::format("cannot load effect module {}: {}", file.string(), why ? why : "unknown error"));
    }
    using EntryFn = const EffectModule* (*)();
    auto entry = reinterpret_cast<EntryFn>(::dlsym(handle, "celwater_effect_module"));
    if (!entry)
        throw PluginError(fmt::format(
            "{} is not a celwater effect: it has no entry point 'celwater_effect_module' "
            "(end the effect's file with CELWATER_EXPORT_EFFECT)", file.string()));
    const EffectModule* module = nullptr;
    try {
        module = entry();
    } catch (const std::exception& e) {
        throw PluginError(fmt::format("{}: the entry point threw: {}", file.string(), e.what()));
    } catch (...) {
        throw PluginError(fmt::format("{}: the entry point threw an unknown exception", file.string()));
    }
    if (!module) throw PluginError(fmt::format("{}: the entry point returned nothing", file.string()));
    if (module->apiVersion != kEffectApiVersion)
        throw PluginError(fmt::format(
            "{} was built for effect interface version {}, this celwater has version {}: rebuild it "
            "against this celwater's headers", file.string(), module->apiVersion, kEffectApiVersion));
    auto plugin = std::shared_ptr<EffectPlugin>(new EffectPlugin());
    plugin->mHandle = handle;
    plugin->mModule = module;
    plugin->mName = module->name ? module->name : file.stem().string();
    plugin->mSummary = module->summary ? module->summary : "";
    plugin->mVersion = module->version ? module->version : "";
    plugin->mFile = file;
    try {
        plugin->mSchema = nlohmann::json::parse(module->paramsSchema ? module->paramsSchema : "{}");
    } catch (const nlohmann::json::parse_error& e) {
        throw PluginError(fmt::format("{}: its parameter schema is not valid JSON: {}", file.string(), e.what()));
    }
    if (!plugin->mSchema.is_object())
        throw PluginError(fmt::format("{}: its parameter schema is not a JSON object", file.string()));
    if (!module->create) throw PluginError(fmt::format("{}: the module has no factory", file.string()));
    return plugin;
}

std::unique_ptr<Effect> EffectPlugin::create(const EffectContext& context) const {
    try {
        std::unique_ptr<Effect> effect = mModule->create(context);
        if (!effect) throw PluginError(fmt::format("effect '{}' returned no effect object", mName));
        return effect;
    } catch (const PluginError&) {
        throw;
    } catch (const std::exception& e) {
        throw PluginError(fmt::format("effect '{}' could not start: {}", mName, e.what()));
    } catch (...) {
        throw PluginError(fmt::format("effect '{}' could not start: unknown exception", mName));
    }
}

std::vector<fs::path> pluginSearchPath(const std::string& envPluginPath, const fs::path& installedDir) {
    std::vector<fs::path> dirs;
    std::size_t start = 0;
    while (start <= envPluginPath.size()) {
        std::size_t colon = envPluginPath.find(':', start);
        std::string part = envPluginPath.substr(start, colon == std::string::npos ? std::string::npos : colon - start);
        if (!part.empty()) dirs.emplace_back(part);
        if (colon == std::string::npos) break;
        start = colon + 1;
    }
    if (!installedDir.empty()) dirs.push_back(installedDir);
    return dirs;
}

std::vector<std::string> availableEffects(const std::vector<fs::path>& searchPath) {
    std::set<std::string> names;
    for (const auto& dir : searchPath) {
        std::error_code ec;
        if (!fs::is_directory(dir, ec)) continue;
        for (const auto& entry : fs::directory_iterator(dir, ec))
            if (entry.path().extension() == ".so") names.insert(entry.path().stem().string());
    }
    return {names.begin(), names.end()};
}

std::string probeModule(const fs::path& file, int timeoutSeconds) {
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0) return "";  // cannot probe: load in-process as before
    std::fflush(nullptr);
    const pid_t pid = ::fork();
    if (pid < 0) {
        ::close(fds[0]);
        ::close(fds[1]);
        return "";
    }
    if (pid == 0) {
        ::close(fds[0]);
        // A module that crashes must kill the child by its signal, which the parent reports, not
        // run a handler the process inherited (a sanitizer's, which would exit with a status
        // instead and file a report about the module's own crash).
        for (int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT}) ::signal(sig, SIG_DFL);
        std::string answer;
        try {
            EffectPlugin::load(file);
        } catch (const std::exception& e) {
            answer = e.what();
            if (answer.empty()) answer = "cannot load";
        } catch (...) {
            answer = "cannot load: unknown exception";
        }
        const std::string message = answer.empty() ? std::string("ok") : answer;
        ssize_t ignored = ::write(fds[1], message.data(), message.size());
        (void)ignored;
        ::_exit(0);  // no atexit handlers, no static destructors of the module
    }
    ::close(fds[1]);
    std::string text;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(timeoutSeconds);
    bool timedOut = false;
    while (true) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
        if (left <= 0) {
            timedOut = true;
            break;
        }
        pollfd p{fds[0], POLLIN, 0};
        const int r = ::poll(&p, 1, static_cast<int>(std::min<long long>(left, 1000)));
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) continue;
        char buffer[4096];
        const ssize_t n = ::read(fds[0], buffer, sizeof(buffer));
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) break;
        text.append(buffer, static_cast<std::size_t>(n));
    }
    ::close(fds[0]);
    if (timedOut) ::kill(pid, SIGKILL);
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    if (timedOut)
        return fmt::format("{}: did not finish loading within {} s", file.string(), timeoutSeconds);
    if (WIFSIGNALED(status))
        return fmt::format("{}: crashed while loading ({})", file.string(), ::strsignal(WTERMSIG(status)));
    if (text == "ok") return "";
    if (text.empty()) return fmt::format("{}: exited while loading (status {})", file.string(), WEXITSTATUS(status));
    return text;
}

std::shared_ptr<EffectPlugin> loadEffect(const std::string& name, const std::vector<fs::path>& searchPath) {
    for (const auto& dir : searchPath) {
        fs::path candidate = dir / (name + ".so");
        std::error_code ec;
        if (fs::exists(candidate, ec)) {
            static std::mutex mutex;
            static std::map<fs::path, std::shared_ptr<EffectPlugin>> loaded;
            std::lock_guard<std::mutex> lock(mutex);
            const fs::path key = fs::weakly_canonical(candidate, ec);
            if (auto it = loaded.find(key); it != loaded.end()) return it->second;
            const std::string why = probeModule(candidate);
            if (!why.empty()) throw PluginError(why);
            return loaded[key] = EffectPlugin::load(candidate);
        }
    }
    std::string dirs;
    for (const auto& d : searchPath) dirs += (dirs.empty() ? "" : ", ") + d.string();
    std::string found;
    for (const auto& n : availableEffects(searchPath)) found += (found.empty() ? "" : ", ") + n;
    throw PluginError(fmt::format("effect: expected one of the installed effects ({}), found \"{}\" "
                                  "(searched {}; add folders with $CELWATER_PLUGIN_PATH)",
                                  found.empty() ? "none" : found, name, dirs));
}

}  // namespace celwater::job
