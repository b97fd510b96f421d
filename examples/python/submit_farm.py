"""Load a job, override a value, validate it, and write its Open Job Description template (what a
farm submitter posts to AWS Deadline Cloud, or runs locally with `openjd run`).

    python examples/python/submit_farm.py examples/ocean.json /shared/out/ocean ocean.template.yaml

Deadline Cloud takes a folder holding template.yaml: `deadline bundle submit FOLDER`."""
import json
import sys

import yaml

import celwater


def main(job_file, out, template_file, chunk=8):
    job = celwater.Job.load(job_file)
    job.set("params.grid", 512)          # as `celwater farm ... --set params.grid=512`
    try:
        job.validate()
    except celwater.JobError as e:
        for path, expected, found in e.problems:
            print(f"{path}: expected {expected}, found {found}", file=sys.stderr)
        return 2
    template = celwater.farm(job, chunk=chunk, out=out)
    with open(template_file, "w") as f:
        yaml.safe_dump(template, f, sort_keys=False, width=100)
    frames = template["parameterDefinitions"][3]["default"]
    print(f"{job.get('name')}: frames {frames} in chunks of {chunk} -> {template_file}")
    print(json.dumps({p["name"]: p["default"] for p in template["parameterDefinitions"]}))
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:4], *map(int, sys.argv[4:5])))
