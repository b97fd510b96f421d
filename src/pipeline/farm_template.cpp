#include "pipeline/farm_template.h"

#include <fmt/format.h>

namespace celwater::pipeline {

namespace {

// A YAML single-quoted scalar.
std::string quoted(const std::string& s) {
    std::string out = "'";
    for (char c : s) {
        if (c == '\'') out += "''";
        else out += c;
    }
    return out + "'";
}

}  // namespace

std::string openJdRange(const std::vector<int>& frames) {
    // Runs of equal steps: "1001-1024", "1-9:2", "5"; comma-joined.
    std::string out;
    std::size_t i = 0;
    while (i < frames.size()) {
        std::size_t j = i;
        int step = 0;
        if (i + 1 < frames.size()) {
            step = frames[i + 1] - frames[i];
            j = i + 1;
            while (j + 1 < frames.size() && frames[j + 1] - frames[j] == step) ++j;
        }
        if (!out.empty()) out += ",";
        if (j == i) out += std::to_string(frames[i]);
        else if (j == i + 1 && step != 1) {
            out += std::to_string(frames[i]);
            j = i;  // a pair with a gap: the second starts the next run
        } else if (step == 1) out += fmt::format("{}-{}", frames[i], frames[j]);
        else out += fmt::format("{}-{}:{}", frames[i], frames[j], step);
        i = j + 1;
    }
    return out;
}

std::size_t openJdTaskCount(const std::vector<int>& frames, int chunk) {
    // As openjd-model divides a CHUNK[INT] range with rangeConstraint CONTIGUOUS: each run of
    // consecutive integers alone, into ceil(run / chunk) chunks (a stepped range is runs of one).
    std::size_t tasks = 0;
    std::size_t i = 0;
    while (i < frames.size()) {
        std::size_t j = i + 1;
        while (j < frames.size() && frames[j] == frames[j - 1] + 1) ++j;
        tasks += (j - i + static_cast<std::size_t>(chunk) - 1) / static_cast<std::size_t>(chunk);
        i = j;
    }
    return tasks;
}

std::string farmTemplate(const std::string& jobName, const std::string& celwater, const std::string& jobFile,
                         const std::string& outDir, const std::string& frames, int chunk,
                         const std::vector<std::string>& overrides) {
    std::string sets;
    for (const std::string& o : overrides) sets += ", '--set', " + quoted(o);
    std::string t;
    t += "# An Open Job Description template (the format AWS Deadline Cloud runs; openjd-cli runs it\n";
    t += "# locally), printed by `celwater farm`. Step Frames: one task per chunk of ChunkSize frames, each\n";
    t += "# writing its frames' files, USD value clips and records into OutDir (a task costs its own frames;\n";
    t += "# a killed task run again redoes only its unfinished frames). Step Finish: every frame present and\n";
    t += "# whole by its hash (else it fails naming the frames), then the stage and manifest.json, written\n";
    t += "# from the records without evaluating a frame. The same bytes as one `celwater render --usd-mode clips`.\n";
    t += "specificationVersion: 'jobtemplate-2023-09'\n";
    t += "extensions: [TASK_CHUNKING]\n";
    t += "name: " + quoted("celwater " + jobName) + "\n";
    t += "parameterDefinitions:\n";
    // STRING, not PATH: OpenJD takes a PATH default relative to the template's folder, and this
    // template is printed before anyone knows where it will be saved.
    t += "  - name: Celwater\n    type: STRING\n";
    t += "    default: " + quoted(celwater) + "\n";
    t += "    description: The celwater binary (a command on PATH, or an absolute path).\n";
    t += "  - name: JobFile\n    type: STRING\n";
    t += "    default: " + quoted(jobFile) + "\n";
    t += "    description: The celwater job (JSON), an absolute path.\n";
    t += "  - name: OutDir\n    type: STRING\n";
    t += "    default: " + quoted(outDir) + "\n";
    t += "    description: The output folder every task writes into, an absolute path.\n";
    t += "  - name: Frames\n    type: STRING\n";
    t += "    default: " + quoted(frames) + "\n";
    t += "    description: Frames to render, of the job's (an OpenJD range expression, e.g. 1001-1100).\n";
    t += "  - name: ChunkSize\n    type: INT\n";
    t += "    default: " + std::to_string(chunk) + "\n";
    t += "    minValue: 1\n";
    t += "    description: Frames per task.\n";
    t += "steps:\n";
    t += "  - name: Frames\n";
    t += "    parameterSpace:\n";
    t += "      taskParameterDefinitions:\n";
    t += "        - name: Frames\n";
    t += "          type: CHUNK[INT]\n";
    t += "          range: '{{Param.Frames}}'\n";
    t += "          chunks:\n";
    t += "            defaultTaskCount: '{{Param.ChunkSize}}'\n";
    t += "            rangeConstraint: CONTIGUOUS\n";
    t += "    script:\n";
    t += "      actions:\n";
    t += "        onRun:\n";
    t += "          command: '{{Param.Celwater}}'\n";
    t += "          args: ['render', '{{Param.JobFile}}', '--out', '{{Param.OutDir}}', '--usd-mode', 'clips',\n";
    t += "                 '--frames', '{{Task.Param.Frames}}', '--resume'" + sets + "]\n";
    t += "  - name: Finish\n";
    t += "    dependencies:\n";
    t += "      - dependsOn: Frames\n";
    t += "    script:\n";
    t += "      actions:\n";
    t += "        onRun:\n";
    t += "          command: '{{Param.Celwater}}'\n";
    t += "          args: ['farm', '{{Param.JobFile}}', '--out', '{{Param.OutDir}}', '--finish'" + sets + "]\n";
    return t;
}

}  // namespace celwater::pipeline
