// celwater Python module (_celwater): the pipeline TD's API over the same library the command
// calls — pipeline::prepareJob, render, finishJob, makeFarmTemplate, listEffects. Nothing here
// renders, validates or formats a message of its own: it converts arguments and answers, runs
// the work off Python's main thread (off_thread.h), and turns the library's errors into Python
// exceptions. The public names are re-exported by celwater/__init__.py; the stubs are
// celwater/__init__.pyi.
#include "python/convert.h"
#include "python/frame.h"
#include "python/off_thread.h"

#include "io/atomic_file.h"
#include "io/install/install_dirs.h"
#include "job/job.h"
#include "job/schema_check.h"
#include "pipeline/effects.h"
#include "pipeline/farm_template.h"
#include "pipeline/frame_output.h"
#include "pipeline/prepare.h"
#include "pipeline/render.h"

#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cerrno>
#include <deque>
#include <filesystem>
#include <optional>

namespace celwater::python {

namespace py = pybind11;
namespace fs = std::filesystem;
using namespace pybind11::literals;

namespace {

py::module_ types() { return py::module_::import("celwater._types"); }

// ---- Errors: the library's, as Python's ----

[[noreturn]] void raise(py::object error) {
    PyErr_SetObject(reinterpret_cast<PyObject*>(Py_TYPE(error.ptr())), error.ptr());
    throw py::error_already_set();
}

void translateErrors(std::exception_ptr p) {
    try {
        if (p) std::rethrow_exception(p);
    } catch (const pipeline::RenderError& e) {
        py::object frame = e.frame() ? py::object(py::int_(*e.frame())) : py::object(py::none());
        py::object error = types().attr("RenderError")(e.what(), "frame"_a = frame, "cause"_a = e.cause(),
                                                      "frames_kept"_a = e.framesKept(), "hint"_a = e.hint());
        PyErr_SetObject(reinterpret_cast<PyObject*>(Py_TYPE(error.ptr())), error.ptr());
    } catch (const job::JobError& e) {
        py::list problems;
        for (const job::Problem& pr : e.details()) problems.append(py::make_tuple(pr.path, pr.expected, pr.found));
        // The label is in the message already (JobErrorWithLabel); a bare JobError has none.
        py::object error = types().attr("JobError")(e.what(), problems, e.problems());
        PyErr_SetObject(reinterpret_cast<PyObject*>(Py_TYPE(error.ptr())), error.ptr());
    } catch (const fs::filesystem_error& e) {
        py::object error = py::reinterpret_borrow<py::object>(PyExc_OSError)(
            e.code().value(), e.code().message(), e.path1().string());
        PyErr_SetObject(PyExc_OSError, error.ptr());
    } catch (const job::PluginError& e) {
        PyErr_SetString(PyExc_RuntimeError, e.what());
    }
}

/// A JobError's message as the command says it (pipeline::badInputLines, the job's label in
/// front), with its problems.
class LabelledJobError : public job::JobError {
public:
    LabelledJobError(const job::JobError& e, const std::string& label)
        : job::JobError(e.details()), mText(join(pipeline::badInputLines(e, label))) {}
    const char* what() const noexcept override { return mText.c_str(); }

private:
    static std::string join(const std::vector<std::string>& lines) {
        std::string out;
        for (const auto& l : lines) out += (out.empty() ? "" : "\n") + l;
        return out;
    }
    std::string mText;
};

// ---- The job ----

/// What render and evaluate need of a job, made once per state of the job (set() starts again).
struct Prepared {
    pipeline::PreparedJob job;
    std::mutex effectMutex;
    std::unique_ptr<Effect> effect;  ///< created by the first evaluate
    std::shared_ptr<FramePool> pool = std::make_shared<FramePool>();
    TopologyCache topology;  ///< GIL held

    const Effect& theEffect() {
        std::lock_guard<std::mutex> lock(effectMutex);
        if (!effect) effect = pipeline::createEffect(job);
        return *effect;
    }
};

class Job {
public:
    static std::shared_ptr<Job> load(const fs::path& path) {
        std::error_code ec;
        if (!fs::exists(path, ec))
            raise(py::reinterpret_borrow<py::object>(PyExc_FileNotFoundError)(ENOENT, "No such file or directory",
                                                                              path.string()));
        auto job = std::make_shared<Job>();
        job->mFile = path.string();
        try {
            job->mSource = pipeline::JobSource::fromFile(path.string());
        } catch (const job::JobError& e) {
            throw LabelledJobError(e, path.string());
        }
        return job;
    }

    static std::shared_ptr<Job> fromDict(py::handle document, const std::optional<fs::path>& baseDir) {
        nlohmann::json doc = toJson(document);
        if (!doc.is_object()) throw py::type_error("expected a dict (the job file's JSON object)");
        auto job = std::make_shared<Job>();
        job->mSource = pipeline::JobSource::fromDocument(std::move(doc), baseDir.value_or(fs::path()), "<dict>");
        return job;
    }

    py::object toDict() const { return toPython(mSource.document); }

    void save(const fs::path& path) {
        io::writeFileAtomic(path, mSource.document.dump(2) + "\n");
        // From now on it is that file's job, as Job.load(path) would give it.
        mSource.baseDir = fs::absolute(path).parent_path();
        mSource.label = path.string();
        mFile = path.string();
        mOverrides.clear();
        mPrepared.reset();
    }

    void set(const std::string& key, py::handle value) {
        // The command's --set: KEY=VALUE with VALUE as JSON text, here the value's own.
        const std::string assignment = key + "=" + toJson(value, key).dump();
        try {
            job::applyOverride(mSource.document, assignment);
        } catch (const job::JobError& e) {
            throw LabelledJobError(e, mSource.label);
        }
        mOverrides.push_back(assignment);
        mPrepared.reset();
    }

    py::object get(const std::string& key) const {
        const nlohmann::json* schema = nullptr;
        std::shared_ptr<job::EffectPlugin> plugin;
        if (mSource.document.contains("effect") && mSource.document["effect"].is_string()) {
            try {
                plugin = job::loadEffect(mSource.document["effect"].get<std::string>(), pipeline::effectSearchPath());
                schema = &plugin->paramsSchema();
            } catch (const std::exception&) {
                // An unknown effect: the job's own defaults still apply.
            }
        }
        const nlohmann::json document = job::withDefaults(mSource.document, schema);
        const nlohmann::json* value = job::valueAt(document, key);
        if (!value) throw py::key_error(key);
        return toPython(*value);
    }

    /// The prepared job (validated, effect loaded, colour config read), made on first use.
    std::shared_ptr<Prepared> prepared() {
        if (!mPrepared) {
            auto p = std::make_shared<Prepared>();
            try {
                p->job = pipeline::prepareJob(mSource, {}, mOcioConfig);
            } catch (const job::JobError& e) {
                throw LabelledJobError(e, mSource.label);
            }
            mPrepared = std::move(p);
        }
        return mPrepared;
    }

    void validate() {
        std::shared_ptr<Prepared> p = prepared();
        try {
            p->theEffect();  // problems the effect finds in its params are bad input too
        } catch (const job::JobError& e) {
            throw LabelledJobError(e, mSource.label);
        }
    }

    const std::string& label() const { return mSource.label; }
    const std::optional<std::string>& file() const { return mFile; }
    const fs::path& baseDir() const { return mSource.baseDir; }
    const std::vector<std::string>& overrides() const { return mOverrides; }
    const std::string& ocioConfig() const { return mOcioConfig; }
    void setOcioConfig(const std::string& path) {
        mOcioConfig = path;
        mPrepared.reset();
    }

private:
    pipeline::JobSource mSource;
    std::optional<std::string> mFile;
    std::vector<std::string> mOverrides;  ///< set() calls as --set assignments (for farm)
    std::string mOcioConfig;
    std::shared_ptr<Prepared> mPrepared;
};

// ---- render ----

/// What the render tells Python: progress on the calling thread (OffThread), warnings through
/// warnings.warn, the command's -v detail through logging ("celwater" logger, debug).
class PythonObserver : public pipeline::RenderObserver {
public:
    PythonObserver(OffThread& thread, py::object progress) : mThread(thread), mProgress(std::move(progress)) {}

    void started(std::size_t frames, const std::string&) override {
        std::lock_guard<std::mutex> lock(mMutex);
        mTotal = frames;
    }
    void frameDone(const pipeline::FrameReport& r) override { push(mReports, r); }
    void note(const std::string& line) override { push(mNotes, line); }
    void warning(const std::string& line) override { push(mWarnings, line); }
    bool stopRequested() const override { return mThread.stop(); }

    /// GIL held.
    void deliver() {
        std::deque<pipeline::FrameReport> reports;
        std::deque<std::string> notes, warnings;
        std::size_t total = 0;
        {
            std::lock_guard<std::mutex> lock(mMutex);
            reports.swap(mReports);
            notes.swap(mNotes);
            warnings.swap(mWarnings);
            total = mTotal;
        }
        if (!notes.empty() || !reports.empty()) {
            py::object log = py::module_::import("logging").attr("getLogger")("celwater");
            for (const auto& n : notes) log.attr("debug")(n);
            for (const auto& r : reports)
                if (!r.skipped) log.attr("debug")("frame " + std::to_string(r.frame) + ": " + r.stagesText);
        }
        for (const auto& w : warnings)
            if (PyErr_WarnEx(PyExc_UserWarning, w.c_str(), 1) != 0) throw py::error_already_set();
        for (const auto& r : reports) {
            ++mDone;
            if (!mProgress.is_none()) mProgress(r.frame, mDone, total);
        }
    }

private:
    template <typename T>
    void push(std::deque<T>& queue, const T& value) {
        {
            std::lock_guard<std::mutex> lock(mMutex);
            queue.push_back(value);
        }
        mThread.wake();
    }

    OffThread& mThread;
    py::object mProgress;
    std::mutex mMutex;
    std::deque<pipeline::FrameReport> mReports;
    std::deque<std::string> mNotes, mWarnings;
    std::size_t mTotal = 0;
    std::size_t mDone = 0;
};

std::string frameSpec(py::handle frames) {
    if (frames.is_none()) return "";
    if (py::isinstance<py::str>(frames)) return frames.cast<std::string>();
    if (py::isinstance<py::int_>(frames)) return std::to_string(frames.cast<long long>());
    std::string spec;
    for (auto f : frames) spec += (spec.empty() ? "" : ",") + std::to_string(f.cast<long long>());
    return spec;
}

py::object summaryObject(const pipeline::RenderSummary& s) {
    static const char* const kStatus[] = {"complete", "pending", "interrupted"};
    return types().attr("RenderSummary")(
        "status"_a = kStatus[static_cast<int>(s.status)], "job_name"_a = s.jobName,
        "out"_a = py::module_::import("pathlib").attr("Path")(s.outDir.string()), "frames"_a = s.frames,
        "rendered"_a = s.rendered, "skipped"_a = s.skipped, "files"_a = s.files, "bytes"_a = s.bytes,
        "seconds"_a = s.seconds, "stage_seconds"_a = s.stageSeconds, "pending_note"_a = s.pendingNote);
}

py::object render(Job& job, const fs::path& out, py::handle frames, std::optional<int> threads, bool resume,
                  std::optional<std::string> usdMode, py::object progress) {
    if (usdMode && *usdMode != "single" && *usdMode != "clips")
        throw py::value_error("usd_mode: expected 'single' or 'clips', found '" + *usdMode + "'");
    if (threads && (*threads < 0 || *threads > 1024))
        throw py::value_error("threads: expected 0 (all cores) to 1024, found " + std::to_string(*threads));
    if (!progress.is_none() && !PyCallable_Check(progress.ptr()))
        throw py::type_error("progress: expected a callable progress(frame, done, total)");
    const std::shared_ptr<Prepared> prepared = job.prepared();
    pipeline::RenderOptions options;
    options.outDir = out;
    options.frames = frameSpec(frames);
    options.threads = threads.value_or(0);
    options.resume = resume;
    options.usdMode = usdMode.value_or("");
    OffThread thread;
    PythonObserver observer(thread, progress);
    pipeline::RenderSummary summary;
    try {
        thread.run([&] { summary = pipeline::render(prepared->job, options, observer); },
                   [&] { observer.deliver(); });
    } catch (const job::JobError& e) {
        throw LabelledJobError(e, job.label());
    }
    return summaryObject(summary);
}

// ---- evaluate ----

class StopInterrupter : public Interrupter {
public:
    explicit StopInterrupter(const OffThread& thread) : mThread(thread) {}
    bool wasInterrupted() const override { return mThread.stop(); }

private:
    const OffThread& mThread;
};

py::object evaluate(Job& job, double frame, bool shot) {
    const std::shared_ptr<Prepared> prepared = job.prepared();
    std::unique_ptr<FrameData> data = prepared->pool->take();
    OffThread thread;
    const StopInterrupter interrupter(thread);
    try {
        thread.run(
            [&] {
                const Effect& effect = prepared->theEffect();
                effect.evaluateInto(frame, *data, &interrupter);
                if (shot) effect.render(*data, pipeline::shotSettings(prepared->job.job));
            },
            [] {});
    } catch (const job::JobError& e) {
        throw LabelledJobError(e, job.label());
    } catch (const py::error_already_set&) {
        throw;
    } catch (const std::exception& e) {
        // As the command reports an effect that fails (pipeline's Run::evaluateInto).
        const std::string message = "effect '" + prepared->job.job.effect + "' failed at frame " +
                                    std::to_string(static_cast<long long>(frame)) + ": " + e.what();
        throw pipeline::RenderError(message, static_cast<int>(frame), 0, "", e.what());
    }
    return frameObject(std::move(data), prepared->pool, prepared->topology);
}

// ---- farm, effects ----

py::object farm(Job& job, int chunk, const fs::path& out, py::handle frames, const std::string& celwater) {
    if (!job.file())
        throw py::value_error("farm: the tasks read a job file, and this job was made from a dict: "
                              "write it with job.save(path) first");
    const std::shared_ptr<Prepared> prepared = job.prepared();
    pipeline::FarmTemplateOptions o;
    o.celwater = celwater;
    o.jobFile = *job.file();
    o.outDir = out.string();
    o.frames = frameSpec(frames);
    o.chunk = chunk;
    o.overrides = job.overrides();
    try {
        return toPython(pipeline::toJson(pipeline::makeFarmTemplate(prepared->job.job, o).tree));
    } catch (const job::JobError& e) {
        throw LabelledJobError(e, job.label());
    }
}

py::object effectObject(const pipeline::EffectInfo& e) {
    py::list parameters;
    for (const pipeline::EffectParameter& p : e.parameters)
        parameters.append(py::dict("path"_a = p.path, "type"_a = p.type, "units"_a = p.units,
                                   "default"_a = toPython(p.defaultValue), "required"_a = p.required,
                                   "range"_a = p.range, "description"_a = p.description,
                                   "schema"_a = toPython(p.schema)));
    return py::dict("name"_a = e.name, "version"_a = e.version, "summary"_a = e.summary,
                    "file"_a = e.file.string(), "schema"_a = toPython(e.schema), "parameters"_a = parameters);
}

py::list effects() {
    const pipeline::EffectList list = pipeline::listEffects();
    for (const auto& [name, why] : list.skipped) {
        const std::string line = "effect module '" + name + "' skipped: " + why;
        if (PyErr_WarnEx(PyExc_RuntimeWarning, line.c_str(), 1) != 0) throw py::error_already_set();
    }
    py::list out;
    for (const pipeline::EffectInfo& e : list.effects) out.append(effectObject(e));
    return out;
}

}  // namespace

}  // namespace celwater::python

namespace py = pybind11;
using namespace pybind11::literals;

PYBIND11_MODULE(_celwater, m) {
    namespace cp = celwater::python;
    namespace fs = std::filesystem;
    m.doc() = "celwater's C++ core (the same library as the celwater command). Use the celwater package.";
    py::register_exception_translator(&cp::translateErrors);

    py::class_<cp::Job, std::shared_ptr<cp::Job>>(m, "Job", R"(A celwater job: one shot of one effect, as a job file describes it.

Make one with Job.load(path) or Job.from_dict(d); change it with set(), read it with get() (the
schema's defaults applied) or to_dict() (as given); validate() checks it as `celwater validate`
does. render(), evaluate() and farm() take it.)")
        .def_static("load", &cp::Job::load, "path"_a,
                    R"(Reads a job file (JSON) as `celwater render JOB` reads it. Relative paths in it
(prop assets, images) are relative to its folder. Raises FileNotFoundError, or JobError for a
file that is not a job (not a regular file, over 16 MiB, invalid JSON, duplicate keys).)")
        .def_static("from_dict", &cp::Job::fromDict, "document"_a, "base_dir"_a = py::none(),
                    R"(A job from a dict holding what a job file holds. Relative paths in it are relative
to base_dir (default: the current folder).)")
        .def("to_dict", &cp::Job::toDict, "The job as given (after set()), without defaults: what a job file of it would hold.")
        .def("save", &cp::Job::save, "path"_a,
             R"(Writes the job (to_dict()) as a job file, whole or not at all; the job is then that
file's, as Job.load(path) gives it (relative paths in it are relative to the file's folder).)")
        .def("set", &cp::Job::set, "key"_a, "value"_a,
             R"(Sets one value by its dotted path, as the command's --set does:
job.set("params.grid", 512), job.set("output.render_resolution.0", 960). Missing objects are
made. Nothing is validated until validate(), render(), evaluate() or farm().)")
        .def("get", &cp::Job::get, "key"_a,
             R"(The value at a dotted path, with the schema's default where the job gives none
(job.get("params.grid") -> 256 for the ocean). Raises KeyError if there is no such value.)")
        .def("validate", &cp::Job::validate,
             R"(Checks the job as `celwater validate` does: the job, its effect and the effect's
params, the colour config, the images it names. Raises JobError with every problem.)")
        .def_property_readonly("label", &cp::Job::label, "The job's name in messages: its file, or '<dict>'.")
        .def_property_readonly("file", &cp::Job::file, "The job file it was loaded from (None for a dict).")
        .def_property_readonly("base_dir", &cp::Job::baseDir, "The folder its relative paths are relative to.")
        .def_property_readonly("overrides", &cp::Job::overrides,
                               "The set() calls so far, as --set KEY=VALUE (what farm() puts in every task).")
        .def_property("ocio_config", &cp::Job::ocioConfig, &cp::Job::setOcioConfig,
                      "OCIO config file, as --ocio-config ('' = $OCIO, else the built-in config).");

    m.def("render", &cp::render, "job"_a, "out"_a, "frames"_a = py::none(), "threads"_a = py::none(),
          "resume"_a = false, "usd_mode"_a = py::none(), "progress"_a = py::none(),
          R"(Renders `job` into the folder `out`: the files `celwater render JOB --out OUT` writes,
byte for byte, for the same frames, resume and usd_mode.

frames: a --frames spec ("1001-1100", "1-10x2", "1001,1005") or a list of frame numbers; None =
the job's range. threads: worker threads (None or 0 = all cores). resume: skip frames whose files
match manifest.json. usd_mode: "single" or "clips" (None = the job's output.usd_mode).
progress(frame, done, total) is called on the calling thread as each frame finishes (or is
skipped by resume).

The GIL is released while it works. Ctrl-C (SIGINT) stops it as it stops the command: the frames
in flight finish, nothing is left half written, and KeyboardInterrupt is raised; resume=True
continues. Returns a RenderSummary. Raises JobError (bad input: nothing written), RenderError
(a failure while rendering: the frames finished before it are kept), OSError (the folder).)");
    m.def("evaluate", &cp::evaluate, "job"_a, "frame"_a, "shot"_a = false,
          R"(One frame of `job` in memory, as render() would write it: a Frame with the water mesh,
every texture layer as an (H, W, C) float32 array with its channel names, the height fields, the
camera, props and lights. The arrays are views of the frame's own memory (read-only, no copy);
they keep it alive. shot=True also renders the shot through the camera (Frame.render, the
render/ EXR's pixels, and its channel names Frame.render_channels: R, G, B, A and the job's AOVs).
Raises JobError or RenderError (the effect failed).)");
    m.def("farm", &cp::farm, "job"_a, "chunk"_a, "out"_a, "frames"_a = py::none(), "celwater"_a = "",
          R"(The job as an Open Job Description template (what `celwater farm JOB --chunk N --out DIR`
prints), as a dict: a Frames step of tasks of `chunk` frames rendering into `out`, then the
Finish step. The job's set() values go into every task as --set. celwater: the binary the tasks
run ('' = this installation's). The job must come from a file (the tasks read it).)");
    m.def("effects", &cp::effects,
          R"(Every installed effect (the installation's plugins, then $CELWATER_PLUGIN_PATH's): a dict
each with name, version, summary, file, schema (its params JSON Schema) and parameters (path,
type, units, default, required, range, description, schema: the rows of `celwater effects NAME`).)");
    m.def("version", [] { return std::string(celwater::pipeline::version()); }, "celwater's version.");
    m.def("_install_lib_dir", [] { return celwater::io::installLibDir(); },
          "The folder of the libcelwater_core.so in use (the installation's lib).");
}
