// The job file: schema errors name the JSON path, the expectation and what was found; --set
// overrides; defaults.
#include "job/job.h"
#include "job/schema_check.h"

#include <gtest/gtest.h>

#include <algorithm>

using namespace celwater::job;
using nlohmann::json;

namespace {

json goodJob() {
    return json::parse(R"({"name": "shot", "effect": "ocean", "frames": {"start": 1001, "end": 1010}})");
}

std::vector<std::string> problemsOf(const json& doc) {
    try {
        parseJob(doc);
    } catch (const JobError& e) {
        return e.problems();
    }
    return {};
}

bool anyContains(const std::vector<std::string>& lines, const std::string& text) {
    return std::any_of(lines.begin(), lines.end(), [&](const std::string& l) { return l.find(text) != std::string::npos; });
}

}  // namespace

class TestJob : public ::testing::Test {};

TEST_F(TestJob, DefaultsAreFilled) {
    Job job = parseJob(goodJob());
    EXPECT_EQ(job.frames.step, 1);
    EXPECT_DOUBLE_EQ(job.frames.fps, 24.0);
    EXPECT_EQ(job.output.resolution, 1024);
    EXPECT_EQ(job.output.compression, "auto");
    EXPECT_EQ(job.output.padding, 4);
    EXPECT_TRUE(job.output.writeUsd && job.output.writeVdb && job.output.writePreview);
    EXPECT_EQ(job.frameList().size(), 10u);
    EXPECT_EQ(job.document["params"], json::object());
}

TEST_F(TestJob, HashIsStableAndChangesWithContent) {
    Job a = parseJob(goodJob());
    Job b = parseJob(goodJob());
    EXPECT_EQ(a.hash(), b.hash());
    json other = goodJob();
    other["seed"] = 3;
    EXPECT_NE(parseJob(other).hash(), a.hash());
}

TEST_F(TestJob, WrongTypeNamesPathExpectationAndValue) {
    json doc = goodJob();
    doc["frames"]["start"] = "soon";
    auto p = problemsOf(doc);
    ASSERT_EQ(p.size(), 1u);
    EXPECT_EQ(p[0], "frames.start: expected an integer >= -1000000 and <= 10000000, found \"soon\" (string)");
}

TEST_F(TestJob, UnknownKeyGetsSuggestion) {
    json doc = goodJob();
    doc["output"] = {{"resolutoin", 64}};
    auto p = problemsOf(doc);
    ASSERT_EQ(p.size(), 1u);
    EXPECT_EQ(p[0], "output.resolutoin: unknown key (did you mean 'resolution'?)");
}

TEST_F(TestJob, UnknownKeyFarFromAnyListsTheKnownOnes) {
    json doc = goodJob();
    doc["zzzzzz"] = 1;
    auto p = problemsOf(doc);
    ASSERT_EQ(p.size(), 1u);
    EXPECT_TRUE(anyContains(p, "zzzzzz: unknown key; expected one of effect, frames, name, output, params, seed"))
        << p[0];
}

TEST_F(TestJob, EveryProblemIsReported) {
    json doc = goodJob();
    doc["frames"]["step"] = 0;
    doc["output"] = {{"compression", "lzw"}, {"resolution", 1.5}};
    doc.erase("effect");
    auto p = problemsOf(doc);
    EXPECT_EQ(p.size(), 4u);
    EXPECT_TRUE(anyContains(p, "frames.step: expected an integer >= 1"));
    EXPECT_TRUE(anyContains(p, "output.compression: expected one of \"auto\""));
    EXPECT_TRUE(anyContains(p, "output.resolution: expected an integer"));
    EXPECT_TRUE(anyContains(p, "effect: expected a string"));
}

TEST_F(TestJob, EnumTypoGetsSuggestion) {
    json doc = goodJob();
    doc["output"] = {{"usd_mode", "clip"}};
    auto p = problemsOf(doc);
    ASSERT_EQ(p.size(), 1u);
    EXPECT_TRUE(anyContains(p, "did you mean 'clips'?"));
}

TEST_F(TestJob, ArrayItemsArePathedByIndex) {
    json doc = goodJob();
    doc["output"] = {{"render_resolution", {1920, 2}}};
    auto p = problemsOf(doc);
    ASSERT_EQ(p.size(), 1u);
    EXPECT_EQ(p[0], "output.render_resolution[1]: expected an integer >= 16 and <= 8192, found 2 (integer)");
}

TEST_F(TestJob, EndBeforeStart) {
    json doc = goodJob();
    doc["frames"]["end"] = 1000;
    auto p = problemsOf(doc);
    ASSERT_EQ(p.size(), 1u);
    EXPECT_TRUE(anyContains(p, "frames.end: expected an integer >= frames.start (1001), found 1000"));
}

TEST_F(TestJob, OverridesReadJsonElseString) {
    json doc = goodJob();
    applyOverride(doc, "output.resolution=2048");
    applyOverride(doc, "output.compression=zip");
    applyOverride(doc, "params.camera.position=[1, 2, 3]");
    applyOverride(doc, "output.render_resolution=[640, 360]");
    applyOverride(doc, "output.render_resolution.1=480");
    EXPECT_EQ(doc["output"]["resolution"], 2048);
    EXPECT_EQ(doc["output"]["compression"], "zip");
    EXPECT_EQ(doc["params"]["camera"]["position"], json::parse("[1,2,3]"));
    EXPECT_EQ(doc["output"]["render_resolution"], json::parse("[640,480]"));
    Job job = parseJob(doc);
    EXPECT_EQ(job.output.renderHeight, 480);
}

TEST_F(TestJob, BadOverridesAreInputErrors) {
    json doc = goodJob();
    EXPECT_THROW(applyOverride(doc, "output.resolution"), JobError);
    EXPECT_THROW(applyOverride(doc, "=3"), JobError);
    EXPECT_THROW(applyOverride(doc, "output..resolution=3"), JobError);
    applyOverride(doc, "output.render_resolution=[1,2]");
    EXPECT_THROW(applyOverride(doc, "output.render_resolution.5=3"), JobError);
}

TEST_F(TestJob, ParamsAreCheckedAgainstTheEffectSchema) {
    Job job = parseJob(goodJob());
    job.document["params"] = {{"grd", 3}};
    const json schema = json::parse(R"({"type": "object", "additionalProperties": false,
        "properties": {"grid": {"type": "integer", "minimum": 64, "default": 256}}})");
    try {
        checkParams(job, schema);
        FAIL() << "expected a JobError";
    } catch (const JobError& e) {
        ASSERT_EQ(e.problems().size(), 1u);
        EXPECT_EQ(e.problems()[0], "params.grd: unknown key (did you mean 'grid'?)");
    }
    job.document["params"] = json::object();
    checkParams(job, schema);
    EXPECT_EQ(job.document["params"]["grid"], 256);
}

TEST_F(TestJob, ClosestMatch) {
    EXPECT_EQ(closestMatch("framse", {"frames", "name"}), "frames");
    EXPECT_EQ(closestMatch("ocaen", {"ocean", "caustics"}), "ocean");
    EXPECT_EQ(closestMatch("xyz", {"frames", "output"}), "");
}
