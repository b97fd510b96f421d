# An Open Job Description job template (the format AWS Deadline Cloud runs) for any celwater job:
# one task per chunk of frames (the TASK_CHUNKING extension), each writing its frames' files and USD value clips into one shared
# folder, then one task that writes the stage that stitches them. The frames are pure functions of
# the job, so chunks can run on any machine, in any order, and the result is the same bytes as one
# process. Run it locally with:
#   openjd run examples/farm/celwater-job.template.yaml --step Stage --run-dependencies \
#     -p Celwater=build/bin/celwater -p JobFile=examples/ocean.json -p OutDir=out/ocean-farm \
#     -p FrameStart=1001 -p FrameEnd=1024
specificationVersion: 'jobtemplate-2023-09'
extensions: [TASK_CHUNKING]
name: 'celwater {{RawParam.JobFile}}'
parameterDefinitions:
  - name: Celwater
    type: PATH
    objectType: FILE
    default: celwater
    description: The celwater binary (on PATH by default).
  - name: JobFile
    type: PATH
    objectType: FILE
    dataFlow: IN
    description: The celwater job (JSON).
  - name: OutDir
    type: PATH
    objectType: DIRECTORY
    dataFlow: OUT
    description: The shared output folder.
  - name: FrameStart
    type: INT
    description: First frame of the job's range to render.
  - name: FrameEnd
    type: INT
    description: Last frame (inclusive).
  - name: ChunkSize
    type: INT
    default: 4
    minValue: 1
    description: Frames per task.
steps:
  - name: Frames
    parameterSpace:
      taskParameterDefinitions:
        - name: Frames
          # A chunk of frames as a range expression ("1001-1004"), which is celwater's --frames.
          type: CHUNK[INT]
          range: '{{Param.FrameStart}}-{{Param.FrameEnd}}'
          chunks:
            defaultTaskCount: '{{Param.ChunkSize}}'
            rangeConstraint: CONTIGUOUS
    script:
      actions:
        onRun:
          command: '{{Param.Celwater}}'
          args: ['render', '{{Param.JobFile}}', '--out', '{{Param.OutDir}}', '--usd-mode', 'clips',
                 '--frames', '{{Task.Param.Frames}}', '--resume']
  - name: Stage
    dependencies:
      - dependsOn: Frames
    script:
      actions:
        onRun:
          command: '{{Param.Celwater}}'
          args: ['render', '{{Param.JobFile}}', '--out', '{{Param.OutDir}}', '--usd-mode', 'clips',
                 '--resume']
